#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "appliance/frame.h"
#include "appliance/mailbox.h"

namespace facekiosk::appliance {

/** \brief What the Kinect's LED shows (driver LED modes map onto these). */
enum class LedState { Off, Green, Red, Yellow, BlinkGreen, BlinkRedYellow };

/** \brief Device events from the USB thread. \context called on the source's thread: must not block */
class SourceEvents
{
public:
	virtual ~SourceEvents() = default;
	/** \brief The device is gone (unplugged, -ENODEV): the appliance closes it and retries open. */
	virtual void deviceLost() = 0;
};

struct SourceStats {
	uint64_t usbErrors = 0;      /* transfer errors the driver counted */
	uint64_t droppedFrames = 0;  /* frames the driver dropped (pool underrun, incomplete) */
};

/**
 * \brief The camera as the appliance sees it: streams depth+RGB pairs into a latest-wins mailbox from
 * its own thread (the USB thread). Implemented over the Kinect driver, and by the synthetic test
 * pattern (synthetic_source.h).
 */
class FrameSource
{
public:
	virtual ~FrameSource() = default;
	virtual std::string_view name() const = 0;
	/**
	 * \brief Open the device and start streaming into `out` (slots already allocated at 640x480).
	 * \return 0, -ENODEV when no device is there (the caller retries), other -errno
	 * \context main thread
	 */
	[[nodiscard]] virtual int start(Mailbox<SensorFrame> *out, SourceEvents *events) = 0;
	/** \brief Stop streaming and close the device; joins the USB thread. \context main thread */
	virtual void stop() = 0;
	/**
	 * \brief Convert a frame the USB thread left in wire format (SensorFrame::wire) into depthMm/rgb.
	 * Hot path: no allocation. \return false when the frame cannot be used (status, not an error)
	 * \context pipeline thread
	 */
	virtual bool prepare(SensorFrame &frame) noexcept
	{
		return !frame.wire;
	}
	[[nodiscard]] virtual int setLed(LedState) { return -95; /* -EOPNOTSUPP */ }
	[[nodiscard]] virtual int setTiltDegrees(double) { return -95; }
	virtual SourceStats stats() const { return {}; }
};

/**
 * \brief The vision pipeline as the appliance sees it (pipeline/face's FacePipeline behind an adapter).
 * \context pipeline thread, except where noted
 */
class ExpressionSource
{
public:
	virtual ~ExpressionSource() = default;
	/** \brief Allocate everything for frames of this size. \return 0 or -errno */
	[[nodiscard]] virtual int configure(int width, int height) = 0;
	/** \brief Hot path: tracks with pose and weights for one frame; no allocation. \return false on a failed frame */
	virtual bool process(const SensorFrame &frame, PipelineResult *out) noexcept = 0;
	virtual void selectNext() = 0;
	virtual void selectPrevious() = 0;
	virtual void restartLearning() = 0;
};

/**
 * \brief The avatar renderer as the appliance sees it: blendshape weights + head pose in, RGBA out.
 * \context render thread (GL contexts are per thread): configure() and render() on the same thread
 */
class AvatarView
{
public:
	virtual ~AvatarView() = default;
	[[nodiscard]] virtual int configure(int width, int height) = 0;
	virtual int avatarCount() const = 0;
	virtual std::string_view avatarName(int index) const = 0;
	[[nodiscard]] virtual int selectAvatar(int index) = 0;
	/** \brief Draw the avatar mirroring `track` into `rgba` (width*height*4). \return 0 or -errno */
	[[nodiscard]] virtual int render(const Track &track, std::span<uint8_t> rgba) noexcept = 0;
};

} /* namespace facekiosk::appliance */
