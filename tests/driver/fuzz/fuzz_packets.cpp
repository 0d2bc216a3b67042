/*
 * libFuzzer target: the iso packet header parser and the frame assembler. The input is a stream of
 * packets, each prefixed by a 16-bit length (mod 1921, the slot size + 1), fed to depth and video
 * assemblers with the real geometries and with a tiny one (3 packets per frame) that completes often.
 * Invariants: no crash, every begun buffer is ended once, no write outside it, counters consistent.
 */
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "driver/packet_assembler.h"

using namespace facekiosk::driver;

namespace {

class Client : public AssemblerClient
{
public:
	explicit Client(size_t bytes) : buf_(bytes) {}
	std::span<uint8_t> beginFrame(StreamType) override
	{
		if (open_)
			std::abort(); /* a second begin without end */
		open_ = true;
		return buf_;
	}
	void endFrame(StreamType, std::span<uint8_t> buffer, bool complete, uint64_t, uint64_t) override
	{
		if (!open_ || buffer.data() != buf_.data())
			std::abort();
		open_ = false;
		completed += complete;
	}
	bool open_ = false;
	uint64_t completed = 0;

private:
	std::vector<uint8_t> buf_;
};

struct Target {
	Client client;
	PacketAssembler assembler;
	Target(StreamType s, FrameGeometry g) : client(g.frameBytes), assembler(s, g, &client) {}
	void check() const
	{
		if (assembler.stats().frames != client.completed)
			std::abort();
	}
};

} /* namespace */

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	Target targets[] = {
		{StreamType::Depth, kDepth11Geometry},
		{StreamType::Video, kBayerGeometry},
		{StreamType::Depth, makeGeometry(30, 12)},
		{StreamType::Video, makeGeometry(24, 12)},
	};
	size_t off = 0;
	while (off + 2 <= size) {
		size_t len = (size_t(data[off]) | size_t(data[off + 1]) << 8) % (kIsoPacketSlotBytes + 1);
		off += 2;
		len = len < size - off ? len : size - off;
		const std::span<const uint8_t> pkt(data + off, len);
		(void)parsePacketHeader(pkt);
		for (Target &t : targets)
			t.assembler.push(pkt);
		off += len;
	}
	for (Target &t : targets) {
		t.check();
		t.assembler.reset();
		if (t.client.open_)
			std::abort();
	}
	return 0;
}
