/*
 * The real driver stack (KinectDevice + libusb_transport.cpp + unmodified libusb) against the emulated
 * Kinect served through umockdev in this process (emu::EmulatorThread). Same checks as the in-process
 * model tests: byte-exact frames, and under loss, corruption, sequence gaps, a stall and unplug +
 * replug no crash, no hang, only the affected frames lost and every one counted. Runs under
 * libumockdev-preload (ctest starts it through umockdev-wrapper).
 */
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <thread>

#include "driver/emulator/umockdev_kinect.h"
#include "driver/kinect_device.h"
#include "tests/driver/core/device_fixture.h"
#include "tests/support/test_support.h"

using namespace facekiosk::driver;
using namespace facekiosk::driver::test;
using namespace std::chrono_literals;

namespace {

const facekiosk::test::Requirement kPreload{"libumockdev-preload in LD_PRELOAD (run through umockdev-wrapper)", [] {
	const char *p = std::getenv("LD_PRELOAD");
	return p && std::strstr(p, "libumockdev-preload");
}};

struct LibusbRun {
	std::unique_ptr<emu::EmulatorThread> emulator;
	CheckingSink sink;
	std::unique_ptr<KinectDevice> device;
	bool unplugFault = false;

	explicit LibusbRun(const std::string &faults, bool pace = false, int motorReplugLagMs = 0)
	{
		emu::DeviceOptions opts;
		opts.faults = *emu::parseFaultSpec(faults);
		opts.seed = 5;
		unplugFault = opts.faults.unplugAfterFrames >= 0;
		emulator = emu::EmulatorThread::create(std::make_unique<PatternSource>(defaultCalibration()), opts,
						       emu::UmockdevOptions{pace, motorReplugLagMs});
		if (!emulator)
			return;
		/* umockdev serves control transfers slowly while iso URBs stream (tens of ms each, more under
		 * ASan): generous timeouts, so that the tests check the driver, not the harness's speed. */
		KinectOptions ko;
		ko.commandTimeoutMs = 10000;
		ko.controlTimeoutMs = 5000;
		device = KinectDevice::create(createLibusbTransport(), &sink, ko);
	}

	emu::DeviceStats modelStats()
	{
		emu::DeviceStats s;
		emulator->invoke([&](emu::DeviceModel &m, const emu::UmockdevKinect &) { s = m.stats(); });
		return s;
	}

	void streamUntil(uint64_t frames, std::chrono::milliseconds timeout = 20s)
	{
		ASSERT_TRUE(emulator);
		ASSERT_TRUE(device);
		const auto t0 = std::chrono::steady_clock::now();
		ASSERT_EQ(device->open(), 0);
		const auto t1 = std::chrono::steady_clock::now();
		/* With an unplug fault the device may vanish while the streams are being started. */
		const int started = device->start();
		if (started != -ENODEV || !unplugFault) {
			ASSERT_EQ(started, 0);
		}
		std::printf("open %.1f ms, start %.1f ms\n",
			    std::chrono::duration<double, std::milli>(t1 - t0).count(),
			    std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count());
		const auto end = std::chrono::steady_clock::now() + timeout;
		while (std::chrono::steady_clock::now() < end) {
			const StreamStats d = device->stats(StreamType::Depth), v = device->stats(StreamType::Video);
			if (d.frames + d.droppedFrames >= frames && v.frames + v.droppedFrames >= frames)
				break;
			std::this_thread::sleep_for(5ms);
		}
		device->stop();
	}

	void expectAccounted(StreamType s, uint64_t slack)
	{
		const StreamStats st = device->stats(s);
		test::expectAccounted(sink, s, st.frames, st.droppedFrames, modelStats().framesSent[size_t(s)], slack);
	}
};

} /* namespace */

TEST(LibusbReplay, CleanStreamIsByteExact)
{
	LibusbRun run("");
	run.streamUntil(30);
	for (StreamType s : {StreamType::Depth, StreamType::Video}) {
		const StreamStats st = run.device->stats(s);
		EXPECT_GE(st.frames, 30u);
		EXPECT_EQ(st.lostPackets + st.droppedFrames + st.resyncs + st.badPackets, 0u);
		run.expectAccounted(s, 0);
	}
	EXPECT_TRUE(run.device->motor().available());
	EXPECT_EQ(run.device->motor().setLed(Led::Green), 0);
}

class LibusbLoss : public ::testing::TestWithParam<const char *>
{
};

TEST_P(LibusbLoss, OnlyAffectedFramesLostAndAllCounted)
{
	LibusbRun run(GetParam());
	run.streamUntil(40);
	const emu::DeviceStats m = run.modelStats();
	for (StreamType s : {StreamType::Depth, StreamType::Video}) {
		const StreamStats st = run.device->stats(s);
		const uint64_t injected = m.lostPackets[size_t(s)] + m.corruptPackets[size_t(s)] + m.seqGaps[size_t(s)];
		EXPECT_GT(injected, 0u);
		EXPECT_GT(st.droppedFrames, 0u);
		EXPECT_EQ(st.transferErrors, 0u);
		run.expectAccounted(s, 1);
	}
	EXPECT_EQ(run.device->unplugEvents(), 0u);
}

INSTANTIATE_TEST_SUITE_P(Faults, LibusbLoss,
			 ::testing::Values("loss=0.01", "loss=0.05", "corrupt=0.003", "gap=0.003"));

TEST(LibusbReplay, StallLosesNothing)
{
	LibusbRun run("stall=5:300");
	run.streamUntil(15);
	const StreamStats st = run.device->stats(StreamType::Depth);
	EXPECT_GE(st.frames, 15u);
	EXPECT_EQ(st.droppedFrames + st.lostPackets + st.resyncs, 0u);
	EXPECT_EQ(run.device->unplugEvents(), 0u);
	EXPECT_EQ(run.modelStats().stallEvents, 1u);
}

TEST(LibusbReplay, UnplugIsAnEventWithin100msAndReplugResumes)
{
	/* Paced: unpaced iso traffic starves the control transfers of the start sequence. */
	LibusbRun run("unplug=20,replug=300", true);
	run.streamUntil(40);
	EXPECT_EQ(run.modelStats().unplugs, 1u);
	EXPECT_EQ(run.device->unplugEvents(), 1u);
	EXPECT_EQ(run.device->replugEvents(), 1u);
	{
		std::lock_guard lock(run.sink.mutex_);
		EXPECT_EQ(run.sink.lost, 1);
		EXPECT_EQ(run.sink.back, 1);
		EXPECT_GT(run.sink.lastOk[0], run.sink.backAt);
		EXPECT_GT(run.sink.lastOk[1], run.sink.backAt);
	}
	const StreamStats st = run.device->stats(StreamType::Depth);
	EXPECT_GE(st.frames, 38u);
	run.expectAccounted(StreamType::Depth, 1);
	run.expectAccounted(StreamType::Video, 1);
}

/*
 * The camera and the motor come back as two devices, the motor after the camera: the driver reopens the
 * camera at once and must find the motor afterwards (it logged "motor not found" and stayed without it).
 */
TEST(LibusbReplay, MotorWorksAfterReplug)
{
	/* The motor comes back well after the driver has the camera streaming again. */
	LibusbRun run("unplug=10,replug=300", true, 600);
	run.streamUntil(25);
	ASSERT_EQ(run.device->replugEvents(), 1u);
	Motor &motor = run.device->motor();
	const auto end = std::chrono::steady_clock::now() + 5s;
	while (!motor.available() && std::chrono::steady_clock::now() < end)
		std::this_thread::sleep_for(10ms);
	ASSERT_TRUE(motor.available()) << "the re-plugged Kinect's motor 045e:02b0 was not re-opened";
	ASSERT_EQ(motor.setLed(Led::Red), 0);
	ASSERT_EQ(motor.setTilt(12), 0);
	/* The emulated servo moves a few degrees per state read; the accelerometer follows the tilt. */
	MotorState state{};
	for (int i = 0; i < 20 && !(Motor::tiltDegrees(state) == 12 && state.tiltStatus == uint8_t(TiltStatus::Stopped)); i++)
		ASSERT_EQ(motor.readState(&state), 0);
	EXPECT_EQ(Motor::tiltDegrees(state), 12);
	EXPECT_EQ(state.tiltStatus, uint8_t(TiltStatus::Stopped));
	EXPECT_GT(state.accelZ, 0);
	run.emulator->invoke([](emu::DeviceModel &m, const emu::UmockdevKinect &) {
		EXPECT_EQ(m.led(), Led::Red);
		EXPECT_EQ(Motor::tiltDegrees(m.motorState()), 12);
	});
}

TEST(LibusbReplay, LostEventArrivesWithin100ms)
{
	/* Paced, so that the time between the last frame and the loss is real-time. */
	LibusbRun run("unplug=30", true);
	ASSERT_TRUE(run.device);
	ASSERT_EQ(run.device->open(), 0);
	ASSERT_EQ(run.device->start(), 0);
	const auto end = std::chrono::steady_clock::now() + 10s;
	while (std::chrono::steady_clock::now() < end && run.sink.okFrames(StreamType::Depth) < 30)
		std::this_thread::sleep_for(1ms);
	const auto last = std::chrono::steady_clock::now();
	while (std::chrono::steady_clock::now() < end) {
		{
			std::lock_guard lock(run.sink.mutex_);
			if (run.sink.lost)
				break;
		}
		std::this_thread::sleep_for(1ms);
	}
	std::lock_guard lock(run.sink.mutex_);
	ASSERT_EQ(run.sink.lost, 1);
	/* The device vanished right after depth frame 30 was sent. */
	EXPECT_LT(run.sink.lostAt - last, 100ms);
}

TEST(LibusbReplay, NoKinectIsENODEV)
{
	LibusbRun run("");
	run.emulator->invoke([](emu::DeviceModel &m, const emu::UmockdevKinect &) { m.unplug(); });
	std::this_thread::sleep_for(50ms);
	auto device = KinectDevice::create(createLibusbTransport(), &run.sink);
	EXPECT_EQ(device->open(), -ENODEV);
}

TEST(LibusbReplay, RegisterReadsWhileStreaming)
{
	LibusbRun run("", true);
	ASSERT_TRUE(run.device);
	ASSERT_EQ(run.device->open(), 0);
	auto t0 = std::chrono::steady_clock::now();
	uint16_t v = 0;
	for (int i = 0; i < 10; i++)
		ASSERT_EQ(run.device->readRegister(kRegDepthFps, &v), 0);
	const double idleMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
	ASSERT_EQ(run.device->start(), 0);
	t0 = std::chrono::steady_clock::now();
	for (int i = 0; i < 10; i++)
		ASSERT_EQ(run.device->readRegister(kRegDepthFps, &v), 0);
	const double busyMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
	EXPECT_EQ(v, kFps30);
	std::printf("10 register reads: %.1f ms idle, %.1f ms while streaming (paced)\n", idleMs, busyMs);
	run.device->stop();
}
