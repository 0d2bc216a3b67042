#pragma once

#include <array>
#include <cstdint>
#include <string_view>

#include "pipeline/face/measurements.h"

namespace facekiosk::pipeline {

/**
 * \brief The key shapes' cross-talk into the other measurements (session 9, docs/pipeline.md "Cross-talk").
 *
 * dlib fits one shape model to the whole face, and some expressions move several measurements: a blink
 * drags the inner eye corner down, so the nostril-to-corner measurement read noseSneer 1.0 on every blink;
 * a smile lifts the upper lip (mouthUpperUp 1.0), an open jaw narrows the mouth (mouthPucker 0.67). The
 * population model below says how far each key shape at weight 1 moves each other measurement (in inner
 * eye distances), fitted offline on calibration renders of held-out identities
 * (tests/pipeline/face/fit_crosstalk.py). The expression estimator weighs the key shapes first and
 * subtracts their predicted movement from the other measurements before those teach their ranges or read
 * as weights, so a real sneer during a blink still reads.
 */

/**
 * \brief The key shapes that explain the others, in this order (the model's columns, and
 * tests/pipeline/face/fit_crosstalk.py's KEY): each shape's row of the measurement-to-blendshape table
 * (expression.cpp's kDrives; test Expression.EachCrosstalkSourceIsItsShapesDrive keeps the two equal).
 */
inline constexpr int kCrosstalkSourceCount = 9;
struct CrosstalkSource {
	std::string_view shape;
	Measurement measurement;
	int side; /* as ShapeDrive::side */
};
inline constexpr std::array<CrosstalkSource, kCrosstalkSourceCount> kCrosstalkSources = {{
	{"jawOpen", Measurement::MouthOpen, +1},
	{"eyeBlink_L", Measurement::EyelidL, -1},
	{"eyeBlink_R", Measurement::EyelidR, -1},
	{"mouthSmile_L", Measurement::CornerL, -1},
	{"mouthSmile_R", Measurement::CornerR, -1},
	{"browInnerUp_L", Measurement::BrowInnerL, +1},
	{"browInnerUp_R", Measurement::BrowInnerR, +1},
	{"browDown_L", Measurement::BrowEyeL, -1},
	{"browDown_R", Measurement::BrowEyeR, -1},
}};

/**
 * \brief The measurements the sources drive: weighed first and not corrected, but for the brows' distance
 * (kCrosstalkSecondStageMask). The mouth corners' and the eyelids' rows are used for their other side
 * alone (kCrosstalkOtherSideMask): an open jaw at 25 deg read mouthFrown 1.0, the other corner's smile
 * 0.54, and an open jaw in distance.json eyeWide 0.50. A corner's
 * row has the jaw's and the other smile's columns only (a real frown comes with browDown, and d3.mp4's
 * fell 0.95 -> 0.8 with the brow's small column in), an eyelid's the jaw's only.
 */
inline constexpr uint32_t kCrosstalkSourceMask = [] {
	uint32_t mask = 0;
	for (const CrosstalkSource &s : kCrosstalkSources)
		mask |= 1u << int(s.measurement);
	return mask;
}();

/**
 * \brief The sources corrected themselves, by the other sources, before the targets no source drives: the
 * brows' distance to their reference, which the near brow of a face turned by 25 deg shortened under every
 * blink, smile and open jaw (browDown_R 0.2-0.7 on yaw_left.json).
 */
inline constexpr uint32_t kCrosstalkSecondStageMask = 1u << int(Measurement::BrowEyeL) | 1u << int(Measurement::BrowEyeR);

/** \brief The sources whose other side (side +1: mouthFrown, eyeWide) loses its predicted movement. */
inline constexpr uint32_t kCrosstalkOtherSideMask = 1u << int(Measurement::CornerL) | 1u << int(Measurement::CornerR) |
						    1u << int(Measurement::EyelidL) | 1u << int(Measurement::EyelidR);

using CrosstalkRows = std::array<std::array<float, kCrosstalkSourceCount>, kMeasurementCount>;

/**
 * \brief A measurement's movement per unit of each source, facing the camera, turned by 25 deg either way,
 * and pitched by 15 deg either way (session 15: an open jaw moves the mouth corners against the inner lips
 * by +0.03 looking up and -0.02 facing the camera, and read mouthFrown 0.8 looking up).
 */
struct CrosstalkModel {
	CrosstalkRows facing{};
	CrosstalkRows leftFar{};  /* yaw +25 deg: the subject's left side turned away */
	CrosstalkRows rightFar{}; /* yaw -25 deg */
	CrosstalkRows up{};       /* pitch +15 deg: looking up */
	CrosstalkRows down{};     /* pitch -15 deg */
};

/**
 * \brief Where the turned and the pitched rows blend in: each from 0 at its start to 1 at its full angle,
 * linearly in |yaw| or |pitch|; the two rows' differences from the facing row add.
 */
struct CrosstalkRamp {
	float yawStartDeg = 10.0f;
	float yawFullDeg = 25.0f;
	float pitchStartDeg = 5.0f;
	float pitchFullDeg = 15.0f;
	bool pitch = true; /* false: the pitched rows unused (before session 15) */
};

/** \brief The fitted population model. */
const CrosstalkModel &crosstalkModel() noexcept;

/** \brief Which measurements the model corrects (a non-zero row; not the sources). */
uint32_t crosstalkTargets(const CrosstalkModel &model) noexcept;

/**
 * \brief The sources' predicted movement of measurement `i`: `sourceWeights` in [0, 1] in kCrosstalkSources
 * order, at the head's yaw and pitch (degrees), the rows blended by `ramp`.
 */
float crosstalkPrediction(int i, const std::array<float, kCrosstalkSourceCount> &sourceWeights, float yawDeg,
			  float pitchDeg, const CrosstalkModel &model, const CrosstalkRamp &ramp) noexcept;

/** \brief Subtract crosstalkPrediction() from each measurement in `mask`. */
void correctCrosstalk(Measurements *m, uint32_t mask, const std::array<float, kCrosstalkSourceCount> &sourceWeights,
		      float yawDeg, float pitchDeg, const CrosstalkModel &model, const CrosstalkRamp &ramp) noexcept;

} /* namespace facekiosk::pipeline */
