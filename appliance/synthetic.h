#pragma once

#include <atomic>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "appliance/sources.h"

namespace facekiosk::appliance {

/**
 * The built-in stand-ins (camera.source = "synthetic"): a test-pattern camera whose frames carry their
 * own truth, a pipeline that reads it back, and the built-in 2D avatar. They let the appliance run, and
 * its threads, states, buttons and watchdog be tested, with no Kinect, no vision pipeline and no GL.
 *
 * The pattern: RGB row 0 holds the magic "FK1", the people count and per person its track id; row 1 + p
 * holds person p's 53 weights, one byte each (weight * 255). Depth shows one disc per person at 1.2 m.
 */

/** \brief The truth weights of person `person` (0-based) in frame `sequence`: smooth, distinct per channel. */
pipeline::BlendshapeWeights syntheticTruth(uint64_t sequence, int person);

/** \brief A paced test-pattern camera with hotplug controls. */
class SyntheticFrameSource : public FrameSource
{
public:
	/** \param realtimePriority SCHED_FIFO priority of its thread (the USB thread's stand-in), 0: normal */
	explicit SyntheticFrameSource(int fps = 30, int realtimePriority = 0) : fps_(fps), realtimePriority_(realtimePriority) {}
	~SyntheticFrameSource() override;

	std::string_view name() const override { return "synthetic"; }
	[[nodiscard]] int start(Mailbox<SensorFrame> *out, SourceEvents *events) override;
	void stop() override;
	[[nodiscard]] int setLed(LedState s) override
	{
		led_.store(static_cast<int>(s));
		return 0;
	}
	[[nodiscard]] int setTiltDegrees(double d) override
	{
		tiltCentiDegrees_.store(static_cast<int>(d * 100));
		return 0;
	}

	/** \brief Unplug (the USB thread reports deviceLost and start() returns -ENODEV) or replug. \context any thread */
	void setPlugged(bool plugged) { plugged_.store(plugged); }
	/** \brief How many visitors stand in view (0..kMaxTracks). \context any thread */
	void setPeople(int n) { people_.store(n); }
	LedState led() const { return static_cast<LedState>(led_.load()); }
	uint64_t framesProduced() const { return produced_.load(); }

private:
	void run(Mailbox<SensorFrame> *out, SourceEvents *events);
	int fps_;
	int realtimePriority_;
	std::thread thread_;
	std::atomic<bool> running_{false};
	std::atomic<bool> plugged_{true};
	std::atomic<int> people_{1};
	std::atomic<int> led_{0};
	std::atomic<int> tiltCentiDegrees_{0};
	std::atomic<uint64_t> produced_{0};
	uint64_t sequence_ = 0;
};

/** \brief Reads the pattern back: "tracks" with the embedded weights, selection and learning like the real pipeline. */
class SyntheticExpressionSource : public ExpressionSource
{
public:
	[[nodiscard]] int configure(int, int) override { return 0; }
	bool process(const SensorFrame &frame, PipelineResult *out) noexcept override;
	void selectNext() override { selectStep_ += 1; }
	void selectPrevious() override { selectStep_ -= 1; }
	void restartLearning() override { learningFrames_ = 30; }

	/** \brief Block process() while set: the "stalled pipeline" of the watchdog tests. \context any thread */
	void setStalled(bool s) { stalled_.store(s); }

private:
	std::atomic<bool> stalled_{false};
	int selectStep_ = 0;
	int selectedId_ = -1;
	int learningFrames_ = 0;
};

/**
 * \brief The built-in avatar: a 2D cartoon head driven by the weights (blinks, brows, jaw, smile, pucker)
 * and the head pose; one colour scheme per configured avatar name. Used when the GL avatar renderer is
 * not built in, and for the screenshots.
 */
class BuiltinAvatarView : public AvatarView
{
public:
	explicit BuiltinAvatarView(std::vector<std::string> names) : names_(std::move(names)) {}
	[[nodiscard]] int configure(int width, int height) override;
	int avatarCount() const override { return static_cast<int>(names_.size()); }
	std::string_view avatarName(int index) const override { return names_.at(index); }
	[[nodiscard]] int selectAvatar(int index) override;
	[[nodiscard]] int render(const Track &track, std::span<uint8_t> rgba) noexcept override;
	int selected() const { return selected_; }

private:
	std::vector<std::string> names_;
	int selected_ = 0;
	int width_ = 0, height_ = 0;
};

} /* namespace facekiosk::appliance */
