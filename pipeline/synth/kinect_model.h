#pragma once

#include <cstdint>
#include <random>
#include <span>
#include <vector>

#include "pipeline/render/renderer.h"
#include "pipeline/synth/scenario.h"

namespace facekiosk::pipeline {

/**
 * The Kinect v1 as the synthetic renderer models it (docs/synth.md). Colour and depth are both rendered
 * from the colour camera, so the depth is already registered to the colour image (no reg_info needed).
 */

/** \brief The colour camera's intrinsics used for synthetic renders (Kinect v1 RGB, 640x480, typical values). */
inline constexpr CameraIntrinsics kKinectColorIntrinsics{640, 480, 525.0f, 525.0f, 319.5f, 239.5f, 0.1f, 10.0f};

inline constexpr int kKinectWidth = 640;
inline constexpr int kKinectHeight = 480;
inline constexpr uint16_t kKinectRawNoValue = 2047; /* FREENECT_DEPTH_RAW_NO_VALUE */
inline constexpr double kKinectMinRangeM = 0.4;      /* nearer returns no value */
inline constexpr double kKinectMaxRangeM = 4.0;      /* farther returns no value */

/**
 * \brief libfreenect's raw-disparity-to-mm model (KINECT_PROTOCOL.md §4.6, freenect_raw_to_mm()),
 * with a device's zero-plane calibration; the defaults are the typical values the doc quotes.
 */
struct KinectDepthCalibration {
	double referenceDistanceMm = 120.0;   /* ZPD */
	double referencePixelSizeMm = 0.1042; /* ZPPS */
	double emitterDistanceCm = 7.5;       /* DCL */
	double constShift = 200.0;
};

/** \brief raw -> mm as libfreenect computes it, before its uint16 conversion (0 for 2047). */
double kinectRawToMm(double raw, const KinectDepthCalibration &cal = {});
/** \brief The exact inverse of kinectRawToMm(): the real-valued raw disparity that gives `mm`. */
double kinectMmToRaw(double mm, const KinectDepthCalibration &cal = {});

/**
 * \brief Turns a metric z-buffer into 11-bit Kinect raw frames: range limits, projector shadows, edge
 * and speckle dropout, Gaussian disparity noise, rounding. Deterministic for a given seed and frame.
 */
class KinectDepthModel
{
public:
	KinectDepthModel(const DepthNoise &noise, const CameraIntrinsics &camera, const KinectDepthCalibration &cal = {});

	/**
	 * \brief `depthM` (z along the optical axis, 0 = nothing drawn) -> `raw11`, both width*height, top row
	 * first. \context allocation-free after construction
	 */
	void convert(std::span<const float> depthM, std::span<uint16_t> raw11, uint64_t seed, uint64_t frame);

private:
	DepthNoise noise_;
	CameraIntrinsics camera_;
	KinectDepthCalibration cal_;
	std::vector<float> work_; /* per pixel: the metric depth kept, or 0 for no value */
};

/** \brief RGB888 -> 8-bit Bayer GRBG mosaic (row 0: G R G R, row 1: B G B G; KINECT_PROTOCOL.md §4.4). */
void bayerMosaicGrbg(std::span<const uint8_t> rgb, std::span<uint8_t> bayer, int width, int height);
/** \brief GRBG mosaic -> RGB888 with OpenCV's bilinear demosaic. */
void bayerDemosaicGrbg(std::span<const uint8_t> bayer, std::span<uint8_t> rgb, int width, int height);

} /* namespace facekiosk::pipeline */
