#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "pipeline/face/face_types.h"

namespace facekiosk::pipeline {

/** \brief One person's head, found in the depth image. */
struct HeadRegion {
	PixelRect box;                 /* full-resolution pixels */
	Eigen::Vector3f centroidM{0, 0, 0}; /* camera frame */
	float depthMm = 0.0f;          /* mean depth of the head cells */
	int cells = 0;                 /* grid cells in the head */
	int label = 0;                 /* component label in labels() */
};

/**
 * \brief Head segmentation (paper 3.1.1, ALGORITHM.md section 1): K-means on the depth histogram separates
 * the background cluster, connected components with a depth-continuity rule split the foreground into
 * people, and the top headHeightM of each component is its head.
 */
struct SegmenterOptions {
	int gridStep = 4;              /* work on every gridStep-th pixel: 160x120 cells for 640x480 */
	int clusters = 3;              /* K of the K-means on depth (paper: silent) */
	int kmeansIterations = 8;
	float minDepthMm = 350.0f;     /* below: the Kinect v1 reports nothing useful */
	float maxDepthMm = 4000.0f;
	float maxForegroundDepthMm = 1900.0f; /* a visitor stands 0.5 to 1.5 m away */
	float neighbourJumpMm = 50.0f; /* 4-neighbours closer than this in depth are one surface */
	float headHeightM = 0.24f;     /* crown to chin, plus margin */
	float minHeadWidthM = 0.10f;
	float maxHeadWidthM = 0.40f;
	float minHeadHeightM = 0.12f;  /* rejects a hand or a ball in front of a face */
	int minCells = 40;
};

class HeadSegmenter
{
public:
	explicit HeadSegmenter(const SegmenterOptions &options = {}) : options_(options) {}

	[[nodiscard]] int configure(int width, int height);
	/** \brief Find heads. \return the number written to `out` (largest heads first) */
	int segment(const uint16_t *depthMm, const ColorIntrinsics &intrinsics, std::span<HeadRegion> out) noexcept;

	/** \brief Whether pixel (u, v) belongs to region `r` of the last segment() call. */
	bool contains(const HeadRegion &r, int u, int v) const
	{
		const int gx = u / options_.gridStep, gy = v / options_.gridStep;
		if (gx < 0 || gy < 0 || gx >= gridW_ || gy >= gridH_)
			return false;
		return labels_[gy * gridW_ + gx] == r.label && gy <= headBottomRow_[r.label];
	}
	/** \brief The depth split found by K-means in the last call (mm; pixels nearer are foreground). */
	float foregroundLimitMm() const { return foregroundLimitMm_; }
	const SegmenterOptions &options() const { return options_; }

private:
	SegmenterOptions options_;
	int width_ = 0, height_ = 0, gridW_ = 0, gridH_ = 0;
	float foregroundLimitMm_ = 0.0f;
	std::vector<uint16_t> cellDepth_;
	std::vector<int32_t> labels_;
	std::vector<int32_t> queue_;
	std::vector<float> histogram_;
	/* per label */
	std::vector<int32_t> count_, topRow_, headBottomRow_;
	std::vector<double> topDepthSum_;
	std::vector<int32_t> topDepthCount_;
	std::vector<HeadRegion> candidates_;
};

} /* namespace facekiosk::pipeline */
