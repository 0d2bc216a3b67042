#include <gtest/gtest.h>

#include <cerrno>
#include <cmath>
#include <random>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "driver/conversions.h"
#include "driver/kinect_protocol.h"
#include "driver/registration.h"

using namespace facekiosk::driver;

TEST(Conversions, Unpack11KnownBits)
{
	/* Pixel 0 = 0x7ff, pixel 1 = 0x001, others 0: bits 11111111 111 00000 000001 00 ... */
	std::vector<uint8_t> packed(11, 0);
	packed[0] = 0xff;
	packed[1] = 0xe0;
	packed[2] = 0x04;
	std::vector<uint16_t> out(8);
	ASSERT_EQ(unpackDepth11(packed, out), 0);
	EXPECT_EQ(out, (std::vector<uint16_t>{0x7ff, 0x001, 0, 0, 0, 0, 0, 0}));
}

TEST(Conversions, Pack11RoundTripFullFrame)
{
	std::mt19937 rng(7);
	std::vector<uint16_t> values(kFramePixels), back(kFramePixels);
	for (auto &v : values)
		v = uint16_t(rng() & 0x7ff);
	std::vector<uint8_t> packed(kDepth11FrameBytes);
	ASSERT_EQ(packDepth11(values, packed), 0);
	ASSERT_EQ(unpackDepth11(packed, back), 0);
	EXPECT_EQ(values, back);
	EXPECT_EQ(unpackDepth11(std::span<const uint8_t>(packed.data(), 10), std::span<uint16_t>(back.data(), 8)),
		  -EINVAL);
}

TEST(Conversions, Pack10RoundTrip)
{
	std::vector<uint16_t> values(kFramePixels), back(kFramePixels);
	for (size_t i = 0; i < values.size(); i++)
		values[i] = uint16_t((i * 37) & 0x3ff);
	std::vector<uint8_t> packed(kDepth10FrameBytes);
	ASSERT_EQ(packDepth10(values, packed), 0);
	/* MSB first: pixels 0, 37, 74 -> bits 0000000000 0000100101 0001001010 */
	EXPECT_EQ(packed[0], 0x00);
	EXPECT_EQ(packed[1], 0x02);
	EXPECT_EQ(packed[2], 0x51);
	ASSERT_EQ(unpackDepth10(packed, back), 0);
	EXPECT_EQ(values, back);
}

TEST(Conversions, MosaicKeepsSiteChannels)
{
	std::vector<uint8_t> rgb(4 * 4 * 3), bayer(16);
	for (size_t i = 0; i < rgb.size(); i++)
		rgb[i] = uint8_t(i);
	ASSERT_EQ(rgbToBayerGrbg(rgb, bayer, 4, 4), 0);
	EXPECT_EQ(bayer[0], rgb[1]);          /* (0,0) G */
	EXPECT_EQ(bayer[1], rgb[3 + 0]);      /* (0,1) R */
	EXPECT_EQ(bayer[4], rgb[12 + 2]);     /* (1,0) B */
	EXPECT_EQ(bayer[5], rgb[15 + 1]);     /* (1,1) G */
	EXPECT_EQ(rgbToBayerGrbg(rgb, bayer, 3, 4), -EINVAL);
}

TEST(Conversions, DemosaicRecoversFlatColour)
{
	const int w = kFrameWidth, h = kFrameHeight;
	std::vector<uint8_t> rgb(size_t(w) * h * 3), bayer(size_t(w) * h), out(rgb.size());
	for (size_t i = 0; i < rgb.size(); i += 3) {
		rgb[i] = 200;
		rgb[i + 1] = 100;
		rgb[i + 2] = 30;
	}
	ASSERT_EQ(rgbToBayerGrbg(rgb, bayer, w, h), 0);
	ASSERT_EQ(bayerGrbgToRgb(bayer, out, w, h), 0);
	/* A wrong pattern constant would swap R and B or put G where R belongs. */
	for (int y : {1, 2, 240, 241, 478})
		for (int x : {1, 2, 320, 321, 638}) {
			const size_t i = (size_t(y) * w + x) * 3;
			EXPECT_EQ(out[i], 200) << x << "," << y;
			EXPECT_EQ(out[i + 1], 100) << x << "," << y;
			EXPECT_EQ(out[i + 2], 30) << x << "," << y;
		}
}

/* Running the demosaic on the calling thread changes nothing in the output: OpenCV's own call. */
TEST(Conversions, DemosaicIsOpenCvsBayerGbToRgb)
{
	std::mt19937 rng(7);
	for (auto [w, h] : {std::pair{kFrameWidth, kFrameHeight}, std::pair{64, 30}, std::pair{1280, 1024}}) {
		std::vector<uint8_t> bayer(size_t(w) * h), out(size_t(w) * h * 3);
		for (uint8_t &b : bayer)
			b = uint8_t(rng());
		ASSERT_EQ(bayerGrbgToRgb(bayer, out, w, h), 0);
		cv::Mat reference;
		cv::cvtColor(cv::Mat(h, w, CV_8UC1, bayer.data()), reference, cv::COLOR_BayerGB2RGB);
		ASSERT_TRUE(reference.isContinuous());
		EXPECT_TRUE(std::equal(out.begin(), out.end(), reference.data)) << w << "x" << h;
	}
}

namespace {

/* docs/protocol.md §4.6, written out independently of the implementation. */
double docRawToMm(int raw, double zpd, double zpps, double dcl, double shift)
{
	const double fixedRefX = (raw - 4 * shift) / 4 - 0.375;
	const double metric = fixedRefX * zpps;
	return 10 * (metric * zpd / (dcl - metric) + zpd);
}

} /* namespace */

TEST(Registration, RawToMmFollowsTheFormula)
{
	const Calibration cal = defaultCalibration();
	auto reg = Registration::create(cal);
	ASSERT_TRUE(reg);
	const ZeroPlaneInfo &z = cal.zeroPlane;
	for (int raw = 0; raw < 1080; raw += 7) {
		const double want = docRawToMm(raw, z.referenceDistanceMm, z.referencePixelSizeMm, z.dcmosEmitterDistCm,
					       cal.constShift);
		if (want > 0 && want < kDepthMmMax) {
			EXPECT_EQ(reg->rawToMm(uint16_t(raw)), uint16_t(want)) << raw;
		}
	}
	/* The examples of the doc (ZPD 120, ZPPS 0.1042, DCL 7.5, shift 200), within the rounding of the text. */
	const std::pair<int, int> examples[] = {{300, 438}, {500, 586}, {700, 887}, {800, 1194}, {900, 1824},
						{1000, 3864}, {1050, 8767}};
	for (auto [raw, mm] : examples)
		EXPECT_NEAR(reg->rawToMm(uint16_t(raw)), mm, 1) << raw;
	EXPECT_EQ(reg->rawToMm(kDepthRawNoValue), kDepthMmNoValue);
	EXPECT_EQ(reg->rawToMm(1500), kDepthMmNoValue); /* past the pole */

	std::vector<uint16_t> raw{800, 2047, 1080, 0}, mm(4);
	ASSERT_EQ(reg->depthToMm(raw, mm), 0);
	EXPECT_EQ(mm[0], reg->rawToMm(800));
	EXPECT_EQ(mm[1], 0);
	EXPECT_LE(mm[2], kDepthMmMax);
}

TEST(Registration, DepthToRgbShiftFormula)
{
	const Calibration cal = defaultCalibration();
	auto reg = Registration::create(cal);
	ASSERT_TRUE(reg);
	const double pixelSize = 1.0 / (double(cal.zeroPlane.referencePixelSizeMm) * 2 * 10);
	const double pixRgbIr = 2.4f * pixelSize * 10;
	const double refPx = double(cal.zeroPlane.referenceDistanceMm) * pixelSize * 10;
	for (int mm : {500, 1200, 3000, 9999}) {
		const double cur = mm * pixelSize;
		EXPECT_EQ(reg->depthToRgbShift()[mm], int32_t((pixRgbIr * (cur - refPx) / cur + 0.375) * 256)) << mm;
	}
	/* At the reference distance the shift is only the 0.375 pixel constant. */
	EXPECT_EQ(reg->depthToRgbShift()[1200], 96);
}

TEST(Registration, ZeroCoefficientsGiveIdentityPlusOne)
{
	Calibration cal = defaultCalibration();
	cal.regInfo = RegInfo{};
	auto reg = Registration::create(cal);
	ASSERT_TRUE(reg);
	auto t = reg->registrationTable();
	for (int y : {0, 100, 478})
		for (int x : {0, 10, 638}) {
			const size_t i = (size_t(y) * kFrameWidth + x) * 2;
			EXPECT_EQ(t[i], (x + 1) * 256);
			EXPECT_EQ(t[i + 1], y + 1);
		}
	/* The last column and row fall off the image. */
	EXPECT_EQ(t[(size_t(10) * kFrameWidth + 639) * 2], 1280 * 256);
	EXPECT_EQ(t[(size_t(479) * kFrameWidth + 10) * 2], 1280 * 256);

	/* Two depth pixels landing on the same colour pixel: the nearer one wins. */
	std::vector<uint16_t> raw(kFramePixels, kDepthRawNoValue), out(kFramePixels);
	int near = 700;
	while (reg->rawToMm(uint16_t(near)) < 1000)
		near++;
	raw[size_t(50) * kFrameWidth + 60] = uint16_t(near);
	ASSERT_EQ(reg->registerDepth(raw, out), 0);
	const uint16_t mm = reg->rawToMm(uint16_t(near));
	const int nx = (61 * 256 + reg->depthToRgbShift()[mm]) / 256;
	EXPECT_EQ(out[size_t(51) * kFrameWidth + nx], mm);
	size_t nonZero = 0;
	for (uint16_t v : out)
		nonZero += v != 0;
	EXPECT_EQ(nonZero, 1u);
}

TEST(Registration, DefaultTablesMapCentreNearCentre)
{
	auto reg = Registration::create(defaultCalibration());
	ASSERT_TRUE(reg);
	auto t = reg->registrationTable();
	const size_t i = (size_t(240) * kFrameWidth + 320) * 2;
	EXPECT_NEAR(t[i] / 256.0, 320, 40);
	EXPECT_NEAR(t[i + 1], 240, 40);
	std::vector<uint16_t> raw(kFramePixels, 800), out(kFramePixels);
	ASSERT_EQ(reg->registerDepth(raw, out), 0);
	size_t filled = 0;
	for (uint16_t v : out)
		filled += v == reg->rawToMm(800);
	EXPECT_GT(filled, kFramePixels / 2); /* a flat wall covers most of the colour image */
}

TEST(Registration, RejectsUnusableCalibration)
{
	Calibration cal = defaultCalibration();
	cal.zeroPlane.referencePixelSizeMm = 0;
	EXPECT_FALSE(Registration::create(cal));
	cal = defaultCalibration();
	cal.zeroPlane.referenceDistanceMm = NAN;
	EXPECT_FALSE(Registration::create(cal));
}
