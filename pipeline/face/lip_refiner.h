#pragma once

#include <cstdint>

#include "pipeline/face/landmark_detector.h"

namespace facekiosk::pipeline {

/** \brief A borrowed RGB888 image. */
struct RgbView {
	const uint8_t *data = nullptr;
	int width = 0;
	int height = 0;
	int stride = 0; /* bytes per row */
};

/*
 * Where the lip colour ends: dlib's 68-point shape model regularises the mouth corners towards its mean
 * shape, and on a face turned by 25 deg the far corner (48 or 54) does not follow a smile at all
 * (docs/ACCURACY.md, "Mouth corners and the far side"). The image still shows the corner: lips are redder
 * than the skin around them in the pseudo-hue R / (R + G) (real lips and the synthetic renders' lip paint
 * alike). The refiner walks from inside the lips outwards along the mouth's axis and puts each outer
 * corner where the lip band across the axis thins out, at the band's centre across.
 */
struct LipRefinerOptions {
	bool enabled = true;
	float alongFraction = 0.25f;   /* search from this share of the mouth width inside dlib's corner to as far outside */
	float acrossFraction = 0.2f;   /* the band across the axis: +- this share of the mouth width */
	float endFraction = 0.35f;     /* the corner: where the band's lip thickness falls below this share of its inner thickness */
	float minContrast = 0.04f;     /* lip minus skin pseudo-hue below this: no cue, dlib's corners stay */
	float maxShiftFraction = 0.3f; /* a refined corner farther than this share of the mouth width from dlib's: dlib's stays */
	int minMouthWidthPx = 10;      /* smaller mouths keep dlib's corners */
	/* Where the refined corner is used: dlib's near corner follows a smile well, and frontally its corners
	 * beat the colour's (jawOpen moves the lip band's end; docs/ACCURACY.md). So only the far corner of a
	 * turned head takes the refined point, with a weight rising from 0 at |yaw| = startDeg to 1 at fullDeg
	 * (yaw > 0 turns the subject's left side, corner 54, away). bothCorners: both, at any yaw (ablation). */
	bool bothCorners = false;
	float startDeg = 10.0f;
	float fullDeg = 25.0f;
	/* FacePipeline: the refined corner's average displacement from dlib's (an EMA at this rate per frame
	 * after a running mean over the first 1 / rate frames) is taken off, so that only its motion is added to
	 * dlib's corner: the colour's corner sits a few pixels from dlib's, and as the head turns through the
	 * yaw ramp that offset would read as a smile (0: off, the refined point itself). */
	float offsetRate = 0.005f;
};

/** \brief What refineMouthCorners() did, for diagnosis and tests. */
struct LipRefineResult {
	bool refined48 = false;
	bool refined54 = false;
	float contrast = 0.0f; /* lip minus skin pseudo-hue */
	float farWeight = 0.0f; /* the far corner's weight at this yaw */
	float weight48 = 0.0f;  /* how much of each refined corner was used (0: dlib's point) */
	float weight54 = 0.0f;
	Eigen::Vector2f corner48{0.0f, 0.0f}, corner54{0.0f, 0.0f}; /* the refined points, where refined */
};

/** \brief The far corner's weight at head yaw `yawDeg`: 0 up to |yaw| = startDeg, 1 from fullDeg. */
float lipFarWeight(const LipRefinerOptions &options, float yawDeg) noexcept;

/**
 * \brief Move the outer mouth corners 48 and 54 of a 68-point fit towards where the image's lip colour
 * ends: the far corner at head yaw `yawDeg` (degrees, > 0: the subject's left side turned away) by the
 * options' yaw weight, or both fully with bothCorners. A corner whose cue is unclear (low lip-skin
 * contrast, the lip band not ending inside the search, a shift beyond maxShiftFraction) keeps dlib's
 * point. Allocates nothing. \context any (no state)
 */
LipRefineResult refineMouthCorners(const RgbView &image, const LipRefinerOptions &options, float yawDeg,
				   LandmarkPoints *points) noexcept;

} /* namespace facekiosk::pipeline */
