#include "driver/packet_assembler.h"

#include <cstring>

namespace facekiosk::driver {

namespace {

/* A sequence jump of more than half the 8-bit range is a reordered or garbled header, not loss. */
constexpr uint8_t kMaxForwardGap = 128;
/* Frames inferred lost while out of sync are only counted for gaps up to 10 s at 30 fps. */
constexpr uint64_t kMaxInferredFrames = 300;

} /* namespace */

PacketAssembler::PacketAssembler(StreamType stream, FrameGeometry geometry, AssemblerClient *client)
	: stream_(stream), geometry_(geometry), client_(client),
	  flagBase_(stream == StreamType::Depth ? kDepthFlagBase : kVideoFlagBase)
{
}

PacketAssembler::~PacketAssembler() = default;

void PacketAssembler::reset(bool countDrop)
{
	if (inFrame_) {
		finishFrame(false);
		if (!countDrop) {
			stats_.droppedFrames--;
			frameIndex_--;
		}
	}
	synced_ = false;
	haveSeq_ = false;
	haveAccounted_ = false;
	tsHave_ = false;
	pos_ = 0;
}

uint64_t PacketAssembler::unwrap(uint32_t timestamp)
{
	/* The 60 MHz counter wraps every ~71.6 s; a large backwards step is a wrap. */
	if (tsHave_ && timestamp < tsLast_ && tsLast_ - timestamp > 0x80000000u)
		tsHigh_ += uint64_t(1) << 32;
	tsHave_ = true;
	tsLast_ = timestamp;
	return tsHigh_ | timestamp;
}

void PacketAssembler::startFrame(uint32_t timestamp)
{
	buffer_ = client_->beginFrame(stream_);
	if (!buffer_.empty() && buffer_.size() < geometry_.frameBytes) {
		client_->endFrame(stream_, buffer_, false, 0, frameIndex_);
		buffer_ = {};
	}
	if (buffer_.empty())
		stats_.underruns++;
	inFrame_ = true;
	frameGood_ = true;
	lastTimestamp_ = timestamp;
}

void PacketAssembler::finishFrame(bool complete)
{
	complete = complete && frameGood_ && !buffer_.empty();
	if (complete)
		stats_.frames++;
	else
		stats_.droppedFrames++;
	if (!buffer_.empty())
		client_->endFrame(stream_, buffer_, complete, complete ? unwrap(lastTimestamp_) : 0, frameIndex_);
	frameIndex_++;
	buffer_ = {};
	inFrame_ = false;
	haveAccounted_ = true;
}

void PacketAssembler::loseSync()
{
	if (inFrame_)
		finishFrame(false);
	synced_ = false;
	stats_.resyncs++;
}

void PacketAssembler::countInferredFrames(uint32_t sofTimestamp)
{
	if (!haveAccounted_ || framePeriodTicks_ == 0)
		return;
	const uint32_t delta = sofTimestamp - lastTimestamp_;
	const uint64_t periods = (uint64_t(delta) + framePeriodTicks_ / 2) / framePeriodTicks_;
	if (periods >= 2 && periods <= kMaxInferredFrames) {
		stats_.droppedFrames += periods - 1;
		frameIndex_ += periods - 1;
	}
}

void PacketAssembler::push(std::span<const uint8_t> packet)
{
	if (packet.empty())
		return; /* microframes without data */

	const std::optional<PacketHeader> hdr = parsePacketHeader(packet);
	if (!hdr || (hdr->flag & 0xf0) != flagBase_ || !hdr->kind()) {
		stats_.badPackets++; /* shows up as a sequence gap on the next good packet */
		return;
	}
	const PacketKind kind = *hdr->kind();

	uint8_t gap = 0;
	bool seqBroken = false;
	if (haveSeq_) {
		gap = uint8_t(hdr->seq - nextSeq_);
		if (gap > kMaxForwardGap) {
			seqBroken = true;
			gap = 0;
		}
		stats_.lostPackets += gap;
	}
	haveSeq_ = true;
	nextSeq_ = uint8_t(hdr->seq + 1);

	const size_t ppf = geometry_.packetsPerFrame;
	size_t newPos = 0;
	if (synced_) {
		if (seqBroken || gap > kMaxTrackedGap) {
			loseSync();
		} else {
			newPos = pos_ + gap;
			if (gap)
				frameGood_ = false;
			/* The gap swallowed the end of the frame in progress (and maybe the next start). */
			while (newPos >= ppf) {
				if (inFrame_)
					finishFrame(false);
				else
					stats_.droppedFrames++, frameIndex_++;
				newPos -= ppf;
			}
			const PacketKind expected = newPos == 0 ? PacketKind::Start
						    : newPos == ppf - 1 ? PacketKind::End
									: PacketKind::Middle;
			if (kind != expected)
				loseSync();
		}
	}

	if (!synced_) {
		if (kind != PacketKind::Start)
			return; /* its frame is counted when it was dropped, or inferred at the next start */
		countInferredFrames(hdr->timestamp60MHz);
		if (inFrame_)
			finishFrame(false);
		synced_ = true;
		newPos = 0;
	}

	if (!inFrame_) {
		startFrame(hdr->timestamp60MHz);
		frameGood_ = newPos == 0;
	}

	const size_t payloadBytes = packet.size() - kPacketHeaderBytes;
	const size_t expectedBytes = newPos == ppf - 1 ? geometry_.lastPayloadBytes : geometry_.payloadPerPacket;
	if (payloadBytes != expectedBytes) {
		stats_.badPackets++;
		frameGood_ = false;
	} else if (frameGood_ && !buffer_.empty()) {
		std::memcpy(buffer_.data() + newPos * geometry_.payloadPerPacket, packet.data() + kPacketHeaderBytes,
			    payloadBytes);
	}
	lastTimestamp_ = hdr->timestamp60MHz;
	pos_ = newPos + 1;

	if (kind == PacketKind::End) {
		finishFrame(true);
		pos_ = 0;
	}
}

} /* namespace facekiosk::driver */
