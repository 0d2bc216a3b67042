#include "tests/appliance/support/e2e_helpers.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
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

double quantile(std::vector<double> v, double q)
{
	if (v.empty())
		return 0;
	std::sort(v.begin(), v.end());
	return v[static_cast<size_t>(q * double(v.size() - 1))];
}

LatencySummary summarizeLatency(const std::vector<appliance::FrameRecord> &records, int64_t startNs, int64_t endNs,
				const char *label)
{
	std::vector<double> latencyMs, waitMs, pipelineMs, handoverMs, drawMs, presentMs;
	for (const appliance::FrameRecord &r : records) {
		if (!r.sequence || r.presentNs < startNs || r.presentNs >= endNs)
			continue;
		latencyMs.push_back(double(r.presentNs - r.capturedNs) * 1e-6);
		waitMs.push_back(double(r.pipelineStartNs - r.capturedNs) * 1e-6);
		pipelineMs.push_back(double(r.pipelineDoneNs - r.pipelineStartNs) * 1e-6);
		handoverMs.push_back(double(r.renderStartNs - r.pipelineDoneNs) * 1e-6);
		drawMs.push_back(double(r.drawnNs - r.renderStartNs) * 1e-6);
		presentMs.push_back(double(r.presentNs - r.drawnNs) * 1e-6);
	}
	LatencySummary s;
	s.frames = latencyMs.size();
	s.fps = double(s.frames) / (double(endNs - startNs) * 1e-9);
	s.p50Ms = quantile(latencyMs, 0.5);
	s.p99Ms = quantile(latencyMs, 0.99);
	std::printf("%s: %zu frames, %.2f fps; latency p50 %.2f ms, p99 %.2f ms, p99-p50 %.2f ms\n", label, s.frames,
		    s.fps, s.p50Ms, s.p99Ms, s.p99Ms - s.p50Ms);
	const std::pair<const char *, const std::vector<double> *> stages[] = {
		{"wait for the pipeline", &waitMs}, {"pipeline", &pipelineMs}, {"wait for the renderer", &handoverMs},
		{"draw", &drawMs}, {"hold + present", &presentMs}};
	for (const auto &[name, v] : stages)
		std::printf("  %-22s p50 %6.2f ms  p99 %6.2f ms\n", name, quantile(*v, 0.5), quantile(*v, 0.99));
	return s;
}

} /* namespace facekiosk::test */
