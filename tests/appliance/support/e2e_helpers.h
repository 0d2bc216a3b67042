#pragma once

/* What the two end-to-end tests (synthetic chain, real chain) share. */

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "appliance/app.h"
#include "tests/appliance/support/notify_listener.h"

namespace facekiosk::test {

/** \brief Point sd_notify at `listener` with a watchdog of `watchdogUsec` (any PID may ping). */
void exportNotifyEnv(const NotifyListener &listener, int64_t watchdogUsec);

/**
 * \brief The outputs of an end-to-end run in `dir`: the file sink (out.avi), the fake buttons, the metrics
 * textfile (facekiosk.prom, rewritten every second) and SCHED_FIFO as on the kiosk.
 */
void useTestOutputs(appliance::Config &config, const std::filesystem::path &dir);

/** \brief A short press (80 ms) of an active-low button on the fake line source. \return 0 or -errno */
int pressButton(appliance::FakeLineSource &lines, appliance::Button button);

/** \brief The steady part of an end-to-end run: next-person a third in, next-avatar two thirds in. */
struct SteadyWindow {
	int64_t startNs = 0, personPressNs = 0, avatarPressNs = 0, endNs = 0;
	int pressStatus = 0; /* the first failed press, or 0 */
};
SteadyWindow runSteadyWindow(appliance::FakeLineSource &lines, int seconds);

/** \brief Who and what the frames showed around the next-person and next-avatar presses. */
struct ButtonOutcome {
	int trackBefore = -1, trackAfter = -1;   /* selected track before / 0.5 s after next-person */
	int avatarBefore = -1, avatarAfter = -1; /* avatar before / 0.5 s after next-avatar (until `endNs`) */
	bool switching = false;                  /* a switching screen was shown */
};
ButtonOutcome buttonOutcome(const std::vector<appliance::FrameRecord> &records, int64_t personPressNs,
			    int64_t avatarPressNs, int64_t endNs);

/** \brief The q-quantile (0..1) of `v` (copied and sorted); 0 when empty. */
double quantile(std::vector<double> v, double q);

/** \brief Frame rate and sensor-to-present latency of the sensor frames presented in [startNs, endNs). */
struct LatencySummary {
	std::size_t frames = 0;
	double fps = 0, p50Ms = 0, p99Ms = 0;
};
/** \brief Summarise, and print the summary with each stage's p50/p99 (where a latency tail comes from). */
LatencySummary summarizeLatency(const std::vector<appliance::FrameRecord> &records, int64_t startNs, int64_t endNs,
				const char *label);

/** \brief Frames in a video file (OpenCV), -1 when it cannot be opened. */
double videoFrameCount(const std::filesystem::path &path);
/** \brief A whole text file ("" when absent). */
std::string readText(const std::filesystem::path &path);

} /* namespace facekiosk::test */
