#pragma once

#include <array>
#include <string_view>

#include "pipeline/face/face_types.h"

namespace facekiosk::pipeline {

/**
 * \brief The geometric measurements (paper 3.2.1, ALGORITHM.md section 4), each taken in the frontal plane
 * (x, y) of the head frame and divided by the inner eye corner distance |p39 - p42|. L is the subject's left.
 * Exact landmark indices are in docs/pipeline.md.
 */
enum class Measurement : int {
	MouthOpen,   /* |p62 - p66|, inner lips */
	MouthWidth,  /* |p48 - p54| */
	LipOffsetX,  /* x(57) - x(51): lower lip sideways against the upper lip (jaw left/right) */
	BrowEyeL,    /* |brow centroid 22-26 - B|, B: the brows' reference (MeasurementDefinitions; legacy: the y difference) */
	BrowEyeR,    /* |brow centroid 17-21 - B| */
	BrowInnerL,  /* y(22) - y(B) */
	BrowInnerR,  /* y(21) - y(B) */
	BrowOuterL,  /* y(26) - y(B) */
	BrowOuterR,  /* y(17) - y(B) */
	EyelidL,     /* y(mean of 43, 44) - y(28): upper lid above the nose bridge (legacy: mean(|p43 - p47|, |p44 - p46|)) */
	EyelidR,     /* y(mean of 37, 38) - y(28) (legacy: mean(|p37 - p41|, |p38 - p40|)) */
	NostrilL,    /* y(42) - y(35) */
	NostrilR,    /* y(39) - y(31) */
	CornerL,     /* y(0.66 p62 + 0.34 p66) - y(54): mouth corner below the lip line (neutral under jawOpen);
		      * cornerFromHead: the corner below a fixed height in the head frame, less cornerJawFactor * opening */
	CornerR,     /* same with 48 */
	HalfWidthL,  /* x(54) - x(33) (halfWidthFromHead: x(54) from the head frame's mid-plane) */
	HalfWidthR,  /* x(33) - x(48) */
	MouthShiftX, /* x(midpoint of 48, 54) - x(33) */
	UpperLipL,   /* y(33) - y(52) */
	UpperLipR,   /* y(33) - y(50) */
	Count
};

inline constexpr int kMeasurementCount = int(Measurement::Count);
static_assert(kMeasurementCount <= 32, "a measurement mask is a uint32_t");

/** \brief Every measurement, as a mask bit per measurement. */
inline constexpr uint32_t kAllMeasurements = (1u << kMeasurementCount) - 1u;
using Measurements = std::array<float, kMeasurementCount>;

/** \brief The subject's left side's measurements (each is followed by its right one in the enum), and the right's. */
inline constexpr uint32_t kLeftMeasurements = 1u << int(Measurement::BrowEyeL) | 1u << int(Measurement::BrowInnerL) |
					      1u << int(Measurement::BrowOuterL) | 1u << int(Measurement::EyelidL) |
					      1u << int(Measurement::NostrilL) | 1u << int(Measurement::CornerL) |
					      1u << int(Measurement::HalfWidthL) | 1u << int(Measurement::UpperLipL);
inline constexpr uint32_t kRightMeasurements = kLeftMeasurements << 1;

inline constexpr std::array<std::string_view, kMeasurementCount> kMeasurementNames = {
	"mouthOpen", "mouthWidth", "lipOffsetX", "browEyeL", "browEyeR", "browInnerL", "browInnerR",
	"browOuterL", "browOuterR", "eyelidL", "eyelidR", "nostrilL", "nostrilR", "cornerL", "cornerR",
	"halfWidthL", "halfWidthR", "mouthShiftX", "upperLipL", "upperLipR",
};

/**
 * \brief Which definition the eyelid and browDown measurements use (ablation; docs/ACCURACY.md). The
 * defaults resist dlib's habits: it moves both eyes' lower lids and inner corners when one eye closes, so
 * the upper lid alone against the nose bridge measures a blink; and browDown moves the brow inwards as
 * well as down, which the distance to the bridge sees and the height alone does not.
 */
struct MeasurementDefinitions {
	bool upperLidFromBridge = true; /* false: the paper's lid opening |upper - lower| */
	bool browDistance = true;       /* false: the brow centroid's height above p27 */
	/*
	 * The brows' reference height (session 5). p27 is what dlib drags down when the eyes close (2.6 mm with
	 * both), so the brows are measured against browNoseTipWeight * y(p30) in the head frame instead, offset
	 * to p27's height on the generic face so that the priors hold. The head frame alone lifts the upper face
	 * when the jaw opens (the pose follows the jaw by ~1.2 mm) and dlib's nose tip rises more (1.7 mm): half
	 * of the nose tip cancels most of both (docs/ACCURACY.md, "Brows"). false: p27, before session 5.
	 */
	bool browRigidReference = true;
	float browNoseTipWeight = 0.5f;
	/* The mouth corners' heights against the head frame (anchored on the rigid landmarks by the pose), not
	 * against dlib's inner lip line: dlib moves 62 and 66 with either corner's smile, so the far corner, once
	 * refined from the image (lip_refiner.h), read the near smile as its own frown. The jaw's drop of the
	 * corners is taken out as cornerJawFactor times the inner lip opening |p62 - p66|. */
	bool cornerFromHead = true;
	float cornerJawFactor = 0.4f;
	/* The same for a corner refined from the image (by its refinement weight): the lip band's far end, on a
	 * turned face, drops less with the jaw than dlib's corner (0.4 read jawOpen as the far smile at -25 deg;
	 * 0.1 against 0.3: far smiles at +25 / -25 deg 0.88 -> 0.93 / 0.97 -> 0.99, docs/ACCURACY.md). */
	float refinedCornerJawFactor = 0.1f;
	/* The half widths against the head frame's mid-plane, not p33: on a face turned by 25 deg dlib's nose
	 * base wanders by ~2 mm between neutral frames (mouthStretch_L 1.00 on a neutral face). */
	bool halfWidthFromHead = true;
	/* Both head-frame references only on a turned face, blended in by MouthState::yawWeight: facing the
	 * camera the landmark references lose no pose error and score better (docs/ACCURACY.md, session 5). */
	bool mouthHeadAtYawOnly = true;
	/*
	 * The nose as a reference only facing the camera (session 6): on a turned face dlib's nose (27-33) jumps
	 * by 2-3 mm against the eyes and brows between neutral frames (yaw_left frame 208: p28 2.5 mm down, the
	 * upper lids still), which read as eyeWide on both eyes, the brows moving and mouthUpperUp. These move
	 * each reference (the lids' p28, the brows' nose reference, the upper lip's p33) to its generic-face
	 * height in the head frame, blended in by this weight times MouthState::yawWeight, like the mouth's
	 * (0: the nose at every yaw, before session 6). The lids take half: the whole head frame cost the far
	 * blink at -25 deg 0.05 in r (the pose's own error); the brows none: the head frame moved their false
	 * activations between the brows and cost browInnerUp / browDown cells at yaw (docs/ACCURACY.md).
	 */
	float lidHeadWeight = 0.5f;
	float browHeadWeight = 0.0f;
	float upperLipHeadWeight = 1.0f;
	/* The same for the far brow of a turned face alone (session 8). Once the robust ICP held the head frame
	 * still under an open jaw, the head frame in place of the nose gained the far brows (yaw_right
	 * browDown_R 0.78 -> 0.94, head_pose 0.81 -> 0.91) and lost no cell; for the near brow it lost
	 * browDown_L at -25 deg (docs/ACCURACY.md, "Session 8"). 0: the nose, as the near brow. */
	float browFarHeadWeight = 1.0f;
	/* The near brow of a turned face takes its reference's sideways place from the inner eye corners: the
	 * person's own x27 moved by the corners' mean shift from their own places, blended in by this weight
	 * times MouthState::yawWeight (0: dlib's p27, before session 14). On a turned face dlib drags p27 with
	 * the near brow and the jaw (yaw_left: +2.1 mm under browDown_R, -1.4 mm under jawOpen) and the inner
	 * corners hardly (+0.35, +0.55), so p27 took away the brow's own inward move and made the jaw a frown
	 * (docs/ACCURACY.md, "Session 14"). The corners still carry the turned face's lift offset, which a
	 * fixed place would read as a frown. */
	float browNearEyeCornerWeight = 1.0f;
	/* The half widths' head-frame midline also while the head turns, blended in from this rate of turn to
	 * the full one (MouthState::turnWeight; the larger of it and yawWeight counts). During head_pose.json's
	 * turns at 25 deg/s dlib's p33 sat off the mouth's middle even at 0 deg of yaw (halfWidthL 0.77-0.80,
	 * halfWidthR 0.69-0.72, against 0.70 / 0.67 facing the camera still) and the neutral face read
	 * mouthStretch_L 0.34 (docs/ACCURACY.md, "Session 15 result"). Full <= start: off, before session 15. */
	float halfWidthTurnStartDegS = 10.0f;
	float halfWidthTurnFullDegS = 20.0f;
};

/** \brief Per frame: how the mouth corners were found and how far the head is turned. */
struct MouthState {
	std::array<float, 2> refinedWeight{}; /* how far corners 54 (L) and 48 (R) were moved to their image refinement */
	float yawWeight = 0.0f;                /* 0 facing the camera .. 1 turned by 25 deg or more (lipFarWeight()) */
	int farSide = 0;                       /* +1: the subject's left is farther from the camera, -1: the right; 0: facing, or no depth pose */
	float turnWeight = 0.0f;               /* 0 still .. 1 turning at MeasurementDefinitions::halfWidthTurnFullDegS or faster */
};

/**
 * \brief Compute the measurements from landmarks in the head frame, divided by `normaliserM` when it is > 0
 * (the person's typical inner eye corner distance), else by this frame's |p39 - p42|. `mouth`: the corner
 * refinement and yaw (the default: dlib's corners, facing the camera). `personHeadM`: the person's own
 * head-frame landmarks facing the camera (FacePipelineOptions::personHeadReference), which a turned face's
 * references move towards in place of the generic face's; nullptr: the generic face. \return false if
 * degenerate
 */
bool computeMeasurements(const Landmarks &landmarks, Measurements *out, float normaliserM = 0.0f,
			 const MeasurementDefinitions &definitions = {}, MouthState mouth = {},
			 const std::array<Eigen::Vector3f, kLandmarkCount> *personHeadM = nullptr) noexcept;

/** \brief This frame's inner eye corner distance |p39 - p42| in the frontal plane, metres. */
float innerEyeDistanceM(const Landmarks &landmarks) noexcept;

} /* namespace facekiosk::pipeline */
