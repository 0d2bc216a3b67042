#pragma once

#include <cstdint>
#include <optional>

#include "driver/kinect_protocol.h"

namespace facekiosk::driver {

/**
 * \brief Pairs depth and colour frames by device timestamp. The two streams share the 60 MHz clock but
 * are not phase-locked, so a pair is the newest depth and colour frames within `toleranceTicks`
 * (default half a frame period). Pure and allocation-free; the caller keeps the frames themselves.
 */
class FramePairer
{
public:
	explicit FramePairer(uint64_t toleranceTicks = kTicksPerFrame30 / 2) : tolerance_(toleranceTicks) {}

	struct Pair {
		uint64_t depthSequence, colorSequence;
		int64_t skewTicks; /* colour minus depth */
	};

	/** \brief Offer a delivered frame. \return a pair when it matches the other stream's latest frame */
	std::optional<Pair> push(StreamType stream, uint64_t sequence, uint64_t timestamp60MHz)
	{
		Latest &mine = latest_[size_t(stream)];
		Latest &other = latest_[size_t(stream == StreamType::Depth ? StreamType::Video : StreamType::Depth)];
		mine = Latest{true, sequence, timestamp60MHz};
		if (!other.valid)
			return std::nullopt;
		const int64_t skew = int64_t(other.timestamp - mine.timestamp);
		if (uint64_t(skew < 0 ? -skew : skew) > tolerance_)
			return std::nullopt;
		const Latest &d = stream == StreamType::Depth ? mine : other;
		const Latest &c = stream == StreamType::Depth ? other : mine;
		other.valid = false; /* each frame is paired at most once */
		mine.valid = false;
		pairs_++;
		return Pair{d.sequence, c.sequence, int64_t(c.timestamp - d.timestamp)};
	}

	void reset() { latest_[0].valid = latest_[1].valid = false; }
	uint64_t pairs() const { return pairs_; }

private:
	struct Latest {
		bool valid = false;
		uint64_t sequence = 0, timestamp = 0;
	};
	Latest latest_[kNumStreams];
	uint64_t tolerance_;
	uint64_t pairs_ = 0;
};

} /* namespace facekiosk::driver */
