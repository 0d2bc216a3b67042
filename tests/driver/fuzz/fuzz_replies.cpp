/*
 * libFuzzer target: the camera command/reply parsers (host side parseReply, device side parseCommand)
 * and the calibration and motor reply parsers. The first 4 bytes choose the expected opcode and tag.
 */
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "driver/kinect_protocol.h"

using namespace facekiosk::driver;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	if (size < 4)
		return 0;
	static constexpr Opcode kOps[] = {Opcode::GetParam, Opcode::SetParam, Opcode::GetFixedParams,
					  Opcode::AlgorithmParams, Opcode::CmosRegister};
	const Opcode op = kOps[data[0] % 5];
	const uint16_t tag = uint16_t(data[1] | data[2] << 8);
	const std::span<const uint8_t> bytes(data + 4, size - 4);

	CamReply reply;
	const int r = parseReply(bytes, op, tag, &reply);
	if (r == 0) {
		if (reply.payload.data() < bytes.data() || reply.payload.size() + kCamHeaderBytes != bytes.size() ||
		    reply.header.tag != tag || reply.header.cmd != uint16_t(op))
			std::abort();
		(void)reply.status();
		RegInfo ri;
		PadInfo pi;
		ZeroPlaneInfo zp;
		uint16_t shift;
		(void)parseRegInfo(reply.payload, &ri);
		(void)parsePadInfo(reply.payload, &pi);
		if (parseZeroPlane(reply.payload, &zp) == 0 && !(zp.referencePixelSizeMm > 0))
			std::abort();
		(void)parseConstShift(reply.payload, &shift);
	}

	CamCommand cmd;
	if (parseCommand(bytes, &cmd) == 0) {
		for (size_t i = 0; i < cmd.header.lenWords + 2u; i++)
			(void)cmd.word(i);
		/* Round trip: a parsed command re-encodes to the same bytes. */
		uint8_t out[kCamMaxCommandBytes];
		uint16_t words[kCamMaxCommandBytes / 2];
		for (size_t i = 0; i < cmd.header.lenWords; i++)
			words[i] = cmd.word(i);
		const int n = buildCommand(Opcode(cmd.header.cmd), cmd.header.tag,
					   std::span<const uint16_t>(words, cmd.header.lenWords), out);
		if (n != int(bytes.size()) || std::memcmp(out, bytes.data(), bytes.size()) != 0)
			std::abort();
	}
	(void)parseMotorState(bytes);
	(void)parseAudioState(bytes);
	if (bytes.size() >= 4 && parseAudioReply(bytes, readLe32(bytes.data())) == 0 && bytes.size() != kAudioReplyBytes)
		std::abort(); /* only a 12-byte reply can be accepted */
	return 0;
}
