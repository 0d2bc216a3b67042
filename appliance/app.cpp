#include "appliance/app.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <thread>
#include <cmath>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <pthread.h>
#include <sched.h>
#include <opencv2/imgproc.hpp>
#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <sys/signalfd.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include "appliance/canvas.h"
#include "appliance/log.h"
#include "appliance/screens.h"
#include "appliance/synthetic.h"

namespace facekiosk::appliance {

namespace {

constexpr int64_t kMs = 1000000;
constexpr int64_t kTickNs = 10 * kMs; /* button polling, retries, watchdog checks */
/*
 * Each start-up phase may take this long before systemd gives up (EXTEND_TIMEOUT_USEC): loading dlib's
 * model and building or drawing GL avatars take about a second here, but tens of seconds on a slow
 * or emulated CPU. The unit's TimeoutStartSec= covers the rest.
 */
constexpr uint64_t kStartPhaseTimeoutUsec = 60ull * 1000 * 1000;

/* The render thread's start-up, reported by the main thread (the notifier is the main thread's). */
enum StartPhase : int { kPhaseDisplay = 1, kPhaseAvatars, kPhaseFirstDraw };
const char *startPhaseStatus(int phase)
{
	switch (phase) {
	case kPhaseDisplay:
		return "starting: opening the display";
	case kPhaseAvatars:
		return "starting: loading the avatars";
	case kPhaseFirstDraw:
		return "starting: drawing each avatar once";
	}
	return "starting";
}
constexpr int kSensorWidth = 640, kSensorHeight = 480;

LedState ledFor(AppState s)
{
	switch (s) {
	case AppState::Starting:
		return LedState::Yellow;
	case AppState::NoCamera:
		return LedState::BlinkRedYellow;
	case AppState::Attract:
		return LedState::BlinkGreen;
	case AppState::Tracking:
	case AppState::Switching:
		return LedState::Green;
	}
	return LedState::Off;
}

void closeFd(int &fd)
{
	if (fd >= 0)
		close(fd);
	fd = -1;
}

void wake(int fd)
{
	uint64_t one = 1;
	/* An eventfd write only fails when the counter would overflow: the wake-up is pending anyway. */
	(void)!write(fd, &one, sizeof(one));
}

/* Avatars are drawn as a mirror; display.mirror = false shows them as others see the visitor. */
void flipHorizontally(std::span<uint8_t> rgba, int w, int h)
{
	auto *px = reinterpret_cast<uint32_t *>(rgba.data());
	for (int y = 0; y < h; ++y)
		std::reverse(px + static_cast<size_t>(y) * w, px + static_cast<size_t>(y) * w + w);
}

void drain(int fd)
{
	uint64_t v;
	(void)!read(fd, &v, sizeof(v));
}

} /* namespace */

int threadPriority(const Config &config, ThreadRole role)
{
	const int p = config.runtime.realtimePriority;
	if (p <= 0)
		return 0;
	switch (role) {
	case ThreadRole::Usb:
		return std::min(99, p + 2);
	case ThreadRole::Main:
		return std::min(99, p + 1);
	case ThreadRole::Pipeline:
	case ThreadRole::Render:
		break;
	}
	return p;
}

/* Optional SCHED_FIFO for the frame path, so that wake-ups are not delayed by other load (the unit then
 * needs LimitRTPRIO= and no RestrictRealtime=). Failing is not fatal: the kiosk runs at normal priority. */
void setThreadRealtime(int priority, const char *thread)
{
	if (priority <= 0)
		return;
	sched_param sp{};
	sp.sched_priority = priority;
	int ret = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
	if (ret)
		log().warn("runtime.realtime_priority: cannot make the {} thread SCHED_FIFO {}: {}, ignoring", thread,
			   priority, std::strerror(ret));
}

App::App(const Config &config, Components components)
	: config_(config), c_(std::move(components)),
	  decoder_(config.buttons.debounceMs, config.buttons.longPressMs, config.buttons.activeLow)
{
}

std::unique_ptr<App> App::create(const Config &config, Components components)
{
	if (!components.source || !components.expression || !components.avatar || !components.display) {
		log().error("App::create: a component is missing");
		return nullptr;
	}
	std::unique_ptr<App> app(new App(config, std::move(components)));
	/* Every buffer of the streaming path is allocated here, before any thread starts. */
	for (SensorFrame &f : app->frames_.slots())
		f.allocate(kSensorWidth, kSensorHeight);
	app->records_.resize(kRecordCapacity);
	app->notifier_.startPhase("starting: loading the face model", kStartPhaseTimeoutUsec);
	if (app->c_.expression->configure(kSensorWidth, kSensorHeight) < 0)
		return nullptr;
	for (int i = 0; i < app->c_.avatar->avatarCount(); ++i) {
		if (app->c_.avatar->avatarName(i) == config.avatar.initial)
			app->selectedAvatar_.store(i);
	}
	if (app->setupLoop() < 0)
		return nullptr;
	return app;
}

App::~App()
{
	stopThreads();
	c_.source->stop();
	closeFd(epollFd_);
	closeFd(signalFd_);
	closeFd(timerFd_);
	closeFd(eventFd_);
	closeFd(stopFd_);
}

int App::setupLoop()
{
	epollFd_ = epoll_create1(EPOLL_CLOEXEC);
	timerFd_ = timerfd_create(CLOCK_MONOTONIC, TFD_CLOEXEC | TFD_NONBLOCK);
	eventFd_ = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
	stopFd_ = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
	if (epollFd_ < 0 || timerFd_ < 0 || eventFd_ < 0 || stopFd_ < 0) {
		int err = errno;
		log().error("Failed to create the event loop: {}", std::strerror(err));
		return -err;
	}
	auto add = [&](int fd) {
		epoll_event ev{};
		ev.events = EPOLLIN;
		ev.data.fd = fd;
		return epoll_ctl(epollFd_, EPOLL_CTL_ADD, fd, &ev);
	};
	int ret = add(timerFd_) | add(eventFd_) | add(stopFd_);
	if (c_.buttons) {
		for (int fd : c_.buttons->fds())
			ret |= add(fd);
	}
	if (ret < 0) {
		int err = errno;
		log().error("Failed to set up epoll: {}", std::strerror(err));
		return -err;
	}
	return 0;
}

void App::requestStop()
{
	if (stopFd_ >= 0)
		wake(stopFd_);
}

void App::deviceLost()
{
	wake(eventFd_);
}

int App::run()
{
	/* Block the stop signals before any thread starts, so that every thread inherits the mask and only
	 * the signalfd sees them. */
	sigset_t mask;
	sigemptyset(&mask);
	sigaddset(&mask, SIGTERM);
	sigaddset(&mask, SIGINT);
	pthread_sigmask(SIG_BLOCK, &mask, nullptr);
	signalFd_ = signalfd(-1, &mask, SFD_CLOEXEC | SFD_NONBLOCK);
	if (signalFd_ < 0) {
		log().error("Failed to create the signalfd: {}", std::strerror(errno));
		return 1;
	}
	epoll_event sev{};
	sev.events = EPOLLIN;
	sev.data.fd = signalFd_;
	(void)epoll_ctl(epollFd_, EPOLL_CTL_ADD, signalFd_, &sev);

	processStarts_ = previousProcessStarts(config_.metrics.textfile) + 1;
	lastMetricsNs_ = nowNs();
	nextMetricsNs_ = lastMetricsNs_ + int64_t(config_.metrics.intervalS) * 1000 * kMs;
	notifier_.status("starting");

	/* The textfile's fsync() happens on a thread of its own, not in the loop that sends the watchdog
	 * pings (docs/threading.md: a 465 ms gap between pings in CI). Started before the main thread raises
	 * its priority, so that the writer stays at normal priority. */
	if (!config_.metrics.textfile.empty())
		metricsWriter_ = std::make_unique<TextfileWriter>(config_.metrics.textfile);
	/* The main thread sends the watchdog pings: under load it must not fall behind the frame path. */
	setThreadRealtime(threadPriority(config_, ThreadRole::Main), "main");
	running_.store(true);
	pipelineThread_ = std::thread([this] { pipelineThread(); });
	renderThread_ = std::thread([this] { renderThread(); });
	for (int phase = 0; !renderReady_.load() && renderStatus_.load() == 0;) {
		if (int p = renderPhase_.load(); p != phase) {
			phase = p;
			notifier_.startPhase(startPhaseStatus(phase), kStartPhaseTimeoutUsec);
		}
		std::this_thread::sleep_for(std::chrono::milliseconds(1));
	}
	if (renderStatus_.load() < 0) {
		stopThreads();
		return 1;
	}
	/* runtime.duration_s counts from here: building GL avatars in configure() can take seconds. */
	startNs_ = nowNs();

	itimerspec its{};
	its.it_interval.tv_nsec = kTickNs;
	its.it_value.tv_nsec = kTickNs;
	(void)timerfd_settime(timerFd_, 0, &its, nullptr);

	tryStartCamera(nowNs());
	int status = 0;
	bool stop = false;
	while (!stop) {
		epoll_event events[8];
		int n = epoll_wait(epollFd_, events, 8, 1000);
		if (n < 0 && errno != EINTR) {
			log().error("epoll_wait failed: {}", std::strerror(errno));
			status = 1;
			break;
		}
		int64_t now = nowNs();
		for (int i = 0; i < n; ++i) {
			int fd = events[i].data.fd;
			if (fd == signalFd_) {
				signalfd_siginfo si;
				if (read(signalFd_, &si, sizeof(si)) == sizeof(si))
					log().info("Received {}, stopping", strsignal(static_cast<int>(si.ssi_signo)));
				stop = true;
			} else if (fd == stopFd_) {
				drain(stopFd_);
				stop = true;
			} else if (fd == eventFd_) {
				drain(eventFd_);
				onDeviceLost(now);
			} else if (fd == timerFd_) {
				drain(timerFd_);
			} else if (c_.buttons) {
				LineEvent evs[32];
				int m = c_.buttons->readEvents(fd, evs);
				for (int k = 0; k < m; ++k)
					decoder_.onLineEvent(evs[k]);
			}
		}
		tick(now);
		if (renderStatus_.load() < 0) {
			status = 1;
			stop = true;
		}
		if (config_.runtime.frames > 0 &&
		    static_cast<int64_t>(metrics_.framesPresented.load()) >= config_.runtime.frames)
			stop = true;
		if (config_.runtime.durationS > 0 && now - startNs_ >= int64_t(config_.runtime.durationS) * 1000 * kMs)
			stop = true;
		if (c_.display->closeRequested())
			stop = true;
	}

	notifier_.stopping("stopping");
	stopThreads();
	c_.source->stop();
	writeMetrics(nowNs());
	if (metricsWriter_)
		metricsWriter_->flush(); /* the final numbers are on disk when run() returns */
	writeFrameLog();
	return status;
}

void App::stopThreads()
{
	running_.store(false);
	frames_.interrupt();
	results_.interrupt();
	if (pipelineThread_.joinable())
		pipelineThread_.join();
	if (renderThread_.joinable())
		renderThread_.join();
}

void App::tryStartCamera(int64_t nowNs)
{
	int ret = c_.source->start(&frames_, this);
	if (ret == 0) {
		if (everStreamed_)
			metrics_.cameraReconnects.fetch_add(1);
		everStreamed_ = true;
		cameraState_.store(static_cast<int>(CameraState::Streaming));
		log().info("Camera streaming ({})", c_.source->name());
		notifier_.ready("streaming");
		return;
	}
	if (cameraState_.load() != static_cast<int>(CameraState::Absent))
		log().warn("No camera ({}): showing the connect-the-camera screen, retrying every {} ms",
			   std::strerror(-ret), config_.camera.retryIntervalMs);
	cameraState_.store(static_cast<int>(CameraState::Absent));
	nextRetryNs_ = nowNs + int64_t(config_.camera.retryIntervalMs) * kMs;
	/* The retry loop runs: systemd may consider us started (README: READY=1 once streaming or retrying). */
	notifier_.ready("no camera, retrying");
}

void App::onDeviceLost(int64_t nowNs)
{
	if (cameraState_.load() != static_cast<int>(CameraState::Streaming))
		return;
	log().warn("Camera lost: closing it, retrying every {} ms", config_.camera.retryIntervalMs);
	c_.source->stop();
	cameraState_.store(static_cast<int>(CameraState::Absent));
	nextRetryNs_ = nowNs + int64_t(config_.camera.retryIntervalMs) * kMs;
}

void App::onButton(const ButtonEvent &ev, int64_t nowNs)
{
	if (ev.longPress) {
		metrics_.longPresses.fetch_add(1);
		statusUntilNs_.store(nowNs + int64_t(config_.display.statusOverlayS) * 1000 * kMs);
		log().info("Long press on {}: status overlay", buttonName(ev.button));
		return;
	}
	metrics_.buttonPresses[static_cast<int>(ev.button)].fetch_add(1);
	int64_t until = nowNs + int64_t(config_.pipeline.switchingMs) * kMs;
	switch (ev.button) {
	case Button::NextPerson:
	case Button::PreviousPerson:
		selectRequests_.fetch_add(ev.button == Button::NextPerson ? 1 : -1);
		switchIsAvatar_.store(false);
		switchUntilNs_.store(until);
		break;
	case Button::NextAvatar:
		avatarRequests_.fetch_add(1);
		switchIsAvatar_.store(true);
		switchUntilNs_.store(until);
		break;
	case Button::RestartLearning:
		learnRequests_.fetch_add(1);
		break;
	}
	log().info("Button {}", buttonName(ev.button));
}

void App::tick(int64_t nowNs)
{
	while (auto ev = decoder_.poll(nowNs))
		onButton(*ev, nowNs);
	if (cameraState_.load() == static_cast<int>(CameraState::Absent) && nowNs >= nextRetryNs_)
		tryStartCamera(nowNs);
	updateWatchdog(nowNs);
	updateOutputs(nowNs);
	if (nowNs >= nextMetricsNs_) {
		writeMetrics(nowNs);
		nextMetricsNs_ = nowNs + int64_t(config_.metrics.intervalS) * 1000 * kMs;
	}
}

void App::updateWatchdog(int64_t nowNs)
{
	uint64_t usec = notifier_.watchdogUsec();
	if (!usec || nowNs < nextWatchdogNs_)
		return;
	/* Checked every quarter period (systemd suggests pinging at half): one late frame on a loaded box
	 * then costs a quarter period, not a whole missed ping. */
	nextWatchdogNs_ = nowNs + static_cast<int64_t>(usec) * 1000 / 4;
	/* STYLE E5: ping only when frames completed since the last ping, or while the retry loop runs. A
	 * stalled pipeline, renderer or USB thread therefore lets systemd's watchdog fire. */
	uint64_t done = completedFrames_.load();
	bool retrying = cameraState_.load() == static_cast<int>(CameraState::Absent);
	if (done != lastWatchdogFrames_ || retrying)
		notifier_.watchdog();
	lastWatchdogFrames_ = done;
}

void App::updateOutputs(int64_t nowNs)
{
	AppState s = state();
	if (s != lastState_) {
		lastState_ = s;
		notifier_.status(stateName(s));
		if (config_.camera.led && cameraState_.load() == static_cast<int>(CameraState::Streaming))
			(void)c_.source->setLed(ledFor(s)); /* best effort: the LED is decoration */
	}
	if (config_.camera.tiltFollow && nowNs >= nextTiltNs_ && hasSelected_.load() &&
	    (s == AppState::Tracking || s == AppState::Switching)) {
		nextTiltNs_ = nowNs + 1000 * kMs; /* the motor is slow: at most one move per second */
		auto target = tiltCorrection(tiltDegrees_, selectedHeadYM_.load(), selectedHeadZM_.load(),
					     config_.camera.tiltMaxDegrees);
		if (target && c_.source->setTiltDegrees(*target) == 0)
			tiltDegrees_ = *target;
	}
}

void App::writeMetrics(int64_t nowNs)
{
	SourceStats st = c_.source->stats();
	metrics_.usbErrors.store(st.usbErrors);
	metrics_.framesDroppedDriver.store(st.droppedFrames);
	metrics_.framesDroppedMailbox.store(frames_.dropped());
	uint64_t frames = metrics_.framesPresented.load();
	MetricsSnapshot s;
	double dt = double(nowNs - lastMetricsNs_) * 1e-9;
	s.fps = dt > 0 ? double(frames - lastMetricsFrames_) / dt : 0;
	s.latencyP50Ms = metrics_.latency.quantileMs(0.5);
	s.latencyP90Ms = metrics_.latency.quantileMs(0.9);
	s.latencyP99Ms = metrics_.latency.quantileMs(0.99);
	s.processStarts = processStarts_;
	s.startTimeS = double(std::chrono::duration_cast<std::chrono::milliseconds>(
				      std::chrono::system_clock::now().time_since_epoch())
				      .count()) /
		       1000.0 - double(nowNs - startNs_) * 1e-9;
	s.state = stateName(state());
	metrics_.latency.reset();
	lastMetricsFrames_ = frames;
	lastMetricsNs_ = nowNs;
	if (metricsWriter_)
		metricsWriter_->submit(formatPrometheus(metrics_, s));
}

std::vector<FrameRecord> App::frameRecords() const
{
	uint64_t n = recordCount_.load();
	std::vector<FrameRecord> out;
	uint64_t first = n > kRecordCapacity ? n - kRecordCapacity : 0;
	for (uint64_t i = first; i < n; ++i)
		out.push_back(records_[i % kRecordCapacity]);
	return out;
}

void App::writeFrameLog() const
{
	if (config_.runtime.frameLog.empty())
		return;
	std::ofstream out(config_.runtime.frameLog);
	out << "sequence,device_timestamp,captured_ns,pipeline_start_ns,pipeline_done_ns,render_start_ns,drawn_ns,"
	       "present_ns,latency_ms,state,track_id,avatar\n";
	for (const FrameRecord &r : frameRecords()) {
		double latencyMs = r.sequence ? double(r.presentNs - r.capturedNs) * 1e-6 : 0.0;
		out << r.sequence << ',' << r.deviceTimestamp << ',' << r.capturedNs << ',' << r.pipelineStartNs << ','
		    << r.pipelineDoneNs << ',' << r.renderStartNs << ',' << r.drawnNs << ',' << r.presentNs << ','
		    << latencyMs << ',' << stateName(r.state) << ',' << r.trackId << ',' << r.avatar << '\n';
	}
	if (!out)
		log().warn("Failed to write runtime.frame_log {}, ignoring", config_.runtime.frameLog);
}

void App::pipelineThread()
{
	setThreadRealtime(threadPriority(config_, ThreadRole::Pipeline), "pipeline");
	while (running_.load()) {
		if (!frames_.waitFor(std::chrono::milliseconds(100)))
			continue;
		SensorFrame &frame = frames_.front();
		const int64_t startNs = nowNs();
		/* The USB thread only copied: the conversions run here, on the frames actually used. */
		if (!c_.source->prepare(frame)) {
			metrics_.pipelineFailures.fetch_add(1);
			continue;
		}
		for (int r = selectRequests_.exchange(0); r != 0; r += r > 0 ? -1 : 1) {
			if (r > 0)
				c_.expression->selectNext();
			else
				c_.expression->selectPrevious();
		}
		if (learnRequests_.exchange(0) > 0)
			c_.expression->restartLearning();
		PipelineResult &out = results_.back();
		out.valid = c_.expression->process(frame, &out);
		if (!out.valid)
			metrics_.pipelineFailures.fetch_add(1);
		if (out.count > config_.pipeline.maxPeople) {
			out.count = config_.pipeline.maxPeople; /* the pipeline reports the nearest first */
			if (out.selected >= out.count)
				out.selected = 0;
		}
		out.sequence = frame.sequence;
		out.deviceTimestamp = frame.deviceTimestamp;
		out.capturedNs = frame.capturedNs;
		out.pipelineStartNs = startNs;
		out.pipelineDoneNs = nowNs();
		(void)results_.publish(); /* an unread result overwritten: the renderer was late, counted */
	}
}

/*
 * llvmpipe compiles a shader variant at its first draw, which takes ~0.1 s here and tens of seconds in an
 * emulated guest. Drawn here, before READY=1, it stalls neither the first visitor's frame nor the
 * watchdog (whose pings need presented frames), nor the first press of the next-avatar button.
 */
void App::drawEachAvatarOnce(std::span<uint8_t> rgba)
{
	const int64_t t0 = nowNs();
	const Track neutral{};
	for (int i = 0; i < c_.avatar->avatarCount(); ++i) {
		int ret = c_.avatar->selectAvatar(i);
		if (ret == 0)
			ret = c_.avatar->render(neutral, rgba);
		/* As in the frame loop, a failed draw is not fatal: the kiosk keeps showing what it can. */
		if (ret < 0)
			log().warn("Failed to draw avatar '{}' at start-up: {}", c_.avatar->avatarName(i),
				   std::strerror(-ret));
	}
	log().info("Drew each of the {} avatars once in {} ms", c_.avatar->avatarCount(), (nowNs() - t0) / kMs);
}

void App::renderThread()
{
	setThreadRealtime(threadPriority(config_, ThreadRole::Render), "render");
	const int w = config_.display.width, h = config_.display.height;
	std::vector<uint8_t> rgba(static_cast<size_t>(w) * h * 4);
	std::vector<std::string> names;
	for (int i = 0; i < c_.avatar->avatarCount(); ++i)
		names.emplace_back(c_.avatar->avatarName(i));
	ScreenPainter painter;
	painter.configure(w, h, names);
	renderPhase_.store(kPhaseDisplay);
	int ret = c_.display->configure(w, h);
	if (ret == 0) {
		renderPhase_.store(kPhaseAvatars);
		ret = c_.avatar->configure(w, h);
	}
	if (ret == 0) {
		renderPhase_.store(kPhaseFirstDraw);
		drawEachAvatarOnce(rgba);
	}
	if (ret == 0)
		ret = c_.avatar->selectAvatar(selectedAvatar_.load());
	if (ret < 0) {
		log().error("Failed to configure the display {}: {}", c_.display->name(), std::strerror(-ret));
		renderStatus_.store(ret);
		return;
	}
	renderReady_.store(true);

	StateMachine machine(config_.pipeline.attractAfterMs);
	const auto framePeriod = std::chrono::nanoseconds(1000000000LL / config_.display.fps);
	Track held{};  /* the last selected visitor, held through brief occlusions */
	int heldId = -1;
	int64_t nextStatusNs = 0;
	while (running_.load()) {
		bool fresh = results_.waitFor(framePeriod);
		CameraState camera = static_cast<CameraState>(cameraState_.load());
		/* Only sensor frames are presented while streaming: no frame means nothing new to show, and a
		 * stall must stay visible to the watchdog. Screens without a sensor run on the frame period. */
		if (!fresh && camera == CameraState::Streaming)
			continue;
		int64_t now = nowNs();
		const PipelineResult *res = fresh ? &results_.front() : nullptr;
		int people = res ? res->count : -1;
		AppState s = machine.update(camera, people, now, switchUntilNs_.load());

		for (int a = avatarRequests_.exchange(0); a > 0; --a) {
			int next = (selectedAvatar_.load() + 1) % c_.avatar->avatarCount();
			if (c_.avatar->selectAvatar(next) == 0)
				selectedAvatar_.store(next);
		}

		if (res && res->selected >= 0 && res->selected < res->count) {
			held = res->tracks[res->selected];
			if (heldId >= 0 && held.id != heldId && s == AppState::Tracking) {
				/* The selected visitor changed by itself (left): show the switch too. */
				switchIsAvatar_.store(false);
				switchUntilNs_.store(now + int64_t(config_.pipeline.switchingMs) * kMs);
			}
			heldId = held.id;
			selectedHeadYM_.store(held.headPositionM[1]);
			selectedHeadZM_.store(held.headPositionM[2]);
			hasSelected_.store(true);
		} else if (s == AppState::Attract || s == AppState::NoCamera) {
			heldId = -1;
			hasSelected_.store(false);
		}
		if (res) {
			/* People seen: ids that were not there in the previous result. */
			for (int i = 0; i < res->count; ++i) {
				bool known = false;
				for (int k = 0; k < previousCount_; ++k)
					known |= previousIds_[k] == res->tracks[i].id;
				if (!known)
					metrics_.peopleSeen.fetch_add(1);
			}
			previousCount_ = res->count;
			for (int i = 0; i < res->count; ++i)
				previousIds_[i] = res->tracks[i].id;
		}

		Canvas canvas(rgba, w, h);
		switch (s) {
		case AppState::Starting:
			painter.paintStarting(canvas, now);
			break;
		case AppState::NoCamera:
			painter.paintNoCamera(canvas, now);
			break;
		case AppState::Attract:
			painter.paintAttract(canvas, now);
			break;
		case AppState::Tracking:
		case AppState::Switching:
			(void)c_.avatar->render(held, rgba); /* a failed render shows the previous picture */
			if (!config_.display.mirror)
				flipHorizontally(rgba, w, h);
			if (s == AppState::Switching) {
				float left = float(switchUntilNs_.load() - now) / float(config_.pipeline.switchingMs * kMs);
				painter.paintSwitching(canvas, switchIsAvatar_.load(), selectedAvatar_.load(),
						       std::clamp(1.0f - left, 0.0f, 1.0f));
			}
			break;
		}
		if (now < statusUntilNs_.load()) {
			if (now >= nextStatusNs) {
				/* Text changes once per second: re-rendered (allocating) only then, only while shown. */
				nextStatusNs = now + 1000 * kMs;
				char l[4][128];
				std::snprintf(l[0], sizeof(l[0]), "state: %s   camera: %s", stateName(s),
					      camera == CameraState::Streaming ? "streaming" : "absent");
				std::snprintf(l[1], sizeof(l[1]), "frames: %llu   latency p50 %.1f ms  p99 %.1f ms",
					      static_cast<unsigned long long>(metrics_.framesPresented.load()),
					      metrics_.latencyTotal.quantileMs(0.5), metrics_.latencyTotal.quantileMs(0.99));
				std::snprintf(l[2], sizeof(l[2]), "people in view: %d   seen: %llu   avatar: %s",
					      std::max(0, people), static_cast<unsigned long long>(metrics_.peopleSeen.load()),
					      names[selectedAvatar_.load()].c_str());
				std::snprintf(l[3], sizeof(l[3]), "uptime: %llds   dropped frames: %llu",
					      static_cast<long long>((now - startNs_) / 1000000000LL),
					      static_cast<unsigned long long>(frames_.dropped()));
				std::string lines[4] = {l[0], l[1], l[2], l[3]};
				painter.setStatusLines(lines);
			}
			painter.paintStatus(canvas);
		}

		const int64_t drawn = nowNs();
		if (res && config_.runtime.presentLatencyMs > 0) {
			/* Fixed latency: a frame drawn early waits for its deadline, so the visitor sees every frame
			 * the same time after its capture whatever the pipeline and draw took; a late one goes at once. */
			const int64_t dueNs = res->capturedNs + int64_t(config_.runtime.presentLatencyMs) * kMs;
			if (drawn < dueNs)
				std::this_thread::sleep_until(std::chrono::steady_clock::time_point(std::chrono::nanoseconds(dueNs)));
		}
		if (c_.display->present(RgbaView{rgba, w, h}) < 0)
			continue; /* a lost frame, not an error: the next one tries again */
		int64_t presented = nowNs();
		FrameRecord &rec = records_[recordCount_.load() % kRecordCapacity];
		rec.sequence = res ? res->sequence : 0;
		rec.deviceTimestamp = res ? res->deviceTimestamp : 0;
		rec.capturedNs = res ? res->capturedNs : 0;
		rec.pipelineStartNs = res ? res->pipelineStartNs : 0;
		rec.pipelineDoneNs = res ? res->pipelineDoneNs : 0;
		rec.renderStartNs = now;
		rec.drawnNs = drawn;
		rec.presentNs = presented;
		rec.state = s;
		rec.trackId = (s == AppState::Tracking || s == AppState::Switching) ? held.id : -1;
		rec.trackInFrame = res && res->selected >= 0 && res->selected < res->count;
		rec.avatar = selectedAvatar_.load();
		rec.weights = held.weights;
		recordCount_.fetch_add(1, std::memory_order_release);
		if (res) {
			metrics_.latency.add(presented - res->capturedNs);
			metrics_.latencyTotal.add(presented - res->capturedNs);
			completedFrames_.fetch_add(1);
		}
		metrics_.framesPresented.fetch_add(1);
		publishedState_.store(static_cast<int>(s));
		metrics_.state.store(static_cast<int>(s));
	}
}

int App::writeScreenshots(const Config &config, const std::string &dir)
{
	const int w = config.display.width, h = config.display.height;
	std::vector<uint8_t> rgba(static_cast<size_t>(w) * h * 4);
	BuiltinAvatarView avatar(config.avatar.names);
	std::vector<std::string> names = config.avatar.names;
	ScreenPainter painter;
	painter.configure(w, h, names);
	if (avatar.configure(w, h) < 0)
		return -EINVAL;
	std::error_code ec;
	std::filesystem::create_directories(dir, ec);
	Track t;
	t.id = 1;
	t.weights = syntheticTruth(40, 0);
	t.weights[*pipeline::blendshapeIndex("jawOpen")] = 0.6f;
	t.weights[*pipeline::blendshapeIndex("mouthSmile_L")] = 0.8f;
	t.weights[*pipeline::blendshapeIndex("mouthSmile_R")] = 0.8f;
	auto save = [&](const char *name) {
		cv::Mat m(h, w, CV_8UC4, rgba.data()), bgr;
		cv::cvtColor(m, bgr, cv::COLOR_RGBA2BGR);
		return cv::imwrite(dir + "/state-" + name + ".png", bgr) ? 0 : -EIO;
	};
	Canvas c(rgba, w, h);
	int64_t t0 = 1200 * kMs;
	int ret = 0;
	painter.paintStarting(c, t0);
	ret |= save("starting");
	painter.paintNoCamera(c, t0);
	ret |= save("no_camera");
	painter.paintAttract(c, t0);
	ret |= save("attract");
	(void)avatar.render(t, rgba);
	ret |= save("tracking");
	(void)avatar.render(t, rgba);
	painter.paintSwitching(c, false, 0, 0.2f);
	ret |= save("switching");
	(void)avatar.render(t, rgba);
	/* A screenshot has no live data: the overlay says so instead of showing made-up figures. */
	std::string lines[4] = {"state: tracking   camera: streaming", "frames: -   latency p50 - ms  p99 - ms",
				"people in view: 1   seen: -   avatar: " + names[0], "(screenshot: no live data)"};
	painter.setStatusLines(lines);
	painter.paintStatus(c);
	ret |= save("status");
	return ret ? -EIO : 0;
}

} /* namespace facekiosk::appliance */
