/*
 * The emulated Kinect through umockdev, seen by unmodified libusb in this process (EmulatorThread):
 * enumeration, descriptors, camera commands, isochronous depth and colour, unplug and replug with
 * libusb hotplug events. Runs under libumockdev-preload (ctest starts it through umockdev-wrapper).
 */
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <thread>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <libusb.h>

#include "driver/emulator/device_model.h"
#include "driver/emulator/umockdev_kinect.h"
#include "tests/support/test_support.h"

namespace facekiosk::driver::emu {
namespace {

const test::Requirement kPreload{"libumockdev-preload in LD_PRELOAD (run through umockdev-wrapper)", [] {
	const char *p = std::getenv("LD_PRELOAD");
	return p && std::strstr(p, "libumockdev-preload");
}};

using namespace std::chrono_literals;

struct Iso {
	std::vector<std::vector<uint8_t>> packets; /* non-empty packets in arrival order */
	std::atomic<int> inFlight{0};
	std::atomic<int> noDevice{0};
	std::atomic<int> completed{0}; /* URBs that came back COMPLETED */
	std::atomic<bool> stop{false};
	size_t maxPackets = 0;
};

void LIBUSB_CALL isoCallback(libusb_transfer *xfer)
{
	auto *iso = static_cast<Iso *>(xfer->user_data);
	if (xfer->status == LIBUSB_TRANSFER_NO_DEVICE) {
		iso->noDevice++;
		iso->inFlight--;
		return;
	}
	if (xfer->status == LIBUSB_TRANSFER_COMPLETED) {
		iso->completed++;
		for (int i = 0; i < xfer->num_iso_packets; i++) {
			const auto &d = xfer->iso_packet_desc[i];
			if (d.actual_length > 0 && iso->packets.size() < iso->maxPackets) {
				const uint8_t *p = libusb_get_iso_packet_buffer_simple(xfer, unsigned(i));
				iso->packets.emplace_back(p, p + d.actual_length);
			}
		}
	}
	if (iso->stop || xfer->status != LIBUSB_TRANSFER_COMPLETED || libusb_submit_transfer(xfer) != 0)
		iso->inFlight--;
}

class UmockdevLibusb : public ::testing::Test
{
protected:
	void start(const std::string &faults = "", bool pace = false)
	{
		DeviceOptions options;
		options.faults = *parseFaultSpec(faults);
		emulator_ = EmulatorThread::create(makeSyntheticSource(), options, {pace});
		ASSERT_TRUE(emulator_);
		ASSERT_EQ(libusb_init(&ctx_), 0);
	}

	void TearDown() override
	{
		if (cam_)
			libusb_close(cam_);
		if (ctx_)
			libusb_exit(ctx_);
		emulator_.reset();
	}

	libusb_device_handle *openCamera()
	{
		libusb_device_handle *h = libusb_open_device_with_vid_pid(ctx_, 0x045e, 0x02ae);
		EXPECT_TRUE(h);
		if (h) {
			EXPECT_EQ(libusb_kernel_driver_active(h, 0), 0);
			EXPECT_EQ(libusb_claim_interface(h, 0), 0);
		}
		return h;
	}

	int command(uint16_t cmd, std::vector<uint16_t> words, std::vector<uint8_t> *reply)
	{
		uint8_t out[64];
		int n = buildCommand(Opcode(cmd), tag_, words, out);
		int w = libusb_control_transfer(cam_, 0x40, 0, 0, 0, out, uint16_t(n), 1000);
		if (w != n) {
			ADD_FAILURE() << "command OUT: " << libusb_error_name(w);
			return -1;
		}
		uint8_t in[512];
		int r;
		do
			r = libusb_control_transfer(cam_, 0xc0, 0, 0, 0, in, sizeof(in), 1000);
		while (r == 0);
		CamReply parsed;
		if (r < 0 || parseReply({in, size_t(r)}, Opcode(cmd), tag_, &parsed) != 0) {
			ADD_FAILURE() << "reply IN: " << (r < 0 ? libusb_error_name(r) : "malformed");
			return -1;
		}
		tag_++;
		reply->assign(parsed.payload.begin(), parsed.payload.end());
		return 0;
	}

	void writeRegs(std::span<const RegisterWrite> writes)
	{
		std::vector<uint8_t> reply;
		for (const RegisterWrite &w : writes)
			ASSERT_EQ(command(uint16_t(Opcode::SetParam), {w.reg, w.value}, &reply), 0);
	}

	/* libfreenect's ring: 16 transfers x 16 packets of 1920 bytes. */
	std::vector<libusb_transfer *> submitRing(uint8_t ep, Iso *iso)
	{
		std::vector<libusb_transfer *> xfers;
		for (int i = 0; i < 16; i++) {
			libusb_transfer *x = libusb_alloc_transfer(16);
			auto *buf = new uint8_t[16 * 1920];
			libusb_fill_iso_transfer(x, cam_, ep, buf, 16 * 1920, 16, isoCallback, iso, 0);
			libusb_set_iso_packet_lengths(x, 1920);
			EXPECT_EQ(libusb_submit_transfer(x), 0);
			iso->inFlight++;
			xfers.push_back(x);
		}
		return xfers;
	}

	void cancelRing(std::vector<libusb_transfer *> &xfers, Iso *iso)
	{
		iso->stop = true;
		for (auto *x : xfers)
			libusb_cancel_transfer(x);
		auto deadline = std::chrono::steady_clock::now() + 5s;
		while (iso->inFlight > 0 && std::chrono::steady_clock::now() < deadline) {
			timeval tv{0, 10000};
			libusb_handle_events_timeout(ctx_, &tv);
		}
		EXPECT_EQ(iso->inFlight, 0);
		for (auto *x : xfers) {
			delete[] x->buffer;
			libusb_free_transfer(x);
		}
		xfers.clear();
	}

	void pump(const std::function<bool()> &done, std::chrono::milliseconds timeout)
	{
		auto deadline = std::chrono::steady_clock::now() + timeout;
		while (!done() && std::chrono::steady_clock::now() < deadline) {
			timeval tv{0, 10000};
			libusb_handle_events_timeout(ctx_, &tv);
		}
	}

	std::unique_ptr<EmulatorThread> emulator_;
	libusb_context *ctx_ = nullptr;
	libusb_device_handle *cam_ = nullptr;
	uint16_t tag_ = 0;
};

TEST_F(UmockdevLibusb, EnumeratesCameraAndMotorWithDescriptors)
{
	start();
	libusb_device **list;
	ssize_t n = libusb_get_device_list(ctx_, &list);
	ASSERT_GT(n, 0);
	int found = 0;
	for (ssize_t i = 0; i < n; i++) {
		libusb_device_descriptor d;
		ASSERT_EQ(libusb_get_device_descriptor(list[i], &d), 0);
		if (d.idVendor != 0x045e)
			continue;
		EXPECT_EQ(libusb_get_bus_number(list[i]), 1);
		if (d.idProduct == 0x02ae) {
			found |= 1;
			EXPECT_EQ(d.bcdDevice, 0x010b);
			EXPECT_EQ(libusb_get_max_iso_packet_size(list[i], 0x81), 1920);
			EXPECT_EQ(libusb_get_max_iso_packet_size(list[i], 0x82), 1920);
		} else if (d.idProduct == 0x02b0) {
			found |= 2;
			EXPECT_EQ(d.iSerialNumber, 0);
		}
	}
	libusb_free_device_list(list, 1);
	EXPECT_EQ(found, 3);

	cam_ = openCamera();
	ASSERT_TRUE(cam_);
	unsigned char serial[64];
	EXPECT_EQ(libusb_get_string_descriptor_ascii(cam_, 3, serial, sizeof(serial)), 16);
	EXPECT_STREQ(reinterpret_cast<char *>(serial), "A00366A08793039A");
	std::vector<uint8_t> reply;
	ASSERT_EQ(command(uint16_t(Opcode::GetFixedParams), {0, 0, 0, 0, 0}, &reply), 0);
	EXPECT_EQ(reply.size(), 322u);
	/* An unknown vendor request STALLs. */
	EXPECT_EQ(libusb_control_transfer(cam_, 0x40, 0x33, 0, 0, nullptr, 0, 1000), LIBUSB_ERROR_PIPE);

	libusb_device_handle *motor = libusb_open_device_with_vid_pid(ctx_, 0x045e, 0x02b0);
	ASSERT_TRUE(motor);
	ASSERT_EQ(libusb_claim_interface(motor, 0), 0);
	EXPECT_EQ(libusb_control_transfer(motor, 0x40, kMotorSetTilt, tiltWValue(8), 0, nullptr, 0, 1000), 0);
	uint8_t state[10];
	EXPECT_EQ(libusb_control_transfer(motor, 0xc0, kMotorReadState, 0, 0, state, 10, 1000), 10);
	EXPECT_EQ(parseMotorState(state)->tiltStatus, uint8_t(TiltStatus::Moving));
	libusb_close(motor);
}

TEST_F(UmockdevLibusb, StreamsDepthAndColourThroughIsoUrbs)
{
	start();
	cam_ = openCamera();
	ASSERT_TRUE(cam_);
	Iso depth, video;
	depth.maxPackets = 242 * 3 + 300;
	video.maxPackets = 162 * 3 + 200;
	auto dx = submitRing(0x82, &depth);
	auto vx = submitRing(0x81, &video);
	writeRegs(depthStartSequence(DepthFormat::Packed11));
	writeRegs(colorStartSequence());
	pump([&] { return depth.packets.size() >= depth.maxPackets && video.packets.size() >= video.maxPackets; }, 20s);
	cancelRing(dx, &depth);
	cancelRing(vx, &video);
	ASSERT_GE(depth.packets.size(), 242u * 3);
	ASSERT_GE(video.packets.size(), 162u * 3);
	/* Every packet is a valid header, seq is continuous, frames are SOF, MOF..., EOF. */
	for (auto *s : {&depth, &video}) {
		const bool isDepth = s == &depth;
		const size_t perFrame = isDepth ? 242 : 162;
		for (size_t i = 0; i < s->packets.size(); i++) {
			auto h = parsePacketHeader(s->packets[i]);
			ASSERT_TRUE(h);
			EXPECT_EQ(h->stream(), isDepth ? StreamType::Depth : StreamType::Video);
			PacketKind want = i % perFrame == 0 ? PacketKind::Start
					  : i % perFrame == perFrame - 1 ? PacketKind::End
									 : PacketKind::Middle;
			EXPECT_EQ(h->kind(), want) << i;
			if (i > 0) {
				EXPECT_EQ(h->seq, uint8_t(s->packets[i - 1][5] + 1));
			}
		}
	}
	/* The first depth frame is the synthetic scene's first frame, byte for byte. */
	auto reference = makeSyntheticSource();
	std::vector<uint16_t> values(kFramePixels);
	ASSERT_TRUE(reference->nextDepth(values));
	std::vector<uint8_t> packed(kDepth11FrameBytes), wire;
	packDepth11(values, packed);
	for (size_t i = 0; i < 242; i++)
		wire.insert(wire.end(), depth.packets[i].begin() + 12, depth.packets[i].end());
	EXPECT_EQ(wire, packed);
}

/*
 * A control transfer made while both paced rings stream completes without waiting behind the iso
 * schedule: EP0 is served ahead of the queued iso URBs, and libusb's event loop returns right after
 * it (one EAGAIN). Before, each one sat through up to 26 paced iso reaps (25-80 ms), and a client that
 * was never late never saw an EAGAIN, so the emulator's host-idle gate kept the streams from starting.
 */
TEST_F(UmockdevLibusb, PacedControlTransfersDoNotWaitForIsoReaps)
{
	start("", true);
	cam_ = openCamera();
	ASSERT_TRUE(cam_);
	Iso depth, video;
	depth.maxPackets = video.maxPackets = 100000;
	auto dx = submitRing(0x82, &depth);
	auto vx = submitRing(0x81, &video);
	writeRegs(depthStartSequence(DepthFormat::Packed11));
	writeRegs(colorStartSequence());
	/* The streams start (the host-idle gate opened) and deliver a frame on each endpoint. */
	pump([&] { return depth.packets.size() >= 242 && video.packets.size() >= 162; }, 10s);
	EXPECT_GE(depth.packets.size(), 242u);
	EXPECT_GE(video.packets.size(), 162u);
	size_t worst = 0;
	std::vector<uint8_t> reply;
	for (int i = 0; i < 20; i++) {
		const size_t before = depth.packets.size() + video.packets.size();
		ASSERT_EQ(command(uint16_t(Opcode::GetParam), {kRegDepthFps}, &reply), 0);
		ASSERT_EQ(reply.size(), kReplyBytesGetParam);
		EXPECT_EQ(readLe16(reply.data() + 2), kFps30);
		worst = std::max(worst, depth.packets.size() + video.packets.size() - before);
	}
	/* Packets that arrived inside one command (an OUT and at least two IN polls): at most one 16-packet URB. */
	EXPECT_LE(worst, 16u);
	cancelRing(dx, &depth);
	cancelRing(vx, &video);
}

long residentKb()
{
	std::ifstream statm("/proc/self/statm");
	long sizePages = 0, residentPages = 0;
	statm >> sizePages >> residentPages;
	return residentPages * (sysconf(_SC_PAGESIZE) / 1024);
}

/*
 * The emulator keeps no memory per iso URB. umockdev's reload() orphaned the short copy of every iso
 * URB (about 280 bytes each, 0.3 MB/s at 30 fps): 8000 URBs leaked over 2 MB. This process is both
 * the client and the emulator, and neither allocates per URB once streaming.
 */
TEST_F(UmockdevLibusb, StreamingKeepsNoMemoryPerUrb)
{
#if defined(__SANITIZE_ADDRESS__)
	/* ASan's quarantine keeps freed memory resident: about 1 kB per URB of churn, not a leak. */
	GTEST_SKIP() << "resident set size is not meaningful under AddressSanitizer";
#endif
	start();
	cam_ = openCamera();
	ASSERT_TRUE(cam_);
	Iso depth, video; /* maxPackets 0: the callback keeps nothing */
	auto dx = submitRing(0x82, &depth);
	auto vx = submitRing(0x81, &video);
	writeRegs(depthStartSequence(DepthFormat::Packed11));
	writeRegs(colorStartSequence());
	const auto urbs = [&] { return depth.completed + video.completed; };
	pump([&] { return urbs() >= 2000; }, 30s); /* warm-up: heap and page cache settle */
	ASSERT_GE(urbs(), 2000);
	const long before = residentKb();
	const int from = urbs();
	pump([&] { return urbs() >= from + 8000; }, 60s);
	const long grownKb = residentKb() - before;
	const int measured = urbs() - from;
	cancelRing(dx, &depth);
	cancelRing(vx, &video);
	ASSERT_GE(measured, 8000);
	EXPECT_LT(grownKb, 512) << "resident set grew " << grownKb << " kB over " << measured << " iso URBs";
}

int LIBUSB_CALL onHotplug(libusb_context *, libusb_device *dev, libusb_hotplug_event event, void *user)
{
	libusb_device_descriptor d;
	libusb_get_device_descriptor(dev, &d);
	if (d.idProduct == 0x02ae) {
		auto *events = static_cast<std::vector<std::pair<libusb_hotplug_event, int>> *>(user);
		events->push_back({event, libusb_get_device_address(dev)});
	}
	return 0;
}

TEST_F(UmockdevLibusb, UnplugCompletesTransfersWithNoDeviceAndReplugIsAHotplugEvent)
{
	/* Paced, so the start sequence is done before the second frame ends. */
	start("unplug=10,replug=300", true);
	ASSERT_TRUE(libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG));
	std::vector<std::pair<libusb_hotplug_event, int>> events;
	libusb_hotplug_callback_handle hp;
	ASSERT_EQ(libusb_hotplug_register_callback(
			  ctx_, libusb_hotplug_event(LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED | LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT),
			  LIBUSB_HOTPLUG_NO_FLAGS, 0x045e, LIBUSB_HOTPLUG_MATCH_ANY, LIBUSB_HOTPLUG_MATCH_ANY, onHotplug,
			  &events, &hp),
		  0);
	cam_ = openCamera();
	ASSERT_TRUE(cam_);
	Iso depth;
	depth.maxPackets = 100000;
	auto dx = submitRing(0x82, &depth);
	writeRegs(depthStartSequence(DepthFormat::Packed11));
	pump([&] { return depth.inFlight == 0; }, 10s);
	EXPECT_EQ(depth.inFlight, 0) << "transfers must not hang after an unplug";
	/* Most come back NO_DEVICE; one completing as the device vanished fails its resubmit instead. */
	EXPECT_GE(depth.noDevice, 14);
	EXPECT_EQ(depth.packets.size(), 10u * 242);
	pump([&] { return events.size() >= 1; }, 2s);
	ASSERT_GE(events.size(), 1u);
	EXPECT_EQ(events[0].first, LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT);
	EXPECT_EQ(events[0].second, 2);
	/* Further I/O on the dead handle fails with NO_DEVICE. */
	uint8_t buf[18];
	EXPECT_EQ(libusb_control_transfer(cam_, 0x80, 6, 0x0100, 0, buf, 18, 1000), LIBUSB_ERROR_NO_DEVICE);
	for (auto *x : dx) {
		delete[] x->buffer;
		libusb_free_transfer(x);
	}
	libusb_close(cam_);
	cam_ = nullptr;
	pump([&] { return events.size() >= 2; }, 3s);
	ASSERT_GE(events.size(), 2u);
	EXPECT_EQ(events[1].first, LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED);
	EXPECT_EQ(events[1].second, 4); /* a new device number, as after a real replug */
	cam_ = openCamera();
	ASSERT_TRUE(cam_);
	tag_ = 0;
	std::vector<uint8_t> reply;
	EXPECT_EQ(command(uint16_t(Opcode::GetFixedParams), {0, 0, 0, 0, 0}, &reply), 0);
	libusb_hotplug_deregister_callback(ctx_, hp);
}

/*
 * A process under libumockdev-preload removes its makeTempDir() directories at exit without crashing.
 * The at-exit handler used to run after the list's destructor and hand freed paths to remove_all():
 * the preload's openat() segfaulted on them (exit status 139); without the preload nothing was removed.
 */
TEST(UmockdevPreload, TempDirsAreRemovedAtExitWithoutACrash)
{
	int fds[2];
	ASSERT_EQ(pipe(fds), 0);
	const pid_t child = fork();
	ASSERT_GE(child, 0);
	if (child == 0) {
		close(fds[0]);
		const std::filesystem::path dir = test::makeTempDir("preload-exit");
		std::ofstream(dir / "file") << "x";
		const std::string s = dir.string();
		const bool written = write(fds[1], s.data(), s.size()) == ssize_t(s.size());
		close(fds[1]);
		std::exit(written && !s.empty() ? 0 : 3); /* runs the at-exit handlers */
	}
	close(fds[1]);
	char buf[4096];
	const ssize_t n = read(fds[0], buf, sizeof(buf));
	close(fds[0]);
	int status = 0;
	ASSERT_EQ(waitpid(child, &status, 0), child);
	ASSERT_GT(n, 0);
	const std::filesystem::path dir(std::string(buf, size_t(n)));
	ASSERT_TRUE(WIFEXITED(status)) << "the child died of signal " << (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
	EXPECT_EQ(WEXITSTATUS(status), 0);
	EXPECT_FALSE(std::filesystem::exists(dir)) << dir << " was not removed at exit";
}

} /* namespace */
} /* namespace facekiosk::driver::emu */
