#pragma once

/*
 * Raw depth to millimetres and depth-to-colour registration from the camera's own calibration
 * replies (docs/protocol.md §4.6, §4.7; libfreenect src/registration.c). Tables are built once in
 * create(); the per-frame functions allocate nothing.
 */

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "driver/kinect_protocol.h"

namespace facekiosk::driver {

constexpr uint16_t kDepthMmNoValue = 0;
constexpr uint16_t kDepthMmMax = 10000; /* DEPTH_MAX_METRIC_VALUE */

class Registration
{
public:
	/** \brief Build the three tables from `calibration`. \return nullptr if the values are unusable (logged) */
	static std::unique_ptr<Registration> create(const Calibration &calibration);

	/** \brief Millimetres for a raw 11-bit value; 0 = no value (2047, or past the formula's range). */
	uint16_t rawToMm(uint16_t raw) const { return rawToMm_[raw & 0x7ff]; }

	/** \brief Unregistered raw -> mm, clamped to 10000 (FREENECT_DEPTH_MM). \return 0 or -EINVAL (sizes) */
	[[nodiscard]] int depthToMm(std::span<const uint16_t> raw, std::span<uint16_t> mm) const;
	/**
	 * \brief Depth in mm aligned to the colour image (FREENECT_DEPTH_REGISTERED): 0 where no depth
	 * lands, the nearest value where several do. Both spans 640*480. \return 0 or -EINVAL
	 */
	[[nodiscard]] int registerDepth(std::span<const uint16_t> raw, std::span<uint16_t> mmOut) const;

	/* Tables, for tests and tools */
	std::span<const uint16_t> rawToMmTable() const { return rawToMm_; }
	std::span<const int32_t> depthToRgbShift() const { return depthToRgbShift_; }
	/** \brief Per depth pixel: {x * 256 (1280 = off image), y} in colour coordinates before the depth shift. */
	std::span<const int32_t> registrationTable() const { return table_; }
	const Calibration &calibration() const { return calibration_; }

	/** \brief freenect_camera_to_world(): depth pixel (x, y) at `mm` to metric x/y in mm. */
	void cameraToWorld(double x, double y, double mm, double *wx, double *wy) const;

private:
	Registration() = default;
	void buildRawToMm();
	void buildDepthToRgb();
	void buildRegistrationTable();

	Calibration calibration_;
	std::vector<uint16_t> rawToMm_;        /* 2048 */
	std::vector<int32_t> depthToRgbShift_; /* 10000 */
	std::vector<int32_t> table_;           /* 640*480*2 */
};

} /* namespace facekiosk::driver */
