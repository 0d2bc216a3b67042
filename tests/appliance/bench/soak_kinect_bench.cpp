/*
 * The appliance soak on the REAL chain: facekiosk-emulator replaying the two-visitor recording (paced,
 * looped) -> libusb -> KinectDevice -> FacePipeline -> GL avatar "ada" -> the null display, for
 * FACEKIOSK_SOAK_S seconds (default 10; the soak is 600). The program re-runs itself under the
 * emulator (kinect_chain.h). Reports, as counters: RSS growth after the warm-up (60 s, or 20 % of shorter
 * runs), sensor frames dropped by the driver (after the warm-up and in total), mailbox drops, the
 * sensor-to-present latency p50/p99 over the run after the warm-up, the frame rate, and the process CPU.
 *   FACEKIOSK_SOAK_S=600 build/bin/facekiosk-bench-appliance-soak-kinect --benchmark_repetitions=1
 */
#include <algorithm>
#include <benchmark/benchmark.h>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <thread>

#include "appliance/app.h"
#include "tests/appliance/kinect_support/kinect_chain.h"

using namespace facekiosk::appliance;
namespace ft = facekiosk::test;

namespace {

int soakSeconds()
{
	const char *env = std::getenv("FACEKIOSK_SOAK_S");
	return env ? std::max(5, std::atoi(env)) : 10;
}

double cpuSeconds()
{
	timespec ts{};
	clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
	return double(ts.tv_sec) + double(ts.tv_nsec) * 1e-9;
}

void BM_SoakKinect(benchmark::State &state)
{
	const int seconds = soakSeconds();
	const int warmupS = std::min(60, std::max(2, seconds / 5));
	for (auto _ : state) {
		Config config;
		config.camera.source = "kinect";
		config.camera.depthRegistered = true;
		config.avatar.names = {"ada"};
		config.avatar.initial = "ada";
		config.display.backend = "none";
		config.buttons.backend = "none";
		config.metrics.textfile = "";
		config.runtime.realtimePriority = 10;
		if (const char *rt = std::getenv("FACEKIOSK_SOAK_RT"))
			config.runtime.realtimePriority = std::atoi(rt);
		ft::KinectChain chain = ft::makeKinectChain(config);
		FrameSource *camera = chain.source;
		auto app = App::create(config, std::move(chain.components));
		if (!app) {
			state.SkipWithError("App::create failed");
			return;
		}
		int status = -1;
		std::thread runner([&] { status = app->run(); });
		/* Streaming starts after the GL avatar is built and the camera initialised: count from there. */
		while (app->state() == AppState::Starting || app->state() == AppState::NoCamera)
			std::this_thread::sleep_for(std::chrono::milliseconds(20));
		std::this_thread::sleep_for(std::chrono::seconds(warmupS));
		const double rssWarm = ft::rssKb(), cpuWarm = cpuSeconds();
		const SourceStats statsWarm = camera->stats();
		const uint64_t framesWarm = app->presentedFrames();
		const int64_t warmNs = nowNs();
		std::this_thread::sleep_for(std::chrono::seconds(seconds - warmupS));
		const double rssEnd = ft::rssKb(), cpuEnd = cpuSeconds();
		const SourceStats statsEnd = camera->stats();
		const uint64_t framesEnd = app->presentedFrames();
		const double measuredS = double(nowNs() - warmNs) * 1e-9;
		app->requestStop();
		runner.join();

		std::vector<double> latencyMs;
		for (const FrameRecord &r : app->frameRecords()) {
			if (r.sequence && r.presentNs >= warmNs)
				latencyMs.push_back(double(r.presentNs - r.capturedNs) * 1e-6);
		}
		state.counters["status"] = status;
		state.counters["seconds"] = seconds;
		state.counters["fps"] = double(framesEnd - framesWarm) / measuredS;
		state.counters["rss_growth_kb"] = rssEnd - rssWarm;
		state.counters["rss_kb"] = rssEnd;
		state.counters["cpu_per_s"] = (cpuEnd - cpuWarm) / measuredS;
		state.counters["dropped_driver"] = double(statsEnd.droppedFrames - statsWarm.droppedFrames);
		state.counters["dropped_driver_total"] = double(statsEnd.droppedFrames);
		state.counters["usb_errors"] = double(statsEnd.usbErrors);
		state.counters["dropped_mailbox"] = double(app->metrics().framesDroppedMailbox.load());
		/* The record ring holds the last 16384 frames (9 min at 30 fps): the whole measured part of a
		 * 10-minute soak with a 60 s warm-up. */
		state.counters["latency_frames"] = double(latencyMs.size());
		state.counters["latency_p50_ms"] = ft::quantile(latencyMs, 0.5);
		state.counters["latency_p99_ms"] = ft::quantile(latencyMs, 0.99);
	}
}

BENCHMARK(BM_SoakKinect)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

} /* namespace */

int main(int argc, char **argv)
{
	if (!ft::underEmulator()) {
		if (!std::filesystem::exists(ft::emulatorProgram()) ||
		    !std::filesystem::exists(ft::kinectChainRecording() / "INDEX.txt")) {
			std::printf("SKIP: missing %s or %s (cmake --build build --target facekiosk-emulator "
				    "kinect-chain-recording)\n",
				    ft::emulatorProgram().c_str(), ft::kinectChainRecording().c_str());
			return 77;
		}
		return ft::rerunUnderEmulator("", std::vector<std::string>(argv + 1, argv + argc),
					      ft::kEmulatorPriority);
	}
	benchmark::Initialize(&argc, argv);
	if (benchmark::ReportUnrecognizedArguments(argc, argv))
		return 1;
	benchmark::RunSpecifiedBenchmarks();
	benchmark::Shutdown();
	return 0;
}
