/*
 * facekiosk-usbip-kinect: the emulated Kinect (emu::DeviceModel) behind a USB/IP server, for
 * `usbip attach -r 127.0.0.1 -b 1-1` (camera) and `-b 1-2` (motor). Used by the VM boot test, where
 * the kernel's vhci-hcd turns it into a real USB device.
 */
#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "driver/emulator/device_model.h"
#include "driver/emulator/usbip/usbip_server.h"
#include "driver/log.h"

namespace {

using namespace facekiosk::driver;

std::atomic<bool> gStop{false};

void onSignal(int)
{
	gStop = true;
}

struct Args {
	usbip::ServerOptions server;
	std::string faults, recording, statsPath;
	uint64_t seed = 1;
};

void usage()
{
	std::fprintf(stderr,
		     "usage: facekiosk-usbip-kinect [--address A] [--port N] [--no-pace] [--faults SPEC]\n"
		     "                              [--recording DIR] [--seed N] [--stats FILE]\n"
		     "  Serves the emulated Kinect over USB/IP: bus id 1-1 the camera, 1-2 the motor.\n"
		     "  --faults: loss=P,corrupt=P,gap=P,stall=N:MS,unplug=N,replug=MS (see docs/emulator.md)\n"
		     "  --stats: rewrite FILE every second with key=value counters\n");
}

int parseArgs(int argc, char **argv, Args *args)
{
	for (int i = 1; i < argc; i++) {
		const std::string_view a = argv[i];
		auto value = [&](std::string *out) {
			if (i + 1 >= argc)
				return false;
			*out = argv[++i];
			return true;
		};
		std::string v;
		if (a == "--no-pace") {
			args->server.pace = false;
		} else if (a == "--address" && value(&v)) {
			args->server.address = v;
		} else if (a == "--port" && value(&v)) {
			args->server.port = uint16_t(std::strtoul(v.c_str(), nullptr, 10));
		} else if (a == "--faults" && value(&v)) {
			args->faults = v;
		} else if (a == "--recording" && value(&v)) {
			args->recording = v;
		} else if (a == "--seed" && value(&v)) {
			args->seed = std::strtoull(v.c_str(), nullptr, 10);
		} else if (a == "--stats" && value(&v)) {
			args->statsPath = v;
		} else {
			usage();
			return -EINVAL;
		}
	}
	return 0;
}

void writeStats(const std::string &path, const usbip::ServerStats &s, const emu::DeviceModel &model)
{
	if (path.empty())
		return;
	const std::string tmp = path + ".tmp";
	FILE *f = std::fopen(tmp.c_str(), "w");
	if (!f)
		return;
	const emu::DeviceStats &m = model.stats();
	std::fprintf(f,
		     "connections=%llu\nimports=%llu\nactive_imports=%llu\ndisconnects=%llu\ncontrol_urbs=%llu\n"
		     "iso_urbs=%llu\niso_packets=%llu\niso_bytes=%llu\nunlinks=%llu\ncam_commands=%llu\n"
		     "frames_depth=%llu\nframes_video=%llu\nconnected=%d\n",
		     (unsigned long long)s.connections, (unsigned long long)s.imports,
		     (unsigned long long)s.activeImports, (unsigned long long)s.disconnects,
		     (unsigned long long)s.controlUrbs, (unsigned long long)s.isoUrbs,
		     (unsigned long long)s.isoPackets, (unsigned long long)s.isoBytes,
		     (unsigned long long)s.unlinks, (unsigned long long)m.camCommands,
		     (unsigned long long)m.framesSent[0], (unsigned long long)m.framesSent[1], model.connected() ? 1 : 0);
	std::fclose(f);
	std::rename(tmp.c_str(), path.c_str());
}

int run(int argc, char **argv)
{
	Args args;
	if (parseArgs(argc, argv, &args) < 0)
		return 2;
	auto faults = emu::parseFaultSpec(args.faults);
	if (!faults)
		return 2;
	std::unique_ptr<emu::FrameSource> source = args.recording.empty() ?
		emu::makeSyntheticSource() : emu::makeRecordingSource(args.recording, true);
	if (!source)
		return 1;
	emu::DeviceOptions options;
	options.faults = *faults;
	options.seed = args.seed;
	auto model = emu::DeviceModel::create(std::move(source), options);
	if (!model)
		return 1;
	auto server = usbip::UsbipServer::create(*model, args.server);
	if (!server)
		return 1;
	std::signal(SIGINT, onSignal);
	std::signal(SIGTERM, onSignal);
	std::signal(SIGPIPE, SIG_IGN);
	while (!gStop) {
		if (server->poll(1000) < 0)
			return 1;
		writeStats(args.statsPath, server->stats(), *model);
	}
	writeStats(args.statsPath, server->stats(), *model);
	return 0;
}

} /* namespace */

int main(int argc, char **argv)
{
	return run(argc, argv);
}
