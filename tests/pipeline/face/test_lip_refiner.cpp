/*
 * The lip refiner on constructed images: a lip-coloured lens on skin-coloured ground, anti-aliased, whose
 * ends are moved by known sub-pixel amounts while dlib's points (the input landmarks) stay put. The refined
 * corners must follow the lips; without a lip cue the input points must come back unchanged.
 */
#include <array>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "pipeline/face/generic_face.h"
#include "pipeline/face/lip_refiner.h"
#include "pipeline/face/measurements.h"
#include "tests/support/alloc_counter.h"

using namespace facekiosk::pipeline;

namespace {

constexpr int kSize = 200;
/* The renders' material colours (pipeline/render/materials.h), as 8-bit. */
constexpr std::array<float, 3> kSkin = {158.0f, 102.0f, 77.0f};
constexpr std::array<float, 3> kLips = {140.0f, 46.0f, 43.0f};

/* A lip lens from x0 to x1, centred on y = yc + lift * s^2 on the right half (s: 0 at the middle, 1 at x1),
 * half thickness h * sqrt(1 - u^2) with u the position between the ends. */
struct LipShape {
	float x0 = 80.0f, x1 = 120.0f, yc = 100.0f, h = 5.0f, liftRight = 0.0f;
};

class Image
{
public:
	explicit Image(const std::array<float, 3> &ground) : pixels_(size_t(kSize) * kSize * 3)
	{
		for (size_t i = 0; i < pixels_.size(); ++i)
			pixels_[i] = uint8_t(ground[i % 3]);
	}
	/* 4x4 supersampled coverage of the lens, blended over the ground. */
	void paintLips(const LipShape &l, const std::array<float, 3> &ground, const std::array<float, 3> &colour)
	{
		const float xm = 0.5f * (l.x0 + l.x1), half = 0.5f * (l.x1 - l.x0);
		for (int y = 0; y < kSize; ++y)
			for (int x = 0; x < kSize; ++x) {
				int in = 0;
				for (int sy = 0; sy < 4; ++sy)
					for (int sx = 0; sx < 4; ++sx) {
						/* Pixel centres at integer coordinates, as dlib's points use them. */
						const float px = float(x) + (float(sx) + 0.5f) / 4.0f - 0.5f;
						const float py = float(y) + (float(sy) + 0.5f) / 4.0f - 0.5f;
						const float u = (px - xm) / half;
						if (std::fabs(u) >= 1.0f)
							continue;
						const float s = std::max(0.0f, u);
						const float centre = l.yc - l.liftRight * s * s;
						in += std::fabs(py - centre) < l.h * std::sqrt(1.0f - u * u);
					}
				const float a = float(in) / 16.0f;
				for (int c = 0; c < 3; ++c)
					pixels_[(size_t(y) * kSize + size_t(x)) * 3 + size_t(c)] =
						uint8_t(std::lround(ground[size_t(c)] + a * (colour[size_t(c)] - ground[size_t(c)])));
			}
	}
	RgbView view() const { return RgbView{pixels_.data(), kSize, kSize, 3 * kSize}; }

private:
	std::vector<uint8_t> pixels_;
};

/* dlib's points for the default lens: the mouth's contour plus the nose base and the chin. */
LandmarkPoints dlibPoints()
{
	LandmarkPoints p{};
	for (auto &q : p)
		q = Eigen::Vector2f(100.0f, 60.0f);
	const LipShape l;
	p[48] = {l.x0 + 1.0f, l.yc};
	p[54] = {l.x1 - 1.0f, l.yc};
	for (int i = 0; i < 5; ++i) {
		const float x = l.x0 + (l.x1 - l.x0) * float(i + 1) / 6.0f;
		p[size_t(49 + i)] = {x, l.yc - 0.9f * l.h};
		p[size_t(59 - i)] = {x, l.yc + 0.9f * l.h};
	}
	p[60] = {l.x0 + 3.0f, l.yc};
	p[64] = {l.x1 - 3.0f, l.yc};
	for (int i = 0; i < 3; ++i) {
		const float x = l.x0 + (l.x1 - l.x0) * float(i + 2) / 6.0f;
		p[size_t(61 + i)] = {x, l.yc - 0.5f};
		p[size_t(67 - i)] = {x, l.yc + 0.5f};
	}
	p[33] = {100.0f, 80.0f};
	p[32] = {95.0f, 81.0f};
	p[34] = {105.0f, 81.0f};
	p[8] = {100.0f, 140.0f};
	return p;
}

/* Both corners refined at any yaw: the cue itself. */
LipRefinerOptions bothCorners()
{
	LipRefinerOptions o;
	o.bothCorners = true;
	return o;
}

LandmarkPoints refined(const LipShape &shape, LipRefineResult *result = nullptr)
{
	Image im(kSkin);
	im.paintLips(shape, kSkin, kLips);
	LandmarkPoints p = dlibPoints();
	const LipRefineResult r = refineMouthCorners(im.view(), bothCorners(), 0.0f, &p);
	if (result)
		*result = r;
	return p;
}

} /* namespace */

TEST(LipRefiner, CornersFollowTheLipEnds)
{
	LipRefineResult r;
	const LandmarkPoints base = refined(LipShape{}, &r);
	ASSERT_TRUE(r.refined48);
	ASSERT_TRUE(r.refined54);
	EXPECT_GT(r.contrast, 0.1f);
	/* The corners sit near the lens's ends (the lens thins to nothing there; the refiner stops a little inside). */
	EXPECT_NEAR(base[48].x(), 80.0f, 1.5f);
	EXPECT_NEAR(base[54].x(), 120.0f, 1.5f);
	EXPECT_NEAR(base[48].y(), 100.0f, 0.3f);
	EXPECT_NEAR(base[54].y(), 100.0f, 0.3f);

	/* The right end 2.5 px further out, dlib's points unchanged: 54 follows, 48 stays. */
	LipShape wider;
	wider.x1 += 2.5f;
	const LandmarkPoints w = refined(wider, &r);
	ASSERT_TRUE(r.refined54);
	EXPECT_NEAR(w[54].x() - base[54].x(), 2.5f, 0.5f);
	EXPECT_NEAR(w[48].x() - base[48].x(), 0.0f, 0.5f);

	/* The right end 1.5 px further in. */
	LipShape narrower;
	narrower.x1 -= 1.5f;
	const LandmarkPoints n = refined(narrower, &r);
	ASSERT_TRUE(r.refined54);
	EXPECT_NEAR(n[54].x() - base[54].x(), -1.5f, 0.5f);
}

TEST(LipRefiner, CornerFollowsTheLipEndUpwards)
{
	/* A smile on one side: the right end of the lens rises by 2 px, the left stays. */
	LipShape smile;
	smile.liftRight = 2.0f;
	LipRefineResult r;
	const LandmarkPoints base = refined(LipShape{});
	const LandmarkPoints s = refined(smile, &r);
	ASSERT_TRUE(r.refined54);
	EXPECT_NEAR(s[54].y() - base[54].y(), -2.0f, 0.5f);
	EXPECT_NEAR(s[48].y() - base[48].y(), 0.0f, 0.2f);
}

TEST(LipRefiner, NoLipCueKeepsDlibsPoints)
{
	/* Skin only, and lips painted in the skin's own hue (darker): no pseudo-hue contrast. */
	const std::array<float, 3> darkSkin = {0.7f * kSkin[0], 0.7f * kSkin[1], 0.7f * kSkin[2]};
	for (bool paint : {false, true}) {
		Image im(kSkin);
		if (paint)
			im.paintLips(LipShape{}, kSkin, darkSkin);
		LandmarkPoints p = dlibPoints();
		const LandmarkPoints before = p;
		const LipRefineResult r = refineMouthCorners(im.view(), bothCorners(), 0.0f, &p);
		EXPECT_FALSE(r.refined48);
		EXPECT_FALSE(r.refined54);
		for (size_t i = 0; i < p.size(); ++i)
			EXPECT_EQ(p[i], before[i]) << "point " << i;
	}
}

TEST(LipRefiner, LipsRunningPastTheSearchKeepDlibsCorner)
{
	/* The lens reaches 12 px past dlib's right corner, beyond the search (a quarter of the mouth width):
	 * no end is seen there, so 54 stays; 48 is refined as usual. */
	LipShape longer;
	longer.x1 += 14.0f;
	LipRefineResult r;
	const LandmarkPoints p = refined(longer, &r);
	EXPECT_TRUE(r.refined48);
	EXPECT_FALSE(r.refined54);
	EXPECT_EQ(p[54], dlibPoints()[54]);
}

TEST(LipRefiner, DisabledOrTinyMouthChangesNothing)
{
	Image im(kSkin);
	im.paintLips(LipShape{}, kSkin, kLips);
	LipRefinerOptions off = bothCorners();
	off.enabled = false;
	LandmarkPoints p = dlibPoints();
	EXPECT_FALSE(refineMouthCorners(im.view(), off, 0.0f, &p).refined54);
	EXPECT_EQ(p[54], dlibPoints()[54]);
	LipRefinerOptions big = bothCorners();
	big.minMouthWidthPx = 100;
	EXPECT_FALSE(refineMouthCorners(im.view(), big, 0.0f, &p).refined54);
	EXPECT_EQ(p[54], dlibPoints()[54]);
}

TEST(LipRefiner, AllocatesNothing)
{
	Image im(kSkin);
	im.paintLips(LipShape{}, kSkin, kLips);
	LandmarkPoints p = dlibPoints();
	facekiosk::test::AllocCounter counter;
	const LipRefineResult r = refineMouthCorners(im.view(), LipRefinerOptions{}, 30.0f, &p);
	EXPECT_EQ(counter.count(), 0u);
	EXPECT_TRUE(r.refined54);
}

TEST(LipRefiner, OnlyTheFarCornerOfATurnedHeadByDefault)
{
	/* The right end of the lens (corner 54, the subject's left) 2.5 px further out than dlib's point. */
	LipShape wider;
	wider.x1 += 2.5f;
	Image im(kSkin);
	im.paintLips(wider, kSkin, kLips);
	const LandmarkPoints full = refined(wider);
	const LipRefinerOptions o; /* defaults: the far corner from 10 deg, fully from 25 deg */
	const LandmarkPoints dlib = dlibPoints();
	auto run = [&](float yawDeg, LipRefineResult *r) {
		LandmarkPoints p = dlib;
		*r = refineMouthCorners(im.view(), o, yawDeg, &p);
		return p;
	};
	LipRefineResult r;
	/* Facing the camera, and below the start: dlib's corners. */
	for (float yaw : {0.0f, 9.0f, -9.0f}) {
		const LandmarkPoints p = run(yaw, &r);
		EXPECT_EQ(p[48], dlib[48]) << yaw;
		EXPECT_EQ(p[54], dlib[54]) << yaw;
	}
	/* +30 deg: the subject's left side (54) is far: it takes the refined point, 48 stays. */
	LandmarkPoints p = run(30.0f, &r);
	EXPECT_FLOAT_EQ(r.farWeight, 1.0f);
	EXPECT_TRUE(r.refined54);
	EXPECT_NEAR((p[54] - full[54]).norm(), 0.0f, 1e-4f);
	EXPECT_EQ(p[48], dlib[48]);
	/* Halfway between start and full: half the way. */
	p = run(17.5f, &r);
	EXPECT_NEAR(r.farWeight, 0.5f, 1e-5f);
	EXPECT_NEAR((p[54] - (dlib[54] + 0.5f * (full[54] - dlib[54]))).norm(), 0.0f, 1e-4f);
	/* -25 deg: 48 is far. */
	p = run(-25.0f, &r);
	EXPECT_TRUE(r.refined48);
	EXPECT_FALSE(r.refined54);
	EXPECT_NEAR((p[48] - full[48]).norm(), 0.0f, 1e-4f);
	EXPECT_EQ(p[54], dlib[54]);
}

namespace {

/* The generic face as frontalised landmarks (head frame, metres). */
Landmarks genericLandmarks()
{
	Landmarks lm;
	lm.headM = genericFace68();
	lm.valid = true;
	return lm;
}

float measure(const Landmarks &lm, Measurement which, const MouthState &mouth)
{
	Measurements m{};
	EXPECT_TRUE(computeMeasurements(lm, &m, 0.0f, MeasurementDefinitions{}, mouth));
	return m[size_t(which)];
}

} /* namespace */

TEST(MouthMeasurements, HeadFrameCornersIgnoreDlibsLipLineOnATurnedFace)
{
	const Landmarks neutral = genericLandmarks();
	const float ied = innerEyeDistanceM(neutral);
	const MouthState facing{}, turned{{0.0f, 0.0f}, 1.0f};
	/* The generic face measures the same with either reference. */
	for (Measurement k : {Measurement::CornerL, Measurement::CornerR, Measurement::HalfWidthL, Measurement::HalfWidthR})
		EXPECT_NEAR(measure(neutral, k, facing), measure(neutral, k, turned), 1e-5f) << int(k);

	/* dlib's inner lips rise 2 mm with the other corner's smile: turned, the far corner does not read it. */
	Landmarks lipsUp = neutral;
	for (int i : {62, 66})
		lipsUp.headM[size_t(i)].y() += 0.002f;
	EXPECT_NEAR(measure(lipsUp, Measurement::CornerL, facing) - measure(neutral, Measurement::CornerL, facing),
		    0.002f / ied, 1e-4f);
	EXPECT_NEAR(measure(lipsUp, Measurement::CornerL, turned), measure(neutral, Measurement::CornerL, turned), 1e-5f);

	/* The corner itself 2 mm up: both read it. */
	Landmarks cornerUp = neutral;
	cornerUp.headM[54].y() += 0.002f;
	for (const MouthState &s : {facing, turned})
		EXPECT_NEAR(measure(cornerUp, Measurement::CornerL, s) - measure(neutral, Measurement::CornerL, s),
			    -0.002f / ied, 1e-4f);

	/* The jaw opens 10 mm: turned, the corner's reference drops by the jaw factor's share, less for a
	 * refined corner. */
	Landmarks open = neutral;
	open.headM[66].y() -= 0.010f;
	const MeasurementDefinitions defs;
	EXPECT_NEAR(measure(open, Measurement::CornerL, turned) - measure(neutral, Measurement::CornerL, turned),
		    -defs.cornerJawFactor * 0.010f / ied, 1e-4f);
	const MouthState refined{{1.0f, 0.0f}, 1.0f};
	EXPECT_NEAR(measure(open, Measurement::CornerL, refined) - measure(neutral, Measurement::CornerL, refined),
		    -defs.refinedCornerJawFactor * 0.010f / ied, 1e-4f);

	/* The nose base wanders 2 mm sideways: turned, the half widths stay. */
	Landmarks noseAside = neutral;
	noseAside.headM[33].x() += 0.002f;
	EXPECT_NEAR(measure(noseAside, Measurement::HalfWidthL, turned), measure(neutral, Measurement::HalfWidthL, turned), 1e-5f);
	EXPECT_NEAR(measure(noseAside, Measurement::HalfWidthL, facing) - measure(neutral, Measurement::HalfWidthL, facing),
		    -0.002f / ied, 1e-4f);
}

/* While the head turns (MouthState::turnWeight, session 15) the half widths take the head frame's midline as
 * on a turned face: dlib's p33 lags the mouth during a fast turn even facing the camera. mouthShiftX keeps p33. */
TEST(MouthMeasurements, ATurningHeadsHalfWidthsIgnoreDlibsNoseBase)
{
	const Landmarks neutral = genericLandmarks();
	const float ied = innerEyeDistanceM(neutral);
	Landmarks noseAside = neutral;
	noseAside.headM[33].x() += 0.002f;
	MouthState still{}, turning{}, half{};
	turning.turnWeight = 1.0f;
	half.turnWeight = 0.5f;
	auto moved = [&](Measurement k, const MouthState &s) { return measure(noseAside, k, s) - measure(neutral, k, s); };
	EXPECT_NEAR(moved(Measurement::HalfWidthL, still), -0.002f / ied, 1e-4f);
	EXPECT_NEAR(moved(Measurement::HalfWidthL, turning), 0.0f, 1e-5f);
	EXPECT_NEAR(moved(Measurement::HalfWidthR, turning), 0.0f, 1e-5f);
	EXPECT_NEAR(moved(Measurement::HalfWidthL, half), -0.001f / ied, 1e-4f);
	EXPECT_NEAR(moved(Measurement::MouthShiftX, turning), -0.002f / ied, 1e-4f);
	/* The larger of the turn and the yaw counts. */
	MouthState turnedSlowly{};
	turnedSlowly.yawWeight = 1.0f;
	turnedSlowly.turnWeight = 0.2f;
	EXPECT_NEAR(moved(Measurement::HalfWidthL, turnedSlowly), 0.0f, 1e-5f);
}
