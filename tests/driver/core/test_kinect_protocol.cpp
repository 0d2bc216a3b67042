#include <gtest/gtest.h>

#include <cerrno>
#include <random>
#include <vector>

#include "driver/kinect_protocol.h"

using namespace facekiosk::driver;
using Bytes = std::vector<uint8_t>;

namespace {

Bytes build(int n, const uint8_t *buf)
{
	EXPECT_GT(n, 0);
	return Bytes(buf, buf + (n > 0 ? n : 0));
}

} /* namespace */

TEST(KinectProtocol, WriteRegisterMatchesWireExample)
{
	/* docs/protocol.md §2.8: write_register(0x06, 0x02) with tag 9 */
	uint8_t buf[64];
	EXPECT_EQ(build(buildWriteRegister(9, kRegDepthStream, kDepthStreamStart, buf), buf),
		  (Bytes{0x47, 0x4d, 0x02, 0x00, 0x03, 0x00, 0x09, 0x00, 0x06, 0x00, 0x02, 0x00}));
}

TEST(KinectProtocol, InitCommandsMatchLibfreenectSequence)
{
	uint8_t buf[64];
	EXPECT_EQ(build(buildGetFixedParams(1, buf), buf),
		  (Bytes{0x47, 0x4d, 0x05, 0x00, 0x04, 0x00, 0x01, 0x00, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0}));
	EXPECT_EQ(build(buildAlgorithmParams(2, AlgorithmParam::RegistrationInfo, kResolutionMedium, kFps30, buf), buf),
		  (Bytes{0x47, 0x4d, 0x05, 0x00, 0x16, 0x00, 0x02, 0x00, 0x40, 0, 0, 0, 0x01, 0, 0x1e, 0, 0, 0}));
	EXPECT_EQ(build(buildCmosWrite(7, kCmosRegFeatures, 0x4002, buf), buf),
		  (Bytes{0x47, 0x4d, 0x03, 0x00, 0x95, 0x00, 0x07, 0x00, 0x01, 0x00, 0x06, 0x81, 0x02, 0x40}));
}

TEST(KinectProtocol, BuildRejectsOverflow)
{
	uint8_t small[10];
	EXPECT_EQ(buildWriteRegister(0, 1, 2, small), -EINVAL);
	std::vector<uint16_t> huge(kCamMaxCommandBytes / 2);
	std::vector<uint8_t> out(4096);
	EXPECT_EQ(buildCommand(Opcode::SetParam, 0, huge, out), -EINVAL);
}

TEST(KinectProtocol, ReplyValidation)
{
	const Bytes ok{0x52, 0x42, 0x01, 0x00, 0x03, 0x00, 0x09, 0x00, 0x00, 0x00};
	CamReply r;
	ASSERT_EQ(parseReply(ok, Opcode::SetParam, 9, &r), 0);
	EXPECT_EQ(r.status(), 0);
	EXPECT_EQ(r.payload.size(), 2u);

	EXPECT_EQ(parseReply({}, Opcode::SetParam, 9, &r), kReplyNotReady);
	EXPECT_EQ(parseReply(Bytes(512, 0xaa), Opcode::SetParam, 9, &r), kReplyNotReady);
	EXPECT_EQ(parseReply(Bytes(ok.begin(), ok.begin() + 7), Opcode::SetParam, 9, &r), -EPROTO);
	EXPECT_EQ(parseReply(ok, Opcode::SetParam, 10, &r), -EPROTO);     /* tag */
	EXPECT_EQ(parseReply(ok, Opcode::GetParam, 9, &r), -EPROTO);      /* cmd */
	Bytes badMagic = ok;
	badMagic[0] = 0x47;
	EXPECT_EQ(parseReply(badMagic, Opcode::SetParam, 9, &r), -EPROTO);
	Bytes badLen = ok;
	badLen[2] = 2;
	EXPECT_EQ(parseReply(badLen, Opcode::SetParam, 9, &r), -EPROTO);
	Bytes odd = ok;
	odd.push_back(0);
	EXPECT_EQ(parseReply(odd, Opcode::SetParam, 9, &r), -EPROTO);
}

TEST(KinectProtocol, CommandRoundTripThroughDeviceSide)
{
	uint8_t cmd[64], reply[64];
	const int n = buildWriteRegister(33, kRegColorFps, kFps30, cmd);
	CamCommand c;
	ASSERT_EQ(parseCommand(std::span<const uint8_t>(cmd, size_t(n)), &c), 0);
	EXPECT_EQ(c.header.cmd, uint16_t(Opcode::SetParam));
	EXPECT_EQ(c.header.tag, 33);
	EXPECT_EQ(c.word(0), kRegColorFps);
	EXPECT_EQ(c.word(1), kFps30);
	EXPECT_EQ(c.word(2), 0);
	const uint8_t status[2] = {0, 0};
	const int m = buildReply(c.header.cmd, c.header.tag, status, reply);
	CamReply r;
	ASSERT_EQ(parseReply(std::span<const uint8_t>(reply, size_t(m)), Opcode::SetParam, 33, &r), 0);
	EXPECT_EQ(buildReply(3, 0, std::span<const uint8_t>(reply, 3), reply), -EINVAL); /* odd payload */
}

TEST(KinectProtocol, PacketHeader)
{
	const uint8_t p[12] = {0x52, 0x42, 0x00, 0x75, 0x00, 0xfe, 0x04, 0x78, 0x78, 0x56, 0x34, 0x12};
	auto h = parsePacketHeader(p);
	ASSERT_TRUE(h);
	EXPECT_EQ(h->stream(), StreamType::Depth);
	EXPECT_EQ(h->kind(), PacketKind::End);
	EXPECT_EQ(h->seq, 0xfe);
	EXPECT_EQ(h->totalBytes, 1144); /* big-endian */
	EXPECT_EQ(h->timestamp60MHz, 0x12345678u);
	uint8_t w[12];
	writePacketHeader(StreamType::Depth, PacketKind::End, 0xfe, 1144, 0x12345678u, w);
	EXPECT_EQ(Bytes(w, w + 12), Bytes(p, p + 12));
	EXPECT_FALSE(parsePacketHeader(std::span<const uint8_t>(p, 11)));
	EXPECT_EQ(packetFlag(StreamType::Video, PacketKind::Start), 0x81);
	EXPECT_EQ(packetFlag(StreamType::Video, PacketKind::Middle), 0x82);
	EXPECT_EQ(packetFlag(StreamType::Depth, PacketKind::Start), 0x71);
}

TEST(KinectProtocol, Geometry)
{
	EXPECT_EQ(kDepth11Geometry.frameBytes, 422400u);
	EXPECT_EQ(kDepth11Geometry.packetsPerFrame, 242u);
	EXPECT_EQ(kBayerGeometry.packetsPerFrame, 162u);
	EXPECT_EQ(kBayerGeometry.lastPayloadBytes, 12u);
	EXPECT_EQ(makeGeometry(3496, 1748).lastPayloadBytes, 1748u);
}

TEST(KinectProtocol, CalibrationRoundTrip)
{
	const Calibration def = defaultCalibration();
	uint8_t buf[400];
	ASSERT_EQ(encodeRegInfo(def.regInfo, buf), int(kReplyBytesRegInfo));
	RegInfo ri{};
	ASSERT_EQ(parseRegInfo(std::span<const uint8_t>(buf, kReplyBytesRegInfo), &ri), 0);
	EXPECT_EQ(ri.dxCenter, 2048330528);
	EXPECT_EQ(ri.dydydyStart, 134214659);
	EXPECT_EQ(ri.cx, -26);
	EXPECT_EQ(parseRegInfo(std::span<const uint8_t>(buf, 117), &ri), -EPROTO);

	ZeroPlaneInfo z;
	z.dcmosRcmosDistCm = 2.3f;
	z.referencePixelSizeMm = 0.1052f;
	ASSERT_EQ(encodeZeroPlane(z, kReplyBytesFixedParams1414, buf), 322);
	ZeroPlaneInfo back;
	ASSERT_EQ(parseZeroPlane(std::span<const uint8_t>(buf, 322), &back), 0);
	EXPECT_FLOAT_EQ(back.referencePixelSizeMm, 0.1052f);
	EXPECT_FLOAT_EQ(back.dcmosRcmosDistCm, 2.4f); /* forced, as libfreenect does */
	EXPECT_EQ(parseZeroPlane(std::span<const uint8_t>(buf, 323), &back), -EPROTO);
	ASSERT_EQ(encodeZeroPlane(z, kReplyBytesFixedParamsNew, buf), 334);
	EXPECT_EQ(parseZeroPlane(std::span<const uint8_t>(buf, 334), &back), 0);
	std::fill_n(buf, 334, 0);
	EXPECT_EQ(parseZeroPlane(std::span<const uint8_t>(buf, 322), &back), -EPROTO); /* zero distances */

	PadInfo pad{1, 2, 3}, padBack;
	ASSERT_EQ(encodePadInfo(pad, buf), 8);
	ASSERT_EQ(parsePadInfo(std::span<const uint8_t>(buf, 8), &padBack), 0);
	EXPECT_EQ(padBack.croppingLines, 3);
	uint16_t shift = 0;
	ASSERT_EQ(encodeConstShift(201, buf), 4);
	ASSERT_EQ(parseConstShift(std::span<const uint8_t>(buf, 4), &shift), 0);
	EXPECT_EQ(shift, 201);
}

TEST(KinectProtocol, Models)
{
	EXPECT_EQ(modelFromCameraIds(0x045e, 0x02ae, 0x010b), KinectModel::Model1414);
	EXPECT_EQ(modelFromCameraIds(0x045e, 0x02ae, 0x010f), KinectModel::Model1473);
	EXPECT_EQ(modelFromCameraIds(0x045e, 0x02bf, 0x010b), KinectModel::KinectForWindows);
	EXPECT_FALSE(modelFromCameraIds(0x045e, 0x02b0, 0x010b));
	EXPECT_FALSE(modelFromCameraIds(0x1234, 0x02ae, 0x010b));
	EXPECT_TRUE(isAudioPid(0x02c3));
	EXPECT_FALSE(isAudioPid(0x02ae));
}

TEST(KinectProtocol, Motor)
{
	EXPECT_EQ(tiltWValue(10), 0x0014);
	EXPECT_EQ(tiltWValue(-10), 0xffec);
	EXPECT_EQ(tiltWValue(90), 62);
	EXPECT_EQ(tiltWValue(-1.7), uint16_t(int16_t(-3)));
	MotorState s;
	s.accelX = -5;
	s.accelY = 819;
	s.accelZ = 3;
	s.tiltHalfDegrees = -20;
	s.tiltStatus = 4;
	uint8_t buf[10];
	encodeMotorState(s, buf);
	EXPECT_EQ(buf[4], 0x03); /* 819 = 0x0333, big-endian */
	EXPECT_EQ(buf[5], 0x33);
	auto back = parseMotorState(buf);
	ASSERT_TRUE(back);
	EXPECT_EQ(back->accelX, -5);
	EXPECT_EQ(back->accelY, 819);
	EXPECT_EQ(back->tiltHalfDegrees, -20);
	EXPECT_EQ(back->tiltStatus, 4);
	EXPECT_FALSE(parseMotorState(std::span<const uint8_t>(buf, 9)));
}

/* docs/protocol.md §5.2 (libfreenect tilt.c): the 1473 / K4W motor commands on the audio device. */
TEST(KinectProtocol, AudioMotorCommands)
{
	uint8_t cmd[kAudioCmdBytes];
	ASSERT_EQ(encodeAudioCommand(7, 0, kAudioCmdLed, audioLedCode(Led::Red), cmd), 20);
	const uint8_t led[20] = {0x09, 0x20, 0x02, 0x06, 7, 0, 0, 0, 0, 0, 0, 0, 0x10, 0, 0, 0, 4, 0, 0, 0};
	EXPECT_EQ(std::vector<uint8_t>(cmd, cmd + 20), std::vector<uint8_t>(led, led + 20));
	ASSERT_EQ(encodeAudioCommand(8, 0, kAudioCmdTilt, audioTiltArg(-12.7), cmd), 20);
	EXPECT_EQ(readLe32(cmd + 12), 0x803bu);
	EXPECT_EQ(int32_t(readLe32(cmd + 16)), -12); /* whole degrees, not doubled */
	EXPECT_EQ(int32_t(audioTiltArg(40)), 31);
	ASSERT_EQ(encodeAudioCommand(9, kAudioStateBytes, kAudioCmdState, std::nullopt, cmd), 16);
	EXPECT_EQ(readLe32(cmd + 8), 0x68u);
	EXPECT_EQ(encodeAudioCommand(9, 0, kAudioCmdState, std::nullopt, std::span<uint8_t>(cmd, 15)), -EINVAL);

	EXPECT_EQ(audioLedCode(Led::Off), 1u);
	EXPECT_EQ(audioLedCode(Led::BlinkGreen), 2u);
	EXPECT_EQ(audioLedCode(Led::Green), 3u);
	EXPECT_EQ(audioLedCode(Led::Yellow), 3u);
	EXPECT_EQ(audioLedCode(Led::BlinkRedYellow), 1u);

	uint8_t reply[kAudioReplyBytes];
	writeLe32(reply, kAudioReplyMagic);
	writeLe32(reply + 4, 9);
	writeLe32(reply + 8, 0);
	EXPECT_EQ(parseAudioReply(reply, 9), 0);
	EXPECT_EQ(parseAudioReply(reply, 8), -EPROTO);
	EXPECT_EQ(parseAudioReply(std::span<const uint8_t>(reply, 11), 9), -EPROTO);
	writeLe32(reply + 8, 1);
	EXPECT_EQ(parseAudioReply(reply, 9), -EIO);
	writeLe32(reply, kAudioCmdMagic);
	EXPECT_EQ(parseAudioReply(reply, 9), -EPROTO);

	std::vector<uint8_t> state(kAudioStateBytes, 0xee);
	writeLe32(state.data() + 16, uint32_t(-3));
	writeLe32(state.data() + 20, uint32_t(-819));
	writeLe32(state.data() + 24, 140);
	writeLe32(state.data() + 28, uint32_t(-10));
	const auto s = parseAudioState(state);
	ASSERT_TRUE(s);
	EXPECT_EQ(s->accelX, -3);
	EXPECT_EQ(s->accelY, -819);
	EXPECT_EQ(s->accelZ, 140);
	EXPECT_EQ(s->tiltHalfDegrees, -20); /* half degrees, as the 1414 reports them */
	EXPECT_FALSE(parseAudioState(std::span<const uint8_t>(state.data(), 103)));
}

TEST(KinectProtocol, StartSequences)
{
	auto d = depthStartSequence(DepthFormat::Packed11);
	ASSERT_EQ(d.size(), 7u);
	EXPECT_EQ(d[0].reg, kRegProjectorCycle);
	EXPECT_EQ(d[2].value, kDepthFormat11Bit);
	EXPECT_EQ(d[5].reg, kRegDepthStream);
	EXPECT_EQ(d[5].value, kDepthStreamStart);
	EXPECT_EQ(depthStartSequence(DepthFormat::Packed10)[2].value, kDepthFormat10Bit);
	auto c = colorStartSequence();
	ASSERT_EQ(c.size(), 5u);
	EXPECT_EQ(c[3].reg, kRegVideoStream);
	EXPECT_EQ(c[3].value, kVideoStreamColor);
}

#include "driver/frame_pairing.h"

TEST(FramePairing, PairsSkewedStreamsByTimestamp)
{
	FramePairer p;
	/* Depth runs 3 frames ahead of colour; colour is 30000 ticks late (0.5 ms). */
	for (uint64_t k = 0; k < 3; k++)
		EXPECT_FALSE(p.push(StreamType::Depth, k, 1000 + k * kTicksPerFrame30));
	for (uint64_t k = 0; k < 3; k++) {
		auto pair = p.push(StreamType::Video, 10 + k, 31000 + k * kTicksPerFrame30);
		ASSERT_TRUE(pair);
		EXPECT_EQ(pair->depthSequence, k);
		EXPECT_EQ(pair->colorSequence, 10 + k);
		EXPECT_EQ(pair->skewTicks, 30000);
	}
	/* A colour frame half a period away from everything does not pair; nor does a frame twice. */
	EXPECT_FALSE(p.push(StreamType::Video, 20, 1000 + 3 * kTicksPerFrame30 + kTicksPerFrame30 / 2 + 1));
	EXPECT_FALSE(p.push(StreamType::Video, 21, 1000));
	EXPECT_EQ(p.pairs(), 3u);
}

/*
 * A late consumer: it takes frames in batches (up to 12 per stream, a latest-wins pool overwriting the
 * rest), all of one stream's batch before the other's, in either order. Every depth/colour pair whose
 * two frames both survived is found, and nothing else pairs.
 */
TEST(FramePairing, LateConsumerStillPairsEverySurvivingPair)
{
	FramePairer p;
	std::mt19937 rng(7);
	uint64_t expected = 0;
	uint64_t k = 0;
	for (int batch = 0; batch < 40; batch++) {
		const uint64_t n = 1 + rng() % 12;
		std::vector<uint64_t> depth, colour;
		for (uint64_t i = 0; i < n; i++, k++) {
			const bool d = rng() % 4 != 0, c = rng() % 4 != 0; /* a quarter of each stream skipped */
			if (d)
				depth.push_back(k);
			if (c)
				colour.push_back(k);
			expected += d && c;
		}
		const bool colourFirst = rng() % 2;
		for (int pass = 0; pass < 2; pass++) {
			const bool doColour = (pass == 0) == colourFirst;
			for (uint64_t f : doColour ? colour : depth) {
				/* Device clock: colour 0.5 ms after depth, +-0.2 ms of jitter. */
				const uint64_t ts = 5000000 + f * kTicksPerFrame30 + (doColour ? 30000 + rng() % 24000 - 12000 : 0);
				auto pair = p.push(doColour ? StreamType::Video : StreamType::Depth, f, ts);
				if (pair) {
					EXPECT_EQ(pair->depthSequence, pair->colorSequence);
				}
			}
		}
	}
	EXPECT_EQ(p.pairs(), expected);
}
