#pragma once

#include <array>
#include <atomic>
#include <memory>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "appliance/buttons.h"
#include "appliance/config.h"
#include "appliance/display.h"
#include "appliance/mailbox.h"
#include "appliance/metrics.h"
#include "appliance/service_notify.h"
#include "appliance/sources.h"
#include "appliance/state.h"

namespace facekiosk::appliance {

/** \brief The threads of the fixed layout (docs/threading.md). */
enum class ThreadRole { Usb, Main, Pipeline, Render };

/**
 * \brief The SCHED_FIFO priority of one thread from runtime.realtime_priority P (0: every thread at
 * normal priority): the USB thread P+2 (it loses iso packets when late), the main thread P+1 (watchdog,
 * buttons; little work), pipeline and render P. Capped at 99.
 */
int threadPriority(const Config &config, ThreadRole role);

/** \brief Make the calling thread SCHED_FIFO `priority` (0: leave it). Failing is logged, not fatal. */
void setThreadRealtime(int priority, const char *thread);

/** \brief The parts the appliance wires together (real or stand-ins). */
struct Components {
	std::unique_ptr<FrameSource> source;
	std::unique_ptr<ExpressionSource> expression;
	std::unique_ptr<AvatarView> avatar;
	std::unique_ptr<Display> display;
	std::unique_ptr<LineSource> buttons; /* may be null: no buttons */
};

/** \brief What happened to one presented frame (the daemon's own per-frame timestamps). */
struct FrameRecord {
	uint64_t sequence = 0;     /* sensor frame, 0 for a screen with no sensor frame (starting, no camera) */
	uint32_t deviceTimestamp = 0; /* the sensor frame's device timestamp (60 MHz) */
	int64_t capturedNs = 0;
	int64_t pipelineStartNs = 0; /* the pipeline thread took the frame */
	int64_t pipelineDoneNs = 0;
	int64_t renderStartNs = 0;   /* the render thread took the result */
	int64_t drawnNs = 0;         /* the picture is drawn, before Display::present() */
	int64_t presentNs = 0;
	AppState state = AppState::Starting;
	int trackId = -1;
	bool trackInFrame = false; /* the track comes from this sensor frame (false: held through a gap) */
	int avatar = 0;
	pipeline::BlendshapeWeights weights{};
};

/**
 * \brief The appliance runtime: a fixed thread layout (docs/threading.md).
 *  - USB thread (inside the FrameSource): sensor frames into `frames_`, a latest-wins mailbox.
 *  - pipeline thread: newest frame -> ExpressionSource -> `results_`, a second latest-wins mailbox.
 *  - render/present thread: newest result -> avatar or state screen -> Display; per-frame latency.
 *  - main thread, run(): epoll over signalfd (SIGTERM/SIGINT), a timerfd tick, the device-event eventfd,
 *    the stop eventfd and the button fds; camera retries, watchdog, LED, tilt, metrics.
 */
class App : public SourceEvents
{
public:
	static std::unique_ptr<App> create(const Config &config, Components components);
	~App() override;

	/**
	 * \brief Run until SIGTERM/SIGINT, requestStop(), or the runtime.frames / runtime.duration_s limit.
	 * Blocks SIGTERM and SIGINT in the calling thread (and the threads it starts) to read them by signalfd.
	 * \return the process exit status: 0 on a clean stop, 1 on a fatal error
	 * \context main thread
	 */
	int run();
	/** \brief Ask run() to return. \context any thread */
	void requestStop();

	/* Observation, for tests, the benchmark and the frame log. */
	AppState state() const { return static_cast<AppState>(publishedState_.load()); }
	uint64_t presentedFrames() const { return metrics_.framesPresented.load(); }
	const Metrics &metrics() const { return metrics_; }
	/** \brief Per-frame records, oldest first (a ring of the last kRecordCapacity). \context after run() returned */
	std::vector<FrameRecord> frameRecords() const;
	static constexpr std::size_t kRecordCapacity = 1 << 14;

	/** \brief Write docs/images-style PNGs of every state into `dir` (state-*.png). \return 0 or -errno */
	static int writeScreenshots(const Config &config, const std::string &dir);

	/* SourceEvents, from the USB thread. */
	void deviceLost() override;

private:
	App(const Config &config, Components components);
	int setupLoop();
	void tick(int64_t nowNs);
	void tryStartCamera(int64_t nowNs);
	void onDeviceLost(int64_t nowNs);
	void onButton(const ButtonEvent &ev, int64_t nowNs);
	void updateWatchdog(int64_t nowNs);
	void updateOutputs(int64_t nowNs);
	void writeMetrics(int64_t nowNs);
	void writeFrameLog() const;
	void pipelineThread();
	void renderThread();
	void drawEachAvatarOnce(std::span<uint8_t> rgba);
	void stopThreads();

	Config config_;
	Components c_;
	ServiceNotifier notifier_;
	Metrics metrics_;
	std::unique_ptr<TextfileWriter> metricsWriter_; /* metrics.textfile; its own thread, started by run() */
	ButtonDecoder decoder_;

	Mailbox<SensorFrame> frames_;
	Mailbox<PipelineResult> results_;

	std::thread pipelineThread_;
	std::thread renderThread_;
	std::atomic<bool> running_{false};
	std::atomic<int> renderStatus_{0};
	std::atomic<bool> renderReady_{false};
	std::atomic<int> renderPhase_{0}; /* StartPhase reached by the render thread's start-up */

	/* main -> other threads */
	std::atomic<int> cameraState_{static_cast<int>(CameraState::Starting)};
	std::atomic<int> selectRequests_{0};   /* +1 next, -1 previous; consumed by the pipeline thread */
	std::atomic<int> learnRequests_{0};
	std::atomic<int> avatarRequests_{0};   /* consumed by the render thread */
	std::atomic<int64_t> switchUntilNs_{0};
	std::atomic<bool> switchIsAvatar_{false};
	std::atomic<int64_t> statusUntilNs_{0};
	/* pipeline/render -> main */
	std::atomic<uint64_t> completedFrames_{0}; /* sensor frames presented: the watchdog's evidence */
	std::atomic<int> publishedState_{static_cast<int>(AppState::Starting)};
	std::atomic<int> selectedAvatar_{0};
	std::atomic<float> selectedHeadYM_{0}, selectedHeadZM_{0};
	std::atomic<bool> hasSelected_{false};

	/* main thread only */
	int epollFd_ = -1, signalFd_ = -1, timerFd_ = -1, eventFd_ = -1, stopFd_ = -1;
	int64_t startNs_ = 0;
	int64_t nextRetryNs_ = 0;
	int64_t nextWatchdogNs_ = 0;
	int64_t nextMetricsNs_ = 0;
	int64_t nextTiltNs_ = 0;
	uint64_t lastWatchdogFrames_ = 0;
	uint64_t lastMetricsFrames_ = 0;
	int64_t lastMetricsNs_ = 0;
	uint64_t processStarts_ = 1;
	bool everStreamed_ = false;
	double tiltDegrees_ = 0;
	AppState lastState_ = AppState::Starting;

	/* render thread only */
	std::vector<FrameRecord> records_;
	std::atomic<uint64_t> recordCount_{0};
	std::array<int, kMaxTracks> previousIds_{};
	int previousCount_ = 0;
};

} /* namespace facekiosk::appliance */
