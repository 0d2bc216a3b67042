#include <gtest/gtest.h>

#include <vector>

#include "driver/packet_assembler.h"
#include "tests/driver/core/synthetic_stream.h"
#include "tests/support/alloc_counter.h"

using namespace facekiosk::driver;
using facekiosk::driver::test::Packet;
using facekiosk::driver::test::SyntheticStream;

namespace {

/* Two preallocated buffers, like a real sink; records what was delivered. */
class Client : public AssemblerClient
{
public:
	explicit Client(size_t bytes) : bufs_{std::vector<uint8_t>(bytes), std::vector<uint8_t>(bytes)} {}

	std::span<uint8_t> beginFrame(StreamType) override
	{
		if (starve)
			return {};
		begun++;
		return bufs_[next_++ % 2];
	}
	void endFrame(StreamType, std::span<uint8_t> buffer, bool complete, uint64_t ts, uint64_t index) override
	{
		ended++;
		if (!complete)
			return;
		if (keep)
			delivered.emplace_back(buffer.begin(), buffer.end());
		timestamps.push_back(ts);
		indices.push_back(index);
	}

	bool starve = false;
	bool keep = true;
	int begun = 0, ended = 0;
	std::vector<std::vector<uint8_t>> delivered;
	std::vector<uint64_t> timestamps, indices;

private:
	std::vector<uint8_t> bufs_[2];
	size_t next_ = 0;
};

struct Fixture : ::testing::Test {
	Fixture() : client(kDepth11Geometry.frameBytes), gen(StreamType::Depth, kDepth11Geometry),
		    assembler(StreamType::Depth, kDepth11Geometry, &client)
	{
	}
	void feed(const std::vector<Packet> &pkts)
	{
		for (const Packet &p : pkts)
			assembler.push(p);
	}
	std::vector<Packet> frame(uint8_t seed, std::vector<uint8_t> *data = nullptr)
	{
		auto d = gen.frameData(seed);
		if (data)
			*data = d;
		return gen.packets(d);
	}
	Client client;
	SyntheticStream gen;
	PacketAssembler assembler;
};

} /* namespace */

TEST_F(Fixture, CleanStreamIsByteExact)
{
	std::vector<uint8_t> d[3];
	for (int i = 0; i < 3; i++)
		feed(frame(uint8_t(i * 31), &d[i]));
	ASSERT_EQ(client.delivered.size(), 3u);
	for (int i = 0; i < 3; i++)
		EXPECT_EQ(client.delivered[i], d[i]);
	EXPECT_EQ(client.timestamps[1] - client.timestamps[0], kTicksPerFrame30);
	const AssemblerStats &s = assembler.stats();
	EXPECT_EQ(s.frames, 3u);
	EXPECT_EQ(s.lostPackets + s.droppedFrames + s.resyncs + s.badPackets + s.underruns, 0u);
	EXPECT_EQ(client.begun, client.ended);
}

TEST_F(Fixture, LostMiddlePacketDropsOnlyThatFrame)
{
	std::vector<uint8_t> d2;
	feed(frame(1));
	auto f = frame(2);
	f.erase(f.begin() + 100);
	feed(f);
	feed(frame(3, &d2));
	ASSERT_EQ(client.delivered.size(), 2u);
	EXPECT_EQ(client.delivered[1], d2);
	EXPECT_EQ(assembler.stats().lostPackets, 1u);
	EXPECT_EQ(assembler.stats().droppedFrames, 1u);
	EXPECT_EQ(assembler.stats().resyncs, 0u); /* small gaps keep the position */
	EXPECT_EQ(client.indices, (std::vector<uint64_t>{0, 2}));
	EXPECT_EQ(client.begun, client.ended);
}

TEST_F(Fixture, BadMagicAndShortPacketAreCounted)
{
	auto f = frame(1);
	f[10][0] = 'X';
	feed(f);
	auto g = frame(2);
	g[20].resize(g[20].size() - 100);
	feed(g);
	auto h = frame(3);
	h[5].resize(7); /* shorter than a header */
	feed(h);
	std::vector<uint8_t> d;
	feed(frame(4, &d));
	ASSERT_EQ(client.delivered.size(), 1u);
	EXPECT_EQ(client.delivered[0], d);
	const AssemblerStats &s = assembler.stats();
	EXPECT_EQ(s.badPackets, 3u);
	EXPECT_EQ(s.lostPackets, 2u); /* the bad-magic and too-short packets left sequence gaps */
	EXPECT_EQ(s.droppedFrames, 3u);
	EXPECT_EQ(s.frames, 1u);
}

TEST_F(Fixture, StartsMidFrameAndSyncsOnNextStart)
{
	auto f = frame(1);
	feed(std::vector<Packet>(f.begin() + 120, f.end()));
	std::vector<uint8_t> d;
	feed(frame(2, &d));
	ASSERT_EQ(client.delivered.size(), 1u);
	EXPECT_EQ(client.delivered[0], d);
	EXPECT_EQ(assembler.stats().droppedFrames, 0u); /* nothing was started before sync */
}

TEST_F(Fixture, CorruptFlagMidFrameResyncs)
{
	feed(frame(1));
	auto f = frame(2);
	f[50][3] = 0x75; /* an EOF where a middle packet belongs */
	feed(f);
	std::vector<uint8_t> d;
	feed(frame(3, &d));
	ASSERT_EQ(client.delivered.size(), 2u);
	EXPECT_EQ(client.delivered[1], d);
	EXPECT_EQ(assembler.stats().resyncs, 1u);
	EXPECT_EQ(assembler.stats().droppedFrames, 1u);
	EXPECT_EQ(client.indices, (std::vector<uint64_t>{0, 2}));
}

TEST_F(Fixture, SequenceWrapsWithoutLoss)
{
	SyntheticStream wrapGen(StreamType::Depth, kDepth11Geometry, 250);
	for (int i = 0; i < 3; i++)
		for (const Packet &p : wrapGen.packets(wrapGen.frameData(uint8_t(i))))
			assembler.push(p);
	EXPECT_EQ(assembler.stats().frames, 3u);
	EXPECT_EQ(assembler.stats().lostPackets, 0u);
}

TEST_F(Fixture, LostEndPacketDropsFrameAndNextIsDelivered)
{
	auto f = frame(1);
	f.pop_back();
	feed(f);
	std::vector<uint8_t> d;
	feed(frame(2, &d));
	ASSERT_EQ(client.delivered.size(), 1u);
	EXPECT_EQ(client.delivered[0], d);
	EXPECT_EQ(assembler.stats().droppedFrames, 1u);
	EXPECT_EQ(assembler.stats().lostPackets, 1u);
	EXPECT_EQ(assembler.stats().resyncs, 0u);
}

TEST_F(Fixture, LostEndAndStartDropsBothFrames)
{
	auto f1 = frame(1), f2 = frame(2);
	f1.pop_back();
	f2.erase(f2.begin());
	feed(f1);
	feed(f2);
	std::vector<uint8_t> d;
	feed(frame(3, &d));
	ASSERT_EQ(client.delivered.size(), 1u);
	EXPECT_EQ(client.delivered[0], d);
	EXPECT_EQ(assembler.stats().droppedFrames, 2u);
	EXPECT_EQ(assembler.stats().lostPackets, 2u);
	EXPECT_EQ(client.indices, (std::vector<uint64_t>{2}));
}

TEST_F(Fixture, LongOutageInfersVanishedFramesFromTimestamps)
{
	feed(frame(1));
	auto f2 = frame(2);
	f2.resize(100); /* the rest of frame 2, all of 3 and 4 vanish */
	feed(f2);
	(void)frame(3);
	(void)frame(4);
	std::vector<uint8_t> d;
	feed(frame(5, &d));
	ASSERT_EQ(client.delivered.size(), 2u);
	EXPECT_EQ(client.delivered[1], d);
	EXPECT_EQ(assembler.stats().droppedFrames, 3u);
	EXPECT_EQ(assembler.stats().resyncs, 1u);
	EXPECT_EQ(client.indices, (std::vector<uint64_t>{0, 4}));
}

TEST_F(Fixture, UnderrunDropsAndCounts)
{
	client.starve = true;
	feed(frame(1));
	client.starve = false;
	feed(frame(2));
	EXPECT_EQ(assembler.stats().underruns, 1u);
	EXPECT_EQ(assembler.stats().droppedFrames, 1u);
	EXPECT_EQ(assembler.stats().frames, 1u);
}

TEST_F(Fixture, TimestampUnwrapsPast32Bits)
{
	SyntheticStream g(StreamType::Depth, kDepth11Geometry, 0, 0xffffffffu - kTicksPerFrame30 / 2);
	for (int i = 0; i < 2; i++)
		for (const Packet &p : g.packets(g.frameData(0)))
			assembler.push(p);
	ASSERT_EQ(client.timestamps.size(), 2u);
	EXPECT_EQ(client.timestamps[1] - client.timestamps[0], kTicksPerFrame30);
}

TEST_F(Fixture, VideoPacketsOnDepthAssemblerAreRejected)
{
	SyntheticStream v(StreamType::Video, kBayerGeometry);
	for (const Packet &p : v.packets(v.frameData(0)))
		assembler.push(p);
	EXPECT_EQ(assembler.stats().badPackets, kBayerGeometry.packetsPerFrame);
	EXPECT_EQ(assembler.stats().frames, 0u);
}

TEST_F(Fixture, ResetDropsFrameInProgress)
{
	auto f = frame(1);
	f.resize(10);
	feed(f);
	assembler.reset();
	EXPECT_EQ(client.begun, client.ended);
	EXPECT_EQ(assembler.stats().droppedFrames, 1u);
	feed(frame(2));
	EXPECT_EQ(assembler.stats().frames, 1u);
}

TEST_F(Fixture, PushAllocatesNothing)
{
	client.keep = false;
	client.timestamps.reserve(16);
	client.indices.reserve(16);
	auto f1 = frame(1), f2 = frame(2);
	f2.erase(f2.begin() + 3);
	facekiosk::test::AllocCounter counter;
	feed(f1);
	feed(f2);
	EXPECT_EQ(counter.count(), 0u);
	EXPECT_EQ(assembler.stats().frames, 1u);
}
