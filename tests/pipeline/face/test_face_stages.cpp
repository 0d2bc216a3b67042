/* Unit tests of the face pipeline's stages on inputs constructed here. */
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "pipeline/face/crosstalk.h"
#include "pipeline/face/expression.h"
#include "pipeline/face/generic_face.h"
#include "pipeline/face/head_segmenter.h"
#include "pipeline/face/icp.h"
#include "pipeline/face/measurements.h"
#include "pipeline/face/sample_set.h"
#include "tests/pipeline/face/synthetic_scene.h"

using namespace facekiosk::pipeline;
using facekiosk::test::SceneHead;

namespace {

constexpr float kDeg = std::numbers::pi_v<float> / 180.0f;

float angleBetweenDeg(const Eigen::Matrix3f &a, const Eigen::Matrix3f &b)
{
	return Eigen::AngleAxisf(a * b.transpose()).angle() / kDeg;
}

} /* namespace */

TEST(HeadSegmenter, TwoHeadsInFrontOfAWall)
{
	const ColorIntrinsics K;
	std::vector<SceneHead> heads = {{FacePose::fromEuler(0, 0, 0, {-0.25f, 0.0f, 0.9f})},
					{FacePose::fromEuler(0.2f, 0, 0, {0.3f, 0.05f, 1.3f})}};
	std::vector<uint16_t> depth;
	facekiosk::test::renderDepth(heads, K, 640, 480, 2600, &depth);
	HeadSegmenter seg;
	ASSERT_EQ(seg.configure(640, 480), 0);
	std::array<HeadRegion, 8> out;
	const int n = seg.segment(depth.data(), K, out);
	ASSERT_EQ(n, 2);
	/* the wall is background: the K-means split lies between the heads and the wall */
	EXPECT_GT(seg.foregroundLimitMm(), 1400.0f);
	EXPECT_LT(seg.foregroundLimitMm(), 2600.0f);
	for (const SceneHead &h : heads) {
		bool found = false;
		for (int i = 0; i < n; ++i) {
			const Eigen::Vector3f d = out[size_t(i)].centroidM - h.pose.translationM;
			found |= std::fabs(d.x()) < 0.03f && std::fabs(d.y() - 0.015f) < 0.04f && d.z() < 0.0f && d.z() > -0.11f;
		}
		EXPECT_TRUE(found) << "head at " << h.pose.translationM.transpose();
	}
}

TEST(HeadSegmenter, HeadIsCutFromTheTorso)
{
	const ColorIntrinsics K;
	std::vector<SceneHead> heads = {{FacePose::fromEuler(0, 0, 0, {0.0f, 0.05f, 1.0f}), true, true}};
	std::vector<uint16_t> depth;
	facekiosk::test::renderDepth(heads, K, 640, 480, 0, &depth);
	HeadSegmenter seg;
	ASSERT_EQ(seg.configure(640, 480), 0);
	std::array<HeadRegion, 8> out;
	ASSERT_EQ(seg.segment(depth.data(), K, out), 1);
	/* the head box ends about 24 cm below the crown, not at the torso's bottom edge */
	const float bottomM = -(out[0].box.y1 - K.cy) * 1.0f / K.fy;
	EXPECT_GT(bottomM, 0.05f + 0.13f - 0.27f);
	EXPECT_LT(out[0].box.width() * 1.0f / K.fx, 0.4f);
}

TEST(HeadSegmenter, NoDepthNoHeads)
{
	std::vector<uint16_t> depth(640 * 480, 0);
	HeadSegmenter seg;
	ASSERT_EQ(seg.configure(640, 480), 0);
	std::array<HeadRegion, 4> out;
	EXPECT_EQ(seg.segment(depth.data(), ColorIntrinsics{}, out), 0);
}

/* (use the grid, point-to-plane) */
class IcpTest : public ::testing::TestWithParam<std::tuple<bool, bool>>
{
};

TEST_P(IcpTest, RecoversAKnownPose)
{
	IcpOptions o;
	o.useGrid = std::get<0>(GetParam());
	o.pointToPlane = std::get<1>(GetParam());
	const std::vector<Eigen::Vector3f> model = makeGenericHeadModel(0.003f);
	NearestReference ref;
	ASSERT_EQ(ref.build(model, o), 0);
	const FacePose truth = FacePose::fromEuler(8 * kDeg, -5 * kDeg, 3 * kDeg, {0.02f, -0.01f, 0.9f});
	std::mt19937 rng(1);
	std::normal_distribution<float> noise(0.0f, 0.001f);
	std::vector<Eigen::Vector3f> data;
	for (size_t i = 0; i < model.size(); i += 7)
		data.push_back(truth.rotation * model[i] + truth.translationM +
			       Eigen::Vector3f(noise(rng), noise(rng), noise(rng)));
	FacePose pose; /* warm start: the previous frame, a few degrees and a centimetre away */
	pose.rotation = Eigen::Matrix3f::Identity();
	pose.translationM = truth.translationM + Eigen::Vector3f(0.01f, 0.005f, -0.005f);
	const IcpResult r = alignIcp(data, ref, o.pointToPlane ? 15 : 200, 0.03f, o, &pose);
	EXPECT_GT(r.inliers, int(data.size()) * 9 / 10);
	/* point-to-point (the paper's step) slides slowly along the head's near-symmetric directions */
	const float tolDeg = o.pointToPlane ? 2.0f : 4.0f;
	EXPECT_LT(angleBetweenDeg(pose.rotation, truth.rotation), tolDeg);
	EXPECT_LT((pose.translationM - truth.translationM).norm(), 0.005f);
	EXPECT_NEAR(pose.yawRad() / kDeg, 8.0f, tolDeg);
	EXPECT_NEAR(pose.pitchRad() / kDeg, -5.0f, tolDeg);
	EXPECT_NEAR(pose.rollRad() / kDeg, 3.0f, tolDeg);
}

INSTANTIATE_TEST_SUITE_P(GridAndFlann, IcpTest,
			 ::testing::Values(std::make_tuple(true, true), std::make_tuple(false, true), std::make_tuple(true, false)));

/* An open jaw against the person's own first frame (IcpOptions::robustScaleM): the chin's points move by
 * a centimetre, the rest of the head not at all. Equal weights tilt the whole head towards the chin. */
TEST(IcpRobust, AnOpenJawDoesNotTiltTheHead)
{
	const std::vector<Eigen::Vector3f> model = makeGenericHeadModel(0.003f);
	const FacePose truth = FacePose::fromEuler(20 * kDeg, 0, 0, {0.0f, 0.0f, 0.9f});
	std::vector<Eigen::Vector3f> data;
	for (size_t i = 0; i < model.size(); i += 5) {
		Eigen::Vector3f p = model[i];
		if (p.y() < -0.045f) /* below the mouth: the jaw drops and swings back */
			p += Eigen::Vector3f(0.0f, -0.010f, 0.004f) * std::min(1.0f, (-0.045f - p.y()) / 0.02f);
		data.push_back(truth.rotation * p + truth.translationM);
	}
	auto errorDeg = [&](float robustScaleM) {
		IcpOptions o;
		o.robustScaleM = robustScaleM;
		NearestReference ref;
		EXPECT_EQ(ref.build(model, o), 0);
		FacePose pose = truth; /* tracking: warm-started at the last frame's pose */
		pose.translationM += Eigen::Vector3f(0.002f, -0.001f, 0.0f);
		alignIcp(data, ref, 10, o.rejectDistanceM, o, &pose);
		return angleBetweenDeg(pose.rotation, truth.rotation);
	};
	const float robust = errorDeg(IcpOptions{}.robustScaleM), equal = errorDeg(0.0f);
	std::printf("rotation error: robust %.2f deg, equal weights %.2f deg\n", robust, equal);
	/* Measured 0.80 against 1.92 deg (the points just below the mouth move by less than the scale). */
	EXPECT_LT(robust, 1.0f);
	EXPECT_LT(robust, 0.6f * equal);
}

TEST(FacePose, EulerRoundTripAndConvention)
{
	const FacePose p = FacePose::fromEuler(0.3f, -0.2f, 0.1f, {0, 0, 1});
	EXPECT_NEAR(p.yawRad(), 0.3f, 1e-5f);
	EXPECT_NEAR(p.pitchRad(), -0.2f, 1e-5f);
	EXPECT_NEAR(p.rollRad(), 0.1f, 1e-5f);
	/* yaw > 0 turns the nose (head -z) towards the image's right (+x) */
	const Eigen::Vector3f nose = FacePose::fromEuler(0.3f, 0, 0, {0, 0, 1}).rotation * Eigen::Vector3f(0, 0, -1);
	EXPECT_GT(nose.x(), 0.2f);
	/* pitch > 0 lifts the nose */
	EXPECT_GT((FacePose::fromEuler(0, 0.3f, 0, {0, 0, 1}).rotation * Eigen::Vector3f(0, 0, -1)).y(), 0.2f);
	/* roll > 0 tips the top of the head towards the image's right */
	EXPECT_GT((FacePose::fromEuler(0, 0, 0.3f, {0, 0, 1}).rotation * Eigen::Vector3f(0, 1, 0)).x(), 0.2f);
}

TEST(SampleSet, WeightFromEquations4And5)
{
	/* w_t = 1 - |0.9 - 0.5| * 0.2 = 0.92; w_R = cos(25 deg)^0.5 = 0.95200 */
	EXPECT_NEAR(sampleWeight(0.9f, std::cos(25 * kDeg)), 0.92f * 0.952001f, 1e-4f);
	EXPECT_NEAR(sampleWeight(0.5f, 1.0f), 1.0f, 1e-6f);
	EXPECT_EQ(sampleWeight(0.5f, -0.5f), 0.0f);
}

TEST(SampleSet, CompensationSamples)
{
	/* w = 0.8: sigma = -ln 0.8 = 0.223144; offset = sigma * sqrt(2 ln 8) = 0.455070 */
	EXPECT_NEAR(compensationOffset(0.8f, -std::log(0.8f)), 0.455070f, 1e-4f);
	EXPECT_LT(compensationOffset(0.3f, 1.0f), 0.0f); /* w < 1/3: no solution */
	SampleSetOptions o;
	o.compensationScale = 1.0f;
	SampleSet s;
	s.configure(o);
	s.add(1.0f, 0.8f);
	ASSERT_EQ(s.samples().size(), 3u);
	EXPECT_NEAR(s.samples()[0].value, 1.0f - 0.455070f, 1e-4f);
	EXPECT_NEAR(s.samples()[0].weight, 0.1f, 1e-6f);
	EXPECT_NEAR(s.samples()[1].weight, 0.8f, 1e-6f);
	EXPECT_NEAR(s.samples()[2].value, 1.0f + 0.455070f, 1e-4f);
	s.add(2.0f, 0.3f); /* invalid: dropped */
	EXPECT_EQ(s.samples().size(), 3u);
	s.add(2.0f, 1.0f); /* w = 1: sigma = 0, no compensation */
	EXPECT_EQ(s.samples().size(), 4u);
}

TEST(SampleSet, MergingKeepsTheSizeFixed)
{
	SampleSetOptions o;
	o.capacity = 3;
	o.compensation = false;
	SampleSet s;
	s.configure(o);
	for (float v : {1.0f, 2.0f, 3.0f})
		s.insert(v, 1.0f);
	s.insert(2.4f, 1.0f); /* nearest is 2 (0.4 < 0.6): v3 = (2 + 2.4) / 2, w3 = 2 (eq. 6, 7) */
	ASSERT_EQ(s.samples().size(), 3u);
	EXPECT_FLOAT_EQ(s.samples()[1].value, 2.2f);
	EXPECT_FLOAT_EQ(s.samples()[1].weight, 2.0f);
	s.insert(3.5f, 3.0f); /* merges with 3: (3 + 10.5) / 4 = 3.375 */
	EXPECT_FLOAT_EQ(s.samples()[2].value, 3.375f);
	EXPECT_FLOAT_EQ(s.samples()[2].weight, 4.0f);
	EXPECT_DOUBLE_EQ(s.totalWeight(), 7.0);
}

TEST(SampleSet, FifoWhenMergingIsOff)
{
	SampleSetOptions o;
	o.capacity = 3;
	o.compensation = false;
	o.merging = false;
	SampleSet s;
	s.configure(o);
	for (float v : {5.0f, 1.0f, 3.0f, 2.0f}) /* the oldest (5) goes */
		s.insert(v, 1.0f);
	ASSERT_EQ(s.samples().size(), 3u);
	EXPECT_FLOAT_EQ(s.samples()[0].value, 1.0f);
	EXPECT_FLOAT_EQ(s.samples()[1].value, 2.0f);
	EXPECT_FLOAT_EQ(s.samples()[2].value, 3.0f);
}

TEST(Range, UnidirectionalDropsIsolatedExtremes)
{
	std::vector<Sample> s;
	for (int i = 0; i < 20; ++i)
		s.push_back({float(i), 1.0f});
	s.push_back({40.0f, 0.3f}); /* a light outlier beyond a gap of 21 > 1% of the width 40 */
	RangeOptions o; /* k = 3%: 0.609 of 20.3 weight: one full sample reaches it, the outlier does not */
	const UniRange r = estimateUnidirectional(s, o);
	ASSERT_TRUE(r.valid);
	EXPECT_FLOAT_EQ(r.min, 0.0f);
	EXPECT_FLOAT_EQ(r.max, 19.0f);
	EXPECT_FLOAT_EQ(unidirectionalWeight(9.5f, r), 0.5f);

	/* a lone low sample of small weight before a dense run: the gap restarts the count */
	std::vector<Sample> t = {{-5.0f, 0.1f}, {0.0f, 1.0f}, {0.01f, 1.0f}, {0.02f, 1.0f}, {1.0f, 1.0f}};
	o.stopWeightFraction = 0.3f; /* 1.23 of 4.1 */
	o.maxScanFraction = 1.0f;
	const UniRange q = estimateUnidirectional(t, o);
	EXPECT_FLOAT_EQ(q.min, 0.0f);
}

TEST(Range, BidirectionalMergesToThree)
{
	/* hand-merged: (0, .1) -> .05 w2; (1, 1.1) -> 1.05 w2; (.05 w2, .2) -> .1 w3 */
	std::vector<Sample> s = {{0.0f, 1}, {0.1f, 1}, {0.2f, 1}, {1.0f, 1}, {1.1f, 1}, {2.0f, 1}};
	std::vector<Sample> scratch(s.size());
	const BiRange r = estimateBidirectional(s, scratch);
	ASSERT_TRUE(r.valid);
	EXPECT_NEAR(r.min, 0.1f, 1e-6f);
	EXPECT_NEAR(r.rest, 1.05f, 1e-6f);
	EXPECT_NEAR(r.max, 2.0f, 1e-6f);
	EXPECT_NEAR(bidirectionalWeight(1.5f, r), 0.45f / 0.95f, 1e-5f);
	EXPECT_NEAR(bidirectionalWeight(0.575f, r), -0.5f, 1e-5f);
}

namespace {

Landmarks frontalLandmarks(float mouthOpenM)
{
	Landmarks lm;
	const auto &f = genericFace68();
	for (int i = 0; i < kLandmarkCount; ++i) {
		lm.headM[size_t(i)] = f[size_t(i)];
		if ((i >= 55 && i <= 59) || i >= 65)
			lm.headM[size_t(i)].y() -= mouthOpenM;
	}
	lm.valid = true;
	return lm;
}

} /* namespace */

TEST(Measurements, NormalisedByInnerEyeDistance)
{
	Measurements m{};
	ASSERT_TRUE(computeMeasurements(frontalLandmarks(0.0f), &m));
	const auto &f = genericFace68();
	const float w = (f[39] - f[42]).head<2>().norm();
	EXPECT_NEAR(m[size_t(Measurement::MouthWidth)], (f[48] - f[54]).head<2>().norm() / w, 1e-5f);
	EXPECT_NEAR(m[size_t(Measurement::EyelidL)], m[size_t(Measurement::EyelidR)], 1e-5f); /* symmetric face */
	Measurements open{};
	ASSERT_TRUE(computeMeasurements(frontalLandmarks(0.02f), &open));
	EXPECT_NEAR(open[size_t(Measurement::MouthOpen)] - m[size_t(Measurement::MouthOpen)], 0.02f / w, 1e-4f);
}

/* A face whose mouth and nose base sit 3 mm lower than the generic face's (session 12): turned (the
 * head-frame references in full), it measures as it does facing the camera only against its own places. */
TEST(Measurements, ATurnedFaceIsMeasuredAgainstItsOwnPlaces)
{
	Landmarks lm = frontalLandmarks(0.0f);
	for (int i = 31; i < kLandmarkCount; ++i)
		if (i < 36 || i >= 48)
			lm.headM[size_t(i)].y() -= 0.003f;
	const std::array<Eigen::Vector3f, kLandmarkCount> own = lm.headM;
	MeasurementDefinitions defs;
	MouthState facing, turned;
	turned.yawWeight = 1.0f;
	Measurements front{}, generic{}, personal{};
	ASSERT_TRUE(computeMeasurements(lm, &front, 0.0f, defs, facing));
	ASSERT_TRUE(computeMeasurements(lm, &generic, 0.0f, defs, turned));
	ASSERT_TRUE(computeMeasurements(lm, &personal, 0.0f, defs, turned, &own));
	const float ied = innerEyeDistanceM(lm);
	for (Measurement k : {Measurement::CornerL, Measurement::CornerR, Measurement::UpperLipL, Measurement::UpperLipR,
			      Measurement::HalfWidthL, Measurement::HalfWidthR, Measurement::EyelidL}) {
		EXPECT_NEAR(personal[size_t(k)], front[size_t(k)], 1e-5f) << int(k);
	}
	/* Against the generic face's places the corners read 3 mm lower turned than facing (a frown), and the
	 * upper lip 3 mm further below the nose. */
	EXPECT_NEAR(generic[size_t(Measurement::CornerL)] - front[size_t(Measurement::CornerL)], 0.003f / ied, 2e-4f);
	EXPECT_NEAR(generic[size_t(Measurement::UpperLipL)] - front[size_t(Measurement::UpperLipL)], 0.003f / ied, 2e-4f);
}

namespace {

/* 10 s of a person: mostly neutral, opening the mouth now and then. */
struct JawTraining {
	ExpressionEstimator e;
	Measurements closed{}, open{};
	const size_t jaw = *blendshapeIndex("jawOpen");
	explicit JawTraining(const ExpressionOptions &options = {})
	{
		e.configure(options);
		EXPECT_TRUE(computeMeasurements(frontalLandmarks(0.0f), &closed));
		EXPECT_TRUE(computeMeasurements(frontalLandmarks(0.03f), &open));
		for (int i = 0; i < 300; ++i)
			e.update(i % 10 < 7 ? closed : open, 0.9f);
	}
};

} /* namespace */

TEST(Expression, JawOpenFollowsTheMouthAndResetForgets)
{
	JawTraining t;
	auto &[e, closed, open, jaw] = t;
	for (int i = 0; i < 5; ++i)
		e.update(closed, 0.9f);
	EXPECT_LT(e.weights()[jaw], 0.1f);
	for (int i = 0; i < 5; ++i)
		e.update(open, 0.9f);
	EXPECT_GT(e.weights()[jaw], 0.8f);
	e.reset();
	EXPECT_EQ(e.weights()[jaw], 0.0f);
	EXPECT_EQ(e.sampleSet(Measurement::MouthOpen).samples().size(), 0u);
}

TEST(Expression, HeldMeasurementsKeepTheirWeightAndAddNoSamples)
{
	JawTraining t;
	auto &[e, closed, open, jaw] = t;
	for (int i = 0; i < 5; ++i)
		e.update(open, 0.9f);
	const float before = e.weights()[jaw];
	ASSERT_GT(before, 0.8f);
	const double weightBefore = e.sampleSet(Measurement::MouthOpen).totalWeight();
	/* An occluder over the face: what dlib reports there (here: a closed mouth) must not move the weight. */
	for (int i = 0; i < ExpressionOptions{}.occlusionHoldFrames - 1; ++i) /* within the hold (then it relaxes) */
		e.update(closed, 0.9f, kAllMeasurements);
	EXPECT_NEAR(e.weights()[jaw], before, 0.01f); /* the output smoothing still settles */
	EXPECT_EQ(e.sampleSet(Measurement::MouthOpen).totalWeight(), weightBefore);
	/* Only the mouth opening held: it keeps its value while the others update. */
	e.update(closed, 0.9f, 1u << int(Measurement::MouthOpen));
	EXPECT_NEAR(e.weights()[jaw], before, 0.01f); /* the output smoothing still settles */
	for (int i = 0; i < 5; ++i)
		e.update(closed, 0.9f);
	EXPECT_LT(e.weights()[jaw], 0.1f);
}

/* A hand kept over the face: after the hold the weights relax to rest, or with occlusionRelaxFrames 0
 * hold for as long as the occlusion lasts. Either way the occluded frames add no samples. */
TEST(Expression, ALongOcclusionRelaxesTowardsRest)
{
	for (const float relaxFrames : {6.0f, 0.0f}) {
		SCOPED_TRACE(relaxFrames > 0.0f ? "relaxing" : "holding (before session 6)");
		ExpressionOptions o;
		o.occlusionRelaxFrames = relaxFrames;
		JawTraining t(o);
		auto &[e, closed, open, jaw] = t;
		for (int i = 0; i < 5; ++i)
			e.update(open, 0.9f);
		const float before = e.weights()[jaw];
		ASSERT_GT(before, 0.8f);
		for (int i = 0; i < o.occlusionHoldFrames; ++i)
			e.update(closed, 0.9f, kAllMeasurements);
		EXPECT_NEAR(e.weights()[jaw], before, 0.01f); /* bridged: a hand passing in front */
		/* 0.67 s more behind the hand */
		for (int i = 0; i < 20; ++i)
			e.update(closed, 0.9f, kAllMeasurements);
		if (relaxFrames > 0.0f)
			EXPECT_LT(e.weights()[jaw], 0.1f);
		else
			EXPECT_NEAR(e.weights()[jaw], before, 0.01f);
		/* Held again after a visible frame: the hold starts anew. */
		for (int i = 0; i < 5; ++i)
			e.update(open, 0.9f);
		for (int i = 0; i < o.occlusionHoldFrames; ++i)
			e.update(closed, 0.9f, kAllMeasurements);
		EXPECT_GT(e.weights()[jaw], 0.8f);
	}
}

/* A one-frame landmark outlier (both lids jumping closed for one frame: distance.json frame 382 read
 * eyeBlink_R 0.50) is dropped by the median or the jump deferral; an opening held two frames or more still
 * reads, one frame late at most. */
TEST(Expression, ASingleFrameSpikeIsDroppedAndAHeldChangeStillReads)
{
	struct Mode {
		const char *name;
		bool median;
		float jumpSigmas;
	};
	for (const Mode mode : {Mode{"off", false, 0.0f}, Mode{"median", true, 0.0f}, Mode{"jump", false, 6.0f}}) {
		SCOPED_TRACE(mode.name);
		ExpressionOptions o;
		o.spikeMedian = mode.median;
		o.spikeJumpSigmas = mode.jumpSigmas;
		JawTraining t(o);
		auto &[e, closed, open, jaw] = t;
		for (int i = 0; i < 10; ++i)
			e.update(closed, 0.9f);
		e.update(open, 0.9f); /* one frame open, then closed again */
		const float spike = e.weights()[jaw];
		e.update(closed, 0.9f);
		if (mode.median || mode.jumpSigmas > 0.0f)
			EXPECT_LT(std::max(spike, e.weights()[jaw]), 0.05f);
		else
			EXPECT_GT(spike, 0.4f);
		for (int i = 0; i < 10; ++i)
			e.update(closed, 0.9f);
		/* A real opening: the weights follow it (with at most one frame of delay). */
		float second = 0.0f;
		for (int i = 0; i < 6; ++i) {
			e.update(open, 0.9f);
			if (i == 1)
				second = e.weights()[jaw];
		}
		EXPECT_GT(second, 0.4f);
		EXPECT_GT(e.weights()[jaw], 0.9f);
	}
}

/* Jitter inflates the noise estimate until its dead zone is wider than the span; a measurement beyond the
 * range's end must still read 1 (before session 4 it read 0: browInnerUp_L on expressions.json). */
TEST(Expression, BeyondTheRangeReadsFullHoweverWideTheNoiseDeadZone)
{
	for (const bool beyondReadsFull : {false, true}) {
		SCOPED_TRACE(beyondReadsFull ? "beyond reads full" : "before session 4");
		ExpressionOptions o;
		o.beyondRangeReadsFull = beyondReadsFull;
		ExpressionEstimator e;
		e.configure(o);
		Measurements closed{}, open{}, wide{};
		ASSERT_TRUE(computeMeasurements(frontalLandmarks(0.0f), &closed));
		ASSERT_TRUE(computeMeasurements(frontalLandmarks(0.03f), &open));
		ASSERT_TRUE(computeMeasurements(frontalLandmarks(0.06f), &wide));
		const size_t jaw = *blendshapeIndex("jawOpen");
		for (int i = 0; i < 300; ++i)
			e.update(i % 10 < 7 ? closed : open, 0.9f);
		for (int i = 0; i < 40; ++i) /* every frame a full step: the noise estimate grows to ~0.9 span */
			e.update(i % 2 ? closed : open, 0.9f);
		for (int i = 0; i < 5; ++i)
			e.update(wide, 0.9f);
		const ExpressionEstimator::Range r = e.ranges()[size_t(Measurement::MouthOpen)];
		ASSERT_GT(wide[size_t(Measurement::MouthOpen)], r.high); /* beyond the learned range */
		if (beyondReadsFull)
			EXPECT_GT(e.weights()[jaw], 0.8f);
		else
			EXPECT_LT(e.weights()[jaw], 0.1f);
	}
}

/* A face held perfectly still (a synthetic render, dlib locked on one fit) drives the noise estimate to 0; its
 * floor keeps the dead zone, so an eyelid a third of eyeWide's span above the learned rest stays neutral
 * (enter_leave's neutral frames read browDown_R 0.16 without it, docs/ACCURACY.md). */
/* A new person whose lips part a little at rest (a quarter of the prior's jaw span): on the prior's ranges
 * that reads as jawOpen, less so with the early dead zone, which a wide-open mouth still passes; once the
 * person's own ranges count (ownBlend 1) the early dead zone is gone and both read the same. */
namespace {

/* A frontal face's measurements with the mouth opened by `share` of the prior's span (0: the prior's rest). */
Measurements withMouthOpen(float share)
{
	const auto prior = ExpressionOptions::defaultMeasurementConfigs()[size_t(Measurement::MouthOpen)].prior;
	Measurements m{};
	EXPECT_TRUE(computeMeasurements(frontalLandmarks(0.0f), &m));
	m[size_t(Measurement::MouthOpen)] = prior.rest + share * prior.highSpan;
	return m;
}

} /* namespace */

TEST(Expression, TheEarlyDeadZoneQuietsAGuessedRestOnly)
{
	const size_t jaw = *blendshapeIndex("jawOpen");
	const auto withMouth = withMouthOpen;
	std::array<float, 2> early{}, wide{}, late{};
	for (int k = 0; k < 2; ++k) {
		ExpressionOptions o;
		o.earlyDeadZone = k == 0 ? 0.0f : 0.2f;
		ExpressionEstimator e;
		e.configure(o);
		for (int i = 0; i < 15; ++i) /* half a second: a sample weight of 13.5, below ownWeightStart */
			e.update(withMouth(0.25f), 0.9f);
		early[size_t(k)] = e.weights()[jaw];
		for (int i = 0; i < 5; ++i)
			e.update(withMouth(1.0f), 0.9f);
		wide[size_t(k)] = e.weights()[jaw];
		for (int i = 0; i < 400; ++i) /* the own ranges take over: a mouth that opens now and then */
			e.update(withMouth(i % 10 < 7 ? 0.25f : 1.0f), 0.9f);
		for (int i = 0; i < 10; ++i)
			e.update(withMouth(0.6f), 0.9f);
		late[size_t(k)] = e.weights()[jaw];
	}
	EXPECT_GT(early[0], 0.1f);
	EXPECT_LT(early[1], 0.5f * early[0]);
	EXPECT_GT(wide[1], 0.8f);
	EXPECT_NEAR(late[1], late[0], 1e-5f);
	EXPECT_GT(late[0], 0.2f);
}

/* The One Euro filter against the fixed EMA on one weight: a zigzag of landmark noise is damped harder, and
 * an expression that starts or ends is followed at least as fast. */
TEST(Expression, TheWeightFilterDampsJitterAndFollowsAMove)
{
	const size_t jaw = *blendshapeIndex("jawOpen");
	const auto withMouth = withMouthOpen;
	std::array<float, 2> zigzag{}, jitterMean{};
	std::array<int, 2> toOpen{}, toClosed{};
	for (int k = 0; k < 2; ++k) {
		SCOPED_TRACE(k == 0 ? "EMA" : "One Euro");
		ExpressionOptions o;
		if (k == 0)
			o.oneEuroMinCutoffHz = 0.0f;
		ExpressionEstimator e;
		e.configure(o);
		for (int i = 0; i < 400; ++i) /* the person's own ranges: a mouth that opens now and then */
			e.update(withMouth(i % 10 < 7 ? 0.0f : 1.0f), 0.9f);
		for (int i = 0; i < 30; ++i)
			e.update(withMouth(0.0f), 0.9f);
		ASSERT_LT(e.weights()[jaw], 0.01f);
		float last = 0.0f, sum = 0.0f;
		for (int i = 0; i < 60; ++i) { /* half open, with a frame-to-frame zigzag */
			e.update(withMouth(i % 2 ? 0.6f : 0.4f), 0.9f);
			if (i >= 30) {
				zigzag[size_t(k)] += std::fabs(e.weights()[jaw] - last);
				sum += e.weights()[jaw];
			}
			last = e.weights()[jaw];
		}
		jitterMean[size_t(k)] = sum / 30.0f;
		for (int i = 0; i < 30; ++i)
			e.update(withMouth(0.0f), 0.9f);
		ASSERT_LT(e.weights()[jaw], 0.01f);
		for (toOpen[size_t(k)] = 1; toOpen[size_t(k)] < 30; ++toOpen[size_t(k)]) {
			e.update(withMouth(1.0f), 0.9f);
			if (e.weights()[jaw] > 0.9f)
				break;
		}
		for (int i = 0; i < 30; ++i)
			e.update(withMouth(1.0f), 0.9f);
		for (toClosed[size_t(k)] = 1; toClosed[size_t(k)] < 30; ++toClosed[size_t(k)]) {
			e.update(withMouth(0.0f), 0.9f);
			if (e.weights()[jaw] < 0.1f)
				break;
		}
	}
	EXPECT_GT(zigzag[0], 0.5f); /* the zigzag does reach the EMA's weight */
	EXPECT_LT(zigzag[1], 0.7f * zigzag[0]);
	EXPECT_NEAR(jitterMean[1], jitterMean[0], 0.05f); /* damped about the same value */
	EXPECT_LT(toOpen[0], 30);
	EXPECT_LE(toOpen[1], toOpen[0]);
	EXPECT_LT(toClosed[0], 30);
	EXPECT_LE(toClosed[1], toClosed[0]);
}

/* ExpressionOptions::yawRest: a measurement that a turned face reads higher at rest (a neutral face's far
 * half-width, +0.5 of its prior span at +25 deg) is learnt as that side's rest and does not read as a
 * stretch, while a real stretch there still does. Without it the turned rest reads as the shape. The same
 * holds for a pitched face. */
TEST(Expression, APersonsOwnRestPerYawTakesAPoseBiasOut)
{
	const auto prior = ExpressionOptions::defaultMeasurementConfigs()[size_t(Measurement::HalfWidthL)].prior;
	Measurements rest{};
	ASSERT_TRUE(computeMeasurements(frontalLandmarks(0.0f), &rest));
	const size_t half = size_t(Measurement::HalfWidthL), stretch = *blendshapeIndex("mouthStretch_L");
	auto turned = [&](float share) {
		Measurements m = rest;
		m[half] += 0.5f * prior.highSpan + share * prior.highSpan;
		return m;
	};
	std::array<float, 2> turnedNeutral{}, turnedStretch{};
	for (int k = 0; k < 2; ++k) {
		SCOPED_TRACE(k == 0 ? "without" : "with the per-yaw rest");
		ExpressionOptions o;
		o.yawRest = k == 1;
		ExpressionEstimator e;
		e.configure(o);
		for (int round = 0; round < 3; ++round) { /* facing, then turned, 4 s each */
			for (int i = 0; i < 120; ++i)
				e.update(rest, 0.9f, 0, 0.0f);
			for (int i = 0; i < 120; ++i)
				e.update(turned(0.0f), 0.9f, 0, 25.0f);
		}
		turnedNeutral[size_t(k)] = e.weights()[stretch];
		for (int i = 0; i < 10; ++i)
			e.update(turned(1.0f), 0.9f, 0, 25.0f);
		turnedStretch[size_t(k)] = e.weights()[stretch];
		/* RGB-only (no depth pose): the per-yaw rest neither learns nor corrects. */
		ExpressionEstimator rgb;
		rgb.configure(o);
		for (int i = 0; i < 240; ++i)
			rgb.update(i < 120 ? rest : turned(0.0f), 0.9f, 0, i < 120 ? 0.0f : 25.0f, false);
		EXPECT_GT(rgb.weights()[stretch], 0.1f);
	}
	EXPECT_GT(turnedNeutral[0], 0.1f);
	EXPECT_LT(turnedNeutral[1], 0.05f);
	EXPECT_GT(turnedStretch[1], 0.5f);
	/* The bins are over pitch too: the same bias on a face pitched by 15 deg, facing the camera. */
	ExpressionOptions o;
	o.yawRest = true;
	ExpressionEstimator e;
	e.configure(o);
	for (int round = 0; round < 3; ++round) {
		for (int i = 0; i < 120; ++i)
			e.update(rest, 0.9f, 0, 0.0f, true, 0.0f);
		for (int i = 0; i < 120; ++i)
			e.update(turned(0.0f), 0.9f, 0, 0.0f, true, 15.0f);
	}
	EXPECT_LT(e.weights()[stretch], 0.05f);
}

TEST(Expression, NoiseFloorKeepsAStillFaceNeutral)
{
	for (const float floor : {0.0f, ExpressionOptions{}.noiseFloor}) {
		SCOPED_TRACE(floor > 0.0f ? "noise floor" : "no floor");
		ExpressionOptions o;
		o.noiseFloor = floor;
		ExpressionEstimator e;
		e.configure(o);
		Measurements m{};
		ASSERT_TRUE(computeMeasurements(frontalLandmarks(0.0f), &m));
		const size_t lid = size_t(Measurement::EyelidL);
		const float rest = m[lid], jitter = 0.002f;
		for (int i = 0; i < 300; ++i) { /* an eye at rest with a little landmark jitter */
			Measurements f = m;
			f[lid] = rest + (i % 2 ? jitter : -jitter);
			e.update(f, 0.9f);
		}
		const ExpressionEstimator::Range r = e.ranges()[lid];
		Measurements still = m;
		still[lid] = r.rest + 0.3f * (r.high - r.rest);
		for (int i = 0; i < 90; ++i)
			e.update(still, 0.9f);
		const float wide = e.weights()[*blendshapeIndex("eyeWide_L")];
		if (floor > 0.0f)
			EXPECT_LT(wide, 0.05f);
		else
			EXPECT_GT(wide, 0.1f);
	}
}

namespace {

/*
 * A key shape (the source) that moves another shape's measurement as the fitted cross-talk model says:
 * 13 s of the source now and then, then the source alone, then the source with the other shape itself.
 */
struct CrosstalkProbe {
	std::vector<const char *> sourceShapes; /* all at once */
	Measurement target;
	const char *targetShape;
	float movement; /* the model's coefficients for the sources, summed */
	float yawDeg;
	float pitchDeg = 0.0f;
};

struct CrosstalkReading {
	float sourceAlone = 0.0f, targetWithSource = 0.0f, targetAfter = 0.0f, source = 0.0f;
};

CrosstalkReading readCrosstalk(const CrosstalkProbe &p, bool crosstalk)
{
	ExpressionOptions o;
	o.crosstalk = crosstalk;
	ExpressionEstimator e;
	e.configure(o);
	Measurements rest{};
	EXPECT_TRUE(computeMeasurements(frontalLandmarks(0.0f), &rest));
	const auto &drives = shapeDrives();
	auto drive = [&](const char *shape) {
		return *std::find_if(drives.begin(), drives.end(), [&](const ShapeDrive &d) { return d.shape == shape; });
	};
	const ShapeDrive tgt = drive(p.targetShape);
	auto span = [&](const ShapeDrive &d) {
		const PriorRange &r = o.measurements[size_t(d.measurement)].prior;
		return float(d.side) * (d.side > 0 ? r.highSpan : r.lowSpan);
	};
	auto frame = [&](float source, float target) {
		Measurements f = rest;
		for (const char *shape : p.sourceShapes) {
			const ShapeDrive src = drive(shape);
			f[size_t(src.measurement)] += source * span(src);
		}
		f[size_t(p.target)] += source * p.movement + target * span(tgt);
		return f;
	};
	for (int i = 0; i < 400; ++i) /* 13 s, the source a fifth of the time */
		e.update(frame(i % 30 < 6 ? 1.0f : 0.0f, 0.0f), 0.9f, 0u, p.yawDeg, true, p.pitchDeg);
	const auto &w = e.weights();
	const size_t t = *blendshapeIndex(p.targetShape);
	CrosstalkReading out;
	for (int i = 0; i < 6; ++i)
		e.update(frame(1.0f, 0.0f), 0.9f, 0u, p.yawDeg, true, p.pitchDeg);
	out.source = 1.0f;
	for (const char *shape : p.sourceShapes)
		out.source = std::min(out.source, w[*blendshapeIndex(shape)]);
	out.sourceAlone = w[t];
	for (int i = 0; i < 6; ++i)
		e.update(frame(1.0f, 1.0f), 0.9f, 0u, p.yawDeg, true, p.pitchDeg);
	out.targetWithSource = w[t];
	for (int i = 0; i < 10; ++i)
		e.update(frame(0.0f, 0.0f), 0.9f, 0u, p.yawDeg, true, p.pitchDeg);
	out.targetAfter = w[t];
	return out;
}

void expectExplainedAway(const CrosstalkProbe &p, float correctedMax, float uncorrectedMin, float realMin)
{
	const CrosstalkReading on = readCrosstalk(p, true), off = readCrosstalk(p, false);
	std::printf("%s from %s: %.3f corrected, %.3f uncorrected; with the shape itself %.3f, after %.3f\n", p.targetShape,
		    p.sourceShapes.front(), on.sourceAlone, off.sourceAlone, on.targetWithSource, on.targetAfter);
	EXPECT_GT(on.source, 0.8f) << "every source reads";
	EXPECT_LT(on.sourceAlone, correctedMax) << p.targetShape << " read from " << p.sourceShapes.front();
	EXPECT_GT(off.sourceAlone, uncorrectedMin) << "without the correction: the probe must show the cross-talk";
	EXPECT_GT(on.targetWithSource, realMin) << "a real " << p.targetShape << " with the " << p.sourceShapes.front();
	EXPECT_LT(on.targetAfter, 0.1f);
}

} /* namespace */

/* dlib drags the inner eye corner down when the eye closes: the nostril-to-corner measurement fell with
 * every blink and read noseSneer_L 1.0 (expressions.json, docs/ACCURACY.md "Session 9 result"). */
TEST(Expression, ABlinkIsNotASneerButASneerDuringABlinkIs)
{
	const float drag = crosstalkModel().facing[size_t(Measurement::NostrilL)][1]; /* per unit of eyeBlink_L */
	ASSERT_LT(drag, -0.03f) << "the model no longer says a blink moves the nostril measurement";
	expectExplainedAway({{"eyeBlink_L"}, Measurement::NostrilL, "noseSneer_L", drag, 0.0f}, 0.1f, 0.5f, 0.8f);
}

/* A corner is the smile's measurement and the frown's: at 25 deg of yaw an open jaw moved the far corner
 * down and read mouthFrown_L 1.0 (yaw_left.json). The frown side alone loses the jaw's predicted movement.
 * The real frown reads about 0.74: the corner teaches its range uncorrected (it is the smile's source), so
 * the frown side's span includes the jaw's drop. */
TEST(Expression, AnOpenJawAtYawIsNotAFrownButAFrownIs)
{
	const float drop = crosstalkModel().leftFar[size_t(Measurement::CornerL)][0]; /* per unit of jawOpen */
	ASSERT_GT(drop, 0.05f) << "the model no longer says an open jaw moves the far corner";
	expectExplainedAway({{"jawOpen"}, Measurement::CornerL, "mouthFrown_L", drop, 25.0f}, 0.15f, 0.5f, 0.6f);
}

/* Looking up by 15 deg an open jaw moves the corners down against the inner lips (+0.03 where facing the
 * camera it moves them up by 0.02), and head_pose.json's jaw at +15 deg read mouthFrown_L 0.80: the pitched
 * rows of the model take it away as the turned ones do (docs/ACCURACY.md, "Session 15 result"). */
TEST(Expression, AnOpenJawLookingUpIsNotAFrownButAFrownIs)
{
	const float drop = crosstalkModel().up[size_t(Measurement::CornerL)][0]; /* per unit of jawOpen */
	ASSERT_GT(drop, 0.03f) << "the model no longer says an open jaw moves the corner looking up";
	EXPECT_LT(crosstalkModel().facing[size_t(Measurement::CornerL)][0], 0.01f) << "facing the camera it does not";
	expectExplainedAway({{"jawOpen"}, Measurement::CornerL, "mouthFrown_L", drop, 0.0f, 15.0f}, 0.15f, 0.3f, 0.6f);
}

/* The near brow of a face turned by 25 deg came closer to its reference under every open jaw, blink and
 * smile (browDown_R 0.2-0.7 on yaw_left.json): its distance is corrected by those sources before it is
 * weighed (crosstalk.h, the second stage). Since session 14 the near brow is measured sideways against the
 * inner eye corners, not p27, and most of that pull is gone at the source; what the refitted model still
 * holds is the blinks' (docs/ACCURACY.md, "Session 14 result"): both eyes closed pull the near brow by
 * less than the noise dead zone, and read 0.05 uncorrected, so the probe's limits are that small. */
TEST(Expression, ABlinkAtYawIsNotTheNearBrowsFrown)
{
	const auto &row = crosstalkModel().leftFar[size_t(Measurement::BrowEyeR)];
	const float pull = row[1] + row[2]; /* eyeBlink_L, eyeBlink_R per unit weight */
	ASSERT_LT(pull, -0.015f) << "the model no longer says a blink moves the near brow";
	EXPECT_EQ(crosstalkModel().facing[size_t(Measurement::BrowEyeR)][0], 0.0f) << "facing the camera nothing is corrected";
	expectExplainedAway({{"eyeBlink_L", "eyeBlink_R"}, Measurement::BrowEyeR, "browDown_R", pull, 25.0f}, 0.01f, 0.04f, 0.8f);
}

/* A frame without depth under its landmarks (weight 0) follows the face but teaches no range: its pose, and
 * so its frontalised measurements, are biased (distance.json at 0.5 m, docs/ACCURACY.md). */
TEST(Expression, ZeroWeightFramesAreFollowedButTeachNothing)
{
	for (const bool weighting : {true, false}) {
		SCOPED_TRACE(weighting ? "weighting" : "no weighting");
		ExpressionOptions o;
		o.samples.weighting = weighting;
		ExpressionEstimator e;
		e.configure(o);
		Measurements closed{}, open{};
		ASSERT_TRUE(computeMeasurements(frontalLandmarks(0.0f), &closed));
		ASSERT_TRUE(computeMeasurements(frontalLandmarks(0.03f), &open));
		const size_t jaw = *blendshapeIndex("jawOpen");
		/* 10 s of an open mouth, all at weight 0: the range stays the prior's and no sample is kept. */
		for (int i = 0; i < 300; ++i)
			e.update(open, 0.0f);
		EXPECT_EQ(e.sampleSet(Measurement::MouthOpen).samples().size(), 0u);
		const ExpressionEstimator::Range prior = e.ranges()[size_t(Measurement::MouthOpen)];
		EXPECT_NEAR(prior.rest, o.measurements[size_t(Measurement::MouthOpen)].prior.rest, 1e-6f);
		EXPECT_GT(e.weights()[jaw], 0.5f); /* still followed, against the prior */
		for (int i = 0; i < 5; ++i)
			e.update(closed, 0.0f);
		EXPECT_LT(e.weights()[jaw], 0.1f);
		/* The same frames at a real weight would have taught the open mouth as the rest. */
		ExpressionEstimator taught;
		taught.configure(o);
		for (int i = 0; i < 300; ++i)
			taught.update(open, 0.9f);
		EXPECT_GT(taught.ranges()[size_t(Measurement::MouthOpen)].rest, prior.rest + 0.5f * open[0]);
	}
}

/* The cross-talk model's columns are named by shape; their measurement and side must be that shape's drive,
 * or the fitted model would silently describe the wrong measurement (the two tables live apart). */
TEST(Expression, EachCrosstalkSourceIsItsShapesDrive)
{
	for (const CrosstalkSource &src : kCrosstalkSources) {
		SCOPED_TRACE(std::string(src.shape));
		const auto drives = shapeDrives();
		const auto d = std::find_if(drives.begin(), drives.end(), [&](const ShapeDrive &x) { return x.shape == src.shape; });
		ASSERT_NE(d, drives.end());
		EXPECT_EQ(int(d->measurement), int(src.measurement));
		EXPECT_EQ(d->side, src.side);
		EXPECT_EQ(std::count_if(drives.begin(), drives.end(), [&](const ShapeDrive &x) { return x.shape == src.shape; }), 1);
	}
}

TEST(Expression, AtLeastTwentyShapesDriven)
{
	std::array<bool, kBlendshapeCount> driven{};
	for (const ShapeDrive &d : shapeDrives()) {
		const auto i = blendshapeIndex(d.shape);
		ASSERT_TRUE(i.has_value()) << d.shape;
		driven[*i] = true;
	}
	EXPECT_GE(std::count(driven.begin(), driven.end(), true), 20);
}

namespace {

/* Measurements at the population prior's rest, with the subject's right mouth corner pulled up (a smile
 * that only the near side's landmarks show at yaw +25 deg) and the mouth centre shifted by `shift`. */
Measurements restWithNearSmile(bool smile, float shift = 0.0f)
{
	const auto prior = ExpressionOptions::defaultMeasurementConfigs();
	Measurements m{};
	for (int i = 0; i < kMeasurementCount; ++i)
		m[size_t(i)] = prior[size_t(i)].prior.rest;
	if (smile)
		m[size_t(Measurement::CornerR)] -= 2.0f * prior[size_t(Measurement::CornerR)].prior.lowSpan;
	m[size_t(Measurement::MouthShiftX)] += shift;
	return m;
}

} /* namespace */

/* The far side under yaw: with the blend on, a far bilateral shape follows the near one as its visibility
 * falls (half way at 17.5 deg with the 10-25 deg ramp), and is its own at frontal; mouthLeft/Right fade. */
TEST(Expression, FarSideFollowsTheNearSideUnderYaw)
{
	ExpressionOptions o;
	o.farSideBlend = true;
	const size_t smileL = *blendshapeIndex("mouthSmile_L"), smileR = *blendshapeIndex("mouthSmile_R");
	const size_t left = *blendshapeIndex("mouthLeft");
	struct Case {
		float yawDeg, farShare;
	};
	for (const Case c : {Case{0.0f, 0.0f}, Case{17.5f, 0.5f}, Case{25.0f, 1.0f}, Case{40.0f, 1.0f}}) {
		SCOPED_TRACE(c.yawDeg);
		ExpressionEstimator e;
		e.configure(o);
		EXPECT_NEAR(e.farSideVisibility(c.yawDeg), 1.0f - c.farShare, 1e-5f);
		for (int i = 0; i < 60; ++i)
			e.update(restWithNearSmile(false), 0.9f, 0, c.yawDeg);
		EXPECT_LT(e.weights()[smileL], 0.05f);
		for (int i = 0; i < 10; ++i)
			e.update(restWithNearSmile(true), 0.9f, 0, c.yawDeg);
		ASSERT_GT(e.weights()[smileR], 0.9f);
		EXPECT_NEAR(e.weights()[smileL], c.farShare * e.weights()[smileR], 0.03f);
		/* The subject's right side is far at negative yaw: its own (still) corner reads the left's 0. */
		ExpressionEstimator mirrored;
		mirrored.configure(o);
		for (int i = 0; i < 10; ++i)
			mirrored.update(restWithNearSmile(true), 0.9f, 0, -c.yawDeg);
		EXPECT_NEAR(mirrored.weights()[smileR], (1.0f - c.farShare) * e.weights()[smileR], 0.03f);
		EXPECT_LT(mirrored.weights()[smileL], 0.05f);
		/* A mouth centre shifted by a full prior span reads mouthLeft 1 at frontal, less with the far side
		 * hidden (the lateral damping is on by default). */
		ExpressionEstimator shifted;
		shifted.configure(o);
		for (int i = 0; i < 10; ++i)
			shifted.update(restWithNearSmile(false, 0.2f), 0.9f, 0, c.yawDeg);
		EXPECT_NEAR(shifted.weights()[left], 1.0f - c.farShare, 0.03f);
	}
}

/* Without the blend (the default) the far side stays its own at any yaw; with the sample gate its samples
 * stay out of the range estimation while it is hidden. */
TEST(Expression, FarSideIsItsOwnWithoutTheBlendAndTheGateKeepsItsSamplesOut)
{
	ExpressionOptions o;
	o.farSideSampleMinVisibility = 0.5f;
	ExpressionEstimator e;
	e.configure(o);
	const size_t smileL = *blendshapeIndex("mouthSmile_L"), smileR = *blendshapeIndex("mouthSmile_R");
	for (int i = 0; i < 10; ++i)
		e.update(restWithNearSmile(true), 0.9f, 0, 25.0f);
	EXPECT_GT(e.weights()[smileR], 0.9f);
	EXPECT_LT(e.weights()[smileL], 0.05f);
	EXPECT_EQ(e.sampleSet(Measurement::CornerL).samples().size(), 0u);
	EXPECT_EQ(e.sampleSet(Measurement::BrowInnerL).samples().size(), 0u);
	EXPECT_GT(e.sampleSet(Measurement::CornerR).samples().size(), 0u);
	EXPECT_GT(e.sampleSet(Measurement::MouthOpen).samples().size(), 0u);
	/* Turned back to frontal, the left side samples again. */
	e.update(restWithNearSmile(false), 0.9f, 0, 5.0f);
	EXPECT_GT(e.sampleSet(Measurement::CornerL).samples().size(), 0u);
}
