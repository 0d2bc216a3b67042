#pragma once

#include <cstdint>
#include <optional>

#include "driver/kinect_protocol.h"

namespace facekiosk::driver {

/**
 * \brief Pairs depth and colour frames by device timestamp. The two streams share the 60 MHz clock but
 * are not phase-locked and may arrive skewed by buffering, so each stream keeps its last kHistory
 * unpaired frames and a new frame pairs with the closest unpaired frame of the other stream within
 * `toleranceTicks` (default half a frame period). Each frame pairs at most once. Pure, no allocation.
 * Arrival order between the streams does not matter: a late consumer that takes a batch of one
 * stream before the other's, skipping frames, still pairs every pair of which both frames reach it,
 * as long as a batch is at most kHistory frames (about half a second).
 */
class FramePairer
{
public:
	static constexpr size_t kHistory = 16;

	explicit FramePairer(uint64_t toleranceTicks = kTicksPerFrame30 / 2) : tolerance_(toleranceTicks) {}

	struct Pair {
		uint64_t depthSequence, colorSequence;
		int64_t skewTicks; /* colour minus depth */
	};

	/** \brief Offer a delivered frame. \return a pair when it matches an unpaired frame of the other stream */
	std::optional<Pair> push(StreamType stream, uint64_t sequence, uint64_t timestamp60MHz)
	{
		const size_t me = size_t(stream), other = 1 - me;
		Entry *best = nullptr;
		uint64_t bestDist = tolerance_ + 1;
		for (Entry &e : history_[other]) {
			if (!e.valid)
				continue;
			const uint64_t d = e.timestamp > timestamp60MHz ? e.timestamp - timestamp60MHz
									: timestamp60MHz - e.timestamp;
			if (d < bestDist) {
				bestDist = d;
				best = &e;
			}
		}
		if (!best) {
			history_[me][next_[me]++ % kHistory] = Entry{true, sequence, timestamp60MHz};
			return std::nullopt;
		}
		best->valid = false;
		pairs_++;
		const Entry mine{true, sequence, timestamp60MHz};
		const Entry &d = stream == StreamType::Depth ? mine : *best;
		const Entry &c = stream == StreamType::Depth ? *best : mine;
		return Pair{d.sequence, c.sequence, int64_t(c.timestamp - d.timestamp)};
	}

	void reset()
	{
		for (auto &h : history_)
			for (Entry &e : h)
				e.valid = false;
	}
	uint64_t pairs() const { return pairs_; }

private:
	struct Entry {
		bool valid = false;
		uint64_t sequence = 0, timestamp = 0;
	};
	Entry history_[kNumStreams][kHistory];
	size_t next_[kNumStreams] = {0, 0};
	uint64_t tolerance_;
	uint64_t pairs_ = 0;
};

} /* namespace facekiosk::driver */
