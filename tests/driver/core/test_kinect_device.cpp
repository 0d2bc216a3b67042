/*
 * KinectDevice against the emulator's in-process device model (tests/driver/core/model_transport.h):
 * the init sequence and calibration, byte-exact streaming, and the fault cases of issue 2 (loss,
 * corruption, sequence gaps, stall, unplug + replug) with every lost frame accounted for.
 */
#include <gtest/gtest.h>

#include <atomic>
#include <future>
#include <pthread.h>
#include <sched.h>
#include <thread>

#include "driver/kinect_device.h"
#include "tests/driver/core/device_fixture.h"
#include "tests/driver/core/model_transport.h"

using namespace facekiosk::driver;
using namespace facekiosk::driver::test;
using namespace std::chrono_literals;

namespace {

Calibration distinctCalibration()
{
	Calibration c = defaultCalibration();
	c.constShift = 203;
	c.padInfo = PadInfo{0, 3, 1};
	c.zeroPlane.referencePixelSizeMm = 0.1052f;
	c.regInfo.ax = 1965;
	return c;
}

struct StreamRun {
	std::unique_ptr<emu::DeviceModel> model;
	CheckingSink sink;
	ModelTransport *transport = nullptr;
	std::unique_ptr<KinectDevice> device;

	explicit StreamRun(emu::FaultSpec faults, uint64_t seed = 3)
	{
		emu::DeviceOptions opts;
		opts.faults = faults;
		opts.seed = seed;
		model = emu::DeviceModel::create(std::make_unique<PatternSource>(distinctCalibration()), opts);
		auto t = std::make_unique<ModelTransport>(model.get());
		transport = t.get();
		KinectOptions ko;
		ko.reopenIntervalMs = 20;
		device = KinectDevice::create(std::move(t), &sink, ko);
	}

	/* Stream until `frames` depth frames were accounted (delivered or dropped) or timeout. */
	void streamUntil(uint64_t frames, std::chrono::milliseconds timeout = 10s)
	{
		ASSERT_EQ(device->open(), 0);
		ASSERT_EQ(device->start(), 0);
		const auto end = std::chrono::steady_clock::now() + timeout;
		while (std::chrono::steady_clock::now() < end) {
			const StreamStats s = device->stats(StreamType::Depth);
			if (s.frames + s.droppedFrames >= frames)
				break;
			std::this_thread::sleep_for(2ms);
		}
		device->stop();
	}

	/* delivered + dropped == sent, allowing the first frame before sync and one cut by an unplug. */
	void expectAccounted(StreamType s, uint64_t slack)
	{
		const StreamStats st = device->stats(s);
		test::expectAccounted(sink, s, st.frames, st.droppedFrames, model->stats().framesSent[size_t(s)], slack);
	}
};

} /* namespace */

TEST(KinectDevice, InitReadsCalibrationAndStreamsByteExact)
{
	StreamRun run({});
	run.streamUntil(20);
	const Calibration c = run.device->calibration();
	EXPECT_EQ(c.constShift, 203);
	EXPECT_EQ(c.padInfo.endLines, 3);
	EXPECT_FLOAT_EQ(c.zeroPlane.referencePixelSizeMm, 0.1052f);
	EXPECT_EQ(c.regInfo.ax, 1965);
	EXPECT_EQ(run.model->cameraRegister(kRegDepthFormat), kDepthFormat11Bit);
	EXPECT_EQ(run.model->cameraRegister(kRegColorFormat), kColorFormatBayer);
	EXPECT_FALSE(run.model->streaming(StreamType::Depth)); /* stop() wrote 0x06 <- 0 */
	EXPECT_FALSE(run.model->streaming(StreamType::Video));
	for (StreamType s : {StreamType::Depth, StreamType::Video}) {
		const StreamStats st = run.device->stats(s);
		EXPECT_GE(st.frames, s == StreamType::Depth ? 20u : 10u);
		EXPECT_EQ(st.lostPackets + st.droppedFrames + st.resyncs + st.badPackets, 0u);
		run.expectAccounted(s, 0);
	}
}

TEST(KinectDevice, RegistersAndMotor)
{
	StreamRun run({});
	ASSERT_EQ(run.device->open(), 0);
	ASSERT_EQ(run.device->writeRegister(kRegIrBrightness, 25), 0);
	uint16_t v = 0;
	ASSERT_EQ(run.device->readRegister(kRegIrBrightness, &v), 0);
	EXPECT_EQ(v, 25);
	ASSERT_TRUE(run.device->motor().available());
	ASSERT_EQ(run.device->motor().setTilt(-10), 0);
	ASSERT_EQ(run.device->motor().setLed(Led::Red), 0);
	EXPECT_EQ(run.model->led(), Led::Red);
	MotorState st;
	ASSERT_EQ(run.device->motor().readState(&st), 0);
	EXPECT_EQ(run.model->motorState().tiltStatus, st.tiltStatus);
}

class Loss : public ::testing::TestWithParam<double>
{
};

TEST_P(Loss, OnlyAffectedFramesLostAndAllCounted)
{
	emu::FaultSpec f;
	f.lossProbability = GetParam();
	StreamRun run(f);
	run.streamUntil(40);
	for (StreamType s : {StreamType::Depth, StreamType::Video}) {
		const StreamStats st = run.device->stats(s);
		const uint64_t lost = run.model->stats().lostPackets[size_t(s)];
		EXPECT_GT(lost, 0u);
		/* Lost packets are seen as sequence gaps; only a loss before the first start packet is not. */
		EXPECT_LE(st.lostPackets, lost);
		EXPECT_GE(st.lostPackets + 3, lost);
		EXPECT_GT(st.droppedFrames, 0u);
		run.expectAccounted(s, 1);
	}
}

INSTANTIATE_TEST_SUITE_P(Rates, Loss, ::testing::Values(0.01, 0.05));

TEST(KinectDevice, CorruptHeadersCostOnlyTheirFrames)
{
	emu::FaultSpec f;
	f.corruptProbability = 0.002;
	StreamRun run(f);
	run.streamUntil(60);
	EXPECT_GT(run.model->stats().corruptPackets[0], 0u);
	for (StreamType s : {StreamType::Depth, StreamType::Video}) {
		const StreamStats st = run.device->stats(s);
		EXPECT_GT(st.frames, 0u);
		EXPECT_LE(st.droppedFrames, run.model->stats().corruptPackets[size_t(s)] * 2 + 1);
		run.expectAccounted(s, 1);
	}
}

TEST(KinectDevice, SequenceGapsDropOnlyTheirFrames)
{
	emu::FaultSpec f;
	f.gapProbability = 0.002;
	StreamRun run(f);
	run.streamUntil(60);
	const uint64_t gaps = run.model->stats().seqGaps[0];
	EXPECT_GT(gaps, 0u);
	const StreamStats st = run.device->stats(StreamType::Depth);
	EXPECT_LE(st.droppedFrames, gaps);
	EXPECT_GE(st.lostPackets, gaps); /* each gap skips 1..3 numbers */
	run.expectAccounted(StreamType::Depth, 1);
	run.expectAccounted(StreamType::Video, 1);
}

TEST(KinectDevice, StallLosesNothing)
{
	emu::FaultSpec f;
	f.stallAfterFrames = 5;
	f.stallMs = 300;
	StreamRun run(f);
	run.streamUntil(15);
	EXPECT_EQ(run.model->stats().stallEvents, 1u);
	const StreamStats st = run.device->stats(StreamType::Depth);
	EXPECT_GE(st.frames, 15u);
	EXPECT_EQ(st.droppedFrames + st.lostPackets + st.resyncs, 0u);
	EXPECT_EQ(run.device->unplugEvents(), 0u);
	run.expectAccounted(StreamType::Depth, 0);
}

TEST(KinectDevice, UnplugIsAnEventAndReplugResumes)
{
	emu::FaultSpec f;
	f.unplugAfterFrames = 8;
	f.replugMs = 150;
	StreamRun run(f);
	run.streamUntil(25);
	EXPECT_EQ(run.model->stats().unplugs, 1u);
	EXPECT_EQ(run.device->unplugEvents(), 1u);
	EXPECT_EQ(run.device->replugEvents(), 1u);
	EXPECT_GE(run.transport->opens.load(), 2);
	{
		std::lock_guard lock(run.sink.mutex_);
		EXPECT_EQ(run.sink.lost, 1);
		EXPECT_EQ(run.sink.back, 1);
		EXPECT_GT(run.sink.backAt, run.sink.lostAt);
		/* Frames came after the replug: streaming resumed in the same process. */
		EXPECT_GT(run.sink.lastOk[0], run.sink.backAt);
		EXPECT_GT(run.sink.lastOk[1], run.sink.backAt);
	}
	const StreamStats st = run.device->stats(StreamType::Depth);
	EXPECT_GE(st.frames, 24u);
	run.expectAccounted(StreamType::Depth, 1);
	run.expectAccounted(StreamType::Video, 1);
}

/* Finding the motor can block for as long as the device takes to answer. The supervisor does that without
 * the lock under which the camera is started: start() returns while the search is still held, and the motor
 * is taken once the search ends. */
TEST(KinectDevice, ASlowMotorSearchDoesNotHoldTheCamera)
{
	StreamRun run({});
	run.transport->makeMotorSlow();
	ASSERT_EQ(run.device->open(), 0);
	ASSERT_TRUE(run.transport->waitForMotorSearch(10s)) << "the supervisor never looked for the motor";
	auto started = std::async(std::launch::async, [&] { return run.device->start(); });
	const bool returned = started.wait_for(10s) == std::future_status::ready;
	run.transport->releaseMotor(); /* before any assertion can return, or the supervisor never ends */
	ASSERT_TRUE(returned) << "start() waited for the motor search";
	EXPECT_EQ(started.get(), 0);
	const auto end = std::chrono::steady_clock::now() + 10s;
	while (!run.device->motor().available() && std::chrono::steady_clock::now() < end)
		std::this_thread::sleep_for(2ms);
	EXPECT_TRUE(run.device->motor().available()) << "the motor was not taken after its search";
	run.device->stop();
}

TEST(KinectDevice, NoDeviceFailsOpenCleanly)
{
	StreamRun run({});
	run.model->unplug();
	EXPECT_EQ(run.device->open(), -ENODEV);
	EXPECT_EQ(run.device->start(), -EINVAL);
}

namespace {

/* Records the scheduling policy of the thread the frames are delivered on (the USB event thread). */
class PolicySink : public CheckingSink
{
public:
	std::span<uint8_t> acquire(StreamType stream, size_t bytes) override
	{
		sched_param sp{};
		int policy = -1;
		if (pthread_getschedparam(pthread_self(), &policy, &sp) == 0) {
			policy_ = policy;
			priority_ = sp.sched_priority;
		}
		return CheckingSink::acquire(stream, bytes);
	}
	std::atomic<int> policy_{-1}, priority_{-1};
};

} /* namespace */

TEST(KinectDevice, EventThreadRunsAtTheRequestedRealtimePriority)
{
	/* Whether this process may use SCHED_FIFO at all (root, CAP_SYS_NICE or RLIMIT_RTPRIO). */
	bool allowed = false;
	std::thread([&] {
		sched_param sp{};
		sp.sched_priority = 3;
		allowed = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
	}).join();
	auto model = emu::DeviceModel::create(std::make_unique<PatternSource>(defaultCalibration()), {});
	PolicySink sink;
	KinectOptions ko;
	ko.eventThreadPriority = 3;
	auto device = KinectDevice::create(std::make_unique<ModelTransport>(model.get()), &sink, ko);
	ASSERT_EQ(device->open(), 0);
	ASSERT_EQ(device->start(), 0);
	const auto end = std::chrono::steady_clock::now() + 10s;
	while (sink.okFrames(StreamType::Depth) < 2 && std::chrono::steady_clock::now() < end)
		std::this_thread::sleep_for(2ms);
	device->stop();
	ASSERT_GE(sink.okFrames(StreamType::Depth), 2u);
	if (allowed) {
		EXPECT_EQ(sink.policy_, SCHED_FIFO);
		EXPECT_EQ(sink.priority_, 3);
	} else {
		EXPECT_EQ(sink.policy_, SCHED_OTHER); /* refused: a warning, and streaming goes on */
	}
	/* The caller's own thread is left alone. */
	int policy = -1;
	sched_param sp{};
	ASSERT_EQ(pthread_getschedparam(pthread_self(), &policy, &sp), 0);
	EXPECT_EQ(policy, SCHED_OTHER);
}
