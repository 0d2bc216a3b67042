#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "pipeline/face/face_types.h"

namespace facekiosk::pipeline {

struct IcpOptions {
	int maxIterations = 10;          /* warm-started frames converge in 3 to 6 */
	int firstFrameIterations = 40;   /* against the generic head model */
	float rejectDistanceM = 0.015f;  /* pairs farther apart are outliers (hair, hands, holes) */
	float firstFrameRejectM = 0.04f;
	float convergeRotationRad = 0.0003f;
	float convergeTranslationM = 0.0001f;
	int maxDataPoints = 500;         /* subsample the head cloud to this many points per frame */
	int maxReferencePoints = 4000;
	float gridCellM = 0.004f;        /* nearest-neighbour lookup grid (see NearestReference) */
	float gridMarginM = 0.02f;
	bool useGrid = true;             /* false: query the FLANN tree directly (allocates per query) */
	bool pointToPlane = true;        /* false: the paper's point-to-point SVD step (converges slower) */
	int normalNeighbours = 10;       /* reference normals from this many neighbours */
	/* Point-to-plane: each pair weighted by its residual, Tukey's biweight with this scale (robustTukey) or
	 * Huber's (0: all pairs equal, before session 8). An open jaw moves the chin and the mouth's surface
	 * against the person's first frame; with equal weights the fit tilted the whole head by up to 2.3 deg of
	 * pitch, which moved every frontalised landmark (docs/ACCURACY.md, "Session 8"). */
	float robustScaleM = 0.006f;
	bool robustTukey = true;
};

/**
 * \brief The reference cloud of a rigid ICP and its nearest-neighbour search. The FLANN kd-tree
 * (KDTreeSingleIndex) answers every query; with useGrid (the default) it is queried once per cell of a
 * 3-D grid around the reference when the reference is built, so that the per-frame search is a table
 * look-up that allocates nothing (FLANN's findNeighbors allocates a small vector per query).
 */
class NearestReference
{
public:
	NearestReference();
	~NearestReference();
	/** \brief Replace the reference (head frame, metres). Allocates: call when a person appears. \return 0 or -errno */
	[[nodiscard]] int build(std::span<const Eigen::Vector3f> points, const IcpOptions &options);
	/** \brief Index of the nearest reference point to q, or -1 when none lies within the grid band. */
	int nearest(const Eigen::Vector3f &q) const noexcept;
	const Eigen::Vector3f &point(int i) const { return points_[size_t(i)]; }
	const Eigen::Vector3f &normal(int i) const { return normals_[size_t(i)]; }
	size_t size() const { return points_.size(); }
	bool empty() const { return points_.empty(); }

private:
	struct Flann;
	std::unique_ptr<Flann> flann_;
	std::vector<Eigen::Vector3f> points_;
	std::vector<Eigen::Vector3f> normals_;
	std::vector<int32_t> grid_;
	Eigen::Vector3f origin_{0, 0, 0};
	int nx_ = 0, ny_ = 0, nz_ = 0;
	float cellM_ = 0.004f;
	bool useGrid_ = true;
};

struct IcpResult {
	int iterations = 0;
	int inliers = 0;
	float rmsM = 0.0f;
	bool converged = false;
};

/**
 * \brief Rigid ICP: the paper's point-to-point step (Algorithm 1, SVD with reflection guard) or, by default,
 * a linearised point-to-plane step (faster along the face's near-symmetric directions). Finds the pose
 * with camera = pose * reference. `data` are camera-frame points; `pose` is the warm start and the result.
 */
IcpResult alignIcp(std::span<const Eigen::Vector3f> data, const NearestReference &reference, int maxIterations,
		   float rejectDistanceM, const IcpOptions &options, FacePose *pose) noexcept;

/**
 * \brief A generic head (frontal half, head frame, metres), generated: an ellipsoid with a nose, brow ridge
 * and eye sockets. Its origin and axes follow the ICT-FaceKit head (z negated): the nose tip is at about
 * (0, 0.004, -0.13). Used to initialise the pose of a new person.
 */
std::vector<Eigen::Vector3f> makeGenericHeadModel(float spacingM = 0.004f, float pitchCorrectionRad = -0.239f);

} /* namespace facekiosk::pipeline */
