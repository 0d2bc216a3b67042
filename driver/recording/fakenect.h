#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "driver/kinect_protocol.h"

namespace facekiosk::driver {

/**
 * libfreenect's fakenect recording format (docs/protocol.md, "fakenect"): a directory with INDEX.txt
 * listing one file per sample in arrival order:
 *   d-<wallclock %f>-<timestamp %u>.pgm   "P5 640 480 65535\n" + 640*480 little-endian uint16 (11-bit raw)
 *   r-<wallclock %f>-<timestamp %u>.ppm   "P6 640 480 255\n" + 640*480*3 RGB888
 *   a-<wallclock %f>-<timestamp %u>.dump  12 bytes: int16 ax, ay, az; int8 tilt (0.5 deg); pad; int32 status
 * plus an optional device.json with the registration data.
 */
enum class SampleType : char { Depth = 'd', Rgb = 'r', Accel = 'a' };

struct AccelSample {
	int16_t ax = 0, ay = 0, az = 0; /* raw accelerometer counts (819 per g) */
	int8_t tiltHalfDegrees = 0;
	int32_t tiltStatus = 0;
};

struct RecordingEntry {
	SampleType type;
	double wallclockS;     /* host wall clock when recorded, seconds */
	uint32_t timestamp60MHz; /* device timestamp of the frame */
	std::string fileName;  /* relative to the recording directory */
};

/**
 * \brief device.json text exactly as fakenect-record writes it (parson pretty print, %1.17g numbers;
 * dx_center, rollout_* and back_comp* are not stored).
 */
std::string formatDeviceJson(const Calibration &calibration);
/** \brief Parse device.json; fields missing in the file keep defaultCalibration()'s values. \return nullopt if malformed */
std::optional<Calibration> parseDeviceJson(const std::string &json);

/** \brief Writes a fakenect recording. \context any single thread */
class FakenectWriter
{
public:
	/** \brief Create the directory (refuses when INDEX.txt exists, as fakenect-record does). \return nullptr on error, logged */
	static std::unique_ptr<FakenectWriter> create(const std::filesystem::path &dir);
	~FakenectWriter();

	/** \brief Append an 11-bit depth frame, 640*480 values. \return 0 or -errno */
	[[nodiscard]] int writeDepth(std::span<const uint16_t> depth11, uint32_t timestamp60MHz, double wallclockS);
	/** \brief Append an RGB888 frame, 640*480*3 bytes. \return 0 or -errno */
	[[nodiscard]] int writeRgb(std::span<const uint8_t> rgb, uint32_t timestamp60MHz, double wallclockS);
	[[nodiscard]] int writeAccel(const AccelSample &accel, uint32_t timestamp60MHz, double wallclockS);
	/** \brief Write device.json (registration data as JSON text, libfreenect's layout). \return 0 or -errno */
	[[nodiscard]] int writeDeviceJson(const std::string &json);

private:
	FakenectWriter() = default;
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

/** \brief Reads a fakenect recording. \context any single thread */
class FakenectReader
{
public:
	/** \brief Parse INDEX.txt (current and 2010 name forms). \return nullptr on error, logged */
	static std::unique_ptr<FakenectReader> open(const std::filesystem::path &dir);
	~FakenectReader();

	const std::vector<RecordingEntry> &entries() const;
	/** \brief Read a depth sample into `depth11` (640*480). \return 0 or -errno (-EPROTO malformed) */
	[[nodiscard]] int readDepth(const RecordingEntry &entry, std::span<uint16_t> depth11) const;
	/** \brief Read an RGB sample into `rgb` (640*480*3). \return 0 or -errno */
	[[nodiscard]] int readRgb(const RecordingEntry &entry, std::span<uint8_t> rgb) const;
	[[nodiscard]] int readAccel(const RecordingEntry &entry, AccelSample *accel) const;
	/** \brief The contents of device.json, if present. */
	std::optional<std::string> deviceJson() const;

private:
	FakenectReader() = default;
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

} /* namespace facekiosk::driver */
