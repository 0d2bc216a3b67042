#pragma once

/*
 * The emulated Kinect v1 (model 1414), device side, independent of any transport: descriptors, EP0
 * control requests of the camera (045e:02ae) and the motor (045e:02b0), and the isochronous packets of
 * the depth (0x82) and video (0x81) endpoints, one packet per 125 us microframe, with fault injection.
 *
 * A transport (umockdev usbdevfs handler, USB/IP server, or a test calling it directly) owns the URBs
 * and the clock of delivery; it asks the model for control replies and, for every iso packet slot, for
 * the packet of the next microframe. docs/emulator.md describes the behaviour.
 */

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "driver/kinect_protocol.h"

namespace facekiosk::driver::emu {

using Clock = std::chrono::steady_clock;

constexpr int kMicroframeUs = 125;
constexpr int kMicroframesPerSecond = 8000;

/* ------------------------------------------------------------------------------- frames */

/**
 * \brief Where the emulated sensor's pictures come from.
 * \context the thread driving the DeviceModel
 */
class FrameSource
{
public:
	virtual ~FrameSource() = default;
	/**
	 * \brief Fill the next depth frame (640x480 11-bit raw values, 2047 = no data).
	 * \return the frame's 60 MHz device timestamp, or nullopt when the source is exhausted
	 */
	virtual std::optional<uint32_t> nextDepth(std::span<uint16_t> depth11) = 0;
	/** \brief Fill the next colour frame (640x480 RGB888). \return its timestamp, or nullopt at the end */
	virtual std::optional<uint32_t> nextRgb(std::span<uint8_t> rgb) = 0;
	/** \brief The calibration replies the camera gives (registration, zero plane, const shift). */
	virtual Calibration calibration() const = 0;
};

/** \brief The built-in scene: a head-like ellipsoid and a shoulder blob at ~0.9 m moving slowly. */
std::unique_ptr<FrameSource> makeSyntheticSource();
/**
 * \brief Frames of a fakenect recording, depth and colour in INDEX.txt order, with their recorded
 * timestamps; `loop` restarts at the end. Calibration from device.json, else defaultCalibration().
 * \return nullptr when the directory is not a readable recording (logged)
 */
std::unique_ptr<FrameSource> makeRecordingSource(const std::filesystem::path &dir, bool loop);

/** \brief Pack 640x480 11-bit values MSB-first (the inverse of libfreenect's unpack). out: 422400 bytes */
void packDepth11(std::span<const uint16_t> depth11, std::span<uint8_t> out);
/** \brief Pack the low 10 bits MSB-first. out: 384000 bytes */
void packDepth10(std::span<const uint16_t> depth11, std::span<uint8_t> out);
/** \brief GRBG mosaic of RGB888: G at (even,even) and (odd,odd), R at (even y, odd x), B at (odd y, even x). */
void mosaicGrbg(std::span<const uint8_t> rgb, std::span<uint8_t> bayer);
/** \brief Raw 11-bit shift for a distance, inverting libfreenect's raw-to-mm with `calibration`. */
uint16_t rawFromMm(double mm, const Calibration &calibration);

/* ------------------------------------------------------------------------------- faults */

/**
 * \brief Fault injection, parsed from "loss=P,corrupt=P,gap=P,stall=N:MS,unplug=N,replug=MS".
 * Probabilities apply per data-carrying iso packet; frame counts are completed depth frames.
 */
struct FaultSpec {
	double lossProbability = 0;    /* packet replaced by an empty microframe (its seq is consumed) */
	double corruptProbability = 0; /* one of the magic, flag or seq header bytes garbled */
	double gapProbability = 0;     /* 1..3 sequence numbers skipped before the packet */
	int stallAfterFrames = -1;     /* no packets on either stream for stallMs after this depth frame */
	int stallMs = 0;
	int unplugAfterFrames = -1; /* both devices vanish after this depth frame */
	int replugMs = -1;          /* ... and come back this long after the unplug (-1: never) */
};

/** \brief Parse SPEC (empty = no faults). \return nullopt on a malformed SPEC (logged) */
std::optional<FaultSpec> parseFaultSpec(std::string_view spec);

/* ------------------------------------------------------------------------------- device */

/** \brief Which of the Kinect's USB devices a request goes to. */
enum class Function { Camera, Motor };

struct SetupPacket {
	uint8_t bmRequestType;
	uint8_t bRequest;
	uint16_t wValue;
	uint16_t wIndex;
	uint16_t wLength;
};

/** \brief Everything a transport needs to enumerate one of the devices. */
struct DeviceIdentity {
	uint16_t idVendor, idProduct, bcdDevice;
	std::span<const uint8_t> deviceDescriptor; /* 18 bytes */
	std::span<const uint8_t> configDescriptor; /* full configuration, wTotalLength bytes */
	const char *manufacturer, *product, *serial; /* serial nullptr: none (the motor) */
};

/** \brief Counters a test can check. */
struct DeviceStats {
	uint64_t controlRequests = 0;
	uint64_t stalls = 0;
	uint64_t camCommands = 0;
	uint64_t isoPackets[kNumStreams] = {};   /* packet slots filled, empty ones included */
	uint64_t dataPackets[kNumStreams] = {};  /* packets carrying frame data, as generated */
	uint64_t framesSent[kNumStreams] = {};   /* frames whose last packet was generated */
	uint64_t lostPackets[kNumStreams] = {};  /* fault: loss */
	uint64_t corruptPackets[kNumStreams] = {}; /* fault: corrupt */
	uint64_t seqGaps[kNumStreams] = {};        /* fault: gap events */
	uint64_t stallEvents = 0;                  /* fault: stall events */
	uint64_t alignSkips[kNumStreams] = {};     /* source frames skipped to join the other stream (setAlignStreamStarts) */
	uint64_t unplugs = 0;
	uint64_t replugs = 0;
};

struct DeviceOptions {
	FaultSpec faults;
	uint64_t seed = 1;
	/* IN polls answered with 0 bytes ("busy") before a camera reply is given, as real firmware does. */
	int busyPollsPerReply = 1;
	/*
	 * A started stream's first frame waits until no camera command or reply happened for this long
	 * (and no reply is pending), as the real sensor needs a moment. libfreenect marks a stream running only after its last start register
	 * write: frames an unpaced emulator finished before then would be dropped by it.
	 */
	int streamStartDelayMs = 50;
	/* The clock for stalls, stream start and replug; tests substitute a fake one. */
	std::function<Clock::time_point()> now = [] { return Clock::now(); };
};

/**
 * \brief The emulated Kinect: camera + motor state machines and the iso packet generator.
 * \context one thread at a time (the transport's); not thread-safe
 */
class DeviceModel
{
public:
	static std::unique_ptr<DeviceModel> create(std::unique_ptr<FrameSource> source, DeviceOptions options);
	~DeviceModel();

	static const DeviceIdentity &identity(Function function);
	/** \brief USB string descriptor `index` (0 = language list) in wire form into `out`. \return bytes or -EPIPE */
	static int stringDescriptor(Function function, uint8_t index, std::span<uint8_t> out);

	/**
	 * \brief Run one control transfer. For OUT `data` holds wLength bytes from the host; for IN the
	 * reply goes into `data` (at most wLength bytes).
	 * \return the data-stage length, -EPIPE for a STALL, -ENODEV while unplugged
	 */
	int control(Function function, const SetupPacket &setup, std::span<uint8_t> data);

	/**
	 * \brief The next microframe's packet on `endpoint` (0x81 video, 0x82 depth) into `out` (the slot).
	 * \return the packet length (0 = empty microframe), -ENODEV while unplugged, -EINVAL bad endpoint
	 */
	int isoPacket(uint8_t endpoint, std::span<uint8_t> out);

	/**
	 * \brief Transports that can tell when the host's event loop returned to its caller (umockdev: a
	 * reap answered EAGAIN) enable this gate and report it with hostIdle(): a stream's first frame then
	 * also waits for the host to have gone idle after the last camera reply, so a client that marks a
	 * stream running right after its last start command (libfreenect) sees the first frame whatever
	 * the scheduling delays.
	 */
	void setHostIdleGate(bool enabled);
	void hostIdle();

	/**
	 * \brief Paced transports (real-time microframes on both endpoints) enable this: a stream whose
	 * first frame starts while the other stream runs joins the other's frame schedule, skipping the
	 * source frames of the time before it started, as the real sensor's streams share one clock. So
	 * frame k of both streams carries (about) the same timestamp however far apart the streams were
	 * started; without it, colour started 0.1 s after depth pairs its frame k with depth frame k+3.
	 */
	void setAlignStreamStarts(bool enabled);

	/** \brief False between an injected unplug and the replug. */
	bool connected() const;
	/** \brief When an unplugged device is due back, if a replug is scheduled. */
	std::optional<Clock::time_point> replugDue() const;
	/** \brief Bring the device back: power-on state (registers, streams, tags), same frame source. */
	void replug();
	/** \brief Unplug now (what the unplug=N fault does after frame N). */
	void unplug();

	bool streaming(StreamType stream) const;
	uint16_t cameraRegister(uint16_t reg) const;
	MotorState motorState() const;
	Led led() const;
	const DeviceStats &stats() const;
	const Calibration &calibration() const;

private:
	DeviceModel() = default;
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

} /* namespace facekiosk::driver::emu */
