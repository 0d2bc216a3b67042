#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/blendshapes.h"

namespace facekiosk::pipeline {

/**
 * The synthetic scenario (docs/synth.md): who stands where, when, with which expression. Camera frame:
 * x towards the image's right, y up, z away from the camera, metres; angles in degrees; time in seconds.
 */

/** \brief The six pose channels, in the order of HeadPose's fields and of truth.csv. */
enum PoseChannel { kPoseX = 0, kPoseY, kPoseZ, kPoseYaw, kPosePitch, kPoseRoll, kPoseChannels };
inline constexpr std::array<const char *, kPoseChannels> kPoseChannelNames = {"x", "y", "z", "yaw", "pitch", "roll"};
/** \brief A pose channel nobody sets: centred, 0.9 m away, facing the camera. */
inline constexpr std::array<double, kPoseChannels> kDefaultPose = {0.0, 0.0, 0.9, 0.0, 0.0, 0.0};

/** \brief Position of the head origin (metres) and orientation (degrees), see headToCamera(). */
struct HeadPose {
	double xM = 0, yM = 0, zM = 0.9;
	double yawDeg = 0, pitchDeg = 0, rollDeg = 0;
};

/**
 * \brief The head's rotation as a matrix (row-major) taking head-frame vectors (x = the subject's left,
 * y up, z out of the face; pipeline/assets/ict_facekit.h) into the scenario's camera frame:
 * R = M0 * Ry(yaw) * Rx(-pitch) * Rz(-roll) with the right-handed rotation matrices and M0 = diag(1, 1, -1)
 * (the face looks at the camera at zero pose). So yaw > 0 turns the nose towards the image's right (the
 * subject's left), pitch > 0 lifts the nose (looks up), roll > 0 tips the top of the head towards the
 * image's right. A head-frame point p lands at (xM, yM, zM) + R p.
 */
std::array<double, 9> headRotation(const HeadPose &pose);

/** \brief The same transform into the renderer's GL camera frame (z towards the viewer), column-major 4x4. */
std::array<float, 16> headToGlCamera(const HeadPose &pose);

/** \brief One keyframe: the channels it sets (unset ones are nullopt). */
struct Keyframe {
	double tS = 0;
	std::array<std::optional<double>, kPoseChannels> pose;
	std::array<std::optional<double>, kBlendshapeCount> weights;
};

struct ScenarioPerson {
	int id = 0;
	double identity = 0;     /* 0 = the generic face; other values vary its proportions deterministically */
	double enterS = 0;       /* present for enterS <= t < leaveS */
	double leaveS = 0;       /* default: the scenario's duration */
	std::vector<Keyframe> keyframes; /* sorted by tS */
};

/** \brief A sphere (e.g. a hand) in front of the camera for t0S <= t < t1S. */
struct Occluder {
	double t0S = 0, t1S = 0;
	double xM = 0, yM = 0, zM = 0.7, rM = 0.04;
};

/** \brief The Kinect depth model's imperfections (docs/synth.md, "Depth model"). */
struct DepthNoise {
	double sigmaRaw = 0.5;         /* Gaussian noise on the raw disparity, before quantisation */
	bool shadows = true;           /* projector shadows beside near objects */
	double baselineM = 0.075;      /* projector to camera distance that sizes the shadows */
	double edgeDropout = 0.5;      /* probability that a pixel at a depth edge returns no value */
	double edgeJumpM = 0.03;       /* neighbour depth difference that makes a pixel an edge */
	double speckleDropout = 0.002; /* probability that any pixel returns no value */
};

enum class HeadSource { Auto, Ict, Procedural };

struct Scenario {
	uint64_t seed = 0;
	double durationS = 0;
	double fps = 30;
	std::vector<ScenarioPerson> people;
	std::vector<Occluder> occluders;
	double lightIntensity = 1.0;
	HeadSource head = HeadSource::Auto;
	DepthNoise noise;

	/** \brief Frames to render: round(durationS * fps). */
	int frameCount() const;
};

/** \brief A person's interpolated state at one time. */
struct PersonState {
	HeadPose pose;
	BlendshapeWeights weights{};
};

/**
 * \brief Parse a scenario. On error returns nullopt and sets `error` to a message naming the key,
 * e.g. "people[0].keyframes[2].weights.jawOpn: unknown blendshape".
 */
std::optional<Scenario> parseScenario(const std::string &jsonText, std::string &error);

/** \brief Read and parse a scenario file (errors prefixed with the path). */
std::optional<Scenario> loadScenario(const std::string &path, std::string &error);

/** \brief Whether the person is in view at `tS`. */
bool isPresent(const ScenarioPerson &person, double tS);

/**
 * \brief A person's pose and weights at `tS`: each channel interpolates linearly between the keyframes
 * that set it and holds after the last; a pose channel holds its first value before it (kDefaultPose if
 * never set), a weight is 0 until first set.
 */
PersonState evaluate(const ScenarioPerson &person, double tS);

} /* namespace facekiosk::pipeline */
