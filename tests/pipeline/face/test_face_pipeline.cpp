/* The whole face pipeline on analytic depth heads with a landmark detector that knows the truth. */
#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>

#include "pipeline/face/face_pipeline.h"
#include "tests/pipeline/face/synthetic_scene.h"
#include "tests/support/alloc_counter.h"

using namespace facekiosk::pipeline;
using facekiosk::test::SceneHead;

namespace {

constexpr float kDeg = std::numbers::pi_v<float> / 180.0f;

class Scene
{
public:
	explicit Scene(std::vector<SceneHead> heads, FacePipelineOptions options = {}) : heads_(std::move(heads))
	{
		auto det = std::make_unique<facekiosk::test::TruthDetector>(options.intrinsics, &heads_);
		detector_ = det.get();
		pipeline_ = FacePipeline::create(options, std::move(det));
		rgb_.assign(640 * 480 * 3, 128);
	}
	const FaceResult &step(bool withDepth = true)
	{
		facekiosk::test::renderDepth(heads_, ColorIntrinsics{}, 640, 480, 2600, &depth_);
		for (int v = occluder.y0; v < occluder.y1; ++v) /* a hand held in front of the face */
			for (int u = occluder.x0; u < occluder.x1; ++u)
				depth_[size_t(v) * 640 + u] = occluderMm;
		FaceFrame f;
		f.rgb = rgb_.data();
		f.depthMm = withDepth ? depth_.data() : nullptr;
		f.timestampUs = frame_++ * 33333;
		return pipeline_->process(f);
	}
	/* For the allocation test: render outside the counted region. */
	void render() { facekiosk::test::renderDepth(heads_, ColorIntrinsics{}, 640, 480, 2600, &depth_); }
	const FaceResult &processOnly()
	{
		FaceFrame f;
		f.rgb = rgb_.data();
		f.depthMm = depth_.data();
		f.timestampUs = frame_++ * 33333;
		return pipeline_->process(f);
	}
	std::vector<SceneHead> heads_;
	PixelRect occluder{};
	uint16_t occluderMm = 0;
	facekiosk::test::TruthDetector *detector_ = nullptr;
	std::unique_ptr<FacePipeline> pipeline_;

private:
	std::vector<uint8_t> rgb_;
	std::vector<uint16_t> depth_;
	int64_t frame_ = 0;
};

const PersonResult *person(const FaceResult &r, int id)
{
	for (int i = 0; i < r.personCount; ++i)
		if (r.people[size_t(i)].id == id)
			return &r.people[size_t(i)];
	return nullptr;
}

} /* namespace */

TEST(FacePipeline, TwoPeopleStableIdsAndSelection)
{
	Scene s({{FacePose::fromEuler(0, 0, 0, {-0.2f, 0.0f, 0.8f})}, {FacePose::fromEuler(0, 0, 0, {0.25f, 0.02f, 1.2f})}});
	ASSERT_TRUE(s.pipeline_);
	const FaceResult *r = nullptr;
	for (int i = 0; i < 10; ++i)
		r = &s.step();
	ASSERT_EQ(r->personCount, 2);
	const int a = r->people[0].id, b = r->people[1].id;
	EXPECT_NE(a, b);
	/* the nearest person is selected first */
	const int nearId = r->people[0].pose.translationM.z() < r->people[1].pose.translationM.z() ? a : b;
	EXPECT_EQ(r->selectedId, nearId);
	int selectedCount = 0;
	for (int i = 0; i < r->personCount; ++i)
		selectedCount += r->people[size_t(i)].selected;
	EXPECT_EQ(selectedCount, 1);
	for (int i = 0; i < 10; ++i) { /* people move a little: the ids stay */
		s.heads_[0].pose.translationM.x() += 0.005f;
		s.heads_[1].pose.translationM.y() -= 0.004f;
		r = &s.step();
	}
	ASSERT_EQ(r->personCount, 2);
	EXPECT_TRUE(person(*r, a));
	EXPECT_TRUE(person(*r, b));
	const int before = s.pipeline_->selectedId();
	s.pipeline_->selectNext();
	EXPECT_NE(s.pipeline_->selectedId(), before);
	s.pipeline_->selectNext();
	EXPECT_EQ(s.pipeline_->selectedId(), before); /* wraps */
	s.pipeline_->selectPrevious();
	EXPECT_NE(s.pipeline_->selectedId(), before);
	r = &s.step();
	EXPECT_EQ(r->selectedId, s.pipeline_->selectedId());
	for (int i = 0; i < r->personCount; ++i)
		EXPECT_FALSE(r->people[size_t(i)].degraded);
}

TEST(FacePipeline, ShortOcclusionKeepsTheIdLongAbsenceDoesNot)
{
	Scene s({{FacePose::fromEuler(0, 0, 0, {-0.2f, 0.0f, 0.8f})}, {FacePose::fromEuler(0, 0, 0, {0.25f, 0.0f, 1.0f})}});
	ASSERT_TRUE(s.pipeline_);
	const FaceResult *r = nullptr;
	for (int i = 0; i < 5; ++i)
		r = &s.step();
	ASSERT_EQ(r->personCount, 2);
	const int second = r->people[1].id;
	s.heads_[1].visible = false;
	for (int i = 0; i < 8; ++i)
		s.step();
	s.heads_[1].visible = true;
	r = &s.step();
	EXPECT_TRUE(person(*r, second)) << "short occlusion must keep id " << second;
	s.heads_[1].visible = false;
	for (int i = 0; i < 40; ++i)
		s.step();
	s.heads_[1].visible = true;
	for (int i = 0; i < 2; ++i)
		r = &s.step();
	EXPECT_EQ(r->personCount, 2);
	EXPECT_FALSE(person(*r, second)) << "a person gone for 40 frames comes back with a new id";
}

TEST(FacePipeline, PoseFollowsAHeadTurn)
{
	/* ICP alone: the landmark anchor needs landmarks on a face's surface, and this analytic head is an
	 * ellipsoid (the anchor is measured on the ICT-rendered scenarios and test-face-accuracy). */
	FacePipelineOptions options;
	options.poseAnchorFrames = 0;
	Scene s({{FacePose::fromEuler(0, 0, 0, {0.0f, 0.0f, 0.9f})}}, options);
	ASSERT_TRUE(s.pipeline_);
	const FaceResult *r = &s.step();
	ASSERT_EQ(r->personCount, 1);
	const FacePose start = r->people[0].pose;
	for (int i = 1; i <= 20; ++i) { /* 20 degrees of yaw, 3 cm sideways over 20 frames */
		s.heads_[0].pose = FacePose::fromEuler(float(i) * kDeg, 0, 0, {0.0015f * i, 0.0f, 0.9f});
		r = &s.step();
	}
	for (int i = 0; i < 10; ++i) /* hold still: the smoothing settles */
		r = &s.step();
	ASSERT_EQ(r->personCount, 1);
	const FacePose &end = r->people[0].pose;
	EXPECT_NEAR((end.yawRad() - start.yawRad()) / kDeg, 20.0f, 2.0f);
	/* The generic head fits this ellipsoid with its origin ~2 cm off the true rotation centre, which a
	 * 20 degree turn shows as ~7 mm of sideways error; the ICT-rendered scenarios measure the real error. */
	EXPECT_NEAR(end.translationM.x() - start.translationM.x(), 0.03f, 0.012f);
	EXPECT_NEAR(end.translationM.z(), 0.9f, 0.03f); /* the generic head only roughly fits the ellipsoid */
}

/* With fitBoxes = 3 each frame fits the tracked box and two boxes shifted diagonally by boxJitter of its size,
 * and the landmarks are the three fits' mean; with 1, one fit in the box itself. */
TEST(FacePipeline, EachFitIsTheMeanOfFitsInShiftedBoxes)
{
	for (const int boxes : {1, 3}) {
		SCOPED_TRACE(testing::Message() << boxes << " boxes");
		FacePipelineOptions options;
		options.fitBoxes = boxes;
		options.boxJitter = 0.05f;
		Scene s({{FacePose::fromEuler(0, 0, 0, {0.0f, 0.0f, 0.8f})}}, options);
		ASSERT_TRUE(s.pipeline_);
		for (int i = 0; i < 5; ++i)
			s.step();
		s.detector_->fittedBoxes.clear();
		s.detector_->offsetByBoxDistance = true;
		const FaceResult &r = s.step();
		ASSERT_EQ(r.personCount, 1);
		const auto &boxesFitted = s.detector_->fittedBoxes;
		ASSERT_EQ(int(boxesFitted.size()), boxes);
		const float widthPx = float(boxesFitted[0].width());
		const float centre0 = 0.5f * float(boxesFitted[0].x0 + boxesFitted[0].x1);
		if (boxes == 3) {
			/* The box itself, then a pair on either side of it. */
			const float c1 = 0.5f * float(boxesFitted[1].x0 + boxesFitted[1].x1);
			const float c2 = 0.5f * float(boxesFitted[2].x0 + boxesFitted[2].x1);
			EXPECT_NEAR(c1 - centre0, 0.05f * widthPx, 1.0f);
			EXPECT_NEAR(c2 - centre0, -0.05f * widthPx, 1.0f);
			EXPECT_NEAR(float(boxesFitted[1].y0 - boxesFitted[0].y0), 0.05f * float(boxesFitted[0].height()), 1.0f);
		}
		/* The nose tip is where the fits put it on average: each fit's offset is its box's distance from
		 * the face's box, so the mean of three is not any one fit's. */
		s.detector_->offsetByBoxDistance = false;
		LandmarkPoints truth{};
		s.detector_->points3d(s.heads_[0], &truth);
		float expectedPx = 0.0f;
		for (const PixelRect &b : boxesFitted)
			expectedPx += std::fabs(0.5f * float(b.x0 + b.x1) - s.detector_->faceBoxCentreX(s.heads_[0]));
		expectedPx /= float(boxesFitted.size());
		const Landmarks *lm = s.pipeline_->landmarks(r.people[0].id);
		ASSERT_NE(lm, nullptr);
		EXPECT_NEAR(lm->pixels[30].x() - truth[30].x(), expectedPx, 0.05f);
		if (boxes == 3) {
			EXPECT_GT(expectedPx, 0.03f * widthPx); /* the shifted fits count */
		}
	}
}

namespace {

/* The centre x of the truth detector's last fitted box (pixels). */
float lastFitCentreX(const Scene &s)
{
	return 0.5f * float(s.detector_->lastFitBox.x0 + s.detector_->lastFitBox.x1);
}

void stepFrames(Scene &s, int frames)
{
	for (int i = 0; i < frames; ++i)
		s.step();
}

} /* namespace */

/* boxDeadbandPx: the landmarks' box keeps its place while its edges move by at most that many pixels, and
 * follows a larger move; 0 follows every move. */
TEST(FacePipeline, TheBoxDeadbandHoldsSmallMovesOnly)
{
	for (const int deadbandPx : {0, 3}) {
		SCOPED_TRACE(testing::Message() << "deadband " << deadbandPx);
		FacePipelineOptions options;
		options.fitBoxes = 1;
		options.boxPoseWeight = 0.0f; /* the landmarks' box, which a drifted fit moves */
		options.boxDeadbandPx = deadbandPx;
		Scene s({{FacePose::fromEuler(0, 0, 0, {0.0f, 0.0f, 0.8f})}}, options);
		ASSERT_TRUE(s.pipeline_);
		stepFrames(s, 5);
		const float x0 = lastFitCentreX(s);
		s.detector_->biasPx = {2.0f, 0.0f};
		stepFrames(s, 3);
		EXPECT_NEAR(lastFitCentreX(s) - x0, deadbandPx > 0 ? 0.0f : 2.0f, 0.6f);
		s.detector_->biasPx = {8.0f, 0.0f};
		stepFrames(s, 3);
		EXPECT_NEAR(lastFitCentreX(s) - x0, 8.0f, 1.5f);
	}
}

/* The pose's box (boxPoseWeight 1 at every yaw) moves with the head pose, not with a fit that drifted; the
 * landmarks' box (weight 0, or a frontal face under session 4's yaw gate, 12-20 deg) moves with the fit. */
TEST(FacePipeline, PoseBoxFollowsTheHeadNotADriftedFit)
{
	struct Case {
		float weight, yawFullDeg;
		bool poseBox;
	};
	for (const Case c : {Case{0.0f, 0.0f, false}, Case{1.0f, 20.0f, false}, Case{1.0f, 0.0f, true}}) {
		SCOPED_TRACE(testing::Message() << "weight " << c.weight << ", yaw full " << c.yawFullDeg);
		FacePipelineOptions options;
		options.fitBoxes = 1; /* one fit, in the box under test */
		options.boxPoseWeight = c.weight;
		options.boxPoseYawStartDeg = 12.0f;
		options.boxPoseYawFullDeg = c.yawFullDeg; /* <= start: the pose's box at every yaw */
		Scene s({{FacePose::fromEuler(0, 0, 0, {0.0f, 0.0f, 0.8f})}}, options);
		ASSERT_TRUE(s.pipeline_);
		stepFrames(s, 5);
		const float x0 = lastFitCentreX(s);
		s.detector_->biasPx = {8.0f, 0.0f};
		stepFrames(s, 5);
		EXPECT_NEAR(lastFitCentreX(s) - x0, c.poseBox ? 0.0f : 8.0f, 1.5f);
		s.detector_->biasPx = {0.0f, 0.0f};
		for (int i = 1; i <= 20; ++i) { /* 3 cm to the image's right over 20 frames */
			s.heads_[0].pose.translationM.x() = 0.0015f * float(i);
			s.step();
		}
		stepFrames(s, 5);
		const float expectedPx = ColorIntrinsics{}.fx * 0.03f / 0.8f;
		EXPECT_NEAR(lastFitCentreX(s) - x0, expectedPx, 4.0f);
		EXPECT_EQ(s.step().personCount, 1);
	}
}

TEST(FacePipeline, JawOpenFromLandmarks)
{
	Scene s({{FacePose::fromEuler(0, 0, 0, {0.0f, 0.0f, 0.7f})}});
	ASSERT_TRUE(s.pipeline_);
	const size_t jaw = *blendshapeIndex("jawOpen");
	const FaceResult *r = nullptr;
	for (int i = 0; i < 200; ++i) {
		s.detector_->mouthOpenM = (i / 20) % 3 == 2 ? 0.03f : 0.0f;
		r = &s.step();
	}
	ASSERT_EQ(r->personCount, 1);
	EXPECT_LT(r->people[0].weights[jaw], 0.15f);
	s.detector_->mouthOpenM = 0.03f;
	for (int i = 0; i < 6; ++i)
		r = &s.step();
	EXPECT_GT(r->people[0].weights[jaw], 0.7f);
}

namespace {

/* The person's jaw range learnt (it opens for 20 frames in every 60), then the jaw held open: \return its
 * weight then. */
float learnTheJawThenOpenIt(Scene &s)
{
	const size_t jaw = *blendshapeIndex("jawOpen");
	for (int i = 0; i < 200; ++i) {
		s.detector_->mouthOpenM = (i / 20) % 3 == 2 ? 0.03f : 0.0f;
		s.step();
	}
	s.detector_->mouthOpenM = 0.03f;
	for (int i = 0; i < 6; ++i)
		s.step();
	return s.step().people[0].weights[jaw];
}

/* A hand over the mouth: what the detector reports there must not drive the weights (they hold). */
void occludeTheOpenMouth(bool hold, float *jawBefore, float *jawDuring)
{
	FacePipelineOptions options;
	options.occludedLandmarks = hold ? 2 : 0;
	Scene s({{FacePose::fromEuler(0, 0, 0, {0.0f, 0.0f, 0.7f})}}, options);
	ASSERT_TRUE(s.pipeline_);
	const size_t jaw = *blendshapeIndex("jawOpen");
	*jawBefore = learnTheJawThenOpenIt(s);
	LandmarkPoints p;
	s.detector_->points3d(s.heads_[0], &p);
	PixelRect mouth{640, 480, 0, 0};
	for (int i = 48; i < kLandmarkCount; ++i) {
		mouth.x0 = std::min(mouth.x0, int(p[size_t(i)].x()) - 4);
		mouth.y0 = std::min(mouth.y0, int(p[size_t(i)].y()) - 4);
		mouth.x1 = std::max(mouth.x1, int(p[size_t(i)].x()) + 5);
		mouth.y1 = std::max(mouth.y1, int(p[size_t(i)].y()) + 5);
	}
	s.occluder = mouth;
	s.occluderMm = 480; /* the face's surface is at about 0.6 m: a hand 12 cm in front of it */
	s.detector_->mouthOpenM = 0.0f;
	const FaceResult *r = nullptr;
	for (int i = 0; i < options.expression.occlusionHoldFrames; ++i) /* after it, the weights relax */
		r = &s.step();
	ASSERT_EQ(r->personCount, 1);
	*jawDuring = r->people[0].weights[jaw];
}

} /* namespace */

TEST(FacePipeline, AHandOverTheMouthHoldsTheWeights)
{
	float before = 0, during = 0;
	occludeTheOpenMouth(true, &before, &during);
	EXPECT_GT(before, 0.7f);
	EXPECT_GT(during, 0.7f);
	/* The same without the hold: the occluded mouth reads closed. */
	occludeTheOpenMouth(false, &before, &during);
	EXPECT_GT(before, 0.7f);
	EXPECT_LT(during, 0.15f);
}

/* dlib's fit of a turned face jumps to another state for a few frames, its nose 8-12 mm sideways
 * (FacePipelineOptions::maxNoseOffPlaneM): those frames hold the weights, as under an occluder. */
TEST(FacePipeline, ANoseThatJumpsSidewaysHoldsTheWeights)
{
	for (const bool hold : {true, false}) {
		SCOPED_TRACE(hold ? "default" : "maxNoseOffPlaneM 0 (before session 8)");
		FacePipelineOptions options;
		if (!hold)
			options.maxNoseOffPlaneM = 0.0f;
		Scene s({{FacePose::fromEuler(0, 0, 0, {0.0f, 0.0f, 0.7f})}}, options);
		ASSERT_TRUE(s.pipeline_);
		const size_t jaw = *blendshapeIndex("jawOpen");
		EXPECT_GT(learnTheJawThenOpenIt(s), 0.7f);
		/* 10 mm at 0.7 m; the mouth the fit reports meanwhile is closed. */
		s.detector_->noseBiasPx = {ColorIntrinsics{}.fx * 0.010f / 0.7f, 0.0f};
		s.detector_->mouthOpenM = 0.0f;
		const FaceResult *r = nullptr;
		for (int i = 0; i < 4; ++i)
			r = &s.step();
		ASSERT_EQ(r->personCount, 1);
		if (hold)
			EXPECT_GT(r->people[0].weights[jaw], 0.7f);
		else
			EXPECT_LT(r->people[0].weights[jaw], 0.15f);
		/* Back in place, the fit drives the weights again. */
		s.detector_->noseBiasPx = {0.0f, 0.0f};
		for (int i = 0; i < 6; ++i)
			r = &s.step();
		EXPECT_LT(r->people[0].weights[jaw], 0.15f);
	}
}

/* A head region on which no face is ever found (head_pose.json's shoulder, hand_occlusion.json's hand) is
 * not a person: not reported, not selectable; reportFacelessHeads restores the old way. */
TEST(FacePipeline, AHeadWithoutAFaceIsNoPerson)
{
	for (const bool reportFaceless : {false, true}) {
		SCOPED_TRACE(reportFaceless ? "faceless heads reported (before session 6)" : "default");
		FacePipelineOptions options;
		options.reportFacelessHeads = reportFaceless;
		Scene s({{FacePose::fromEuler(0, 0, 0, {-0.2f, 0.0f, 0.9f})}, {FacePose::fromEuler(0, 0, 0, {0.25f, 0.02f, 0.8f})}},
			options);
		ASSERT_TRUE(s.pipeline_);
		s.heads_[1].faceVisible = false; /* the nearer one: it would be selected first */
		const FaceResult *r = nullptr;
		for (int i = 0; i < 10; ++i)
			r = &s.step();
		ASSERT_EQ(r->personCount, reportFaceless ? 2 : 1);
		if (reportFaceless)
			continue;
		const int id = r->people[0].id;
		EXPECT_TRUE(r->people[0].faceFound);
		EXPECT_EQ(r->selectedId, id);
		s.pipeline_->selectNext();
		EXPECT_EQ(s.pipeline_->selectedId(), id);
		/* Once its face shows, it is a person. */
		s.heads_[1].faceVisible = true;
		for (int i = 0; i < 160; ++i) /* depth-tracked heads look for a face on loss or every 150 frames */
			r = &s.step();
		EXPECT_EQ(r->personCount, 2);
	}
}

TEST(FacePipeline, RgbOnlyFallbackIsDegradedWithAPnpPose)
{
	const FacePose truth = FacePose::fromEuler(10 * kDeg, -5 * kDeg, 0, {0.05f, 0.02f, 0.8f});
	Scene s({{truth}});
	ASSERT_TRUE(s.pipeline_);
	const FaceResult *r = nullptr;
	for (int i = 0; i < 15; ++i)
		r = &s.step(false);
	ASSERT_EQ(r->personCount, 1);
	const PersonResult &p = r->people[0];
	EXPECT_TRUE(p.degraded);
	EXPECT_FALSE(r->depthUsed);
	EXPECT_LT(Eigen::AngleAxisf(p.pose.rotation * truth.rotation.transpose()).angle() / kDeg, 2.0f);
	EXPECT_LT((p.pose.translationM - truth.translationM).norm(), 0.005f);
	EXPECT_EQ(r->selectedId, p.id);
}

TEST(FacePipeline, NoAllocationPerFrameInSteadyState)
{
	Scene s({{FacePose::fromEuler(0, 0, 0, {-0.2f, 0.0f, 0.8f})}, {FacePose::fromEuler(0, 0, 0, {0.25f, 0.02f, 1.2f})}});
	ASSERT_TRUE(s.pipeline_);
	for (int i = 0; i < 40; ++i)
		s.step();
	uint64_t allocations = 0;
	for (int i = 0; i < 30; ++i) {
		s.heads_[0].pose = FacePose::fromEuler(0.01f * i, 0, 0, {-0.2f + 0.001f * i, 0.0f, 0.8f});
		s.render();
		facekiosk::test::AllocCounter counter;
		const FaceResult &r = s.processOnly();
		allocations += counter.count();
		ASSERT_EQ(r.personCount, 2);
	}
	EXPECT_EQ(allocations, 0u);
}

/* The spike filters (session 6, second round) keep fixed-size state: update() still allocates nothing. */
TEST(FacePipeline, SpikeFiltersAllocateNothingPerFrame)
{
	ExpressionOptions o;
	o.spikeMedian = true;
	o.spikeJumpSigmas = 6.0f;
	ExpressionEstimator e;
	e.configure(o);
	Measurements m{};
	size_t allocations = 0;
	for (int i = 0; i < 60; ++i) {
		for (size_t k = 0; k < m.size(); ++k)
			m[k] = 0.3f + 0.01f * float((i * 7 + int(k)) % 5) + (i % 13 == 0 ? 0.2f : 0.0f);
		facekiosk::test::AllocCounter counter;
		e.update(m, 0.9f, i % 20 == 10 ? kAllMeasurements : 0u);
		allocations += counter.count();
	}
	EXPECT_EQ(allocations, 0u);
}

TEST(FacePipeline, StageTimingsAreReported)
{
	Scene s({{FacePose::fromEuler(0, 0, 0, {0.0f, 0.0f, 0.9f})}});
	ASSERT_TRUE(s.pipeline_);
	const FaceResult &r = s.step();
	double sum = 0.0;
	for (size_t i = 0; i < kFaceStageCount; ++i) {
		EXPECT_EQ(r.stages[i].name, kFaceStageNames[i]);
		EXPECT_GE(r.stages[i].ms, 0.0);
		sum += r.stages[i].ms;
	}
	EXPECT_NEAR(sum, r.totalMs, 1e-6 + 1e-3 * r.totalMs);
	EXPECT_GT(r.totalMs, 0.0);
}
