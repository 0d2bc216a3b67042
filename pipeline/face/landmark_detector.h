#pragma once

#include <array>
#include <cmath>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "pipeline/face/face_types.h"

namespace facekiosk::pipeline {

/** \brief A borrowed 8-bit grey image. */
struct GrayView {
	const uint8_t *data = nullptr;
	int width = 0;
	int height = 0;
	int stride = 0; /* bytes per row */
};

using LandmarkPoints = std::array<Eigen::Vector2f, kLandmarkCount>;

/** \brief A face box turned by rollRad about its centre (pixels; rollRad > 0 turns it clockwise on screen). */
struct RotatedBox {
	Eigen::Vector2f centre{0.0f, 0.0f};
	Eigen::Vector2f size{0.0f, 0.0f}; /* width, height */
	float rollRad = 0.0f;
};

/**
 * \brief A face detector plus a 68-point (iBUG / Multi-PIE layout) landmark fitter. The pipeline needs only
 * these two calls, so another model can replace dlib's. \context pipeline thread (not thread-safe)
 */
class LandmarkDetector
{
public:
	virtual ~LandmarkDetector() = default;
	virtual std::string_view name() const = 0;
	/**
	 * \brief Find faces whose box lies mostly inside `roi`. `expectedFaceWidthPx` (0 = unknown) lets the
	 * detector rescale the region so that small faces are found. \return the number of boxes written
	 */
	virtual int detectFaces(const GrayView &image, const PixelRect &roi, float expectedFaceWidthPx,
				std::span<PixelRect> out) noexcept = 0;
	/** \brief Fit the 68 points inside a face box (the detector's box convention). \return false on failure */
	virtual bool fit(const GrayView &image, const PixelRect &face, LandmarkPoints *points) noexcept = 0;
	/**
	 * \brief fit() in a box turned in the image plane (a tilted head). The default supports roll 0 only.
	 * \return false on failure
	 */
	virtual bool fitRotated(const GrayView &image, const RotatedBox &box, LandmarkPoints *points) noexcept
	{
		if (std::fabs(box.rollRad) > 1e-3f)
			return false;
		const Eigen::Vector2f tl = box.centre - 0.5f * box.size;
		return fit(image, PixelRect{int(std::lround(tl.x())), int(std::lround(tl.y())),
					    int(std::lround(tl.x() + box.size.x())), int(std::lround(tl.y() + box.size.y()))},
			   points);
	}
	/**
	 * \brief Fit again, starting from the face box that `points` (e.g. the last frame's fit) imply: tracking
	 * without a detector, at any roll. The default uses the points' bounding box. \return false on failure
	 */
	virtual bool refit(const GrayView &image, LandmarkPoints *points) noexcept
	{
		Eigen::Vector2f lo = (*points)[0], hi = lo;
		for (const auto &p : *points) {
			lo = lo.cwiseMin(p);
			hi = hi.cwiseMax(p);
		}
		return fitRotated(image, RotatedBox{0.5f * (lo + hi), hi - lo, 0.0f}, points);
	}
};

/** \brief The path of dlib's 68-point model from libdlib-data. */
inline constexpr std::string_view kDefaultDlibModelPath = "/usr/share/dlib/shape_predictor_68_face_landmarks.dat";

/**
 * \brief dlib's HOG frontal face detector and dlib's 68-point model, whose trees our own allocation-free
 * evaluator runs (dlib::shape_predictor allocates per call). `modelPath` may name the .dat or a
 * .dat.bz2 (decompressed once into the user's cache directory). Licence caveat: the model was trained on
 * iBUG 300-W, whose terms exclude commercial use without clearance (docs/pipeline.md).
 * \return nullptr when the model cannot be loaded (logged)
 */
std::unique_ptr<LandmarkDetector> createDlibLandmarkDetector(const std::string &modelPath = std::string(kDefaultDlibModelPath));

} /* namespace facekiosk::pipeline */
