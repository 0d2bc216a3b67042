#pragma once

/* Test helper: cuts wire frames into iso packets exactly as the device does (docs/protocol.md §3.5). */

#include <cstdint>
#include <vector>

#include "driver/kinect_protocol.h"

namespace facekiosk::driver::test {

using Packet = std::vector<uint8_t>;

class SyntheticStream
{
public:
	SyntheticStream(StreamType stream, FrameGeometry geometry, uint8_t firstSeq = 0, uint32_t firstTs = 1000)
		: stream_(stream), geometry_(geometry), seq_(firstSeq), ts_(firstTs)
	{
	}

	/** \brief A frame whose byte i is (seed + i * 7) & 0xff: cheap, position-dependent content. */
	std::vector<uint8_t> frameData(uint8_t seed) const
	{
		std::vector<uint8_t> data(geometry_.frameBytes);
		for (size_t i = 0; i < data.size(); i++)
			data[i] = uint8_t(seed + i * 7);
		return data;
	}

	/** \brief The packets of the next frame; advances sequence and timestamp. */
	std::vector<Packet> packets(const std::vector<uint8_t> &data)
	{
		std::vector<Packet> out;
		const size_t n = geometry_.packetsPerFrame;
		for (size_t i = 0; i < n; i++) {
			const size_t len = i == n - 1 ? geometry_.lastPayloadBytes : geometry_.payloadPerPacket;
			Packet p(kPacketHeaderBytes + len);
			const PacketKind kind = i == 0 ? PacketKind::Start : i == n - 1 ? PacketKind::End : PacketKind::Middle;
			writePacketHeader(stream_, kind, seq_++, uint16_t(p.size()), ts_,
					  std::span<uint8_t, kPacketHeaderBytes>(p.data(), kPacketHeaderBytes));
			std::copy_n(data.begin() + i * geometry_.payloadPerPacket, len, p.begin() + kPacketHeaderBytes);
			out.push_back(std::move(p));
		}
		ts_ += kTicksPerFrame30;
		return out;
	}

	uint32_t timestamp() const { return ts_; }

private:
	StreamType stream_;
	FrameGeometry geometry_;
	uint8_t seq_;
	uint32_t ts_;
};

} /* namespace facekiosk::driver::test */
