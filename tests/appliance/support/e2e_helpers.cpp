#include "tests/appliance/support/e2e_helpers.h"

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <opencv2/videoio.hpp>
#include <thread>

namespace facekiosk::test {

void exportNotifyEnv(const NotifyListener &listener, int64_t watchdogUsec)
{
	setenv("NOTIFY_SOCKET", listener.path().c_str(), 1);
	setenv("WATCHDOG_USEC", std::to_string(watchdogUsec).c_str(), 1);
	unsetenv("WATCHDOG_PID");
}

void useTestOutputs(appliance::Config &config, const std::filesystem::path &dir)
{
	config.display.backend = "file";
	config.display.filePath = (dir / "out.avi").string();
	config.buttons.backend = "fake";
	config.buttons.fakePath = (dir / "buttons.fifo").string(); /* in-process tests inject through a pipe instead */
	config.metrics.textfile = (dir / "facekiosk.prom").string();
	config.metrics.intervalS = 1;
	config.runtime.realtimePriority = 10; /* refused without privileges (logged) */
}

int pressButton(appliance::FakeLineSource &lines, appliance::Button button)
{
	int ret = lines.inject(button, false); /* active low: pressed */
	std::this_thread::sleep_for(std::chrono::milliseconds(80));
	return ret < 0 ? ret : lines.inject(button, true);
}

SteadyWindow runSteadyWindow(appliance::FakeLineSource &lines, int seconds)
{
	SteadyWindow w;
	auto sleepS = [](int s) { std::this_thread::sleep_for(std::chrono::seconds(s)); };
	w.startNs = appliance::nowNs();
	sleepS(seconds / 3);
	w.personPressNs = appliance::nowNs();
	w.pressStatus = pressButton(lines, appliance::Button::NextPerson);
	sleepS(seconds / 3);
	w.avatarPressNs = appliance::nowNs();
	int ret = pressButton(lines, appliance::Button::NextAvatar);
	w.pressStatus = w.pressStatus < 0 ? w.pressStatus : ret;
	sleepS(seconds - 2 * (seconds / 3));
	w.endNs = appliance::nowNs();
	return w;
}

ButtonOutcome buttonOutcome(const std::vector<appliance::FrameRecord> &records, int64_t personPressNs,
			    int64_t avatarPressNs, int64_t endNs)
{
	constexpr int64_t kSettleNs = 500 * 1000000LL;
	ButtonOutcome o;
	for (const appliance::FrameRecord &r : records) {
		if (r.trackId > 0 && r.presentNs < personPressNs)
			o.trackBefore = r.trackId;
		if (r.trackId > 0 && r.presentNs > personPressNs + kSettleNs && r.presentNs < avatarPressNs)
			o.trackAfter = r.trackId;
		if (r.presentNs < avatarPressNs)
			o.avatarBefore = r.avatar;
		if (r.presentNs > avatarPressNs + kSettleNs && r.presentNs < endNs)
			o.avatarAfter = r.avatar;
		o.switching |= r.state == appliance::AppState::Switching;
	}
	return o;
}

double videoFrameCount(const std::filesystem::path &path)
{
	cv::VideoCapture video(path.string());
	return video.isOpened() ? video.get(cv::CAP_PROP_FRAME_COUNT) : -1;
}

std::string readText(const std::filesystem::path &path)
{
	std::ifstream in(path);
	return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

} /* namespace facekiosk::test */
