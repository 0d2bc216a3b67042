/*
 * The appliance end to end on the REAL chain: facekiosk-emulator replaying a synthetic two-visitor
 * recording (umockdev, paced, looped) -> libusb -> KinectDevice -> FacePipeline -> the GL avatars "ada" and
 * "pip" -> the file sink (an MJPG video), with the fake line source for the buttons and a test
 * NOTIFY_SOCKET. The test re-runs itself as the emulator's COMMAND (kinect_chain.h); the emulator unplugs
 * the camera after a fixed number of depth frames and replugs it 2 s later.
 *   warm-up until tracking; steady FACEKIOSK_E2E_STEADY_S s (default 60): fps, latency spread, weights vs
 *   the recording's truth, next-person at 1/3 and next-avatar at 2/3; a stalled pipeline (no watchdog
 *   pings, then pings again); unplug (no-camera screen), replug (tracking again, same process).
 * Figures come from the daemon's own per-frame timestamps (App::frameRecords()).
 */
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <gtest/gtest.h>
#include <thread>

#include "appliance/app.h"
#include "appliance/wiring.h"
#include "tests/appliance/kinect_support/kinect_chain.h"
#include "tests/appliance/support/e2e_helpers.h"
#include "tests/support/test_support.h"

using namespace facekiosk::appliance;
using namespace std::chrono_literals;
namespace ft = facekiosk::test;

namespace {

const ft::Requirement kEmulator{"build/bin/facekiosk-emulator (cmake --build build --target facekiosk-emulator)",
				[] { return std::filesystem::exists(ft::emulatorProgram()); }};
const ft::Requirement kRecording{"the two-visitor recording (cmake --build build --target kinect-chain-recording)",
				 [] { return std::filesystem::exists(ft::kinectChainRecording() / "INDEX.txt"); }};
const ft::Requirement kUmockdev{"umockdev (umockdev-run and libumockdev-preload.so.0)",
				[] { return ft::haveProgram("umockdev-run"); }};

constexpr int64_t kWatchdogUsec = 1000000;
constexpr int64_t kMs = 1000000;
constexpr int kFps = 30;
constexpr double kJawCorrelationFloor = 0.7;

int steadySeconds()
{
	const char *env = std::getenv("FACEKIOSK_E2E_STEADY_S");
	return env ? std::max(6, std::atoi(env)) : 60;
}

/* Steady part, stall and its recovery, plus margin for the warm-up: then the emulator unplugs. */
int unplugAfterFrames(int steadyS)
{
	return kFps * (steadyS + 20);
}

bool waitFor(const App &app, AppState s, std::chrono::seconds timeout)
{
	auto until = std::chrono::steady_clock::now() + timeout;
	while (std::chrono::steady_clock::now() < until) {
		if (app.state() == s)
			return true;
		std::this_thread::sleep_for(20ms);
	}
	return false;
}

/* Correlation of the avatar's jawOpen with each visitor's truth over the frames in [from, to). */
std::array<double, 2> jawCorrelations(const std::vector<FrameRecord> &records, const std::vector<ft::TruthRow> &truth,
				      int64_t from, int64_t to, size_t *used)
{
	const int jaw = *facekiosk::pipeline::blendshapeIndex("jawOpen");
	std::vector<double> shown, person[2];
	for (const FrameRecord &r : records) {
		if (!r.sequence || !r.trackInFrame || r.presentNs < from || r.presentNs >= to ||
		    (r.state != AppState::Tracking && r.state != AppState::Switching))
			continue;
		int frame = ft::recordingFrame(r.deviceTimestamp);
		float t[2] = {-1, -1};
		for (const ft::TruthRow &row : truth) {
			if (row.frame == frame && (row.person == 1 || row.person == 2))
				t[row.person - 1] = row.jawOpen;
		}
		if (t[0] < 0 || t[1] < 0)
			continue;
		shown.push_back(r.weights[jaw]);
		person[0].push_back(t[0]);
		person[1].push_back(t[1]);
	}
	*used = shown.size();
	return {ft::correlation(shown, person[0]), ft::correlation(shown, person[1])};
}

} /* namespace */

TEST(ApplianceKinectEndToEnd, RealChain)
{
	const int steadyS = steadySeconds();
	if (!ft::underEmulator()) {
		const std::string faults = "unplug=" + std::to_string(unplugAfterFrames(steadyS)) + ",replug=2000";
		int status = ft::rerunUnderEmulator(faults, {"--gtest_filter=ApplianceKinectEndToEnd.RealChain"},
						    ft::kEmulatorPriority);
		if (status == 77)
			GTEST_SKIP() << "the re-run under the emulator skipped";
		EXPECT_EQ(status, 0) << "the re-run under facekiosk-emulator failed (its output is above)";
		return;
	}

	ft::ScratchDir scratch("e2e-kinect");
	const std::filesystem::path dir = scratch.path();
	ft::NotifyListener notify((dir / "notify.sock").string());
	ASSERT_TRUE(notify.ok());
	ft::exportNotifyEnv(notify, kWatchdogUsec);

	Config config;
	config.camera.source = "kinect";
	config.camera.depthRegistered = true; /* a synthetic recording */
	config.camera.retryIntervalMs = 200;
	config.pipeline.attractAfterMs = 1000;
	config.pipeline.switchingMs = 300;
	/* The GL avatars from the packages the build made, as the Debian package installs them. */
	config.avatar.directory = (ft::buildDir() / "share/facekiosk/avatars").string();
	config.avatar.names = {"ada", "pip"};
	ft::useTestOutputs(config, dir);
	std::string error;
	ASSERT_EQ(validateConfig(config, &error, embeddedAvatarNames()), 0) << error;

	ft::KinectChain chain = ft::makeKinectChain(config);
	ASSERT_TRUE(chain.components.display);
	ButtonLineNames names{config.buttons.nextPerson, config.buttons.previousPerson, config.buttons.nextAvatar,
			      config.buttons.restartLearning};
	auto buttons = FakeLineSource::create(names);
	ASSERT_TRUE(buttons);
	FakeLineSource *lines = buttons.get();
	chain.components.buttons = std::move(buttons);
	FrameSource *camera = chain.source;
	ft::StallableExpression *pipeline = chain.expression;
	auto app = App::create(config, std::move(chain.components));
	ASSERT_TRUE(app);
	int status = -1;
	std::thread runner([&] { status = app->run(); });

	auto now = [] { return nowNs(); };

	/* Warm-up: the GL avatars are built, the stream starts (2-4 s under umockdev), the visitors are found. */
	const bool tracking = waitFor(*app, AppState::Tracking, 60s);
	EXPECT_TRUE(tracking) << "never reached tracking; state " << stateName(app->state());
	std::this_thread::sleep_for(2s);
	const SourceStats statsBefore = camera->stats();
	const ft::SteadyWindow steady = ft::runSteadyWindow(*lines, steadyS);
	ASSERT_EQ(steady.pressStatus, 0);
	const int64_t steadyStart = steady.startNs, steadyEnd = steady.endNs;
	const int64_t personPressAt = steady.personPressNs, avatarPressAt = steady.avatarPressNs;
	const SourceStats statsAfter = camera->stats();

	/* A stalled pipeline: the watchdog pings must stop; they resume when it recovers. */
	const int64_t stallAt = now();
	pipeline->setStalled(true);
	std::this_thread::sleep_for(2500ms);
	const int64_t unstallAt = now();
	pipeline->setStalled(false);
	std::this_thread::sleep_for(2s);

	/* The emulator unplugs the camera: the no-camera screen while retries run; replug: tracking again. */
	const bool lost = waitFor(*app, AppState::NoCamera, 40s);
	const int64_t unplugSeenAt = now();
	EXPECT_TRUE(lost) << "the unplug was not seen; state " << stateName(app->state());
	const bool back = waitFor(*app, AppState::Tracking, 40s);
	const int64_t replugSeenAt = now();
	EXPECT_TRUE(back) << "no tracking after the replug; state " << stateName(app->state());
	std::this_thread::sleep_for(1s);
	EXPECT_EQ(app->metrics().cameraReconnects.load(), 1u);

	app->requestStop();
	runner.join();
	EXPECT_EQ(status, 0);
	const std::vector<FrameRecord> records = app->frameRecords();
	ASSERT_FALSE(records.empty());

	/* Frame rate and sensor-to-present latency over the steady window. */
	const std::string label = "steady " + std::to_string(steadyS) + " s";
	const ft::LatencySummary latency = ft::summarizeLatency(records, steadyStart, steadyEnd, label.c_str());
	EXPECT_GE(latency.fps, 29.0);
	EXPECT_LE(latency.p99Ms - latency.p50Ms, 5.0);
	EXPECT_EQ(statsAfter.droppedFrames - statsBefore.droppedFrames, 0u) << "sensor frames dropped by the driver";

	/* The avatar's jawOpen follows the selected visitor's truth, and the person button changed who. */
	const auto truth = ft::readTruth(ft::kinectChainRecording() / "truth.csv");
	ASSERT_FALSE(truth.empty());
	size_t usedBefore = 0, usedAfter = 0;
	auto before = jawCorrelations(records, truth, steadyStart, personPressAt, &usedBefore);
	auto after = jawCorrelations(records, truth, personPressAt + 1000 * kMs, steadyEnd, &usedAfter);
	std::printf("jawOpen vs truth: before next-person r = %.2f (visitor 1) %.2f (visitor 2) over %zu frames; "
		    "after r = %.2f %.2f over %zu frames\n",
		    before[0], before[1], usedBefore, after[0], after[1], usedAfter);
	const int followedBefore = before[0] >= before[1] ? 0 : 1;
	const int followedAfter = after[0] >= after[1] ? 0 : 1;
	EXPECT_GT(before[followedBefore], kJawCorrelationFloor);
	EXPECT_GT(after[followedAfter], kJawCorrelationFloor);
	EXPECT_NE(followedBefore, followedAfter) << "next person did not move the avatar to the other visitor";

	/* The person button changed the track; the avatar button moved from "ada" to "pip". */
	const ft::ButtonOutcome o = ft::buttonOutcome(records, personPressAt, avatarPressAt, steadyEnd);
	EXPECT_GT(o.trackBefore, 0);
	EXPECT_GT(o.trackAfter, 0);
	EXPECT_NE(o.trackBefore, o.trackAfter);
	EXPECT_EQ(o.avatarBefore, 0);
	EXPECT_EQ(o.avatarAfter, 1);
	EXPECT_TRUE(o.switching);

	/* Unplug showed the no-camera screen; replug returned to tracking. */
	bool noCamera = false, trackingAfterReplug = false;
	for (const FrameRecord &r : records) {
		noCamera |= r.state == AppState::NoCamera && r.presentNs > unstallAt && r.presentNs <= replugSeenAt;
		trackingAfterReplug |= r.state == AppState::Tracking && r.sequence && r.presentNs > unplugSeenAt;
	}
	EXPECT_TRUE(noCamera);
	EXPECT_TRUE(trackingAfterReplug);

	/* systemd's view: READY=1, regular WATCHDOG=1 (gaps below WATCHDOG_USEC), none while stalled. */
	EXPECT_EQ(notify.times("READY=1").size(), 1u);
	auto pings = notify.times("WATCHDOG=1");
	double maxGapMs = 0;
	int stalledPings = 0, pingsAfter = 0;
	for (size_t i = 0; i < pings.size(); ++i) {
		if (i && pings[i - 1] >= steadyStart && pings[i] < stallAt)
			maxGapMs = std::max(maxGapMs, double(pings[i] - pings[i - 1]) * 1e-6);
		/* One ping may still be due from frames completed just before the stall. */
		if (pings[i] > stallAt + kWatchdogUsec * 1000 / 2 + 50 * kMs && pings[i] < unstallAt)
			stalledPings++;
		pingsAfter += pings[i] > unstallAt + 300 * kMs && pings[i] < unplugSeenAt;
	}
	std::printf("WATCHDOG=1: %zu pings, max gap %.0f ms while streaming (limit %lld ms), %d while stalled, %d after\n",
		    pings.size(), maxGapMs, static_cast<long long>(kWatchdogUsec / 1000), stalledPings, pingsAfter);
	EXPECT_GT(pings.size(), size_t(2 * steadyS));
	EXPECT_LT(maxGapMs, kWatchdogUsec / 1000.0);
	EXPECT_EQ(stalledPings, 0);
	EXPECT_GT(pingsAfter, 0);

	/* The outputs: a video with the frames (complete once the display is closed), the metrics textfile. */
	app.reset();
	EXPECT_GT(ft::videoFrameCount(dir / "out.avi"), 29.0 * steadyS);
	const std::string text = ft::readText(dir / "facekiosk.prom");
	EXPECT_NE(text.find("facekiosk_camera_reconnects_total 1\n"), std::string::npos) << text;
	EXPECT_NE(text.find("facekiosk_button_presses_total{button=\"next_person\"} 1\n"), std::string::npos);
}
