#include "pipeline/face/pose_bias.h"

#include <algorithm>
#include <array>

namespace facekiosk::pipeline {

namespace {

/* The features, each 0 facing the camera at the reference size: y = yaw / 30 deg, p = pitch / 20 deg,
 * u = iedPxRef / iedPx - 1 (1 / size: dlib's error grows as the face shrinks). */
enum Term { kY, kY2, kP, kP2, kYP, kU, kU2, kTermCount };

/*
 * The project's own measurement (not third-party data): neutral renders of identities and seeds that no
 * accuracy scenario uses, fitted on the estimated pose. Regenerate with (docs/pipeline.md, "Pose- and
 * size-dependent bias"):
 *   for s in tests/scenarios/calibration/cal_*.json; do n=$(basename $s .json);
 *     build/bin/facekiosk synth --scenario $s --out /tmp/bias/rec_$n;
 *     build/bin/facekiosk analyze --no-pose-bias --recording /tmp/bias/rec_$n --out /tmp/bias/$n.csv \
 *       --measurements /tmp/bias/${n}_meas.csv; done
 *   python3 tests/pipeline/face/fit_pose_bias.py $(for n in cal_pose_a cal_pose_b cal_pose_c cal_pose_d \
 *     cal_distance_a cal_distance_b; do echo $n=/tmp/bias/$n.csv,/tmp/bias/${n}_meas.csv; done)
 * and paste its last lines here. A zero row: the fit did not explain that measurement's bias on held-out
 * recordings, so it is left alone. The half widths are not forced in (`--force halfWidthL,halfWidthR`):
 * their yaw slope changes sign between identities, so the population mean would only fit the evaluation's
 * own face (docs/ACCURACY.md, "Second round").
 */
constexpr PoseBiasRange kRange = {30.0f, 20.0f, 11.43f, 34.92f, 21.31f};
/* y, y2, p, p2, yp, u, u2 */
constexpr std::array<std::array<float, kTermCount>, kMeasurementCount> kTable = {{
	{{-0.00967f, 0.01041f, 0.02019f, 0.00137f, -0.01481f, 0.00519f, 0.01015f}}, /* mouthOpen */
	{{-0.01690f, 0.03908f, 0.00662f, -0.00342f, 0.00050f, -0.04626f, 0.01292f}}, /* mouthWidth */
	{{-0.02540f, -0.00672f, -0.00405f, -0.00616f, -0.07959f, -0.00645f, 0.01254f}}, /* lipOffsetX */
	{{-0.00951f, 0.01261f, 0.03614f, -0.01059f, -0.02356f, -0.02618f, 0.03960f}}, /* browEyeL */
	{{0.01525f, 0.01581f, 0.03843f, -0.00628f, -0.00535f, -0.02433f, 0.04675f}}, /* browEyeR */
	{{0.00000f, 0.00000f, 0.00000f, 0.00000f, 0.00000f, 0.00000f, 0.00000f}}, /* browInnerL */
	{{0.00000f, 0.00000f, 0.00000f, 0.00000f, 0.00000f, 0.00000f, 0.00000f}}, /* browInnerR */
	{{0.10226f, 0.13702f, 0.04641f, 0.03339f, 0.04691f, -0.04004f, 0.04327f}}, /* browOuterL */
	{{-0.08820f, 0.09271f, 0.06109f, 0.03506f, -0.07898f, -0.07209f, 0.07802f}}, /* browOuterR */
	{{0.03126f, 0.02253f, 0.12034f, -0.02408f, -0.00472f, -0.05695f, 0.04160f}}, /* eyelidL */
	{{0.01142f, 0.01660f, 0.12837f, -0.01937f, -0.01974f, -0.05791f, 0.03789f}}, /* eyelidR */
	{{-0.02586f, 0.02147f, 0.04693f, 0.03058f, -0.02991f, -0.04637f, 0.04169f}}, /* nostrilL */
	{{0.03355f, 0.01940f, 0.04811f, 0.02772f, -0.01216f, -0.03915f, 0.03267f}}, /* nostrilR */
	{{0.00000f, 0.00000f, 0.00000f, 0.00000f, 0.00000f, 0.00000f, 0.00000f}}, /* cornerL */
	{{0.00000f, 0.00000f, 0.00000f, 0.00000f, 0.00000f, 0.00000f, 0.00000f}}, /* cornerR */
	{{0.00000f, 0.00000f, 0.00000f, 0.00000f, 0.00000f, 0.00000f, 0.00000f}}, /* halfWidthL */
	{{0.00000f, 0.00000f, 0.00000f, 0.00000f, 0.00000f, 0.00000f, 0.00000f}}, /* halfWidthR */
	{{-0.06549f, -0.02027f, 0.00814f, -0.00787f, -0.08104f, -0.00221f, 0.00190f}}, /* mouthShiftX */
	{{0.00000f, 0.00000f, 0.00000f, 0.00000f, 0.00000f, 0.00000f, 0.00000f}}, /* upperLipL */
	{{0.00000f, 0.00000f, 0.00000f, 0.00000f, 0.00000f, 0.00000f, 0.00000f}}, /* upperLipR */
}};

/*
 * The mouth's rows for a frame lifted with the person's own mouth depth (FacePipelineOptions::personMouthDepth;
 * session 13): the same fit (fit_pose_bias.py, the same six renders) on that lift, the other rows as above.
 * On it the half widths' bias is alike across faces and passes the held-out test (gain +0.32 / +0.24); the
 * corners and upper lips still do not, and stay uncorrected. That fit's size range (11.52-35.17 px, reference
 * 21.26) differs a little from kRange's; the size terms are off by default. docs/ACCURACY.md, "Session 13
 * result".
 */
struct MouthRow {
	Measurement measurement;
	std::array<float, kTermCount> terms;
};
constexpr std::array<MouthRow, 6> kOwnMouthDepthRows = {{
	{Measurement::MouthOpen, {-0.01206f, 0.01223f, 0.02247f, 0.00343f, -0.01856f, 0.00577f, 0.01142f}},
	{Measurement::MouthWidth, {-0.03227f, 0.05291f, 0.00379f, -0.00631f, 0.00001f, -0.03442f, -0.00674f}},
	{Measurement::LipOffsetX, {0.02949f, -0.00422f, -0.00517f, -0.00540f, -0.05659f, -0.00804f, 0.02208f}},
	{Measurement::HalfWidthL, {-0.05547f, -0.01404f, 0.01454f, -0.00827f, -0.00967f, -0.01970f, 0.00135f}},
	{Measurement::HalfWidthR, {0.02290f, 0.06639f, -0.01086f, 0.00183f, 0.00959f, -0.01468f, -0.00815f}},
	{Measurement::MouthShiftX, {-0.05859f, -0.00395f, 0.01253f, -0.00667f, 0.00248f, -0.00320f, 0.00653f}},
}};

const std::array<float, kTermCount> &row(size_t k, const PoseBiasOptions &o) noexcept
{
	if (o.ownMouthDepth)
		for (const MouthRow &r : kOwnMouthDepthRows)
			if (size_t(r.measurement) == k)
				return r.terms;
	return kTable[k];
}

struct Features {
	std::array<float, kTermCount> f{};
};

Features features(float yawDeg, float pitchDeg, float iedPx, const PoseBiasOptions &o) noexcept
{
	Features r;
	if (o.pose) {
		const float y = std::clamp(yawDeg, -kRange.yawDeg, kRange.yawDeg) / kRange.yawDeg;
		const float p = std::clamp(pitchDeg, -kRange.pitchDeg, kRange.pitchDeg) / kRange.pitchDeg;
		r.f[kY] = y;
		r.f[kY2] = y * y;
		r.f[kP] = p;
		r.f[kP2] = p * p;
		r.f[kYP] = y * p;
	}
	/* No size yet (the normaliser's first frame) reads as the reference size. */
	if (o.size && iedPx > 0.0f) {
		const float u = kRange.iedPxRef / std::clamp(iedPx, kRange.iedPxMin, kRange.iedPxMax) - 1.0f;
		r.f[kU] = u;
		r.f[kU2] = u * u;
	}
	return r;
}

float dot(const std::array<float, kTermCount> &a, const Features &x) noexcept
{
	float s = 0.0f;
	for (size_t j = 0; j < a.size(); ++j)
		s += a[j] * x.f[j];
	return s;
}

} /* namespace */

PoseBiasRange poseBiasRange() noexcept
{
	return kRange;
}

uint32_t poseBiasMask(const PoseBiasOptions &options) noexcept
{
	uint32_t mask = 0;
	for (size_t k = 0; k < kTable.size(); ++k)
		for (float c : row(k, options))
			if (c != 0.0f)
				mask |= 1u << k;
	return mask;
}

float poseBias(Measurement k, float yawDeg, float pitchDeg, float iedPx, const PoseBiasOptions &options) noexcept
{
	const int i = int(k);
	if (i < 0 || i >= kMeasurementCount)
		return 0.0f;
	return dot(row(size_t(i), options), features(yawDeg, pitchDeg, iedPx, options));
}

void correctPoseBias(Measurements *m, float yawDeg, float pitchDeg, float iedPx, const PoseBiasOptions &options) noexcept
{
	if (!options.pose && !options.size)
		return;
	const Features x = features(yawDeg, pitchDeg, iedPx, options);
	for (size_t k = 0; k < m->size(); ++k)
		(*m)[k] -= dot(row(k, options), x);
}

} /* namespace facekiosk::pipeline */
