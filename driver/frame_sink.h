#pragma once

/*
 * What the caller of KinectDevice implements (appliance on top of its frame pool; probe; tests).
 * Buffers are the caller's, preallocated: the driver never allocates per frame.
 */

#include <chrono>
#include <cstdint>
#include <span>

#include "driver/kinect_protocol.h"

namespace facekiosk::driver {

enum class FrameStatus : uint8_t {
	Ok,      /* every packet arrived; the buffer holds the whole wire frame */
	Dropped, /* a packet was missing or bad, or the stream stopped: contents are undefined */
};

struct FrameInfo {
	StreamType stream;
	uint64_t sequence;       /* index of the frame on the wire since the stream started; gaps = drops */
	uint64_t timestamp60MHz; /* device clock of the EOF packet, unwrapped to 64 bits */
	std::chrono::steady_clock::time_point hostReceiveTime; /* when the EOF packet was handed to the driver */
	std::chrono::steady_clock::time_point hostStartTime;   /* when the SOF packet was: readout began */
	FrameStatus status;
	size_t bytes; /* wire frame size: 422400 (11-bit), 384000 (10-bit), 307200 (Bayer) */
};

enum class DeviceEvent : uint8_t {
	Lost, /* unplugged or dead: streams stopped; the driver retries opening it */
	Back, /* re-opened and re-initialised after a loss; the streams that ran are running again */
};

/**
 * \brief Receives frames and device events.
 * \context acquire()/commit(): the USB event thread. They must not block or allocate (E4 in STYLE.md):
 * swap a buffer into a mailbox and return. deviceEvent(): the driver's supervisor thread.
 */
class FrameSink
{
public:
	virtual ~FrameSink() = default;
	/** \brief A buffer of at least `bytes` for the next frame of `stream`; empty = none free (frame dropped). */
	virtual std::span<uint8_t> acquire(StreamType stream, size_t bytes) = 0;
	/** \brief Every acquired buffer comes back here exactly once, complete (Ok) or not (Dropped). */
	virtual void commit(std::span<uint8_t> buffer, const FrameInfo &info) = 0;
	virtual void deviceEvent(DeviceEvent event) { (void)event; }
};

} /* namespace facekiosk::driver */
