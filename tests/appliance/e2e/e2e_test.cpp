/*
 * The appliance end to end, in one process: the synthetic camera (frames carry their own truth) ->
 * pipeline thread -> built-in avatar -> the file sink (an MJPG video), with the fake line source for the
 * buttons and a test NOTIFY_SOCKET. One scenario of about 60 s (FACEKIOSK_E2E_STEADY_S shortens it):
 *   steady tracking (fps, latency jitter, weights vs truth, READY=1 and regular WATCHDOG=1),
 *   buttons (next person, next avatar), the Kinect LED per state, nobody (attract), unplug (no-camera screen) and replug
 *   (tracking again, no restart), a stalled pipeline (watchdog pings stop, then resume), SIGTERM-free stop.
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
#include "appliance/synthetic.h"
#include "tests/appliance/support/e2e_helpers.h"
#include "tests/support/test_support.h"

using namespace facekiosk::appliance;
using namespace std::chrono_literals;

namespace {

constexpr int64_t kWatchdogUsec = 400000;

int64_t now()
{
	return nowNs();
}

} /* namespace */

TEST(ApplianceEndToEnd, Scenario)
{
	const char *env = std::getenv("FACEKIOSK_E2E_STEADY_S");
	const int steadyS = env ? std::max(5, std::atoi(env)) : 40;
	auto dir = facekiosk::test::makeTempDir("e2e");
	std::filesystem::create_directories(dir / "avatars/fox");

	facekiosk::test::NotifyListener notify((dir / "notify.sock").string());
	ASSERT_TRUE(notify.ok());
	facekiosk::test::exportNotifyEnv(notify, kWatchdogUsec);

	Config config;
	config.camera.source = "synthetic";
	config.camera.retryIntervalMs = 200;
	config.pipeline.attractAfterMs = 500;
	config.pipeline.switchingMs = 300;
	config.avatar.directory = (dir / "avatars").string();
	config.avatar.names = {"builtin", "fox"};
	facekiosk::test::useTestOutputs(config, dir);
	std::string error;
	ASSERT_EQ(validateConfig(config, &error), 0) << error;

	ButtonLineNames names{config.buttons.nextPerson, config.buttons.previousPerson, config.buttons.nextAvatar,
			      config.buttons.restartLearning};
	auto source = std::make_unique<SyntheticFrameSource>(30, threadPriority(config, ThreadRole::Usb));
	auto expression = std::make_unique<SyntheticExpressionSource>();
	auto buttons = FakeLineSource::create(names);
	ASSERT_TRUE(buttons);
	SyntheticFrameSource *camera = source.get();
	SyntheticExpressionSource *pipeline = expression.get();
	FakeLineSource *lines = buttons.get();
	camera->setPeople(2);

	Components c;
	c.source = std::move(source);
	c.expression = std::move(expression);
	c.avatar = std::make_unique<BuiltinAvatarView>(config.avatar.names);
	c.display = createDisplay(config);
	c.buttons = std::move(buttons);
	auto app = App::create(config, std::move(c));
	ASSERT_TRUE(app);
	int status = -1;
	std::thread runner([&] { status = app->run(); });


	/* Steady tracking, with a person switch and an avatar switch a third and two thirds in. */
	std::this_thread::sleep_for(2s); /* warm-up: threads up, first frames, video file opened */
	const facekiosk::test::SteadyWindow steady = facekiosk::test::runSteadyWindow(*lines, steadyS);
	ASSERT_EQ(steady.pressStatus, 0);
	const int64_t steadyStart = steady.startNs, steadyEnd = steady.endNs;
	const int64_t personPressAt = steady.personPressNs, avatarPressAt = steady.avatarPressNs;

	/* The Kinect LED shows the state (camera.led, on by default): green while tracking. */
	EXPECT_EQ(camera->led(), LedState::Green);

	/* Nobody there: attract (blinking green); somebody again: tracking. */
	camera->setPeople(0);
	std::this_thread::sleep_for(1500ms);
	EXPECT_EQ(app->state(), AppState::Attract);
	EXPECT_EQ(camera->led(), LedState::BlinkGreen);
	camera->setPeople(1);
	std::this_thread::sleep_for(1s);
	EXPECT_EQ(app->state(), AppState::Tracking);
	EXPECT_EQ(camera->led(), LedState::Green);

	/* Unplug: the no-camera screen while retries run; replug: tracking, same process. */
	const int64_t unplugAt = now();
	camera->setPlugged(false);
	std::this_thread::sleep_for(2s);
	EXPECT_EQ(app->state(), AppState::NoCamera);
	const int64_t replugAt = now();
	camera->setPlugged(true);
	std::this_thread::sleep_for(2s);
	EXPECT_EQ(app->state(), AppState::Tracking);
	EXPECT_EQ(app->metrics().cameraReconnects.load(), 1u);

	/* A stalled pipeline: the watchdog pings must stop; they resume when it recovers. */
	const int64_t stallAt = now();
	pipeline->setStalled(true);
	std::this_thread::sleep_for(2s);
	const int64_t unstallAt = now();
	pipeline->setStalled(false);
	std::this_thread::sleep_for(1500ms);

	app->requestStop();
	runner.join();
	EXPECT_EQ(status, 0);

	const std::vector<FrameRecord> records = app->frameRecords();
	ASSERT_FALSE(records.empty());

	/* Frame rate and sensor-to-present latency over the steady window. */
	const std::string label = "steady " + std::to_string(steadyS) + " s";
	const facekiosk::test::LatencySummary latency =
		facekiosk::test::summarizeLatency(records, steadyStart, steadyEnd, label.c_str());
	EXPECT_GE(latency.fps, 29.0);
	EXPECT_LE(latency.p99Ms - latency.p50Ms, 5.0);
	EXPECT_EQ(app->metrics().framesDroppedDriver.load(), 0u);

	/* Every tracking frame shows the weights of its own sensor frame and selected visitor. */
	int checked = 0, wrong = 0;
	for (const FrameRecord &r : records) {
		if (!r.sequence || (r.state != AppState::Tracking && r.state != AppState::Switching) || r.trackId < 1 ||
		    !r.trackInFrame)
			continue;
		auto truth = syntheticTruth(r.sequence, r.trackId - 1);
		for (std::size_t i = 0; i < truth.size(); ++i)
			wrong += std::fabs(truth[i] - r.weights[i]) > 0.5f / 255.0f + 1e-6f;
		checked++;
	}
	EXPECT_GT(checked, 29 * steadyS);
	EXPECT_EQ(wrong, 0);

	/* The person button moved the avatar from visitor 1 to visitor 2; the avatar button to "fox". */
	const auto o = facekiosk::test::buttonOutcome(records, personPressAt, avatarPressAt, steadyEnd);
	EXPECT_EQ(o.trackBefore, 1);
	EXPECT_EQ(o.trackAfter, 2);
	EXPECT_EQ(o.avatarBefore, 0);
	EXPECT_EQ(o.avatarAfter, 1);
	EXPECT_TRUE(o.switching);
	EXPECT_EQ(app->metrics().buttonPresses[static_cast<int>(Button::NextPerson)].load(), 1u);
	EXPECT_EQ(app->metrics().buttonPresses[static_cast<int>(Button::NextAvatar)].load(), 1u);

	/* Unplug showed the no-camera screen; replug returned to tracking. */
	bool noCamera = false, trackingAfterReplug = false;
	for (const FrameRecord &r : records) {
		noCamera |= r.state == AppState::NoCamera && r.presentNs > unplugAt && r.presentNs < replugAt;
		trackingAfterReplug |= r.state == AppState::Tracking && r.presentNs > replugAt && r.presentNs < stallAt;
	}
	EXPECT_TRUE(noCamera);
	EXPECT_TRUE(trackingAfterReplug);

	/* systemd's view: READY=1, regular WATCHDOG=1 (gaps below WATCHDOG_USEC), none while stalled. */
	auto ready = notify.times("READY=1");
	ASSERT_EQ(ready.size(), 1u);
	auto pings = notify.times("WATCHDOG=1");
	double maxGapMs = 0, maxGapAtS = 0;
	int stalledPings = 0, pingsAfter = 0;
	for (std::size_t i = 0; i < pings.size(); ++i) {
		if (i && pings[i] < stallAt && double(pings[i] - pings[i - 1]) * 1e-6 > maxGapMs) {
			maxGapMs = double(pings[i] - pings[i - 1]) * 1e-6;
			maxGapAtS = double(pings[i - 1] - steadyStart) * 1e-9;
		}
		/* One ping may still be due from frames completed just before the stall. */
		if (pings[i] > stallAt + kWatchdogUsec * 1000 / 2 + 50000000 && pings[i] < unstallAt)
			stalledPings++;
		pingsAfter += pings[i] > unstallAt + 200000000;
	}
	std::printf("WATCHDOG=1: %zu pings, max gap %.0f ms at +%.2f s (limit %lld ms; unplug +%.2f s, replug +%.2f s), "
		    "%d while stalled, %d after\n",
		    pings.size(), maxGapMs, maxGapAtS, static_cast<long long>(kWatchdogUsec / 1000),
		    double(unplugAt - steadyStart) * 1e-9, double(replugAt - steadyStart) * 1e-9, stalledPings, pingsAfter);
	EXPECT_GT(pings.size(), size_t(2 * steadyS));
	EXPECT_LT(maxGapMs, kWatchdogUsec / 1000.0);
	EXPECT_EQ(stalledPings, 0);
	EXPECT_GT(pingsAfter, 0);
	bool stopping = false;
	for (const auto &m : notify.messages()) {
		stopping |= m.text == "STOPPING=1";
		EXPECT_EQ(m.pid, getpid());
	}
	EXPECT_TRUE(stopping);

	/* The outputs: a video with the frames (complete once the display is closed), the metrics textfile. */
	app.reset();
	EXPECT_GT(facekiosk::test::videoFrameCount(dir / "out.avi"), 29.0 * steadyS);
	const std::string text = facekiosk::test::readText(dir / "facekiosk.prom");
	EXPECT_NE(text.find("facekiosk_camera_reconnects_total 1\n"), std::string::npos) << text;
	EXPECT_NE(text.find("facekiosk_button_presses_total{button=\"next_person\"} 1\n"), std::string::npos);
}
