#pragma once

#include <array>
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pipeline/blendshapes.h"

namespace facekiosk::pipeline {

/** \brief Pinhole intrinsics of the colour camera (depth is registered to it). Kinect v1 colour defaults. */
struct ColorIntrinsics {
	float fx = 525.0f;
	float fy = 525.0f;
	float cx = 319.5f;
	float cy = 239.5f;
};

/**
 * \brief One input frame, borrowed for one process() call. The depth image, when present, is registered
 * to the colour image: same size, depthMm[v * width + u] is the depth of colour pixel (u, v), 0 = invalid.
 */
struct FaceFrame {
	const uint8_t *rgb = nullptr;       /* width * height * 3, RGB888 */
	const uint16_t *depthMm = nullptr;  /* width * height, or nullptr when there is no depth stream */
	int width = 640;
	int height = 480;
	int64_t timestampUs = 0;
};

/** \brief An axis-aligned pixel rectangle, [x0, x1) x [y0, y1). */
struct PixelRect {
	int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
	int width() const { return x1 - x0; }
	int height() const { return y1 - y0; }
	bool empty() const { return x1 <= x0 || y1 <= y0; }
};

/**
 * \brief A rigid head pose: p_camera = rotation * p_head + translationM. Camera frame: x towards the image's
 * right, y up, z away from the camera. The head frame has x towards the subject's left (the image's right
 * when facing the camera), y up, and the face looking towards -z (at the camera) when the pose is identity.
 * The head frame is ICT-FaceKit's (pipeline/assets) with z negated, so its origin is the ICT head origin.
 * Euler angles follow the synthetic scenarios (pipeline/synth/scenario.h): yaw > 0 turns the nose towards
 * the image's right, pitch > 0 lifts the nose, roll > 0 tips the top of the head towards the image's right;
 * rotation = Ry(-yaw) * Rx(pitch) * Rz(-roll) with the usual right-handed matrices.
 */
struct FacePose {
	Eigen::Matrix3f rotation = Eigen::Matrix3f::Identity();
	Eigen::Vector3f translationM = Eigen::Vector3f::Zero();

	float yawRad() const;
	float pitchRad() const;
	float rollRad() const;
	static FacePose fromEuler(float yawRad, float pitchRad, float rollRad, const Eigen::Vector3f &tM);
};

inline constexpr int kLandmarkCount = 68;

/** \brief The 68 iBUG / Multi-PIE points, in pixels (2D) and, when lifted, in the head frame (metres). */
struct Landmarks {
	std::array<Eigen::Vector2f, kLandmarkCount> pixels;
	std::array<Eigen::Vector3f, kLandmarkCount> headM;
	bool valid = false;
};

/** \brief What the pipeline reports per tracked person and frame. */
struct PersonResult {
	int id = 0;
	bool selected = false;
	bool degraded = false;     /* no usable depth: PnP pose from the 2D landmarks */
	bool faceFound = false;    /* landmarks fitted this frame (else weights are held) */
	FacePose pose;
	BlendshapeWeights weights{};
	PixelRect headBox;
};

} /* namespace facekiosk::pipeline */
