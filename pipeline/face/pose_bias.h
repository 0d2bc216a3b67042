#pragma once

#include <cstdint>

#include "pipeline/face/measurements.h"

namespace facekiosk::pipeline {

/**
 * \brief The neutral face's measurement bias as a function of the head pose and of the face's size in the
 * image (session 6, docs/pipeline.md "Pose- and size-dependent bias").
 *
 * dlib's fit and the frontalisation leave each measurement of a neutral face a little different at every
 * yaw, pitch and distance; the range estimator learns the rest where the person stands, so a turn or a step
 * back read as an expression. A population model, fitted offline on neutral renders of held-out identities
 * (tests/pipeline/face/fit_pose_bias.py), is subtracted before the expression estimator sees the
 * measurements. It is 0 facing the camera at the reference size, and the pose and size are clamped to the
 * range it was fitted on.
 */
struct PoseBiasOptions {
	bool pose = true;  /* the yaw and pitch terms (false: the measurements before session 6) */
	/* The face size terms: off by default, they over-corrected distance.json's far eyelids (neutral frames
	 * over 0.1: 54 -> 77 of 135, docs/ACCURACY.md "Pose- and size-dependent bias (session 6)"). */
	bool size = false;
	/* The mouth's rows fitted on the lift with the person's own mouth depth
	 * (FacePipelineOptions::personMouthDepth), for a frame lifted that way. */
	bool ownMouthDepth = false;
};

/** \brief The range the table was fitted on (pose and size are clamped to it) and the reference size. */
struct PoseBiasRange {
	float yawDeg;      /* |yaw| <= this */
	float pitchDeg;    /* |pitch| <= this */
	float iedPxMin;    /* the inner eye distance in pixels */
	float iedPxMax;
	float iedPxRef;    /* the size at which the size terms are 0 */
};

PoseBiasRange poseBiasRange() noexcept;

/** \brief Which measurements the table corrects (the others' fit did not explain their bias). */
uint32_t poseBiasMask(const PoseBiasOptions &options = {}) noexcept;

/**
 * \brief The modelled neutral bias of measurement \p k (normalised units, as computeMeasurements() gives
 * them) at this pose and inner eye distance in pixels; 0 for a measurement the table leaves alone.
 */
float poseBias(Measurement k, float yawDeg, float pitchDeg, float iedPx, const PoseBiasOptions &options = {}) noexcept;

/** \brief Subtract the modelled bias from every measurement. Allocates nothing. */
void correctPoseBias(Measurements *m, float yawDeg, float pitchDeg, float iedPx,
		     const PoseBiasOptions &options = {}) noexcept;

} /* namespace facekiosk::pipeline */
