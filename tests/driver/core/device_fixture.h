#pragma once

/* Test helpers shared by the in-process device tests: a deterministic frame source and a checking sink. */

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <vector>

#include "driver/conversions.h"
#include "driver/emulator/device_model.h"
#include "driver/frame_sink.h"

namespace facekiosk::driver::test {

constexpr uint32_t kFirstTimestamp = 5'000'000;

/* Frame k has timestamp kFirstTimestamp + k * 2,000,000 and content computed from k. */
inline uint16_t depthValue(size_t i, uint64_t k)
{
	return uint16_t((i * 5 + k * 17) % 2047);
}
inline uint8_t rgbValue(size_t i, uint64_t k)
{
	return uint8_t(i * 3 + k * 11 + (i / 1920));
}

class PatternSource : public emu::FrameSource
{
public:
	explicit PatternSource(Calibration cal) : cal_(cal) {}
	std::optional<uint32_t> nextDepth(std::span<uint16_t> depth) override
	{
		for (size_t i = 0; i < depth.size(); i++)
			depth[i] = depthValue(i, depthK_);
		return uint32_t(kFirstTimestamp + depthK_++ * kTicksPerFrame30);
	}
	std::optional<uint32_t> nextRgb(std::span<uint8_t> rgb) override
	{
		for (size_t i = 0; i < rgb.size(); i++)
			rgb[i] = rgbValue(i, rgbK_);
		return uint32_t(kFirstTimestamp + rgbK_++ * kTicksPerFrame30 + 1000);
	}
	Calibration calibration() const override { return cal_; }

private:
	Calibration cal_;
	uint64_t depthK_ = 0, rgbK_ = 0;
};

/* Preallocated buffers; verifies every Ok frame against the pattern, on the event thread. */
class CheckingSink : public FrameSink
{
public:
	CheckingSink()
	{
		for (auto &b : buffers_)
			b.assign(kDepth11FrameBytes, 0);
		inUse_.fill(false);
		depth_.resize(kFramePixels);
		rgb_.resize(kFramePixels * 3);
		bayer_.resize(kFramePixels);
	}

	std::span<uint8_t> acquire(StreamType, size_t bytes) override
	{
		std::lock_guard lock(mutex_);
		for (size_t i = 0; i < buffers_.size(); i++)
			if (!inUse_[i] && buffers_[i].size() >= bytes) {
				inUse_[i] = true;
				return std::span<uint8_t>(buffers_[i].data(), bytes);
			}
		return {};
	}

	void commit(std::span<uint8_t> buffer, const FrameInfo &info) override
	{
		if (info.status == FrameStatus::Ok) {
			const bool good = verify(buffer, info);
			std::lock_guard lock(mutex_);
			(good ? ok : bad)[size_t(info.stream)]++;
			lastOk[size_t(info.stream)] = std::chrono::steady_clock::now();
		} else {
			std::lock_guard lock(mutex_);
			droppedCommits[size_t(info.stream)]++;
		}
		std::lock_guard lock(mutex_);
		for (size_t i = 0; i < buffers_.size(); i++)
			if (buffers_[i].data() == buffer.data())
				inUse_[i] = false;
	}

	void deviceEvent(DeviceEvent event) override
	{
		std::lock_guard lock(mutex_);
		(event == DeviceEvent::Lost ? lostAt : backAt) = std::chrono::steady_clock::now();
		(event == DeviceEvent::Lost ? lost : back)++;
	}

	uint64_t okFrames(StreamType s)
	{
		std::lock_guard lock(mutex_);
		return ok[size_t(s)];
	}

	/* Counters, read under lock by tests after stop() */
	std::mutex mutex_;
	uint64_t ok[kNumStreams] = {}, bad[kNumStreams] = {}, droppedCommits[kNumStreams] = {};
	int lost = 0, back = 0;
	std::chrono::steady_clock::time_point lostAt, backAt, lastOk[kNumStreams];

private:
	bool verify(std::span<const uint8_t> buffer, const FrameInfo &info)
	{
		const uint64_t base = info.stream == StreamType::Depth ? kFirstTimestamp : kFirstTimestamp + 1000;
		if (info.timestamp60MHz < base || (info.timestamp60MHz - base) % kTicksPerFrame30)
			return false;
		const uint64_t k = (info.timestamp60MHz - base) / kTicksPerFrame30;
		if (info.stream == StreamType::Depth) {
			if (unpackDepth11(buffer, depth_) < 0)
				return false;
			for (size_t i = 0; i < depth_.size(); i++)
				if (depth_[i] != depthValue(i, k))
					return false;
			return true;
		}
		for (size_t i = 0; i < rgb_.size(); i++)
			rgb_[i] = rgbValue(i, k);
		if (rgbToBayerGrbg(rgb_, bayer_, kFrameWidth, kFrameHeight) < 0)
			return false;
		return std::equal(bayer_.begin(), bayer_.end(), buffer.begin());
	}

	std::array<std::vector<uint8_t>, 6> buffers_;
	std::array<bool, 6> inUse_;
	std::vector<uint16_t> depth_;
	std::vector<uint8_t> rgb_, bayer_;
};

/*
 * Every frame the device sent is delivered or counted as dropped (within `slack`: the first frame
 * before sync, one cut by an unplug), and every delivered frame was byte-identical.
 */
inline void expectAccounted(CheckingSink &sink, StreamType s, uint64_t delivered, uint64_t dropped, uint64_t sent,
			    uint64_t slack)
{
	EXPECT_LE(delivered + dropped, sent + slack) << "stream " << int(s);
	EXPECT_GE(delivered + dropped + slack, sent) << "stream " << int(s);
	std::lock_guard lock(sink.mutex_);
	EXPECT_EQ(sink.bad[size_t(s)], 0u) << "a delivered frame differs from what was sent";
	EXPECT_EQ(sink.ok[size_t(s)], delivered);
}

} /* namespace facekiosk::driver::test */
