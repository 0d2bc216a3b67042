#include "driver/kinect_protocol.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>

namespace facekiosk::driver {

std::optional<KinectModel> modelFromCameraIds(uint16_t idVendor, uint16_t idProduct, uint16_t bcdDevice)
{
	if (idVendor != kVendorMicrosoft)
		return std::nullopt;
	if (idProduct == kPidK4wCamera)
		return KinectModel::KinectForWindows;
	if (idProduct != kPidNuiCamera)
		return std::nullopt;
	/* libfreenect treats any bcdDevice other than 267 as the "new model" (1473). */
	return bcdDevice == kBcdDevice1414 ? KinectModel::Model1414 : KinectModel::Model1473;
}

bool isAudioPid(uint16_t idProduct)
{
	return idProduct == kPidNuiAudio || idProduct == kPidK4wAudio || idProduct == kPidK4wAudioAlt1 ||
	       idProduct == kPidK4wAudioAlt2;
}

/* --------------------------------------------------------------------------- framing */

namespace {

void writeHeader(uint8_t m0, uint8_t m1, uint16_t lenWords, uint16_t cmd, uint16_t tag, uint8_t *p)
{
	p[0] = m0;
	p[1] = m1;
	writeLe16(p + 2, lenWords);
	writeLe16(p + 4, cmd);
	writeLe16(p + 6, tag);
}

CamHeader readHeader(const uint8_t *p)
{
	return CamHeader{readLe16(p + 2), readLe16(p + 4), readLe16(p + 6)};
}

} /* namespace */

int buildCommand(Opcode cmd, uint16_t tag, std::span<const uint16_t> payload, std::span<uint8_t> out)
{
	const size_t total = kCamHeaderBytes + payload.size() * 2;
	if (total > out.size() || total > kCamMaxCommandBytes)
		return -EINVAL;
	writeHeader(kCmdMagic0, kCmdMagic1, uint16_t(payload.size()), uint16_t(cmd), tag, out.data());
	for (size_t i = 0; i < payload.size(); i++)
		writeLe16(out.data() + kCamHeaderBytes + 2 * i, payload[i]);
	return int(total);
}

int buildWriteRegister(uint16_t tag, uint16_t reg, uint16_t value, std::span<uint8_t> out)
{
	const uint16_t words[] = {reg, value};
	return buildCommand(Opcode::SetParam, tag, words, out);
}

int buildReadRegister(uint16_t tag, uint16_t reg, std::span<uint8_t> out)
{
	const uint16_t words[] = {reg};
	return buildCommand(Opcode::GetParam, tag, words, out);
}

int buildGetFixedParams(uint16_t tag, std::span<uint8_t> out)
{
	const uint16_t words[5] = {};
	return buildCommand(Opcode::GetFixedParams, tag, words, out);
}

int buildAlgorithmParams(uint16_t tag, AlgorithmParam id, uint16_t resolution, uint16_t fps,
			 std::span<uint8_t> out)
{
	const uint16_t words[] = {uint16_t(id), 0 /* format */, resolution, fps, 0 /* offset */};
	return buildCommand(Opcode::AlgorithmParams, tag, words, out);
}

int buildCmosRead(uint16_t tag, uint16_t reg, std::span<uint8_t> out)
{
	const uint16_t words[] = {1, uint16_t(reg & 0x7fff), 0};
	return buildCommand(Opcode::CmosRegister, tag, words, out);
}

int buildCmosWrite(uint16_t tag, uint16_t reg, uint16_t value, std::span<uint8_t> out)
{
	const uint16_t words[] = {1, uint16_t(reg | kCmosWriteFlag), value};
	return buildCommand(Opcode::CmosRegister, tag, words, out);
}

uint16_t CamReply::status() const
{
	return payload.size() >= 2 ? readLe16(payload.data()) : 0xffff;
}

int parseReply(std::span<const uint8_t> bytes, Opcode cmd, uint16_t tag, CamReply *reply)
{
	if (bytes.empty() || bytes.size() == kCamReplyBufferBytes)
		return kReplyNotReady;
	if (bytes.size() < kCamHeaderBytes)
		return -EPROTO;
	if (bytes[0] != kReplyMagic0 || bytes[1] != kReplyMagic1)
		return -EPROTO;
	const CamHeader h = readHeader(bytes.data());
	const size_t payloadBytes = bytes.size() - kCamHeaderBytes;
	if (h.cmd != uint16_t(cmd) || h.tag != tag)
		return -EPROTO;
	/* Odd payloads cannot match len*2: stricter than libfreenect's payload/2 rounding. */
	if (payloadBytes % 2 || size_t(h.lenWords) * 2 != payloadBytes)
		return -EPROTO;
	reply->header = h;
	reply->payload = bytes.subspan(kCamHeaderBytes);
	return 0;
}

uint16_t CamCommand::word(size_t i) const
{
	return 2 * i + 1 < payload.size() ? readLe16(payload.data() + 2 * i) : 0;
}

int parseCommand(std::span<const uint8_t> bytes, CamCommand *command)
{
	if (bytes.size() < kCamHeaderBytes || bytes.size() > kCamMaxCommandBytes)
		return -EPROTO;
	if (bytes[0] != kCmdMagic0 || bytes[1] != kCmdMagic1)
		return -EPROTO;
	const CamHeader h = readHeader(bytes.data());
	const size_t payloadBytes = bytes.size() - kCamHeaderBytes;
	if (payloadBytes % 2 || size_t(h.lenWords) * 2 != payloadBytes)
		return -EPROTO;
	command->header = h;
	command->payload = bytes.subspan(kCamHeaderBytes);
	return 0;
}

int buildReply(uint16_t cmd, uint16_t tag, std::span<const uint8_t> payload, std::span<uint8_t> out)
{
	const size_t total = kCamHeaderBytes + payload.size();
	if (payload.size() % 2 || total > out.size() || total >= kCamReplyBufferBytes)
		return -EINVAL;
	writeHeader(kReplyMagic0, kReplyMagic1, uint16_t(payload.size() / 2), cmd, tag, out.data());
	if (!payload.empty())
		std::memcpy(out.data() + kCamHeaderBytes, payload.data(), payload.size());
	return int(total);
}

/* ------------------------------------------------------------------------ registers */

std::span<const RegisterWrite> depthStartSequence(DepthFormat format)
{
	/* libfreenect freenect_start_depth(); the order matters to the firmware. */
	static constexpr RegisterWrite k11[] = {
		{kRegProjectorCycle, 0}, {kRegDepthStream, kDepthStreamStop}, {kRegDepthFormat, kDepthFormat11Bit},
		{kRegDepthResolution, kResolutionMedium}, {kRegDepthFps, kFps30},
		{kRegDepthStream, kDepthStreamStart}, {kRegDepthHflip, 0},
	};
	static constexpr RegisterWrite k10[] = {
		{kRegProjectorCycle, 0}, {kRegDepthStream, kDepthStreamStop}, {kRegDepthFormat, kDepthFormat10Bit},
		{kRegDepthResolution, kResolutionMedium}, {kRegDepthFps, kFps30},
		{kRegDepthStream, kDepthStreamStart}, {kRegDepthHflip, 0},
	};
	return format == DepthFormat::Packed11 ? std::span<const RegisterWrite>(k11) : std::span<const RegisterWrite>(k10);
}

std::span<const RegisterWrite> colorStartSequence()
{
	static constexpr RegisterWrite kSeq[] = {
		{kRegColorFormat, kColorFormatBayer}, {kRegColorResolution, kResolutionMedium}, {kRegColorFps, kFps30},
		{kRegVideoStream, kVideoStreamColor}, {kRegColorHflip, 0},
	};
	return kSeq;
}

/* -------------------------------------------------------------------------- packets */

std::optional<StreamType> PacketHeader::stream() const
{
	switch (flag & 0xf0) {
	case kDepthFlagBase:
		return StreamType::Depth;
	case kVideoFlagBase:
		return StreamType::Video;
	default:
		return std::nullopt;
	}
}

std::optional<PacketKind> PacketHeader::kind() const
{
	switch (flag & 0x0f) {
	case kFlagStart:
		return PacketKind::Start;
	case kFlagMiddle:
		return PacketKind::Middle;
	case kFlagEnd:
		return PacketKind::End;
	default:
		return std::nullopt;
	}
}

std::optional<PacketHeader> parsePacketHeader(std::span<const uint8_t> packet)
{
	if (packet.size() < kPacketHeaderBytes || packet[0] != kPacketMagic0 || packet[1] != kPacketMagic1)
		return std::nullopt;
	PacketHeader h;
	h.flag = packet[3];
	h.unknown = packet[4];
	h.seq = packet[5];
	h.totalBytes = uint16_t((packet[6] << 8) | packet[7]);
	h.timestamp60MHz = readLe32(packet.data() + 8);
	return h;
}

uint8_t packetFlag(StreamType stream, PacketKind kind)
{
	const uint8_t base = stream == StreamType::Depth ? kDepthFlagBase : kVideoFlagBase;
	switch (kind) {
	case PacketKind::Start:
		return base | kFlagStart;
	case PacketKind::Middle:
		return base | kFlagMiddle;
	case PacketKind::End:
		break;
	}
	return base | kFlagEnd;
}

void writePacketHeader(StreamType stream, PacketKind kind, uint8_t seq, uint16_t totalBytes,
		       uint32_t timestamp60MHz, std::span<uint8_t, kPacketHeaderBytes> out)
{
	out[0] = kPacketMagic0;
	out[1] = kPacketMagic1;
	out[2] = 0;
	out[3] = packetFlag(stream, kind);
	out[4] = 0;
	out[5] = seq;
	out[6] = uint8_t(totalBytes >> 8); /* big-endian, unlike everything else */
	out[7] = uint8_t(totalBytes);
	writeLe32(out.data() + 8, timestamp60MHz);
}

/* ---------------------------------------------------------------------- calibration */

Calibration defaultCalibration()
{
	Calibration c;
	/* A real 1414's reg_info (docs/protocol.md "Example registration payload"). */
	c.regInfo = RegInfo{2048330528, 1964, 56, -26, 600, 6161, -13, 2825, 684, 5,
			    6434, 10062, 130801, 0, 0, 170, 136, 2095986, 890, 763,
			    2096378, 134215474, 134217093, 134216989, 134216925, 0, 134216984, 0, 134214659};
	c.padInfo = PadInfo{};
	c.zeroPlane = ZeroPlaneInfo{};
	c.constShift = 200;
	return c;
}

namespace {

float readLeFloat(const uint8_t *p)
{
	const uint32_t bits = readLe32(p);
	float f;
	std::memcpy(&f, &bits, sizeof f);
	return f;
}

void writeLeFloat(uint8_t *p, float f)
{
	uint32_t bits;
	std::memcpy(&bits, &f, sizeof bits);
	writeLe32(p, bits);
}

} /* namespace */

int parseRegInfo(std::span<const uint8_t> payload, RegInfo *out)
{
	if (payload.size() != kReplyBytesRegInfo)
		return -EPROTO;
	int32_t v[29];
	for (size_t i = 0; i < 29; i++)
		v[i] = int32_t(readLe32(payload.data() + 2 + 4 * i));
	std::memcpy(out, v, sizeof v);
	return 0;
}

int parsePadInfo(std::span<const uint8_t> payload, PadInfo *out)
{
	if (payload.size() != kReplyBytesPadInfo)
		return -EPROTO;
	out->startLines = readLe16(payload.data() + 2);
	out->endLines = readLe16(payload.data() + 4);
	out->croppingLines = readLe16(payload.data() + 6);
	return 0;
}

int parseZeroPlane(std::span<const uint8_t> payload, ZeroPlaneInfo *out)
{
	if (payload.size() != kReplyBytesFixedParams1414 && payload.size() != kReplyBytesFixedParamsNew)
		return -EPROTO;
	const uint8_t *p = payload.data() + kZeroPlaneOffset;
	ZeroPlaneInfo z;
	z.dcmosEmitterDistCm = readLeFloat(p);
	z.dcmosRcmosDistCm = 2.4f; /* "OpenNI seems to use a hardcoded value of 2.4" (libfreenect) */
	z.referenceDistanceMm = readLeFloat(p + 8);
	z.referencePixelSizeMm = readLeFloat(p + 12);
	/* Values that would make the depth formulas divide by zero or go NaN are a bad reply. */
	if (!std::isfinite(z.dcmosEmitterDistCm) || !std::isfinite(z.referenceDistanceMm) ||
	    !std::isfinite(z.referencePixelSizeMm) || z.dcmosEmitterDistCm <= 0.f ||
	    z.referenceDistanceMm <= 0.f || z.referencePixelSizeMm <= 0.f)
		return -EPROTO;
	*out = z;
	return 0;
}

int parseConstShift(std::span<const uint8_t> payload, uint16_t *out)
{
	if (payload.size() != kReplyBytesConstShift)
		return -EPROTO;
	*out = readLe16(payload.data() + 2);
	return 0;
}

int encodeRegInfo(const RegInfo &info, std::span<uint8_t> out)
{
	if (out.size() < kReplyBytesRegInfo)
		return -EINVAL;
	int32_t v[29];
	std::memcpy(v, &info, sizeof v);
	writeLe16(out.data(), kStatusOk);
	for (size_t i = 0; i < 29; i++)
		writeLe32(out.data() + 2 + 4 * i, uint32_t(v[i]));
	return int(kReplyBytesRegInfo);
}

int encodePadInfo(const PadInfo &info, std::span<uint8_t> out)
{
	if (out.size() < kReplyBytesPadInfo)
		return -EINVAL;
	writeLe16(out.data(), kStatusOk);
	writeLe16(out.data() + 2, info.startLines);
	writeLe16(out.data() + 4, info.endLines);
	writeLe16(out.data() + 6, info.croppingLines);
	return int(kReplyBytesPadInfo);
}

int encodeZeroPlane(const ZeroPlaneInfo &info, size_t totalBytes, std::span<uint8_t> out)
{
	if ((totalBytes != kReplyBytesFixedParams1414 && totalBytes != kReplyBytesFixedParamsNew) ||
	    out.size() < totalBytes)
		return -EINVAL;
	std::fill_n(out.begin(), totalBytes, uint8_t(0));
	uint8_t *p = out.data() + kZeroPlaneOffset;
	writeLeFloat(p, info.dcmosEmitterDistCm);
	writeLeFloat(p + 4, info.dcmosRcmosDistCm);
	writeLeFloat(p + 8, info.referenceDistanceMm);
	writeLeFloat(p + 12, info.referencePixelSizeMm);
	return int(totalBytes);
}

int encodeConstShift(uint16_t constShift, std::span<uint8_t> out)
{
	if (out.size() < kReplyBytesConstShift)
		return -EINVAL;
	writeLe16(out.data(), kStatusOk);
	writeLe16(out.data() + 2, constShift);
	return int(kReplyBytesConstShift);
}

/* ---------------------------------------------------------------------------- motor */

uint16_t tiltWValue(double degrees)
{
	if (!(degrees == degrees))
		degrees = 0.0; /* NaN */
	degrees = std::clamp(degrees, -double(kMotorTiltLimitDeg), double(kMotorTiltLimitDeg));
	return uint16_t(int16_t(degrees * 2));
}

std::optional<MotorState> parseMotorState(std::span<const uint8_t> reply)
{
	if (reply.size() != kMotorStateBytes)
		return std::nullopt;
	auto be16 = [&](size_t i) { return int16_t(uint16_t((reply[i] << 8) | reply[i + 1])); };
	MotorState s;
	s.accelX = be16(2);
	s.accelY = be16(4);
	s.accelZ = be16(6);
	s.tiltHalfDegrees = int8_t(reply[8]);
	s.tiltStatus = reply[9];
	return s;
}

uint32_t audioLedCode(Led led)
{
	switch (led) {
	case Led::Green:
	case Led::Yellow: /* the audio path has no yellow */
		return 3;
	case Led::Red:
		return 4;
	case Led::BlinkGreen:
		return 2;
	case Led::Off:
	case Led::BlinkRedYellow: /* libfreenect's fall-through: off */
	default:
		return 1;
	}
}

int encodeAudioCommand(uint32_t tag, uint32_t arg1, uint32_t cmd, std::optional<uint32_t> arg2,
		       std::span<uint8_t> out)
{
	const size_t bytes = arg2 ? kAudioCmdBytes : kAudioCmdBytes - 4;
	if (out.size() < bytes)
		return -EINVAL;
	const uint32_t words[5] = {kAudioCmdMagic, tag, arg1, cmd, arg2.value_or(0)};
	for (size_t i = 0; i < bytes / 4; i++)
		writeLe32(out.data() + 4 * i, words[i]);
	return int(bytes);
}

uint32_t audioTiltArg(double degrees)
{
	if (!(degrees == degrees))
		degrees = 0.0; /* NaN */
	degrees = std::clamp(degrees, -double(kMotorTiltLimitDeg), double(kMotorTiltLimitDeg));
	return uint32_t(int32_t(degrees));
}

int parseAudioReply(std::span<const uint8_t> reply, uint32_t tag)
{
	if (reply.size() != kAudioReplyBytes || readLe32(reply.data()) != kAudioReplyMagic ||
	    readLe32(reply.data() + 4) != tag)
		return -EPROTO;
	return readLe32(reply.data() + 8) == 0 ? 0 : -EIO;
}

std::optional<MotorState> parseAudioState(std::span<const uint8_t> reply)
{
	if (reply.size() != kAudioStateBytes)
		return std::nullopt;
	auto le32 = [&](size_t i) { return int32_t(readLe32(reply.data() + i)); };
	MotorState s;
	s.accelX = int16_t(le32(16));
	s.accelY = int16_t(le32(20));
	s.accelZ = int16_t(le32(24));
	s.tiltHalfDegrees = int8_t(std::clamp<int64_t>(int64_t(le32(28)) * 2, -128, 127)); /* libfreenect: tilt_angle = tilt * 2 */
	return s;
}

void encodeMotorState(const MotorState &state, std::span<uint8_t, kMotorStateBytes> out)
{
	auto be16 = [&](size_t i, int16_t v) {
		out[i] = uint8_t(uint16_t(v) >> 8);
		out[i + 1] = uint8_t(v);
	};
	out[0] = 0;
	out[1] = 0;
	be16(2, state.accelX);
	be16(4, state.accelY);
	be16(6, state.accelZ);
	out[8] = uint8_t(state.tiltHalfDegrees);
	out[9] = state.tiltStatus;
}

} /* namespace facekiosk::driver */
