/*
 * The pose- and size-dependent bias model (pipeline/face/pose_bias.h): the fitted table is applied, it is 0
 * facing the camera at the reference size, the pose and size are clamped to the fitted range, the options
 * switch its terms off, and a correction allocates nothing.
 */
#include <cmath>

#include <gtest/gtest.h>

#include "pipeline/face/pose_bias.h"
#include "tests/support/alloc_counter.h"

using namespace facekiosk::pipeline;

namespace {

/* Both parts of the model (the size terms are off by default). */
constexpr PoseBiasOptions kBoth{true, true};

Measurements restWithBias(float yawDeg, float pitchDeg, float iedPx, const PoseBiasOptions &o = kBoth)
{
	Measurements m{};
	for (int k = 0; k < kMeasurementCount; ++k)
		m[size_t(k)] = 0.1f * float(k + 1) + poseBias(Measurement(k), yawDeg, pitchDeg, iedPx, o);
	return m;
}

float maxAbsBias(float yawDeg, float pitchDeg, float iedPx, const PoseBiasOptions &o = kBoth)
{
	float worst = 0.0f;
	for (int k = 0; k < kMeasurementCount; ++k)
		worst = std::max(worst, std::fabs(poseBias(Measurement(k), yawDeg, pitchDeg, iedPx, o)));
	return worst;
}

} /* namespace */

TEST(PoseBias, ZeroFacingTheCameraAtTheReferenceSize)
{
	const PoseBiasRange r = poseBiasRange();
	EXPECT_LT(r.iedPxMin, r.iedPxRef);
	EXPECT_GT(r.iedPxMax, r.iedPxRef);
	for (int k = 0; k < kMeasurementCount; ++k)
		EXPECT_EQ(poseBias(Measurement(k), 0.0f, 0.0f, r.iedPxRef, kBoth), 0.0f) << kMeasurementNames[size_t(k)];
	/* No size known yet reads as the reference size. */
	EXPECT_EQ(maxAbsBias(0.0f, 0.0f, 0.0f), 0.0f);
}

TEST(PoseBias, TheTableIsApplied)
{
	/* Some measurements are corrected, and the correction matters where the scenarios go. */
	EXPECT_NE(poseBiasMask(), 0u);
	const float ref = poseBiasRange().iedPxRef;
	EXPECT_GT(maxAbsBias(25.0f, 0.0f, ref), 0.005f);
	EXPECT_GT(maxAbsBias(-25.0f, 0.0f, ref), 0.005f);
	EXPECT_GT(maxAbsBias(0.0f, 15.0f, ref), 0.005f);
	EXPECT_GT(maxAbsBias(0.0f, 0.0f, poseBiasRange().iedPxMin), 0.005f);
	/* A measurement left alone has no bias anywhere. */
	for (int k = 0; k < kMeasurementCount; ++k) {
		if (!(poseBiasMask() >> k & 1u)) {
			EXPECT_EQ(poseBias(Measurement(k), 25.0f, -15.0f, 12.0f, kBoth), 0.0f);
		}
	}
}

TEST(PoseBias, AMeasurementAtAFittedPoseLosesItsBias)
{
	for (float yaw : {-25.0f, -10.0f, 0.0f, 12.0f, 25.0f})
		for (float pitch : {-15.0f, 0.0f, 15.0f})
			for (float px : {12.0f, 20.0f, 35.0f}) {
				Measurements m = restWithBias(yaw, pitch, px);
				correctPoseBias(&m, yaw, pitch, px, kBoth);
				for (int k = 0; k < kMeasurementCount; ++k)
					EXPECT_NEAR(m[size_t(k)], 0.1f * float(k + 1), 1e-5f)
						<< kMeasurementNames[size_t(k)] << " yaw " << yaw << " pitch " << pitch << " px " << px;
			}
}

TEST(PoseBias, ThePoseAndSizeAreClampedToTheFittedRange)
{
	const PoseBiasRange r = poseBiasRange();
	for (int k = 0; k < kMeasurementCount; ++k) {
		const Measurement m = Measurement(k);
		EXPECT_EQ(poseBias(m, 70.0f, 0.0f, r.iedPxRef), poseBias(m, r.yawDeg, 0.0f, r.iedPxRef));
		EXPECT_EQ(poseBias(m, -70.0f, 0.0f, r.iedPxRef), poseBias(m, -r.yawDeg, 0.0f, r.iedPxRef));
		EXPECT_EQ(poseBias(m, 0.0f, 45.0f, r.iedPxRef), poseBias(m, 0.0f, r.pitchDeg, r.iedPxRef));
		EXPECT_EQ(poseBias(m, 0.0f, -45.0f, r.iedPxRef), poseBias(m, 0.0f, -r.pitchDeg, r.iedPxRef));
		EXPECT_EQ(poseBias(m, 0.0f, 0.0f, 3.0f, kBoth), poseBias(m, 0.0f, 0.0f, r.iedPxMin, kBoth));
		EXPECT_EQ(poseBias(m, 0.0f, 0.0f, 90.0f, kBoth), poseBias(m, 0.0f, 0.0f, r.iedPxMax, kBoth));
	}
}

/* The fit's sign where the issue saw the bias: on cal_distance_a the neutral eyelids L / R read 0.259 / 0.262
 * at 0.9 m and 0.237 / 0.239 at 1.6 m (lower, i.e. closing): the far face's bias must be negative. */
TEST(PoseBias, AFarFacesEyelidsReadLower)
{
	const float farPx = poseBiasRange().iedPxMin;
	EXPECT_LT(poseBias(Measurement::EyelidL, 0.0f, 0.0f, farPx, kBoth), -0.01f);
	EXPECT_LT(poseBias(Measurement::EyelidR, 0.0f, 0.0f, farPx, kBoth), -0.01f);
	/* The default leaves the size alone. */
	EXPECT_EQ(poseBias(Measurement::EyelidL, 0.0f, 0.0f, farPx), 0.0f);
}

TEST(PoseBias, OptionsSwitchTheTermsOff)
{
	const float ref = poseBiasRange().iedPxRef, farPx = poseBiasRange().iedPxMin;
	PoseBiasOptions noPose = kBoth;
	noPose.pose = false;
	EXPECT_EQ(maxAbsBias(25.0f, 15.0f, ref, noPose), 0.0f);
	EXPECT_GT(maxAbsBias(25.0f, 15.0f, farPx, noPose), 0.0f);
	PoseBiasOptions noSize = kBoth;
	noSize.size = false;
	EXPECT_EQ(maxAbsBias(0.0f, 0.0f, farPx, noSize), 0.0f);
	PoseBiasOptions off;
	off.pose = off.size = false;
	Measurements m = restWithBias(25.0f, 15.0f, farPx);
	const Measurements before = m;
	correctPoseBias(&m, 25.0f, 15.0f, farPx, off);
	EXPECT_EQ(m, before);
	/* The default corrects the pose terms only. */
	const PoseBiasOptions defaults;
	EXPECT_TRUE(defaults.pose);
	EXPECT_FALSE(defaults.size);
	Measurements d = restWithBias(25.0f, 15.0f, farPx, noSize);
	correctPoseBias(&d, 25.0f, 15.0f, farPx);
	for (int k = 0; k < kMeasurementCount; ++k)
		EXPECT_NEAR(d[size_t(k)], 0.1f * float(k + 1), 1e-5f);
}

TEST(PoseBias, ACorrectionAllocatesNothing)
{
	Measurements m = restWithBias(20.0f, -10.0f, 15.0f);
	facekiosk::test::AllocCounter counter;
	for (int i = 0; i < 1000; ++i)
		correctPoseBias(&m, 20.0f - 0.04f * float(i), -10.0f, 15.0f, kBoth);
	EXPECT_EQ(counter.count(), 0u);
	EXPECT_TRUE(std::isfinite(m[0]));
}
