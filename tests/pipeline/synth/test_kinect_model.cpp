#include <cmath>
#include <numeric>

#include <gtest/gtest.h>

#include "pipeline/synth/kinect_model.h"

using namespace facekiosk::pipeline;

namespace {

/* A depth model with only the named imperfection left on (and rounding). */
DepthNoise onlyNoise(double sigmaRaw, bool shadows)
{
	DepthNoise noise;
	noise.sigmaRaw = sigmaRaw;
	noise.shadows = shadows;
	noise.edgeDropout = 0;
	noise.speckleDropout = 0;
	return noise;
}

} /* namespace */

TEST(KinectDepth, RawToMmMatchesLibfreenectTable)
{
	/* KINECT_PROTOCOL.md §4.6, ZPD=120, ZPPS=0.1042, DCL=7.5, shift=200 (the doc's values are rounded). */
	const std::pair<int, int> table[] = {{300, 438}, {500, 586}, {700, 887}, {800, 1194},
					     {900, 1824}, {1000, 3864}, {1050, 8767}};
	for (auto [raw, mm] : table)
		EXPECT_EQ(std::lround(kinectRawToMm(raw)), mm) << raw;
	EXPECT_EQ(kinectRawToMm(2047), 0.0);
}

TEST(KinectDepth, RoundTripWithinQuantisation)
{
	for (double mm = 400; mm <= 4000; mm += 7.3) {
		const double raw = kinectMmToRaw(mm);
		EXPECT_NEAR(kinectRawToMm(raw), mm, 1e-6 * mm);
		/* What the driver reports for the quantised raw value is within one raw step of the truth. */
		const long q = std::lround(raw);
		const double step = kinectRawToMm(q + 1) - kinectRawToMm(q);
		const double reported = std::floor(kinectRawToMm(static_cast<double>(q)));
		EXPECT_LE(std::fabs(reported - mm), 0.5 * step + 1.0) << mm;
	}
}

TEST(KinectDepth, ModelQuantisesAndDropsOutOfRange)
{
	CameraIntrinsics cam = kKinectColorIntrinsics;
	cam.width = 8;
	cam.height = 4;
	KinectDepthModel model(onlyNoise(0, false), cam);
	std::vector<float> z(32, 1.2f);
	z[0] = 0.3f;  /* too near */
	z[1] = 4.5f;  /* too far */
	z[2] = 0.0f;  /* nothing */
	std::vector<uint16_t> raw(32);
	model.convert(z, raw, 1, 0);
	EXPECT_EQ(raw[0], kKinectRawNoValue);
	EXPECT_EQ(raw[1], kKinectRawNoValue);
	EXPECT_EQ(raw[2], kKinectRawNoValue);
	EXPECT_EQ(raw[20], std::lround(kinectMmToRaw(1200.0)));
	EXPECT_NEAR(kinectRawToMm(raw[20]), 1200.0, 3.5);
}

TEST(KinectDepth, NoiseIsSeededAndUnbiased)
{
	CameraIntrinsics cam = kKinectColorIntrinsics;
	KinectDepthModel model(onlyNoise(1.0, false), cam);
	std::vector<float> z(640 * 480, 1.0f);
	std::vector<uint16_t> a(z.size()), b(z.size()), c(z.size());
	model.convert(z, a, 7, 3);
	model.convert(z, b, 7, 3);
	model.convert(z, c, 7, 4);
	EXPECT_EQ(a, b);
	EXPECT_NE(a, c);
	const double expected = kinectMmToRaw(1000.0);
	double sum = 0, sq = 0;
	for (uint16_t v : a) {
		sum += v;
		sq += (v - expected) * (v - expected);
	}
	EXPECT_NEAR(sum / a.size(), expected, 0.05);
	/* Gaussian sigma 1 plus rounding (1/12): about 1.04. */
	EXPECT_NEAR(std::sqrt(sq / a.size()), 1.04, 0.05);
}

TEST(KinectDepth, ShadowFallsLeftOfNearObjects)
{
	CameraIntrinsics cam = kKinectColorIntrinsics;
	cam.width = 200;
	cam.height = 1;
	KinectDepthModel model(onlyNoise(0, true), cam);
	/* Wall at 1.5 m, object at 0.7 m over columns 100..139. */
	std::vector<float> z(200, 1.5f);
	for (int x = 100; x < 140; ++x)
		z[x] = 0.7f;
	std::vector<uint16_t> raw(200);
	model.convert(z, raw, 1, 0);
	/* Shadow width f*b*(1/0.7 - 1/1.5) = 525*0.075*0.762 = 30 px, on the left. */
	const int width = 525.0 * 0.075 * (1 / 0.7 - 1 / 1.5);
	for (int x = 100 - width + 1; x < 100; ++x)
		EXPECT_EQ(raw[x], kKinectRawNoValue) << x;
	EXPECT_NE(raw[100 - width - 2], kKinectRawNoValue);
	for (int x = 100; x < 200; ++x)
		EXPECT_NE(raw[x], kKinectRawNoValue) << x;
}

TEST(Bayer, MosaicSitesAreGrbg)
{
	const int w = 4, h = 2;
	std::vector<uint8_t> rgb(w * h * 3);
	for (int i = 0; i < w * h; ++i) {
		rgb[3 * i] = 10;
		rgb[3 * i + 1] = 20;
		rgb[3 * i + 2] = 30;
	}
	std::vector<uint8_t> bayer(w * h);
	bayerMosaicGrbg(rgb, bayer, w, h);
	EXPECT_EQ(bayer, (std::vector<uint8_t>{20, 10, 20, 10, 30, 20, 30, 20}));
}

TEST(Bayer, DemosaicRestoresFlatColours)
{
	const int w = 16, h = 12;
	for (std::array<uint8_t, 3> c : {std::array<uint8_t, 3>{200, 40, 10}, {10, 220, 30}, {5, 60, 250}}) {
		std::vector<uint8_t> rgb(w * h * 3), bayer(w * h), back(w * h * 3);
		for (int i = 0; i < w * h; ++i)
			std::copy(c.begin(), c.end(), rgb.begin() + 3 * i);
		bayerMosaicGrbg(rgb, bayer, w, h);
		bayerDemosaicGrbg(bayer, back, w, h);
		/* Away from the border every pixel has its colour back: the pattern name is right. */
		for (int y = 2; y < h - 2; ++y)
			for (int x = 2; x < w - 2; ++x)
				for (int k = 0; k < 3; ++k)
					EXPECT_EQ(back[3 * (y * w + x) + k], c[k]) << x << "," << y << " ch " << k;
	}
}
