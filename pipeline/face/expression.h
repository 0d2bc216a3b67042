#pragma once

#include <array>
#include <span>
#include <string_view>
#include <vector>

#include "pipeline/blendshapes.h"
#include "pipeline/face/crosstalk.h"
#include "pipeline/face/measurements.h"
#include "pipeline/face/sample_set.h"

namespace facekiosk::pipeline {

/** \brief How a measurement's range is estimated (paper 3.2.2). */
enum class RangeKind {
	UniUp,   /* unidirectional, rest at the low end (mouth opening) */
	UniDown, /* unidirectional, rest at the high end (eye closing) */
	Bi,      /* bidirectional around a rest value */
};

/** \brief A population prior: the neutral value and how far a full expression moves it either way. */
struct PriorRange {
	float rest = 0.0f;
	float lowSpan = 0.1f;
	float highSpan = 0.1f;
};

struct MeasurementConfig {
	RangeKind kind = RangeKind::Bi;
	PriorRange prior;
};

/** \brief One row of the measurement-to-blendshape table: shape = gain * max(0, side * normalised). */
struct ShapeDrive {
	std::string_view shape;
	Measurement measurement;
	int side; /* +1: the measurement above rest drives the shape; -1: below rest */
	float gain = 1.0f;
};

/**
 * \brief The range estimator (ablation): the paper's (eq. 8/9 ranges: trimmed ends for unidirectional
 * measurements, three merged clusters for bidirectional ones), a running min/max, OpenSeeFace-style median
 * with decaying extremes, or MedianTrimmed: the rest is the sample set's weighted median and each side's
 * end is the paper's unidirectional trimmed scan (section 6.1) from that side.
 */
enum class RangeEstimator { Paper, RunningMinMax, MedianDecay, MedianTrimmed };

struct ExpressionOptions {
	SampleSetOptions samples;
	RangeOptions range;
	RangeEstimator estimator = RangeEstimator::MedianTrimmed; /* docs/ACCURACY.md, the ablation table */
	float ownWeightStart = 30.0f;  /* sample weight before which only the prior counts (~1 s at 30 fps) */
	float ownWeightFull = 150.0f;  /* sample weight from which only the person's own ranges count (~5 s) */
	float minSpanFraction = 0.6f;  /* a learned span never shrinks below this share of the prior span */
	/* The same for the far side of a unidirectional measurement's rest (the eyelid's high side: eyeWide). A
	 * person rarely goes there, so its learned end is the jitter around rest, and 0.6 of the prior read a
	 * lid 2.5 % of the inner eye distance above rest as eyeWide 0.2 (three_people, session 6). */
	float restSideMinSpanFraction = 1.0f;
	float deadZone = 0.06f;        /* normalised values below this read as 0 (landmark noise at rest) */
	/* While a new person's own ranges are blended in, the dead zone is this much wider, narrowing with the
	 * blend (0: deadZone throughout, before session 10): on the prior's ranges a neutral face's largest
	 * weight averaged 0.10-0.47 over its first 5 s (docs/ACCURACY.md, "Session 10 result"). */
	float earlyDeadZone = 0.2f;
	float smoothing = 0.5f;        /* EMA weight of the new frame's weights (when oneEuroMinCutoffHz is 0) */
	/* The weights' temporal filter: a One Euro filter (Casiez et al., CHI 2012) per weight, whose cutoff
	 * rises with the weight's speed: a still face is smoothed hard (landmark jitter read as expressions),
	 * a blink is followed with little lag (the fixed EMA left a saturated blink at 0.125 three frames after
	 * it ended, three_people.json; docs/ACCURACY.md, "Session 11 result").
	 * Cutoff = oneEuroMinCutoffHz + oneEuroBeta * |dw/dt| (weight units per second), dw/dt low-passed at
	 * oneEuroDerivativeCutoffHz before its magnitude is taken. oneEuroMinCutoffHz 0: the fixed EMA
	 * `smoothing` (before session 11). */
	float oneEuroMinCutoffHz = 2.0f;
	float oneEuroBeta = 1.5f;
	float oneEuroDerivativeCutoffHz = 1.0f;
	/* The frame rate the filter's cutoffs are set for: the Kinect's. Like every other time constant here
	 * (occlusionHoldFrames, ...) the filter counts frames, so a 24 fps video runs it 20 % slower. */
	float frameRateHz = 30.0f;
	/* The person's own rest per pose (session 11, off: not yet robust): each measurement's running median
	 * is kept in 3 x 3 bins of yaw (split at +-yawRestSplitDeg) and pitch (+-yawRestPitchSplitDeg; 0: yaw
	 * only), and once the facing bin and the current one each hold yawRestMinFrames frames, the current
	 * bin's difference from facing is subtracted, in proportion to |yaw| up to yawRestFullDeg or |pitch| up
	 * to yawRestPitchFullDeg. The population's pose bias (pose_bias.h) leaves what differs between faces: on
	 * the calibration faces the far mouth corner read a smile on every neutral frame at +25 deg, and with
	 * this the four faces meet 20 of 36 key cells, not 15. But a bin that a person holds while expressing
	 * takes in part of the expression: head_pose's brows fell to 0.76-0.89 at 30 frames (docs/ACCURACY.md,
	 * "Session 11 result"). With a depth pose only: RGB-only yaw and pitch are PnP's. */
	bool yawRest = false;
	int yawRestMinFrames = 60;
	float yawRestSplitDeg = 12.5f;
	float yawRestFullDeg = 25.0f;
	float yawRestPitchSplitDeg = 7.5f; /* the bins are over pitch too (0: yaw only) */
	float yawRestPitchFullDeg = 15.0f;
	float yawRestStep = 0.001f; /* the running median's step per frame, normalised units */
	float measurementSmoothing = 1.0f; /* EMA weight of the new measurement before normalisation (1: none) */
	/* Normalise the median of each measurement's last 3 frames: one frame of latency, but a single-frame
	 * landmark outlier (both lids 0.31 -> 0.19 -> 0.31 on distance.json frame 382: eyeBlink_R 0.50) no
	 * longer reaches the weights, while an expression held 2 frames or more still does. */
	bool spikeMedian = false;
	/* A step from the last value used of more than this many noise sigmas waits one frame: the frame after
	 * it is used whatever it reads, so only a jump that returns at once is lost, and slow movement keeps
	 * its timing (0: off). */
	float spikeJumpSigmas = 0.0f;
	float noiseDeadZoneSigmas = 3.0f;  /* dead zone around rest in the measurement's own noise sigmas (0: off) */
	float noiseRate = 0.05f;           /* EMA rate of the noise estimate (frame-to-frame steps) */
	/* The noise estimate never below this share of the prior range: a face held perfectly still (a
	 * synthetic render, dlib locked on one fit) drives it to 0, and the dead zone with it, so a rest
	 * estimate off by a little read as an expression (browDown_R 0.16 on enter_leave's neutral frames). */
	float noiseFloor = 0.02f;
	float noiseStepClamp = 6.0f;       /* a step enters the noise estimate clamped at this many sigmas */
	float noiseInitial = 0.02f;        /* first noise guess, as a share of the prior range */
	/* A measurement beyond its range's end reads 1 however wide the noise dead zone has grown (false: the
	 * behaviour before session 4, when a dead zone wider than the span read that whole side as 0). */
	bool beyondRangeReadsFull = true;
	int rangeUpdateInterval = 2;   /* frames between range re-estimations (the bidirectional merge is O(n^2)) */
	float decayPerUpdate = 0.001f; /* MedianDecay: extremes decay toward the median (OpenSeeFace) */
	std::array<MeasurementConfig, kMeasurementCount> measurements = defaultMeasurementConfigs();
	/* The far side under yaw (docs/ACCURACY.md, "Far side under yaw"): its visibility v falls linearly from
	 * 1 at |yaw| = farSideStartDeg to 0 at farSideFullDeg; yaw > 0 turns the subject's left side away. */
	float farSideStartDeg = 10.0f;
	float farSideFullDeg = 25.0f;
	bool farSideBlend = false;       /* a far bilateral shape becomes v * own + (1 - v) * near (off: it loses) */
	bool farSideDampLateral = true;  /* mouthLeft/Right scaled by v: a turned face's mouth centre is biased */
	float farSideSampleMinVisibility = 0.0f; /* below this v the far side adds no range samples (0: off) */
	/* A held (occluded) measurement keeps its last value for occlusionHoldFrames, bridging a hand that
	 * passes in front of the face, then relaxes towards rest with this time constant: a visitor who keeps a
	 * hand over their face is most likely not holding an expression behind it, and an avatar frozen in a
	 * raised brow for seconds looks broken (hand_occlusion.json read browInnerUp_R 0.74 for 1.5 s).
	 * occlusionRelaxFrames 0: hold for as long as the occlusion lasts (the way before session 6). */
	int occlusionHoldFrames = 15;     /* 0.5 s at 30 fps */
	float occlusionRelaxFrames = 6.0f; /* time constant, 0.2 s at 30 fps */
	/* Subtract the key shapes' predicted movement from the other measurements (crosstalk.h; session 9: a
	 * blink read noseSneer 1.0, a smile mouthUpperUp 1.0). The turned rows blend in over the far-side
	 * ramp (farSideStartDeg .. farSideFullDeg), the pitched rows over crosstalkPitchStartDeg ..
	 * crosstalkPitchFullDeg of |pitch| (crosstalkPitch false: not at all, before session 15). false: the
	 * weights before session 9. */
	bool crosstalk = true;
	bool crosstalkPitch = true;
	float crosstalkPitchStartDeg = 5.0f;
	float crosstalkPitchFullDeg = 15.0f;
	float crosstalkMinSpanFraction = 1.0f; /* minSpanFraction for the measurements it corrects */
	float frownSpanShare = 0.0f;           /* the corners' frown side's share of that (0: minSpanFraction) */
	bool crosstalkAfterLearning = true;    /* correct in proportion to how far the person's own ranges count */

	/** \brief The population prior for these measurement definitions (ICT-FaceKit's generic face). */
	static std::array<MeasurementConfig, kMeasurementCount> defaultMeasurementConfigs(
		const MeasurementDefinitions &definitions);
	/* The default definitions' (no default argument: its temporary trips g++ 12's -Wdangling-pointer) */
	static std::array<MeasurementConfig, kMeasurementCount> defaultMeasurementConfigs();
};

/** \brief The measurement-to-blendshape table (docs/pipeline.md). */
std::span<const ShapeDrive> shapeDrives();

/**
 * \brief One person's expression state: a sample set per measurement, its range, and the blendshape
 * weights. configure() allocates; update() does not. \context pipeline thread
 */
class ExpressionEstimator
{
public:
	void configure(const ExpressionOptions &options);
	/** \brief Forget everything learned (a new person). */
	void reset();
	/**
	 * \brief Add one frame's measurements with sample weight w (eq. 4, 5) and recompute the weights. The
	 * measurements whose bit is set in `heldMask` (bit i = Measurement i; e.g. occluded by a hand) add no
	 * sample and keep their last normalised value for occlusionHoldFrames, then relax towards rest. `yawDeg` is the head's yaw (> 0: the subject's left side
	 * turned away), for the far-side options; `yawFromDepth`: that yaw and `pitchDeg` come from the depth pose
	 * (the per-pose rests learn and correct only then).
	 */
	void update(const Measurements &measured, float sampleWeight, uint32_t heldMask = 0, float yawDeg = 0.0f,
		    bool yawFromDepth = true, float pitchDeg = 0.0f) noexcept;
	/** \brief The far side's visibility in [0, 1] at this yaw (1: frontal). */
	float farSideVisibility(float yawDeg) const noexcept;
	const BlendshapeWeights &weights() const { return weights_; }
	/** \brief The signed normalised value of each measurement in [-1, 1] from the last update. */
	const std::array<float, kMeasurementCount> &normalised() const { return normalised_; }
	struct Range {
		float rest, low, high; /* absolute values: low <= rest <= high */
	};
	const std::array<Range, kMeasurementCount> &ranges() const { return ranges_; }
	const SampleSet &sampleSet(Measurement m) const { return sets_[size_t(m)]; }

private:
	/* The options' blend of the cross-talk model's turned and pitched rows. */
	CrosstalkRamp crosstalkRamp() const noexcept;
	void estimateRanges() noexcept;
	/* raw_ into weights_: the fixed EMA or the One Euro filter (ExpressionOptions). */
	void filterWeights() noexcept;
	/* Learn this frame into the per-pose rests and subtract the current pose's difference from facing
	 * (ExpressionOptions::yawRest). */
	void correctYawRest(Measurements &m, float yawDeg, float pitchDeg, bool learn, uint32_t heldBits) noexcept;
	/* Measurement i's raw value (or its hold) into normalised_[i]: noise, dead zone, eq. 8/9. */
	void normalise(int i, float raw, bool held) noexcept;
	/* A deviation d from measurement i's rest as a weight magnitude (eq. 8/9, the noise and fixed dead zones). */
	float magnitude(int i, float d, float dzUnits) const noexcept;

	ExpressionOptions options_;
	std::array<SampleSet, kMeasurementCount> sets_;
	std::array<Range, kMeasurementCount> ranges_{};
	std::array<float, kMeasurementCount> normalised_{};
	std::array<float, kMeasurementCount> noise_{}, last_{}, smoothed_{};
	std::array<int, kMeasurementCount> heldFrames_{}; /* consecutive frames each measurement has been held */
	float relaxPerFrame_ = 1.0f; /* a held value's factor per frame after the hold (occlusionRelaxFrames) */
	std::array<float, kMeasurementCount> deviation_{}, deadZoneUnits_{}; /* the last normalise()'s, per measurement */
	std::array<float, kMeasurementCount> beforeLast_{}; /* the raw value before last_, for spikeMedian */
	std::array<float, kMeasurementCount> used_{}; /* the last value normalised, for spikeJumpSigmas */
	uint32_t deferred_ = 0;                       /* bit i: measurement i's last jump waited a frame */
	/* RunningMinMax / MedianDecay state */
	std::array<float, kMeasurementCount> runMin_{}, runMax_{}, runMedian_{};
	std::vector<Sample> scratch_;
	BlendshapeWeights weights_{};
	BlendshapeWeights raw_{};
	/* The person's own rest per pose bin (yaw and pitch each below -split, between, above +split), a running median per measurement. */
	std::array<std::array<float, 9>, kMeasurementCount> yawRest_{}; /* bin = 3 * yaw bin + pitch bin; 4: facing */
	std::array<std::array<int, 9>, kMeasurementCount> yawRestFrames_{};
	BlendshapeWeights speed_{}; /* the One Euro filter's low-passed dw/dt per weight, weight units per second */
	std::array<int, 64> driveIndex_{};
	/* Bilateral shapes as (left, right) blendshape indices; lateral mouth shapes */
	std::array<std::array<int, 2>, 32> pairIndex_{};
	int pairCount_ = 0;
	std::array<int, 2> lateralIndex_{};
	uint32_t crosstalkTargets_ = 0; /* the measurements the cross-talk model corrects */
	int frames_ = 0;
	double ownWeight_ = 0.0;
	float ownBlend_ = 0.0f; /* 0: the prior's ranges, 1: the person's own (ownWeightStart .. ownWeightFull) */
};

} /* namespace facekiosk::pipeline */
