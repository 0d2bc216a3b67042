/* The brow refiner on constructed images: a dark band on skin grey, moved and turned by known amounts. */
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "pipeline/face/brow_refiner.h"
#include "pipeline/face/generic_face.h"
#include "pipeline/face/measurements.h"
#include "tests/support/alloc_counter.h"

using namespace facekiosk::pipeline;

namespace {

constexpr int kWidth = 200, kHeight = 160;
constexpr float kSkin = 180.0f, kBrow = 70.0f;
constexpr float kBandPx = 5.0f;   /* the band's height below its upper edge */
constexpr float kBrowRowPx = 80.0f; /* dlib's brow points lie on this row (before turning) */
const Eigen::Vector2f kCentre(100.0f, 90.0f);

Eigen::Vector2f turn(const Eigen::Vector2f &p, float rollRad)
{
	const float c = std::cos(rollRad), s = std::sin(rollRad);
	const Eigen::Vector2f d = p - kCentre;
	return kCentre + Eigen::Vector2f(c * d.x() - s * d.y(), s * d.x() + c * d.y());
}

/* Landmarks of an upright face (inner eye distance 24 px), turned by rollRad about kCentre. */
LandmarkPoints faceLandmarks(float rollRad)
{
	LandmarkPoints p;
	for (auto &q : p)
		q = kCentre;
	p[36] = {60, 100};
	p[39] = {88, 100};
	p[42] = {112, 100};
	p[45] = {140, 100};
	for (int k = 0; k < 5; ++k) {
		p[size_t(17 + k)] = {60.0f + 8.0f * float(k), kBrowRowPx};
		p[size_t(22 + k)] = {108.0f + 8.0f * float(k), kBrowRowPx};
	}
	for (auto &q : p)
		q = turn(q, rollRad);
	return p;
}

/*
 * Skin grey with the brows as dark bands whose upper edge lies edgeShiftPx below kBrowRowPx (upright), the
 * whole picture turned by rollRad; each pixel is the mean of 8 x 8 sub-samples, so the edge is at sub-pixel.
 * leftBrow = false leaves the subject's left brow (image right) out.
 */
std::vector<uint8_t> browImage(float edgeShiftPx, float rollRad, bool leftBrow = true, float noise = 0.0f)
{
	std::vector<uint8_t> img(size_t(kWidth) * kHeight);
	std::mt19937 rng(7);
	std::normal_distribution<float> n(0.0f, 1.0f);
	constexpr int kSub = 8;
	for (int v = 0; v < kHeight; ++v)
		for (int u = 0; u < kWidth; ++u) {
			float sum = 0.0f;
			for (int a = 0; a < kSub; ++a)
				for (int b = 0; b < kSub; ++b) {
					const Eigen::Vector2f q(float(u) - 0.5f + (float(b) + 0.5f) / kSub,
								float(v) - 0.5f + (float(a) + 0.5f) / kSub);
					const Eigen::Vector2f up = turn(q, -rollRad); /* back to the upright face */
					const float s = up.y() - (kBrowRowPx + edgeShiftPx);
					const bool inX = (up.x() > 52.0f && up.x() < 96.0f) || (leftBrow && up.x() > 104.0f && up.x() < 148.0f);
					sum += inX && s >= 0.0f && s < kBandPx ? kBrow : kSkin;
				}
			const float g = sum / float(kSub * kSub) + noise * n(rng);
			img[size_t(v) * kWidth + u] = uint8_t(std::clamp(std::lround(g), 0l, 255l));
		}
	return img;
}

GrayView view(const std::vector<uint8_t> &img)
{
	return GrayView{img.data(), kWidth, kHeight, kWidth};
}

/* The point on the edge itself (the default places it dlib's mean offset below, tested apart). */
template <class Options = BrowRefinerOptions>
Options onEdge()
{
	Options o;
	o.edgeOffsetIed = 0.0f;
	return o;
}

} /* namespace */

TEST(BrowRefiner, FollowsTheBandToSubPixel)
{
	for (const float shift : {-3.6f, -2.25f, -0.7f, 0.0f, 0.4f, 1.3f, 3.1f}) {
		const auto img = browImage(shift, 0.0f, true, 1.5f);
		LandmarkPoints p = faceLandmarks(0.0f);
		BrowRefiner refiner(onEdge());
		EXPECT_EQ(refiner.refine(view(img), &p), 10) << shift;
		for (int i = 17; i <= 26; ++i) {
			EXPECT_NEAR(p[size_t(i)].y(), kBrowRowPx + shift, 0.2f) << "point " << i << ", band moved by " << shift;
			EXPECT_FLOAT_EQ(p[size_t(i)].x(), faceLandmarks(0.0f)[size_t(i)].x()) << i;
		}
	}
}

TEST(BrowRefiner, SearchesAlongTheTurnedFaceAxis)
{
	const float roll = 20.0f * std::numbers::pi_v<float> / 180.0f;
	const float shift = 1.8f;
	const auto img = browImage(shift, roll);
	LandmarkPoints p = faceLandmarks(roll);
	const LandmarkPoints dlib = p;
	BrowRefiner refiner(onEdge());
	EXPECT_EQ(refiner.refine(view(img), &p), 10);
	const Eigen::Vector2f down = turn(kCentre + Eigen::Vector2f(0, 1), roll) - kCentre;
	for (int i = 17; i <= 26; ++i) {
		const Eigen::Vector2f d = p[size_t(i)] - dlib[size_t(i)];
		EXPECT_NEAR(d.dot(down), shift, 0.2f) << i;
		EXPECT_NEAR(d.norm(), std::fabs(shift), 0.2f) << i; /* along the face's axis, not the image's */
	}
}

TEST(BrowRefiner, PlacesThePointTheOffsetBelowTheEdge)
{
	const float shift = -1.2f;
	const auto img = browImage(shift, 0.0f);
	LandmarkPoints p = faceLandmarks(0.0f);
	BrowRefinerOptions o;
	o.edgeOffsetIed = 0.06f;
	EXPECT_EQ(BrowRefiner(o).refine(view(img), &p), 10);
	const float iedPx = (p[42] - p[39]).norm();
	for (int i = 17; i <= 26; ++i)
		EXPECT_NEAR(p[size_t(i)].y(), kBrowRowPx + shift + 0.06f * iedPx, 0.2f) << i;
}

TEST(BrowRefiner, HairAboveTheBrowIsNotTheBrow)
{
	/* A dark fringe down to 4.5 px above the brow: its lower edge is dark above, skin below (the other sign). */
	const float shift = 0.8f;
	std::vector<uint8_t> img = browImage(shift, 0.0f, true, 1.0f);
	for (int v = 0; v < int(kBrowRowPx + shift - 4.5f); ++v)
		for (int u = 0; u < kWidth; ++u)
			img[size_t(v) * kWidth + u] = 40;
	LandmarkPoints p = faceLandmarks(0.0f);
	EXPECT_EQ(BrowRefiner(onEdge()).refine(view(img), &p), 10);
	for (int i = 17; i <= 26; ++i)
		EXPECT_NEAR(p[size_t(i)].y(), kBrowRowPx + shift, 0.2f) << i;
}

TEST(BrowRefiner, InnerEndsTakeTheirNeighboursShiftByItsWeight)
{
	/* Past the brows' heads (the glabella, a turned face's nose side) another edge lies 2.5 px lower, under
	 * the inner ends' strips only (21 at x 92, 22 at x 108, strips +-2.4 px): by the weight they keep to their brow. */
	const float shift = 0.6f, other = 2.5f;
	std::vector<uint8_t> img = browImage(shift, 0.0f, true, 1.0f);
	const std::vector<uint8_t> lower = browImage(shift + other, 0.0f, true, 1.0f);
	for (int v = 0; v < kHeight; ++v)
		for (const int u0 : {89, 105})
			for (int u = u0; u <= u0 + 6; ++u)
				img[size_t(v) * kWidth + size_t(u)] = lower[size_t(v) * kWidth + size_t(u)];
	for (const float weight : {1.0f, 0.5f, 0.0f}) {
		BrowRefinerOptions o = onEdge();
		o.innerEndNeighbourWeight = weight;
		LandmarkPoints p = faceLandmarks(0.0f);
		EXPECT_EQ(BrowRefiner(o).refine(view(img), &p), 10);
		for (int i = 17; i <= 26; ++i) {
			const bool inner = i == 21 || i == 22;
			EXPECT_NEAR(p[size_t(i)].y(), kBrowRowPx + shift + (inner ? (1.0f - weight) * other : 0.0f), 0.3f)
				<< "point " << i << ", neighbour weight " << weight;
		}
	}
}

TEST(BrowRefiner, NoBandKeepsDlibsPoints)
{
	const std::vector<uint8_t> img = browImage(0.0f, 0.0f, false, 2.0f);
	/* Plain skin, and a face with only its right brow (image left): no band, no move. */
	const std::vector<uint8_t> skin(size_t(kWidth) * kHeight, uint8_t(kSkin));
	for (const std::vector<uint8_t> *image : {&skin, &img}) {
		LandmarkPoints p = faceLandmarks(0.0f);
		const LandmarkPoints dlib = p;
		BrowRefiner refiner;
		const int moved = refiner.refine(view(*image), &p);
		for (int i = 22; i <= 26; ++i)
			EXPECT_EQ(p[size_t(i)], dlib[size_t(i)]) << "left brow point " << i;
		if (image == &skin) {
			EXPECT_EQ(moved, 0);
			EXPECT_EQ(p, dlib);
		} else {
			EXPECT_EQ(moved, 5); /* the right brow is there */
		}
	}
}

TEST(BrowRefiner, DisabledOrDegenerateEyesChangeNothing)
{
	const auto img = browImage(2.0f, 0.0f);
	LandmarkPoints p = faceLandmarks(0.0f);
	const LandmarkPoints dlib = p;
	BrowRefinerOptions off;
	off.enabled = false;
	EXPECT_EQ(BrowRefiner(off).refine(view(img), &p), 0);
	EXPECT_EQ(p, dlib);
	for (auto &q : p)
		q = kCentre; /* every point at one place: no eye line */
	const LandmarkPoints collapsed = p;
	EXPECT_EQ(BrowRefiner().refine(view(img), &p), 0);
	EXPECT_EQ(p, collapsed);
}

TEST(BrowRefiner, AllocatesNothing)
{
	const auto img = browImage(1.0f, 0.1f, true, 1.0f);
	BrowRefiner refiner;
	LandmarkPoints p = faceLandmarks(0.1f);
	facekiosk::test::AllocCounter counter;
	int moved = 0;
	for (int k = 0; k < 100; ++k) {
		LandmarkPoints q = p;
		moved += refiner.refine(view(img), &q);
	}
	EXPECT_EQ(counter.count(), 0u);
	EXPECT_EQ(moved, 1000);
}

TEST(BrowMeasurements, RigidReferenceIgnoresTheBridgeAndFollowsTheBrow)
{
	Landmarks lm;
	for (int i = 0; i < kLandmarkCount; ++i)
		lm.headM[size_t(i)] = genericFace68()[size_t(i)];
	const float ied = innerEyeDistanceM(lm);
	Measurements rest, bridgeDown, browUp;
	MeasurementDefinitions rigid, legacy;
	legacy.browRigidReference = false;
	ASSERT_TRUE(computeMeasurements(lm, &rest, 0.0f, rigid));
	/* The generic face reads the same against either reference (the priors hold). */
	Measurements restLegacy;
	ASSERT_TRUE(computeMeasurements(lm, &restLegacy, 0.0f, legacy));
	EXPECT_NEAR(rest[size_t(Measurement::BrowInnerL)], restLegacy[size_t(Measurement::BrowInnerL)], 1e-5f);
	EXPECT_NEAR(rest[size_t(Measurement::BrowEyeR)], restLegacy[size_t(Measurement::BrowEyeR)], 1e-5f);
	/* dlib drags p27 down when the eyes close: the rigid reference does not see it, p27 does. */
	Landmarks closed = lm;
	closed.headM[27].y() -= 0.0026f;
	ASSERT_TRUE(computeMeasurements(closed, &bridgeDown, 0.0f, rigid));
	EXPECT_NEAR(bridgeDown[size_t(Measurement::BrowInnerL)], rest[size_t(Measurement::BrowInnerL)], 1e-5f);
	ASSERT_TRUE(computeMeasurements(closed, &bridgeDown, 0.0f, legacy));
	EXPECT_NEAR(bridgeDown[size_t(Measurement::BrowInnerL)] - rest[size_t(Measurement::BrowInnerL)], 0.0026f / ied, 1e-4f);
	/* A raised inner brow reads as its rise. */
	Landmarks raised = lm;
	raised.headM[22].y() += 0.003f;
	ASSERT_TRUE(computeMeasurements(raised, &browUp, 0.0f, rigid));
	EXPECT_NEAR(browUp[size_t(Measurement::BrowInnerL)] - rest[size_t(Measurement::BrowInnerL)], 0.003f / ied, 1e-4f);
	EXPECT_NEAR(browUp[size_t(Measurement::BrowInnerR)], rest[size_t(Measurement::BrowInnerR)], 1e-5f);
}

/* On a turned face the far brow is measured against the head frame (browFarHeadWeight), the near one
 * against the nose: a nose that wanders moves the near brow's measurements only. */
TEST(BrowMeasurements, TheFarBrowOfATurnedFaceIgnoresTheNose)
{
	Landmarks lm;
	for (int i = 0; i < kLandmarkCount; ++i)
		lm.headM[size_t(i)] = genericFace68()[size_t(i)];
	Landmarks noseUp = lm;
	for (int i = 27; i <= 35; ++i)
		noseUp.headM[size_t(i)].y() += 0.003f;
	const MeasurementDefinitions defs;
	ASSERT_GT(defs.browFarHeadWeight, 0.0f);
	for (const int farSide : {+1, -1}) {
		SCOPED_TRACE(farSide > 0 ? "left brow far" : "right brow far");
		MouthState turned;
		turned.yawWeight = 1.0f;
		turned.farSide = farSide;
		Measurements rest, moved;
		ASSERT_TRUE(computeMeasurements(lm, &rest, 0.0f, defs, turned));
		ASSERT_TRUE(computeMeasurements(noseUp, &moved, 0.0f, defs, turned));
		const auto farInner = farSide > 0 ? Measurement::BrowInnerL : Measurement::BrowInnerR;
		const auto nearInner = farSide > 0 ? Measurement::BrowInnerR : Measurement::BrowInnerL;
		const auto farEye = farSide > 0 ? Measurement::BrowEyeL : Measurement::BrowEyeR;
		EXPECT_NEAR(moved[size_t(farInner)], rest[size_t(farInner)], 1e-5f);
		EXPECT_NEAR(moved[size_t(farEye)], rest[size_t(farEye)], 1e-5f);
		/* Half the nose tip's rise (browNoseTipWeight 0.5) lowers the near brow's reading. */
		EXPECT_LT(moved[size_t(nearInner)], rest[size_t(nearInner)] - 0.02f);
	}
	/* Facing the camera both brows follow the nose. */
	Measurements rest, moved;
	ASSERT_TRUE(computeMeasurements(lm, &rest, 0.0f, defs, MouthState{}));
	ASSERT_TRUE(computeMeasurements(noseUp, &moved, 0.0f, defs, MouthState{}));
	EXPECT_LT(moved[size_t(Measurement::BrowInnerL)], rest[size_t(Measurement::BrowInnerL)] - 0.02f);
	EXPECT_LT(moved[size_t(Measurement::BrowInnerR)], rest[size_t(Measurement::BrowInnerR)] - 0.02f);
}

/* On a turned face dlib drags p27 sideways with the near brow and the jaw; the near brow's sideways
 * reference comes from the inner eye corners instead (browNearEyeCornerWeight), so a brow that moves
 * inward reads as that move whatever p27 does, and an offset of the whole face changes nothing. */
TEST(BrowMeasurements, TheNearBrowOfATurnedFaceTakesItsSidewaysReferenceFromTheEyeCorners)
{
	Landmarks lm;
	for (int i = 0; i < kLandmarkCount; ++i)
		lm.headM[size_t(i)] = genericFace68()[size_t(i)];
	MouthState turned;
	turned.yawWeight = 1.0f;
	turned.farSide = +1; /* the left side away: the right brow (17-21) is the near one */
	const MeasurementDefinitions defs;
	ASSERT_GT(defs.browNearEyeCornerWeight, 0.0f);
	MeasurementDefinitions bridge = defs;
	bridge.browNearEyeCornerWeight = 0.0f;
	const auto eyeR = size_t(Measurement::BrowEyeR);
	auto measure = [&](const Landmarks &l, const MeasurementDefinitions &d) {
		Measurements m;
		EXPECT_TRUE(computeMeasurements(l, &m, 0.0f, d, turned));
		return m[eyeR];
	};
	/* The near brow lowered the dlib way: 2 mm inward, p27 dragged 2 mm with it. */
	Landmarks frown = lm;
	for (int i = 17; i <= 21; ++i)
		frown.headM[size_t(i)].x() += 0.002f;
	frown.headM[27].x() += 0.002f;
	EXPECT_LT(measure(frown, defs), measure(lm, defs) - 0.02f);
	EXPECT_NEAR(measure(frown, bridge), measure(lm, bridge), 0.01f);
	/* p27 alone dragged (an open jaw): nothing with the corners, a frown with p27. */
	Landmarks dragged = lm;
	dragged.headM[27].x() -= 0.002f;
	EXPECT_NEAR(measure(dragged, defs), measure(lm, defs), 1e-5f);
	EXPECT_LT(measure(dragged, bridge), measure(lm, bridge) - 0.02f);
	/* The whole face 2 mm sideways (a turned face's lift offset) changes nothing. */
	Landmarks shifted = lm;
	for (auto &p : shifted.headM)
		p.x() += 0.002f;
	EXPECT_NEAR(measure(shifted, defs), measure(lm, defs), 1e-5f);
	/* Facing the camera the reference is p27's, as before. */
	turned.yawWeight = 0.0f;
	EXPECT_NEAR(measure(dragged, defs), measure(dragged, bridge), 1e-6f);
}

namespace {

/* Skin grey with each eye a dark region (lashes and iris, or a closed lid's lash line) below its upper
 * lid's edge at rightEdgeRow / leftEdgeRow (image rows; < 0: that eye has no edge). */
std::vector<uint8_t> eyeImage(float rightEdgeRow, float rightDarkPx, float leftEdgeRow, float leftDarkPx)
{
	std::vector<uint8_t> img(size_t(kWidth) * kHeight, uint8_t(kSkin));
	auto paint = [&](int x0, int x1, float edge, float dark) {
		if (edge < 0.0f)
			return;
		for (int v = 0; v < kHeight; ++v)
			for (int u = x0; u < x1; ++u) {
				/* The row's share of [edge, edge + dark): the edge at sub-pixel. */
				const float top = std::max(float(v) - 0.5f, edge), bottom = std::min(float(v) + 0.5f, edge + dark);
				const float share = std::clamp(bottom - top, 0.0f, 1.0f);
				img[size_t(v) * kWidth + u] = uint8_t(std::lround(kSkin + share * (kBrow - kSkin)));
			}
	};
	paint(62, 88, rightEdgeRow, rightDarkPx);
	paint(112, 138, leftEdgeRow, leftDarkPx);
	return img;
}

/* dlib's upper-lid points on row 98 for both eyes. */
LandmarkPoints eyeLandmarks()
{
	LandmarkPoints p = faceLandmarks(0.0f);
	p[37] = {70, 98};
	p[38] = {78, 98};
	p[43] = {122, 98};
	p[44] = {130, 98};
	return p;
}

} /* namespace */

/* dlib shut both lids' points half-way; the right eye is open (its lid's edge 3.4 px higher), the left
 * closed (a lash line 2.6 px lower): each lid goes to its own eye's edge. */
TEST(LidRefiner, EachEyesLidGoesToItsOwnEdge)
{
	const auto img = eyeImage(94.6f, 8.0f, 100.6f, 2.0f);
	LandmarkPoints p = eyeLandmarks();
	LidRefiner refiner(onEdge<LidRefinerOptions>());
	EXPECT_EQ(refiner.refine(view(img), &p), 4);
	for (int i : {37, 38})
		EXPECT_NEAR(p[size_t(i)].y(), 94.6f, 0.35f) << i;
	for (int i : {43, 44})
		EXPECT_NEAR(p[size_t(i)].y(), 100.6f, 0.35f) << i;
	EXPECT_FLOAT_EQ(p[37].x(), 70.0f); /* moved along the face's up axis only */
	EXPECT_NEAR(refiner.shiftsPx()[0], 3.4f, 0.35f); /* along the face's up axis */
}

TEST(LidRefiner, AnEyeWithoutAnEdgeKeepsItsPointsAndTheOffsetPlacesBelow)
{
	const auto img = eyeImage(-1.0f, 0.0f, 95.0f, 8.0f);
	LandmarkPoints p = eyeLandmarks();
	LidRefinerOptions o = onEdge<LidRefinerOptions>();
	o.edgeOffsetIed = 0.05f; /* 1.2 px at this face's 24 px */
	LidRefiner refiner(o);
	EXPECT_EQ(refiner.refine(view(img), &p), 2);
	EXPECT_FLOAT_EQ(p[37].y(), 98.0f);
	EXPECT_FLOAT_EQ(p[38].y(), 98.0f);
	EXPECT_NEAR(p[43].y(), 96.2f, 0.35f);
	EXPECT_NEAR(p[44].y(), 96.2f, 0.35f);
}

/* An open eye's white above its lower lid is a second edge of the lid's polarity, lower down: the lid's is
 * the uppermost one with topmostShare of the strongest, even when the white's is stronger. */
TEST(LidRefiner, TheUppermostEdgeIsTheLidsNotTheEyeWhitesBelowIt)
{
	auto img = eyeImage(94.6f, 3.0f, -1.0f, 0.0f); /* lashes 94.6-97.6, then the white, then */
	for (int v = 101; v < 104; ++v)                /* the lower lid's dark rim, darker than the lashes */
		for (int u = 62; u < 88; ++u)
			img[size_t(v) * kWidth + u] = uint8_t(kBrow - 40.0f);
	LandmarkPoints p = eyeLandmarks();
	LidRefiner uppermost(onEdge<LidRefinerOptions>());
	EXPECT_EQ(uppermost.refine(view(img), &p), 2);
	EXPECT_NEAR(p[37].y(), 94.6f, 0.35f);
	LidRefinerOptions strongest = onEdge<LidRefinerOptions>();
	strongest.topmostShare = 0.0f;
	p = eyeLandmarks();
	LidRefiner(strongest).refine(view(img), &p);
	EXPECT_NEAR(p[37].y(), 100.5f, 0.35f); /* the rim's edge (row 101 begins at 100.5): why the share exists */
}

TEST(LidRefiner, DisabledChangesNothingAndAllocatesNothing)
{
	const auto img = eyeImage(94.6f, 8.0f, 100.6f, 2.0f);
	LandmarkPoints p = eyeLandmarks();
	LidRefinerOptions disabled;
	disabled.enabled = false;
	LidRefiner off(disabled);
	EXPECT_EQ(off.refine(view(img), &p), 0);
	EXPECT_FLOAT_EQ(p[43].y(), 98.0f);
	LidRefiner refiner(onEdge<LidRefinerOptions>());
	facekiosk::test::AllocCounter counter;
	const int moved = refiner.refine(view(img), &p);
	EXPECT_EQ(counter.count(), 0u);
	EXPECT_EQ(moved, 4);
}

/* With a person's offsets the edge's mean place against dlib's point is taken off: the first frame leaves
 * dlib's points where they are, and a lid that then closes by 6 px moves them by that much, less the
 * small share of the move that the mean has learnt. */
TEST(LidRefiner, APersonsOwnOffsetIsLearntAndAMoveStillReads)
{
	LidRefiner refiner; /* the defaults: offsetRate 0.01 */
	LidOffsets offsets;
	LandmarkPoints p = eyeLandmarks();
	EXPECT_EQ(refiner.refine(view(eyeImage(94.6f, 8.0f, 94.6f, 8.0f)), &p, &offsets), 4);
	EXPECT_NEAR(p[37].y(), 98.0f, 1e-3f);
	EXPECT_NEAR(p[43].y(), 98.0f, 1e-3f);
	EXPECT_NEAR(offsets.meanIed[0], 3.4f / 24.0f, 0.02f); /* the edge above dlib's point, ied */
	EXPECT_EQ(offsets.frames[1], 1);
	for (int i = 0; i < 200; ++i) { /* the open eyes for a while: the mean settles at a rate of 0.01 */
		p = eyeLandmarks();
		refiner.refine(view(eyeImage(94.6f, 8.0f, 94.6f, 8.0f)), &p, &offsets);
	}
	p = eyeLandmarks(); /* dlib keeps both lids open; the left one has closed (its lash line 6 px lower) */
	refiner.refine(view(eyeImage(94.6f, 8.0f, 100.6f, 2.0f)), &p, &offsets);
	EXPECT_NEAR(p[37].y(), 98.0f, 0.35f);
	EXPECT_NEAR(p[43].y(), 98.0f + 6.0f * 0.99f, 0.35f);
}

namespace {

/* `frames` frames with both eyes open, or with the left one shut (its lash line 6 px below the open lid's
 * edge); dlib's points stay open. \return the last frame's refined points */
LandmarkPoints refineFrames(LidRefiner &refiner, LidOffsets &offsets, int frames, bool leftShut,
			    const std::array<float, 2> &lastBlink = {})
{
	LandmarkPoints p{};
	for (int i = 0; i < frames; ++i) {
		p = eyeLandmarks();
		refiner.refine(view(leftShut ? eyeImage(94.6f, 8.0f, 100.6f, 2.0f) : eyeImage(94.6f, 8.0f, 94.6f, 8.0f)), &p,
			       &offsets, lastBlink);
	}
	return p;
}

/* 100 frames with both eyes open, then a wink of the left eye held for 90, with `lastBlink` as the
 * estimator's weights during it. */
struct HeldWink {
	LidRefiner refiner;
	float openMeanIed = 0.0f; /* the left eye's mean offset before the wink */
	LidOffsets offsets;       /* after it */
	LandmarkPoints last{};    /* the wink's last refined points */
};

HeldWink holdWink(const LidRefinerOptions &o, const std::array<float, 2> &lastBlink = {})
{
	HeldWink w{LidRefiner(o)};
	refineFrames(w.refiner, w.offsets, 100, false);
	w.openMeanIed = w.offsets.meanIed[1];
	w.last = refineFrames(w.refiner, w.offsets, 90, true, lastBlink);
	return w;
}

} /* namespace */

/* A wink held for 3 s (90 frames, the left lid's edge 6 px = 0.25 ied below its open place): unclamped, the
 * left eye's mean offset follows it a long way; clamped at 0.03 ied it moves at most 90 x 0.01 x 0.03 ied,
 * so the open eye afterwards sits where it did before the wink. The right eye stays open throughout. */
TEST(LidRefiner, AClampedOffsetIsNotPulledByAHeldWink)
{
	for (const float clampIed : {0.0f, 0.03f}) {
		SCOPED_TRACE(testing::Message() << "clamp " << clampIed);
		LidRefinerOptions o;
		o.offsetGateIed = clampIed;
		const HeldWink w = holdWink(o);
		const LidOffsets &offsets = w.offsets;
		const float drift = std::fabs(offsets.meanIed[1] - w.openMeanIed);
		if (clampIed > 0.0f) {
			EXPECT_LE(drift, 90 * o.offsetRate * clampIed + 1e-4f);
		} else {
			EXPECT_GT(drift, 0.05f); /* 0.25 ied x (1 - 0.99^90) = 0.15 */
		}
		EXPECT_NEAR(offsets.meanIed[0], 3.4f / 24.0f, 0.02f);
	}
}

/* The same held wink, reported by the estimator (the left eye's last eyeBlink 0.8): the left eye's mean
 * offset does not move while the blink weight is above closingBlinkWeight (0.3, the default), and learns
 * again once it falls; 0 lets every frame teach. The right eye, open, learns throughout. */
TEST(LidRefiner, AClosingEyeDoesNotTeachItsOffset)
{
	for (const float closing : {0.0f, 0.3f}) {
		SCOPED_TRACE(testing::Message() << "closingBlinkWeight " << closing);
		LidRefinerOptions o;
		o.closingBlinkWeight = closing;
		HeldWink w = holdWink(o, {0.0f, 0.8f});
		LidOffsets &offsets = w.offsets;
		const float openMean = w.openMeanIed;
		const LandmarkPoints &p = w.last;
		if (closing > 0.0f) {
			EXPECT_NEAR(offsets.meanIed[1], openMean, 1e-6f);
			EXPECT_NEAR(p[43].y(), 98.0f + 6.0f, 0.35f); /* the wink still reads in full */
		} else {
			EXPECT_GT(std::fabs(offsets.meanIed[1] - openMean), 0.05f);
		}
		EXPECT_NEAR(offsets.meanIed[0], 3.4f / 24.0f, 0.02f);
		refineFrames(w.refiner, offsets, 1, true, {0.0f, 0.0f}); /* open again: the frames teach */
		if (closing > 0.0f) {
			EXPECT_NE(offsets.meanIed[1], openMean);
		}
	}
}
