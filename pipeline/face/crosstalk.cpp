#include "pipeline/face/crosstalk.h"

#include <algorithm>
#include <cmath>

namespace facekiosk::pipeline {

namespace {

/*
 * Fitted by tests/pipeline/face/fit_crosstalk.py on tests/scenarios/calibration/cal_crosstalk_{a,b,c,d}.json
 * and cal_crosstalk_pitch_{a,b,c,d}.json (identities 0.7, -1.2, 1.8 and -0.4 at 0.9, 1.15, 0.7 and 1.35 m,
 * turned and pitched; docs/ACCURACY.md "Session 9 result", "Session 15 result"). Rows: measurements in
 * enum order; columns: kCrosstalkSources. The rows of the measurements that no source drives are non-zero,
 * and the mouth corners' and eyelids' (for the frown and eyeWide) and the near brow's at yaw in a few
 * columns. Units: inner eye distances per unit weight.
 */
#include "pipeline/face/crosstalk_model.inc"

} /* namespace */

const CrosstalkModel &crosstalkModel() noexcept { return kModel; }

uint32_t crosstalkTargets(const CrosstalkModel &model) noexcept
{
	uint32_t mask = 0;
	for (int i = 0; i < kMeasurementCount; ++i)
		for (const CrosstalkRows *rows : {&model.facing, &model.leftFar, &model.rightFar, &model.up, &model.down})
			for (float c : (*rows)[size_t(i)])
				if (c != 0.0f)
					mask |= 1u << i;
	return mask & ~(kCrosstalkSourceMask & ~kCrosstalkSecondStageMask);
}

float crosstalkPrediction(int i, const std::array<float, kCrosstalkSourceCount> &sourceWeights, float yawDeg,
			  float pitchDeg, const CrosstalkModel &model, const CrosstalkRamp &ramp) noexcept
{
	auto share = [](float angleDeg, float startDeg, float fullDeg) {
		return std::clamp((std::fabs(angleDeg) - startDeg) / std::max(1e-3f, fullDeg - startDeg), 0.0f, 1.0f);
	};
	const float turned = share(yawDeg, ramp.yawStartDeg, ramp.yawFullDeg);
	const float pitched = ramp.pitch ? share(pitchDeg, ramp.pitchStartDeg, ramp.pitchFullDeg) : 0.0f;
	const auto &facing = model.facing[size_t(i)];
	const auto &side = (yawDeg > 0.0f ? model.leftFar : model.rightFar)[size_t(i)];
	const auto &tilt = (pitchDeg > 0.0f ? model.up : model.down)[size_t(i)];
	float predicted = 0.0f;
	for (int k = 0; k < kCrosstalkSourceCount; ++k) {
		const float f = facing[size_t(k)];
		predicted += (f + turned * (side[size_t(k)] - f) + pitched * (tilt[size_t(k)] - f)) * sourceWeights[size_t(k)];
	}
	return predicted;
}

void correctCrosstalk(Measurements *m, uint32_t mask, const std::array<float, kCrosstalkSourceCount> &sourceWeights,
		      float yawDeg, float pitchDeg, const CrosstalkModel &model, const CrosstalkRamp &ramp) noexcept
{
	for (int i = 0; i < kMeasurementCount; ++i)
		if ((mask >> i & 1u) != 0)
			(*m)[size_t(i)] -= crosstalkPrediction(i, sourceWeights, yawDeg, pitchDeg, model, ramp);
}

} /* namespace facekiosk::pipeline */
