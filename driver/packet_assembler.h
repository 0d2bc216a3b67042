#pragma once

#include <cstdint>
#include <span>

#include "driver/kinect_protocol.h"

namespace facekiosk::driver {

/** \brief Counters of one stream's assembly; every packet and frame that did not make it is counted. */
struct AssemblerStats {
	uint64_t frames = 0;        /* complete frames delivered */
	uint64_t lostPackets = 0;   /* packets missing from the sequence numbers (a corrupt packet counts too) */
	uint64_t badPackets = 0;    /* received but unusable: short, bad magic, wrong stream, bad flag or size */
	uint64_t droppedFrames = 0; /* frames started (or inferred) on the wire but not delivered */
	uint64_t resyncs = 0;       /* times the stream lost its position and waited for the next start packet */
	uint64_t underruns = 0;     /* frames dropped because the client had no free buffer */
};

/**
 * \brief The receiver of assembled frames. beginFrame() hands out a caller-owned buffer of at least the
 * frame size; exactly one endFrame() follows for every non-empty beginFrame().
 * \context the thread calling PacketAssembler::push() (the USB event thread): copy only, never block
 */
class AssemblerClient
{
public:
	virtual ~AssemblerClient() = default;
	/** \brief A buffer for the next frame, or an empty span when none is free (the frame is dropped). */
	virtual std::span<uint8_t> beginFrame(StreamType stream) = 0;
	/**
	 * \brief The frame in `buffer` is complete (`complete`) or dropped (buffer returned unused).
	 * \param timestamp60MHz device timestamp of the EOF packet, unwrapped to 64 bits
	 * \param frameIndex index of this frame on the wire since start(), counting dropped frames too
	 */
	virtual void endFrame(StreamType stream, std::span<uint8_t> buffer, bool complete, uint64_t timestamp60MHz,
			      uint64_t frameIndex) = 0;
};

/**
 * \brief Turns one stream's iso packets into frames (docs/protocol.md §3.4), stricter than libfreenect:
 * a frame with any missing, corrupt or wrong-size packet is dropped (never delivered with stale bytes).
 *
 * The position in the frame is followed through the 8-bit sequence numbers across small gaps, so the
 * next frame is delivered without waiting; a gap larger than kMaxTrackedGap, or a flag that does not
 * match the position, loses sync until the next start-of-frame packet. Frames that vanish entirely
 * while out of sync are inferred from the 60 MHz timestamps and counted as dropped.
 *
 * No allocation, no I/O, no logging: safe on the USB event thread and fuzzable.
 */
class PacketAssembler
{
public:
	static constexpr unsigned kMaxTrackedGap = 5; /* libfreenect's limit before "resyncing" */

	PacketAssembler(StreamType stream, FrameGeometry geometry, AssemblerClient *client);
	~PacketAssembler();

	/**
	 * \brief Forget the stream position (stream restart, replug). A frame in progress goes back to the
	 * client as dropped; `countDrop` false for an orderly stop, where nothing was lost.
	 */
	void reset(bool countDrop = true);
	/** \brief Nominal frame period in 60 MHz ticks, to infer frames lost while out of sync. */
	void setFramePeriod(uint32_t ticks) { framePeriodTicks_ = ticks; }

	/** \brief One iso packet as received (header + payload); zero-length packets are ignored. */
	void push(std::span<const uint8_t> packet);

	const AssemblerStats &stats() const { return stats_; }
	StreamType stream() const { return stream_; }
	const FrameGeometry &geometry() const { return geometry_; }
	bool synced() const { return synced_; }

private:
	void startFrame(uint32_t timestamp);
	void finishFrame(bool complete);
	void loseSync();
	void countInferredFrames(uint32_t sofTimestamp);
	uint64_t unwrap(uint32_t timestamp);

	StreamType stream_;
	FrameGeometry geometry_;
	AssemblerClient *client_;
	uint8_t flagBase_;

	bool synced_ = false;
	bool haveSeq_ = false;
	uint8_t nextSeq_ = 0;    /* expected sequence number of the next packet */
	size_t pos_ = 0;         /* index in the frame of the next expected packet (valid when synced_) */
	bool inFrame_ = false;   /* a frame was begun and not yet ended */
	bool frameGood_ = false; /* no packet of the current frame is missing or bad */
	std::span<uint8_t> buffer_;
	uint32_t lastTimestamp_ = 0;    /* of the last packet that belonged to an accounted frame */
	bool haveAccounted_ = false;
	uint64_t frameIndex_ = 0;       /* frames accounted (delivered or dropped) */
	uint64_t tsHigh_ = 0;           /* unwrap state */
	uint32_t tsLast_ = 0;
	bool tsHave_ = false;
	uint32_t framePeriodTicks_ = kTicksPerFrame30;
	AssemblerStats stats_;
};

} /* namespace facekiosk::driver */
