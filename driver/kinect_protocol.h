#pragma once

/*
 * The Kinect v1 (model 1414, also 1473 / Kinect for Windows) USB protocol as pure bytes in, bytes out:
 * IDs, endpoints, the GM/RB camera command framing, register addresses, the 12-byte isochronous packet
 * header, frame geometry, calibration reply layouts and the motor requests. No I/O here, so every parser
 * is fuzzable and the emulator (driver/emulator/) shares the constants with the host side.
 *
 * Sources for every number: docs/protocol.md (libfreenect src/cameras.c, src/tilt.c, src/usb_libusb10.c).
 */

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>

namespace facekiosk::driver {

/* -------------------------------------------------------------------------------------------- IDs */

constexpr uint16_t kVendorMicrosoft = 0x045e;
constexpr uint16_t kPidNuiCamera = 0x02ae;   /* Xbox NUI Camera, 1414 and 1473 */
constexpr uint16_t kPidNuiMotor = 0x02b0;    /* Xbox NUI Motor: tilt, LED, accelerometer (1414 only) */
constexpr uint16_t kPidNuiAudio = 0x02ad;    /* Xbox NUI Audio (motor/LED path of the 1473) */
constexpr uint16_t kPidK4wCamera = 0x02bf;   /* Kinect for Windows camera; iso endpoints in alt setting 1 */
constexpr uint16_t kPidK4wAudio = 0x02be;    /* K4W audio, bootloader */
constexpr uint16_t kPidK4wAudioAlt1 = 0x02c3; /* K4W audio after SDK firmware upload */
constexpr uint16_t kPidK4wAudioAlt2 = 0x02bb; /* K4W audio after beta firmware upload */
constexpr uint16_t kBcdDevice1414 = 0x010b;  /* camera bcdDevice of the 1414; anything else is a "new model" */

enum class KinectModel { Model1414, Model1473, KinectForWindows };

/** \brief Model from the camera's idProduct and bcdDevice (libfreenect fnusb_open_subdevices()). */
std::optional<KinectModel> modelFromCameraIds(uint16_t idVendor, uint16_t idProduct, uint16_t bcdDevice);
/** \brief True for every audio PID (bootloader and post-firmware) of 1414/1473/K4W. */
bool isAudioPid(uint16_t idProduct);

/* ------------------------------------------------------------------------------ endpoints, USB */

constexpr uint8_t kVideoEndpoint = 0x81; /* iso IN: colour (Bayer/UYVY) or IR */
constexpr uint8_t kDepthEndpoint = 0x82; /* iso IN: depth */
constexpr int kCameraInterface = 0;
constexpr int kK4wCameraAltSetting = 1;  /* K4W only: libfreenect fnusb_claim_camera() */
constexpr int kNumTransfers = 16;         /* per stream, libfreenect Linux NUM_XFERS */
constexpr int kPacketsPerTransfer = 16;   /* libfreenect PKTS_PER_XFER; NUM*PKTS <= 1000, PKTS % 8 == 0 */
constexpr size_t kIsoPacketSlotBytes = 1920; /* max iso packet size (1+mult)*960 on both endpoints */

/* Camera control transfers (EP0), docs/protocol.md §2.1 */
constexpr uint8_t kCamRequestTypeOut = 0x40; /* vendor, device, OUT */
constexpr uint8_t kCamRequestTypeIn = 0xc0;  /* vendor, device, IN */
constexpr uint8_t kCamRequest = 0x00;
constexpr size_t kCamReplyBufferBytes = 0x200; /* IN wLength; a reply of exactly this size is USB3 garbage */
constexpr size_t kCamMaxCommandBytes = 0x400;  /* header + payload limit of send_cmd() */

/* ---------------------------------------------------------------------------- GM/RB framing */

constexpr size_t kCamHeaderBytes = 8;
constexpr uint8_t kCmdMagic0 = 0x47; /* 'G' */
constexpr uint8_t kCmdMagic1 = 0x4d; /* 'M' (OpenNI XN_HOST_MAGIC_26 0x4d47) */
constexpr uint8_t kReplyMagic0 = 0x52; /* 'R' */
constexpr uint8_t kReplyMagic1 = 0x42; /* 'B' (OpenNI XN_FW_MAGIC_26 0x4252) */

enum class Opcode : uint16_t {
	GetParam = 0x0002,        /* [reg] -> [status][value] */
	SetParam = 0x0003,        /* [reg][value] -> [status] */
	GetFixedParams = 0x0004,  /* [0]x5 -> 322 B (1414) / 334 B (1473, K4W), zero plane floats at 94 */
	AlgorithmParams = 0x0016, /* [param_id][format][resolution][fps][offset] */
	CmosRegister = 0x0095,    /* [1][reg | 0x8000 on write][value] -> [status][?][value] */
};

enum class AlgorithmParam : uint16_t {
	ConstShift = 0x00,       /* depth info: reply [status][const_shift] (4 B) */
	RegistrationInfo = 0x40, /* reply [status] + 29 x int32 (118 B) */
	PaddingInfo = 0x41,      /* reply [status][start_lines][end_lines][cropping_lines] (8 B) */
};

/* Exact reply payload sizes (status word included) that libfreenect checks; docs/protocol.md §2.9 */
constexpr size_t kReplyBytesSetParam = 2;
constexpr size_t kReplyBytesGetParam = 4;
constexpr size_t kReplyBytesFixedParams1414 = 322;
constexpr size_t kReplyBytesFixedParamsNew = 334; /* 1473 and K4W */
constexpr size_t kReplyBytesRegInfo = 118;
constexpr size_t kReplyBytesPadInfo = 8;
constexpr size_t kReplyBytesConstShift = 4;
constexpr size_t kReplyBytesCmos = 6;
constexpr size_t kZeroPlaneOffset = 94; /* payload offset of the 4 floats in GET_FIXED_PARAMS */

/* OpenNI NACK status codes (first reply word); 0 = ACK */
constexpr uint16_t kStatusOk = 0;
constexpr uint16_t kStatusInvalidCommand = 2;
constexpr uint16_t kStatusBadParams = 5;

/* Resolution and rate words of ALGORITHM_PARAMS and the mode registers */
constexpr uint16_t kResolutionMedium = 1; /* 640x480 (IR 640x488) */
constexpr uint16_t kResolutionHigh = 2;   /* 1280x1024 */
constexpr uint16_t kFps30 = 0x1e;
constexpr uint16_t kFps15 = 0x0f;

struct CamHeader {
	uint16_t lenWords; /* payload length in 16-bit words */
	uint16_t cmd;
	uint16_t tag;
};

/**
 * \brief Build a GM command: header + `payload` words (LE) into `out`.
 * \return the number of bytes written, or -EINVAL when it does not fit in `out` or kCamMaxCommandBytes
 */
[[nodiscard]] int buildCommand(Opcode cmd, uint16_t tag, std::span<const uint16_t> payload,
			       std::span<uint8_t> out);
/* Convenience builders for the commands the driver sends; each returns like buildCommand(). */
[[nodiscard]] int buildWriteRegister(uint16_t tag, uint16_t reg, uint16_t value, std::span<uint8_t> out);
[[nodiscard]] int buildReadRegister(uint16_t tag, uint16_t reg, std::span<uint8_t> out);
[[nodiscard]] int buildGetFixedParams(uint16_t tag, std::span<uint8_t> out);
[[nodiscard]] int buildAlgorithmParams(uint16_t tag, AlgorithmParam id, uint16_t resolution, uint16_t fps,
				       std::span<uint8_t> out);
[[nodiscard]] int buildCmosRead(uint16_t tag, uint16_t reg, std::span<uint8_t> out);
[[nodiscard]] int buildCmosWrite(uint16_t tag, uint16_t reg, uint16_t value, std::span<uint8_t> out);

/** \brief A validated RB reply; `payload` aliases the input and starts with the status word. */
struct CamReply {
	CamHeader header;
	std::span<const uint8_t> payload;
	uint16_t status() const;
};

/* parseReply() results besides 0 */
constexpr int kReplyNotReady = 1; /* 0 bytes or exactly 512 bytes: poll again (libfreenect send_cmd) */

/**
 * \brief Validate an RB reply to the command (`cmd`, `tag`), host side (docs/protocol.md §2.3).
 * \return 0 and fills `reply`; kReplyNotReady for an empty or 512-byte (USB 3 garbage) answer;
 * -EPROTO for a short reply, wrong magic, cmd, tag or a len that does not match the byte count
 */
[[nodiscard]] int parseReply(std::span<const uint8_t> bytes, Opcode cmd, uint16_t tag, CamReply *reply);

/** \brief A parsed GM command, device side (emulator). `payload` aliases the input. */
struct CamCommand {
	CamHeader header;
	std::span<const uint8_t> payload;
	/** \brief Payload word `i` (LE), 0 when past the end. */
	uint16_t word(size_t i) const;
};
/** \brief Parse a GM command. \return 0 or -EPROTO (short, bad magic, len mismatch, odd length) */
[[nodiscard]] int parseCommand(std::span<const uint8_t> bytes, CamCommand *command);
/**
 * \brief Build an RB reply (device side): header echoing cmd/tag, then `payload` bytes (status first).
 * \return bytes written, or -EINVAL (odd payload, does not fit, or would be >= 512 bytes)
 */
[[nodiscard]] int buildReply(uint16_t cmd, uint16_t tag, std::span<const uint8_t> payload,
			     std::span<uint8_t> out);

/* ----------------------------------------------------------------------- camera registers */

constexpr uint16_t kRegVideoStream = 0x0005;   /* 0 stop, 1 start colour, 3 start IR */
constexpr uint16_t kRegDepthStream = 0x0006;   /* 0 stop/reset, 2 start */
constexpr uint16_t kRegColorFormat = 0x000c;   /* 0 Bayer, 5 UYVY */
constexpr uint16_t kRegColorResolution = 0x000d; /* 1 640x480, 2 1280x1024 */
constexpr uint16_t kRegColorFps = 0x000e;      /* 0x1e 30 fps, 0x0f 15 fps */
constexpr uint16_t kRegDepthFormat = 0x0012;   /* 3 11-bit packed, 2 10-bit packed */
constexpr uint16_t kRegDepthResolution = 0x0013; /* 1 640x480 */
constexpr uint16_t kRegDepthFps = 0x0014;      /* 0x1e 30 fps */
constexpr uint16_t kRegIrBrightness = 0x0015;  /* 1..50; K4W near mode 0x07 on / 0x1e off */
constexpr uint16_t kRegDepthHflip = 0x0017;    /* 0 off; mirror state persists across reboots */
constexpr uint16_t kRegIrFormat = 0x0019;      /* 0 luminance 10-bit packed */
constexpr uint16_t kRegIrResolution = 0x001a;  /* 1 640x488, 2 1280x1024 */
constexpr uint16_t kRegIrFps = 0x001b;         /* 0x1e 30, 0x0f 15 */
constexpr uint16_t kRegColorHflip = 0x0047;    /* 0 off */
constexpr uint16_t kRegIrHflip = 0x0048;       /* 0 off */
constexpr uint16_t kRegProjectorCycle = 0x0105; /* 0 disables IR auto-cycle that hangs depth in the dark */
constexpr uint16_t kRegK4wNearMode = 0x02ef;   /* K4W: 0x0000 near on, 0x0190 off */

constexpr uint16_t kVideoStreamStop = 0;
constexpr uint16_t kVideoStreamColor = 1;
constexpr uint16_t kVideoStreamIr = 3;
constexpr uint16_t kDepthStreamStop = 0;
constexpr uint16_t kDepthStreamStart = 2;
constexpr uint16_t kColorFormatBayer = 0;
constexpr uint16_t kColorFormatUyvy = 5;
constexpr uint16_t kDepthFormat11Bit = 3;
constexpr uint16_t kDepthFormat10Bit = 2;

constexpr uint16_t kCmosRegFeatures = 0x0106;  /* bit14 auto exposure, bit7 flicker, bit1 AWB, bit4 raw */
constexpr uint16_t kCmosWriteFlag = 0x8000;

struct RegisterWrite {
	uint16_t reg;
	uint16_t value;
};

enum class DepthFormat { Packed11, Packed10 };

/** \brief Register writes that start depth in `format`, 640x480 at 30 fps (after the iso submit). */
std::span<const RegisterWrite> depthStartSequence(DepthFormat format);
/** \brief Register writes that start Bayer colour 640x480 at 30 fps. */
std::span<const RegisterWrite> colorStartSequence();
constexpr RegisterWrite kDepthStop{kRegDepthStream, kDepthStreamStop};
constexpr RegisterWrite kVideoStop{kRegVideoStream, kVideoStreamStop};

/* ------------------------------------------------------------------ iso packets, frames */

enum class StreamType : uint8_t { Depth = 0, Video = 1 };
constexpr size_t kNumStreams = 2;

constexpr size_t kPacketHeaderBytes = 12;
constexpr uint8_t kPacketMagic0 = 0x52; /* 'R' */
constexpr uint8_t kPacketMagic1 = 0x42; /* 'B' */
constexpr uint8_t kDepthFlagBase = 0x70;
constexpr uint8_t kVideoFlagBase = 0x80;
constexpr uint8_t kFlagStart = 0x01;  /* SOF = base | 1 */
constexpr uint8_t kFlagMiddle = 0x02; /* MOF = base | 2 */
constexpr uint8_t kFlagEnd = 0x05;    /* EOF = base | 5 */
constexpr size_t kDepthPacketBytes = 1760; /* DEPTH_PKTSIZE, whatever wMaxPacketSize says */
constexpr size_t kVideoPacketBytes = 1920; /* VIDEO_PKTSIZE */
constexpr size_t kDepthPayloadBytes = kDepthPacketBytes - kPacketHeaderBytes; /* 1748 */
constexpr size_t kVideoPayloadBytes = kVideoPacketBytes - kPacketHeaderBytes; /* 1908 */

constexpr uint32_t kTimestampHz = 60'000'000; /* device clock of the packet timestamp */
constexpr uint32_t kTicksPerFrame30 = kTimestampHz / 30; /* 2,000,000 */

enum class PacketKind : uint8_t { Start, Middle, End };

/** \brief The 12-byte header that starts every non-empty iso packet. */
struct PacketHeader {
	uint8_t flag;            /* byte 3: base | 1/2/5 */
	uint8_t unknown;         /* byte 4: ignored by libfreenect */
	uint8_t seq;             /* byte 5: per-stream counter, wraps, continuous across frames */
	uint16_t totalBytes;     /* bytes 6-7 big-endian: header + payload; informational */
	uint32_t timestamp60MHz; /* bytes 8-11 LE */

	std::optional<StreamType> stream() const;
	std::optional<PacketKind> kind() const;
};

/** \brief Parse the header. \return nullopt when shorter than 12 bytes or the magic is not "RB" */
std::optional<PacketHeader> parsePacketHeader(std::span<const uint8_t> packet);
/** \brief Write a header for (stream, kind) into out[0..12) (emulator side). */
void writePacketHeader(StreamType stream, PacketKind kind, uint8_t seq, uint16_t totalBytes,
		       uint32_t timestamp60MHz, std::span<uint8_t, kPacketHeaderBytes> out);
uint8_t packetFlag(StreamType stream, PacketKind kind);

/** \brief How a wire frame is cut into iso packets (libfreenect stream_init()). */
struct FrameGeometry {
	size_t frameBytes;       /* wire bytes of one frame */
	size_t payloadPerPacket; /* 1748 depth, 1908 video */
	size_t packetsPerFrame;  /* ceil(frameBytes / payloadPerPacket) */
	size_t lastPayloadBytes; /* frameBytes % payloadPerPacket, or payloadPerPacket */
};

constexpr FrameGeometry makeGeometry(size_t frameBytes, size_t payloadPerPacket)
{
	const size_t rem = frameBytes % payloadPerPacket;
	return FrameGeometry{frameBytes, payloadPerPacket, (frameBytes + payloadPerPacket - 1) / payloadPerPacket,
			     rem ? rem : payloadPerPacket};
}

constexpr int kFrameWidth = 640;
constexpr int kFrameHeight = 480;
constexpr size_t kFramePixels = size_t(kFrameWidth) * kFrameHeight;
constexpr size_t kDepth11FrameBytes = kFramePixels * 11 / 8; /* 422400 */
constexpr size_t kDepth10FrameBytes = kFramePixels * 10 / 8; /* 384000 */
constexpr size_t kBayerFrameBytes = kFramePixels;            /* 307200 */
constexpr FrameGeometry kDepth11Geometry = makeGeometry(kDepth11FrameBytes, kDepthPayloadBytes); /* 242 pkts */
constexpr FrameGeometry kDepth10Geometry = makeGeometry(kDepth10FrameBytes, kDepthPayloadBytes); /* 220 pkts */
constexpr FrameGeometry kBayerGeometry = makeGeometry(kBayerFrameBytes, kVideoPayloadBytes);     /* 162 pkts */
static_assert(kDepth11Geometry.packetsPerFrame == 242 && kDepth11Geometry.lastPayloadBytes == 1132);
static_assert(kDepth10Geometry.packetsPerFrame == 220 && kDepth10Geometry.lastPayloadBytes == 1188);
static_assert(kBayerGeometry.packetsPerFrame == 162 && kBayerGeometry.lastPayloadBytes == 12);

constexpr uint16_t kDepthRawNoValue = 2047; /* FREENECT_DEPTH_RAW_NO_VALUE */

/* ----------------------------------------------------------- calibration reply layouts */

/** \brief freenect_reg_info: 29 int32 in wire order (ALGORITHM_PARAMS 0x40). */
struct RegInfo {
	int32_t dxCenter, ax, bx, cx, dx, dxStart, ay, by, cy, dy, dyStart, dxBetaStart, dyBetaStart,
		rolloutBlank, rolloutSize, dxBetaInc, dyBetaInc, dxdxStart, dxdyStart, dydxStart, dydyStart,
		dxdxdxStart, dydxdxStart, dxdxdyStart, dydxdyStart, backComp1, dydydxStart, backComp2,
		dydydyStart;
};
static_assert(sizeof(RegInfo) == 29 * 4);

struct PadInfo {
	uint16_t startLines = 0, endLines = 0, croppingLines = 0;
};

struct ZeroPlaneInfo {
	float dcmosEmitterDistCm = 7.5f;   /* baseline IR camera to projector */
	float dcmosRcmosDistCm = 2.4f;     /* IR to RGB camera; libfreenect forces 2.4 */
	float referenceDistanceMm = 120.f; /* zero-plane distance */
	float referencePixelSizeMm = 0.1042f;
};

/** \brief Everything the camera tells the host for depth-to-mm and registration. */
struct Calibration {
	RegInfo regInfo{};
	PadInfo padInfo{};
	ZeroPlaneInfo zeroPlane{};
	uint16_t constShift = 200;
};

/** \brief Calibration of a typical 1414 (the example device in docs/protocol.md), for recordings without device.json. */
Calibration defaultCalibration();

/* Each parser takes the reply payload (status word first) and checks the exact size. \return 0 or -EPROTO */
[[nodiscard]] int parseRegInfo(std::span<const uint8_t> payload, RegInfo *out);
[[nodiscard]] int parsePadInfo(std::span<const uint8_t> payload, PadInfo *out);
/** \brief Accepts 322 or 334 bytes; like libfreenect it replaces dcmos_rcmos_dist with 2.4. */
[[nodiscard]] int parseZeroPlane(std::span<const uint8_t> payload, ZeroPlaneInfo *out);
[[nodiscard]] int parseConstShift(std::span<const uint8_t> payload, uint16_t *out);

/* Encoders for the device side: write a reply payload (status 0 first). \return bytes written or -EINVAL */
[[nodiscard]] int encodeRegInfo(const RegInfo &info, std::span<uint8_t> out);
[[nodiscard]] int encodePadInfo(const PadInfo &info, std::span<uint8_t> out);
[[nodiscard]] int encodeZeroPlane(const ZeroPlaneInfo &info, size_t totalBytes, std::span<uint8_t> out);
[[nodiscard]] int encodeConstShift(uint16_t constShift, std::span<uint8_t> out);

/* ------------------------------------------------------------------------------- motor */

constexpr uint8_t kMotorRequestTypeOut = 0x40;
constexpr uint8_t kMotorRequestTypeIn = 0xc0;
constexpr uint8_t kMotorSetLed = 0x06;     /* wValue = LED code, wLength 0 */
constexpr uint8_t kMotorReadiness = 0x10;  /* wiki only: returns 0x22; unused */
constexpr uint8_t kMotorSetTilt = 0x31;    /* wValue = (int16)(degrees * 2) */
constexpr uint8_t kMotorReadState = 0x32;  /* 10-byte reply */
constexpr size_t kMotorStateBytes = 10;
constexpr int kMotorTiltLimitDeg = 31;
constexpr int kAccelCountsPerG = 819;      /* Kionix KXSD9 */

enum class Led : uint16_t { Off = 0, Green = 1, Red = 2, Yellow = 3, BlinkGreen = 4, BlinkRedYellow = 6 };
enum class TiltStatus : uint8_t { Stopped = 0x00, Limit = 0x01, Moving = 0x04 };

struct MotorState {
	int16_t accelX = 0, accelY = 0, accelZ = 0; /* raw counts, 819 per g */
	int8_t tiltHalfDegrees = 0;                 /* -128 while moving */
	uint8_t tiltStatus = 0;
};

/** \brief wValue of SET_TILT: clamp to [-31, 31] degrees, times 2, truncated (libfreenect). */
uint16_t tiltWValue(double degrees);
/** \brief Parse the 10-byte state reply (BE accelerometer). \return nullopt unless exactly 10 bytes */
std::optional<MotorState> parseMotorState(std::span<const uint8_t> reply);
/** \brief Encode a state reply (device side) into out[0..10). */
void encodeMotorState(const MotorState &state, std::span<uint8_t, kMotorStateBytes> out);

/* 1473 / K4W: motor and LED over bulk on the audio device (docs/protocol.md §5.2) */
constexpr uint32_t kAudioCmdMagic = 0x06022009;
constexpr uint32_t kAudioReplyMagic = 0x0a6fe000;
constexpr uint8_t kAudioBulkOut = 0x01;
constexpr uint8_t kAudioBulkIn = 0x81;
constexpr uint32_t kAudioCmdLed = 0x10;
constexpr uint32_t kAudioCmdTilt = 0x803b;
constexpr uint32_t kAudioCmdState = 0x8032;
constexpr size_t kAudioCmdBytes = 20;   /* 16 without arg2 (the state command) */
constexpr size_t kAudioReplyBytes = 12;
constexpr size_t kAudioStateBytes = 104; /* also the state command's arg1 */

/*
 * The wire codec of that path only: nothing opens the audio device yet (it answers only after the
 * audios.bin firmware upload; docs/driver.md, "Known hardware issues").
 */
/** \brief The LED command's code (libfreenect's mapping: Yellow is solid green, BlinkRedYellow is 1 = off). */
uint32_t audioLedCode(Led led);
/** \brief magic, tag, arg1, cmd[, arg2], LE. \return bytes written (16 or 20), -EINVAL when `out` is short */
[[nodiscard]] int encodeAudioCommand(uint32_t tag, uint32_t arg1, uint32_t cmd, std::optional<uint32_t> arg2,
				     std::span<uint8_t> out);
/** \brief The tilt command's arg2: whole degrees clamped to +-31, not doubled as on the 1414. */
uint32_t audioTiltArg(double degrees);
/** \brief The 12-byte status reply. \return 0, -EIO (non-zero status), -EPROTO (size, magic or tag) */
[[nodiscard]] int parseAudioReply(std::span<const uint8_t> reply, uint32_t tag);
/** \brief The 104-byte state IN: LE int32 x, y, z, tilt at bytes 16..31; no status (tiltStatus 0). */
std::optional<MotorState> parseAudioState(std::span<const uint8_t> reply);

/* ------------------------------------------------------------------------- LE helpers */

inline uint16_t readLe16(const uint8_t *p)
{
	return uint16_t(p[0] | (p[1] << 8));
}
inline uint32_t readLe32(const uint8_t *p)
{
	return uint32_t(p[0]) | (uint32_t(p[1]) << 8) | (uint32_t(p[2]) << 16) | (uint32_t(p[3]) << 24);
}
inline void writeLe16(uint8_t *p, uint16_t v)
{
	p[0] = uint8_t(v);
	p[1] = uint8_t(v >> 8);
}
inline void writeLe32(uint8_t *p, uint32_t v)
{
	for (int i = 0; i < 4; i++)
		p[i] = uint8_t(v >> (8 * i));
}

} /* namespace facekiosk::driver */
