#include "pipeline/face/face_pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <vector>

#include <Eigen/SVD>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/face/brow_refiner.h"
#include "pipeline/face/generic_face.h"
#include "pipeline/face/lip_refiner.h"
#include "pipeline/face/measurements.h"
#include "pipeline/face/stage.h"
#include "pipeline/log.h"

namespace facekiosk::pipeline {

namespace {

constexpr int kMaxRegions = 16;
constexpr float kFaceWidthM = 0.15f; /* ear-to-ear width of the face box dlib's detector draws, roughly */

constexpr int kFirstMouthLandmark = 48;
constexpr size_t kMouthLandmarks = kLandmarkCount - kFirstMouthLandmark;

struct Track {
	bool active = false;
	bool seen = false; /* has produced a pose or landmarks at least once */
	int id = 0;
	int missed = 0;
	int region = -1; /* head region index this frame, -1 none */
	HeadRegion lastRegion;
	bool poseValid = false;
	FacePose rawPose, pose; /* the ICP reference's head frame (camera = pose * reference) */
	/* The generic face's head frame inside the reference's (reference = anchor * generic), averaged
	 * over the first frames with landmarks on depth: reported poses and frontalisation use pose * anchor. */
	FacePose anchor;
	Eigen::Vector4d anchorQuatSum{0, 0, 0, 0};
	Eigen::Vector3d anchorTranslationSum{0, 0, 0};
	int anchorCount = 0;
	std::array<Eigen::Vector3f, kLandmarkCount> cameraM{}; /* landmarks lifted with depth, camera frame */
	std::array<bool, kLandmarkCount> cameraValid{};
	NearestReference reference;
	bool degraded = false;
	float depthCoverage = 0.0f; /* share of the landmarks with valid depth this frame (0: RGB-only lift) */
	/* landmarks */
	bool haveFace = false;
	bool faceFound = false;
	bool faceEverFound = false; /* a person, not just a head region (FacePipelineOptions::reportFacelessHeads) */
	PixelRect faceBox;
	std::array<float, 4> boxRel{};
	/* The last detection's box and its rigid landmarks: the tracked box follows them (options.rigidBox). */
	PixelRect detectedBox;
	std::array<Eigen::Vector2f, 13> detectedRigid{};
	/* The detected box's centre at the face's depth, in the ICP reference's frame (options.boxPoseWeight). */
	Eigen::Vector3f detectedCentreRef{0, 0, 0};
	float detectedDepthM = 0.0f; /* 0: no pose at the detection, the box follows the landmarks */
	int sinceDetect = 0;
	LandmarkPoints points{};
	MouthState mouth; /* how far the corners were moved to the lip colour's end, and the yaw's weight */
	std::array<Eigen::Vector2f, 2> lipOffsetPx{}; /* corners 54, 48: the refined points' mean displacement from dlib's */
	std::array<int, 2> lipOffsetFrames{};
	/* The head's rate of turn (MouthState::turnWeight): the last frame's yaw and time, and the rate's EMA. */
	float lastYawDeg = 0.0f;
	int64_t lastYawUs = -1; /* -1: no frame yet */
	float yawRateDegS = 0.0f;
	LidOffsets lidOffsets; /* the upper lids' edge against dlib's points, this person's mean */
	/* The brow points' head-frame positions, averaged over the person's first frames lifted with depth
	 * (FacePipelineOptions::browAnchor). */
	std::array<Eigen::Vector3f, BrowRefiner::kCount> browHeadM{};
	int browHeadFrames = 0;
	/* Every landmark's head-frame position, averaged over the person's first frames facing the camera
	 * (FacePipelineOptions::personHeadReference). */
	std::array<Eigen::Vector3f, kLandmarkCount> personHeadM{};
	int personHeadFrames = 0;
	/* Each mouth landmark's (48-67) head-frame depth from the Kinect less the generic face's, averaged over
	 * the same frames, and how many had depth there (FacePipelineOptions::personMouthDepth). */
	std::array<float, kMouthLandmarks> personMouthDepthM{};
	std::array<int, kMouthLandmarks> personMouthDepthFrames{};
	bool ownMouthDepth = false; /* this frame was lifted with them */
	float noseMeanXM = 0.0f; /* the frontalised nose tip's mean x (FacePipelineOptions::maxNoseOffPlaneM) */
	int noseFrames = 0;
	Landmarks lm;
	Measurements meas{};
	bool measValid = false;
	float innerEyeM = 0.0f; /* the person's inner eye corner distance, a slow average */
	int innerEyeFrames = 0;
	float sampleW = 0.0f;
	uint32_t heldMeasurements = 0; /* measurements on an occluded part of the face this frame */
	cv::Mat rvec, tvec;
	bool pnpValid = false;
	ExpressionEstimator expr;
};

/*
 * How much a depth frame's measurements may teach the ranges, from the share of landmarks on valid depth.
 * Where depth is missing (nearer than the Kinect's range, shadows) the head pose is biased: at 0.5 m in
 * distance.json the pitch was off by 7-11 deg, which rotates vertical measurements (eyelid +0.09, mouth
 * corner -0.04) and taught a rest the face no longer had once the pose was right (mouthFrown_L 0.95 on a
 * neutral face). Frames lifted without depth (the PnP fallback) frontalise with another pose and get 0.
 */
float depthReliability(float coverage, float minCoverage, float fullCoverage)
{
	if (fullCoverage <= minCoverage)
		return coverage >= minCoverage ? 1.0f : 0.0f;
	return std::clamp((coverage - minCoverage) / (fullCoverage - minCoverage), 0.0f, 1.0f);
}

PixelRect landmarkBounds(const LandmarkPoints &p)
{
	float x0 = p[0].x(), x1 = x0, y0 = p[0].y(), y1 = y0;
	for (const auto &q : p) {
		x0 = std::min(x0, q.x());
		x1 = std::max(x1, q.x());
		y0 = std::min(y0, q.y());
		y1 = std::max(y1, q.y());
	}
	return {int(x0), int(y0), int(x1) + 1, int(y1) + 1};
}

PixelRect expand(const PixelRect &r, float f, int w, int h)
{
	const int dx = int(r.width() * f), dy = int(r.height() * f);
	return {std::max(0, r.x0 - dx), std::max(0, r.y0 - dy), std::min(w, r.x1 + dx), std::min(h, r.y1 + dy)};
}

/* a * b: first b, then a. */
FacePose compose(const FacePose &a, const FacePose &b)
{
	FacePose p;
	p.rotation = a.rotation * b.rotation;
	p.translationM = a.rotation * b.translationM + a.translationM;
	return p;
}

constexpr float kRadToDeg = 180.0f / std::numbers::pi_v<float>;

/* The channels mouthAtRest() looks at: every mouth* channel and jawOpen, picked out at compile time. */
constexpr std::array<bool, kBlendshapeCount> kMouthOrJaw = [] {
	std::array<bool, kBlendshapeCount> m{};
	for (size_t i = 0; i < kBlendshapeCount; ++i)
		m[i] = kBlendshapeNames[i].starts_with("mouth") || kBlendshapeNames[i] == "jawOpen";
	return m;
}();

/* No mouth or jaw weight above maxWeight (the last frame's output; 1: any). */
bool mouthAtRest(const BlendshapeWeights &w, float maxWeight) noexcept
{
	if (maxWeight >= 1.0f)
		return true;
	for (size_t i = 0; i < kBlendshapeCount; ++i)
		if (kMouthOrJaw[i] && w[i] > maxWeight)
			return false;
	return true;
}

/* The head's pitch as reported (the anchored pose), in degrees. */
float headPitchDeg(const Track &t)
{
	return compose(t.rawPose, t.anchor).pitchRad() * kRadToDeg;
}

/* The head's yaw as reported (the anchored pose), in degrees: > 0 turns the subject's left side away. */
float headYawDeg(const Track &t)
{
	return compose(t.rawPose, t.anchor).yawRad() * kRadToDeg;
}

FacePose inverse(const FacePose &a)
{
	FacePose p;
	p.rotation = a.rotation.transpose();
	p.translationM = -(p.rotation * a.translationM);
	return p;
}

/*
 * Landmarks that move with the skull, not with the expression: the nose (bridge, tip, base) and the four
 * eye corners (a blink leaves the corners in place).
 */
constexpr std::array<int, 13> kRigidLandmarks = {27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 39, 42, 45};

/*
 * Rigid least-squares fit camera = pose * model over the valid points (Kabsch, SVD with reflection guard),
 * then once more without the points farther than rejectM. Returns false with fewer than 6 points.
 */
bool fitRigid(const std::array<Eigen::Vector3f, kLandmarkCount> &model, const std::array<Eigen::Vector3f, kLandmarkCount> &cam,
	      const std::array<bool, kLandmarkCount> &valid, float rejectM, FacePose *pose)
{
	std::array<bool, kLandmarkCount> use = valid;
	for (int pass = 0; pass < 2; ++pass) {
		Eigen::Vector3d mm = Eigen::Vector3d::Zero(), mc = Eigen::Vector3d::Zero();
		int n = 0;
		for (int i : kRigidLandmarks)
			if (use[size_t(i)]) {
				mm += model[size_t(i)].cast<double>();
				mc += cam[size_t(i)].cast<double>();
				++n;
			}
		if (n < 6)
			return false;
		mm /= n;
		mc /= n;
		Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
		for (int i : kRigidLandmarks)
			if (use[size_t(i)])
				H += (model[size_t(i)].cast<double>() - mm) * (cam[size_t(i)].cast<double>() - mc).transpose();
		Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
		Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
		if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0)
			D(2, 2) = -1;
		const Eigen::Matrix3d R = svd.matrixV() * D * svd.matrixU().transpose();
		pose->rotation = R.cast<float>();
		pose->translationM = (mc - R * mm).cast<float>();
		for (int i : kRigidLandmarks)
			if (use[size_t(i)] &&
			    (pose->rotation * model[size_t(i)] + pose->translationM - cam[size_t(i)]).norm() > rejectM)
				use[size_t(i)] = false;
	}
	return true;
}

float iou(const PixelRect &a, const PixelRect &b)
{
	const int x0 = std::max(a.x0, b.x0), y0 = std::max(a.y0, b.y0);
	const int x1 = std::min(a.x1, b.x1), y1 = std::min(a.y1, b.y1);
	if (x1 <= x0 || y1 <= y0)
		return 0.0f;
	const float inter = float(x1 - x0) * float(y1 - y0);
	return inter / (float(a.width()) * a.height() + float(b.width()) * b.height() - inter);
}

} /* namespace */

struct FaceFrameContext {
	const FaceFrame *frame = nullptr;
	bool depth = false;
	std::array<HeadRegion, kMaxRegions> regions{};
	int regionCount = 0;
};

struct FacePipeline::Impl {
	FacePipelineOptions options;
	std::unique_ptr<LandmarkDetector> detector;
	BrowRefiner browRefiner;
	BrowRefiner anchoredBrowRefiner; /* options.brows with options.browAnchorSearchIed */
	LidRefiner lidRefiner;
	HeadSegmenter segmenter;
	NearestReference genericHead;
	Eigen::Vector3f genericCentroid{0, 0, 0};
	std::array<Track, kMaxPeople> tracks;
	std::vector<Eigen::Vector3f> cloud;
	cv::Mat gray;
	cv::Mat objectPoints, imagePoints, cameraMatrix;
	std::array<PixelRect, 8> faces{};
	FaceFrameContext ctx;
	FaceResult result;
	int nextId = 1;
	int rgbDetectCounter = 0;
	int selectedId = 0;
	std::array<std::unique_ptr<FaceStage>, kFaceStageCount> stages;

	Track *find(int id)
	{
		for (auto &t : tracks)
			if (t.active && t.id == id)
				return &t;
		return nullptr;
	}
	const Track *find(int id) const { return const_cast<Impl *>(this)->find(id); }

	/* A track the callers see as a person (results, selection). */
	bool reported(const Track &t) const noexcept
	{
		return t.active && t.seen && (t.faceEverFound || options.reportFacelessHeads);
	}

	Track *newTrack()
	{
		for (auto &t : tracks) {
			if (t.active)
				continue;
			t.active = true;
			t.seen = false;
			t.id = nextId++;
			t.missed = 0;
			t.region = -1;
			t.poseValid = false;
			t.anchor = FacePose{};
			t.anchorQuatSum.setZero();
			t.anchorTranslationSum.setZero();
			t.anchorCount = 0;
			t.haveFace = false;
			t.faceFound = false;
			t.faceEverFound = false;
			t.faceBox = PixelRect{};
			t.sinceDetect = 0;
			t.measValid = false;
			t.innerEyeFrames = 0;
			t.pnpValid = false;
			t.lm.valid = false;
			t.lipOffsetFrames = {0, 0};
			t.lastYawUs = -1;
			t.yawRateDegS = 0.0f;
			t.lidOffsets = LidOffsets{};
			t.browHeadFrames = 0;
			t.personHeadFrames = 0;
			t.personMouthDepthFrames = {};
			t.noseFrames = 0;
			t.expr.reset(); /* a new person: the sample sets start from the population prior */
			return &t;
		}
		return nullptr;
	}

	void associate() noexcept;
	void collectCloud(const Track &t, int maxPoints) noexcept;
	void poseTrack(Track &t) noexcept;
	void landmarkTrack(Track &t) noexcept;
	bool fitFace(Track &t, const PixelRect &roi, float expectedPx) noexcept;
	void refineMouth(Track &t) noexcept;
	void refineTurnedBrows(Track &t, const GrayView &img) noexcept;
	void rememberDetection(Track &t, const PixelRect &box) noexcept;
	PixelRect trackedBox(const Track &t) const noexcept;
	/* The landmark fit in a face box, the mean over options.fitBoxes shifted boxes. */
	bool fitInBox(const GrayView &img, const PixelRect &box, LandmarkPoints *points) noexcept;
	LandmarkPoints fitScratch{};
	bool liftWithDepth(Track &t) noexcept;
	void updateAnchor(Track &t) noexcept;
	void refineAnchorBySymmetry(Track &t) noexcept;
	bool liftWithPnp(Track &t) noexcept;
	void correctBias(Track &t, float innerEyeM) const noexcept;
	/* One frame's Kinect depth at the mouth landmarks into the person's offsets from the generic face. */
	void learnMouthDepth(Track &t) const noexcept;
	void detectNewFacesRgb() noexcept;
	void fixSelection() noexcept;
};

namespace {

using Clock = std::chrono::steady_clock;

/* Each stage runs its step for every person; FacePipeline times the calls. */
class LambdaStage final : public FaceStage
{
public:
	using Fn = void (*)(FacePipeline::Impl &, FaceFrameContext &);
	LambdaStage(std::string_view name, std::chrono::microseconds budget, FacePipeline::Impl &impl, Fn fn)
		: name_(name), budget_(budget), impl_(impl), fn_(fn)
	{
	}
	std::string_view name() const override { return name_; }
	std::chrono::microseconds budget() const override { return budget_; }
	int configure(int, int) override { return 0; }
	StageResult process(FaceFrameContext &ctx) noexcept override
	{
		fn_(impl_, ctx);
		return StageResult::Ok;
	}

private:
	std::string_view name_;
	std::chrono::microseconds budget_;
	FacePipeline::Impl &impl_;
	Fn fn_;
};

} /* namespace */

void FacePipeline::Impl::associate() noexcept
{
	for (auto &t : tracks)
		t.region = -1;
	if (ctx.depth) {
		/* Greedy nearest-centroid matching of heads to tracks. */
		std::array<bool, kMaxRegions> used{};
		for (;;) {
			float best = options.trackMatchDistanceM;
			int bt = -1, br = -1;
			for (int i = 0; i < kMaxPeople; ++i) {
				const Track &t = tracks[size_t(i)];
				if (!t.active || t.region >= 0)
					continue;
				for (int r = 0; r < ctx.regionCount; ++r) {
					if (used[size_t(r)])
						continue;
					const float d = (ctx.regions[size_t(r)].centroidM - t.lastRegion.centroidM).norm();
					if (d < best) {
						best = d;
						bt = i;
						br = r;
					}
				}
			}
			if (bt < 0)
				break;
			tracks[size_t(bt)].region = br;
			used[size_t(br)] = true;
		}
		for (int r = 0; r < ctx.regionCount; ++r) {
			if (used[size_t(r)])
				continue;
			Track *t = newTrack();
			if (!t)
				break;
			t->region = r;
		}
	}
	for (auto &t : tracks) {
		if (!t.active)
			continue;
		if (t.region >= 0) {
			t.missed = 0;
			t.lastRegion = ctx.regions[size_t(t.region)];
		} else if (ctx.depth && ++t.missed > options.maxMissedFrames) {
			t.active = false;
		}
	}
}

void FacePipeline::Impl::collectCloud(const Track &t, int maxPoints) noexcept
{
	cloud.clear();
	const HeadRegion &r = ctx.regions[size_t(t.region)];
	const ColorIntrinsics &K = options.intrinsics;
	const float cellPixels = float(options.segmenter.gridStep * options.segmenter.gridStep);
	const int stride = std::max(1, int(std::ceil(std::sqrt(r.cells * cellPixels / float(maxPoints)))));
	const uint16_t *depth = ctx.frame->depthMm;
	const int w = ctx.frame->width;
	for (int v = r.box.y0; v < r.box.y1; v += stride) {
		for (int u = r.box.x0; u < r.box.x1; u += stride) {
			const uint16_t d = depth[size_t(v) * w + u];
			if (!d || !segmenter.contains(r, u, v) || std::fabs(float(d) - r.depthMm) > 250.0f)
				continue;
			if (int(cloud.size()) >= maxPoints)
				return;
			const float z = d * 0.001f;
			cloud.emplace_back((u - K.cx) * z / K.fx, -(v - K.cy) * z / K.fy, z);
		}
	}
}

void FacePipeline::Impl::poseTrack(Track &t) noexcept
{
	if (t.region < 0)
		return;
	const IcpOptions &io = options.icp;
	if (!t.poseValid) {
		/* First frame of a person: fit the generic head, coarse to fine, then keep this frame as reference. */
		collectCloud(t, io.maxDataPoints * 2);
		if (cloud.size() < 50)
			return;
		Eigen::Vector3f c = Eigen::Vector3f::Zero();
		for (const auto &p : cloud)
			c += p;
		c /= float(cloud.size());
		FacePose pose;
		pose.translationM = c - genericCentroid;
		const float rejects[3] = {io.firstFrameRejectM, 0.5f * io.firstFrameRejectM, io.rejectDistanceM};
		/* The generic head differs from any face by more than the robust weights' scale, which is meant for
		 * a face against its own first frame: equal weights here. */
		IcpOptions generic = io;
		generic.robustScaleM = 0.0f;
		for (float rej : rejects)
			alignIcp(cloud, genericHead, io.firstFrameIterations / 3 + 1, rej, generic, &pose);
		collectCloud(t, io.maxReferencePoints);
		const Eigen::Matrix3f Rt = pose.rotation.transpose();
		for (auto &p : cloud)
			p = Rt * (p - pose.translationM);
		if (t.reference.build(cloud, io) < 0)
			return;
		t.rawPose = t.pose = pose;
		t.poseValid = true;
		t.seen = true;
		return;
	}
	collectCloud(t, io.maxDataPoints);
	if (cloud.size() < 30)
		return;
	FacePose pose = t.rawPose;
	const IcpResult r = alignIcp(cloud, t.reference, io.maxIterations, io.rejectDistanceM, io, &pose);
	if (r.inliers < int(cloud.size()) / 3)
		return; /* lost this frame: hold the pose */
	t.rawPose = pose;
	const float a = std::clamp(options.poseSmoothing, 0.0f, 1.0f);
	t.pose.translationM += a * (pose.translationM - t.pose.translationM);
	const Eigen::Quaternionf q0(t.pose.rotation), q1(pose.rotation);
	t.pose.rotation = q0.slerp(a, q1).normalized().toRotationMatrix();
}

void FacePipeline::Impl::rememberDetection(Track &t, const PixelRect &box) noexcept
{
	const PixelRect lb = landmarkBounds(t.points);
	const float lw = float(std::max(1, lb.width())), lh = float(std::max(1, lb.height()));
	t.boxRel = {(box.x0 - lb.x0) / lw, (box.y0 - lb.y0) / lh, (box.x1 - lb.x1) / lw, (box.y1 - lb.y1) / lh};
	t.detectedBox = box;
	for (size_t k = 0; k < kRigidLandmarks.size(); ++k)
		t.detectedRigid[k] = t.points[size_t(kRigidLandmarks[k])];
	t.detectedDepthM = 0.0f;
	if (options.boxPoseWeight > 0.0f && ctx.depth && t.poseValid && t.region >= 0) {
		const ColorIntrinsics &K = options.intrinsics;
		const float z = ctx.regions[size_t(t.region)].depthMm * 0.001f;
		const Eigen::Vector3f cam((0.5f * float(box.x0 + box.x1) - K.cx) * z / K.fx,
					  -(0.5f * float(box.y0 + box.y1) - K.cy) * z / K.fy, z);
		t.detectedCentreRef = t.rawPose.rotation.transpose() * (cam - t.rawPose.translationM);
		t.detectedDepthM = z;
	}
	t.faceBox = box;
	t.sinceDetect = 0;
}

PixelRect FacePipeline::Impl::trackedBox(const Track &t) const noexcept
{
	const PixelRect &b = t.detectedBox;
	Eigen::Vector2f centre;
	float scale = 1.0f;
	if (!options.rigidBox) {
		/* The box follows the last landmarks' bounds with the offsets measured at the last detection. */
		const PixelRect lb = landmarkBounds(t.points);
		const float lw = float(lb.width()), lh = float(lb.height());
		return {lb.x0 + int(t.boxRel[0] * lw), lb.y0 + int(t.boxRel[1] * lh), lb.x1 + int(t.boxRel[2] * lw),
			lb.y1 + int(t.boxRel[3] * lh)};
	}
	/* The detected box moved and scaled as the rigid landmarks (nose, eye corners) moved since the detection:
	 * the bounds of all 68 points grow when the jaw opens or the brows rise, and a box that follows them
	 * feeds the expression back into the next fit (crosstalk, and a rest that drifts after each expression). */
	Eigen::Vector2f c0 = Eigen::Vector2f::Zero(), c1 = Eigen::Vector2f::Zero();
	for (size_t k = 0; k < kRigidLandmarks.size(); ++k) {
		c0 += t.detectedRigid[k];
		c1 += t.points[size_t(kRigidLandmarks[k])];
	}
	c0 /= float(kRigidLandmarks.size());
	c1 /= float(kRigidLandmarks.size());
	float s0 = 0.0f, s1 = 0.0f;
	for (size_t k = 0; k < kRigidLandmarks.size(); ++k) {
		s0 += (t.detectedRigid[k] - c0).norm();
		s1 += (t.points[size_t(kRigidLandmarks[k])] - c1).norm();
	}
	scale = s0 > 1e-3f ? s1 / s0 : 1.0f;
	centre = c1 + scale * (Eigen::Vector2f(0.5f * float(b.x0 + b.x1), 0.5f * float(b.y0 + b.y1)) - c0);
	float k = std::clamp(options.boxPoseWeight, 0.0f, 1.0f);
	if (k > 0.0f && options.boxPoseYawFullDeg > options.boxPoseYawStartDeg) {
		const float yawDeg = std::fabs(headYawDeg(t));
		k *= std::clamp((yawDeg - options.boxPoseYawStartDeg) /
					(options.boxPoseYawFullDeg - options.boxPoseYawStartDeg), 0.0f, 1.0f);
	}
	if (k > 0.0f && ctx.depth && t.poseValid && t.detectedDepthM > 0.0f) {
		/* The detection's centre carried by the head pose: the fitted landmarks play no part in it. */
		const ColorIntrinsics &K = options.intrinsics;
		const Eigen::Vector3f c = t.rawPose.rotation * t.detectedCentreRef + t.rawPose.translationM;
		if (c.z() > 0.1f) {
			centre += k * (Eigen::Vector2f(K.fx * c.x() / c.z() + K.cx, -K.fy * c.y() / c.z() + K.cy) - centre);
			scale += k * (t.detectedDepthM / c.z() - scale);
		}
	}
	const float hw = 0.5f * scale * float(b.width()), hh = 0.5f * scale * float(b.height());
	return {int(std::lround(centre.x() - hw)), int(std::lround(centre.y() - hh)), int(std::lround(centre.x() + hw)),
		int(std::lround(centre.y() + hh))};
}

namespace {

/* Whether every edge of `box` lies within `px` pixels of `last` (a non-empty box). */
bool withinDeadband(const PixelRect &box, const PixelRect &last, int px) noexcept
{
	if (px <= 0 || last.empty())
		return false;
	return std::abs(box.x0 - last.x0) <= px && std::abs(box.y0 - last.y0) <= px && std::abs(box.x1 - last.x1) <= px &&
	       std::abs(box.y1 - last.y1) <= px;
}

} /* namespace */

bool FacePipeline::Impl::fitInBox(const GrayView &img, const PixelRect &box, LandmarkPoints *points) noexcept
{
	if (options.fitBoxes <= 1)
		return detector->fit(img, box, points);
	/* The shifts, in units of boxJitter times the box's size: the box itself, then pairs about it. An even
	 * count leaves the box itself out, so that every count is symmetric about it. */
	static constexpr std::array<std::array<float, 2>, 5> kShifts{{{0, 0}, {1, 1}, {-1, -1}, {1, -1}, {-1, 1}}};
	const int n = std::min(options.fitBoxes, int(kShifts.size()));
	const int first = 1 - n % 2; /* even: from the first pair */
	/* fit()'s convention: the box's corners are (x0, y0) and (x1 - 1, y1 - 1). */
	const Eigen::Vector2f size(float(box.width()), float(box.height()));
	const Eigen::Vector2f centre = Eigen::Vector2f(float(box.x0), float(box.y0)) + 0.5f * (size - Eigen::Vector2f(1, 1));
	std::array<Eigen::Vector2f, kLandmarkCount> sum;
	sum.fill(Eigen::Vector2f::Zero());
	for (int j = 0; j < n; ++j) {
		const size_t k = size_t(first + j);
		const RotatedBox rb{centre + options.boxJitter * Eigen::Vector2f(kShifts[k][0] * size.x(), kShifts[k][1] * size.y()),
				    size, 0.0f};
		if (!detector->fitRotated(img, rb, &fitScratch))
			return false;
		for (size_t i = 0; i < sum.size(); ++i)
			sum[i] += fitScratch[i];
	}
	for (size_t i = 0; i < sum.size(); ++i)
		(*points)[i] = sum[i] / float(n);
	return true;
}

bool FacePipeline::Impl::fitFace(Track &t, const PixelRect &roi, float expectedPx) noexcept
{
	const GrayView img{gray.data, gray.cols, gray.rows, int(gray.step)};
	auto validate = [&]() {
		const PixelRect b = landmarkBounds(t.points);
		const int cx = (b.x0 + b.x1) / 2, cy = (b.y0 + b.y1) / 2;
		if (cx < roi.x0 || cx >= roi.x1 || cy < roi.y0 || cy >= roi.y1)
			return false;
		if (expectedPx > 0 && (b.width() < 0.35f * expectedPx || b.width() > 2.5f * expectedPx))
			return false;
		return b.width() > 8 && b.height() > 8;
	};
	auto detect = [&]() {
		const int n = detector->detectFaces(img, roi, expectedPx, faces);
		if (n <= 0)
			return false;
		/* The largest face: in a head region there is one person. */
		int best = 0;
		for (int i = 1; i < n; ++i)
			if (faces[size_t(i)].width() > faces[size_t(best)].width())
				best = i;
		const PixelRect box = faces[size_t(best)];
		if (!fitInBox(img, box, &t.points))
			return false;
		rememberDetection(t, box);
		return validate();
	};
	++t.sinceDetect;
	/* With depth the head region says where the face is and validate() checks the fit against it: detect
	 * again only on loss (HOG costs milliseconds and allocates). RGB-only, also every N frames. */
	bool tracked = false;
	if (t.haveFace && (ctx.depth || t.sinceDetect < options.redetectEveryFrames)) {
		PixelRect box = trackedBox(t);
		if (withinDeadband(box, t.faceBox, options.boxDeadbandPx))
			box = t.faceBox;
		tracked = fitInBox(img, box, &t.points) && validate();
		if (tracked)
			t.faceBox = box;
	}
	if (!tracked)
		t.haveFace = detect();
	/* After the fit: the tracked box follows the rigid landmarks only, so neither refinement feeds back. */
	if (t.haveFace) {
		if (options.browAnchor && ctx.depth && t.poseValid && t.browHeadFrames >= options.browAnchorFrames)
			refineTurnedBrows(t, img);
		else
			browRefiner.refine(img, &t.points);
		/* A closing eye's lid offset does not teach the person's mean (LidRefinerOptions::closingBlinkWeight). */
		constexpr size_t kBlinkR = *blendshapeIndex("eyeBlink_R"), kBlinkL = *blendshapeIndex("eyeBlink_L");
		lidRefiner.refine(img, &t.points, &t.lidOffsets, {t.expr.weights()[kBlinkR], t.expr.weights()[kBlinkL]});
		refineMouth(t);
	}
	return t.haveFace;
}

/*
 * The brows refined from the image (browRefiner), and on a turned face the brows' inner points' heights
 * taken from a second search centred on the person's own brow positions (Track::browHeadM) projected with
 * this frame's pose, blended in by the yaw's weight (options.browAnchor). Along the eye line the points keep
 * dlib's place: the brows' inward pull under browDown is read there. Facing the camera: browRefiner's alone.
 */
void FacePipeline::Impl::refineTurnedBrows(Track &t, const GrayView &img) noexcept
{
	const float yaw = headYawDeg(t), far = lipFarWeight(options.lips, yaw);
	if (!(far > 0.0f)) {
		browRefiner.refine(img, &t.points);
		return;
	}
	const LandmarkPoints dlib = t.points;
	browRefiner.refine(img, &t.points);
	Eigen::Vector2f across = dlib[45] - dlib[36];
	if (!(across.norm() > 2.0f))
		return;
	across.normalize();
	const ColorIntrinsics &K = options.intrinsics;
	const FacePose posed = compose(t.rawPose, t.anchor);
	LandmarkPoints anchored = dlib;
	for (int k = 0; k < BrowRefiner::kCount; ++k) {
		const Eigen::Vector3f cam = posed.rotation * t.browHeadM[size_t(k)] + posed.translationM;
		if (!(cam.z() > 0.1f))
			return;
		anchored[size_t(BrowRefiner::kFirst + k)] =
			Eigen::Vector2f(K.cx + K.fx * cam.x() / cam.z(), K.cy - K.fy * cam.y() / cam.z());
	}
	if (anchoredBrowRefiner.refine(img, &anchored) == 0)
		return;
	for (int i = BrowRefiner::kFirst; i <= BrowRefiner::kLast; ++i) {
		/* 17-21, the subject's right brow, is the far one at negative yaw (the mouth corners' convention). */
		const bool isFar = (i <= 21) == (yaw < 0.0f);
		if (!isFar && options.browAnchorFarOnly)
			continue;
		const int fromInner = i <= 21 ? 21 - i : i - 22; /* 21 and 22 are the brows' inner ends */
		if (fromInner >= options.browAnchorPoints)
			continue;
		Eigen::Vector2f q = anchored[size_t(i)];
		q += (dlib[size_t(i)] - q).dot(across) * across;
		t.points[size_t(i)] += far * (q - t.points[size_t(i)]);
	}
}

/* The outer mouth corners from the image's lip colour (options.lips): dlib's shape model holds the far
 * corner of a turned face still under a smile. */
void FacePipeline::Impl::refineMouth(Track &t) noexcept
{
	const FaceFrame &f = *ctx.frame;
	const std::array<Eigen::Vector2f, 2> dlib = {t.points[54], t.points[48]};
	const LipRefineResult r = refineMouthCorners(RgbView{f.rgb, f.width, f.height, 3 * f.width}, options.lips,
						     headYawDeg(t), &t.points);
	t.mouth.refinedWeight = {r.weight54, r.weight48};
	const float rate = options.lips.offsetRate;
	if (rate > 0.0f) {
		const std::array<Eigen::Vector2f, 2> refined = {r.corner54, r.corner48};
		const std::array<int, 2> index = {54, 48};
		for (size_t i = 0; i < 2; ++i) {
			const float w = t.mouth.refinedWeight[i];
			if (w <= 0.0f)
				continue;
			const float k = std::max(rate, 1.0f / float(++t.lipOffsetFrames[i]));
			t.lipOffsetPx[i] += k * ((refined[i] - dlib[i]) - t.lipOffsetPx[i]);
			t.points[size_t(index[i])] -= w * t.lipOffsetPx[i];
		}
	}
	const float yaw = headYawDeg(t);
	t.mouth.yawWeight = lipFarWeight(options.lips, yaw);
	/* How fast the head turns, from the reported yaw between frames, halved into an EMA each frame: on
	 * expressions.json's still face the ICP's yaw steps by 0.05 deg (median) and 0.32 deg (p99) between
	 * frames, 9.5 deg/s at p99, under the half widths' start. */
	const int64_t now = ctx.frame->timestampUs;
	if (t.lastYawUs >= 0 && now > t.lastYawUs) {
		const float degS = std::fabs(yaw - t.lastYawDeg) / (1e-6f * float(now - t.lastYawUs));
		t.yawRateDegS += 0.5f * (degS - t.yawRateDegS);
	}
	t.lastYawDeg = yaw;
	t.lastYawUs = now;
	/* Only with a depth pose: the far brow's head-frame reference relies on the ICP (browFarHeadWeight), and
	 * PnP's yaw on the real clips changes by a median 4-8 deg/s between frames (13-22 at p90), so its rate of
	 * turn would pass the half widths' start on most frames (MeasurementDefinitions::halfWidthTurnStartDegS). */
	const bool depthPose = ctx.depth && t.poseValid;
	const float start = options.definitions.halfWidthTurnStartDegS, full = options.definitions.halfWidthTurnFullDegS;
	t.mouth.turnWeight = depthPose && full > start ? std::clamp((t.yawRateDegS - start) / (full - start), 0.0f, 1.0f) : 0.0f;
	t.mouth.farSide = !depthPose ? 0 : yaw > 0.0f ? 1 : yaw < 0.0f ? -1 : 0;
}

bool FacePipeline::Impl::liftWithDepth(Track &t) noexcept
{
	const ColorIntrinsics &K = options.intrinsics;
	const uint16_t *depth = ctx.frame->depthMm;
	const int w = ctx.frame->width, h = ctx.frame->height, r = options.landmarkDepthRadius;
	std::array<float, kLandmarkCount> z{};
	std::array<float, kLandmarkCount> sorted{};
	std::array<uint16_t, 121> win{};
	int nValid = 0;
	for (int i = 0; i < kLandmarkCount; ++i) {
		const int u = int(std::lround(t.points[size_t(i)].x())), v = int(std::lround(t.points[size_t(i)].y()));
		int n = 0;
		for (int y = std::max(0, v - r); y <= std::min(h - 1, v + r); ++y)
			for (int x = std::max(0, u - r); x <= std::min(w - 1, u + r); ++x)
				if (const uint16_t d = depth[size_t(y) * w + x]; d && n < int(win.size()))
					win[size_t(n++)] = d;
		if (n == 0) {
			z[size_t(i)] = 0.0f;
			continue;
		}
		std::nth_element(win.begin(), win.begin() + n / 2, win.begin() + n);
		z[size_t(i)] = win[size_t(n / 2)];
		sorted[size_t(nValid++)] = z[size_t(i)];
	}
	if (nValid < int(options.minValidDepthFraction * kLandmarkCount))
		return false;
	std::nth_element(sorted.begin(), sorted.begin() + nValid / 2, sorted.begin() + nValid);
	const float faceMm = sorted[size_t(nValid / 2)];
	int accepted = 0;
	int occluded = 0;
	for (int i = 0; i < kLandmarkCount; ++i) {
		float d = z[size_t(i)];
		/* The nose (27-35) stands in front of the face by itself; the jaw line (0-16) borders the background. */
		if (((i >= 17 && i <= 26) || i >= 36) && d > 0.0f && d < faceMm - options.occluderInFrontMm)
			++occluded;
		/* Holes and edges (a landmark on the background or a hand): use the face's depth. */
		const bool valid = d && std::fabs(d - faceMm) <= 80.0f;
		if (!valid)
			d = faceMm;
		accepted += valid;
		const float zm = d * 0.001f;
		const Eigen::Vector2f &p = t.points[size_t(i)];
		t.cameraM[size_t(i)] = Eigen::Vector3f((p.x() - K.cx) * zm / K.fx, -(p.y() - K.cy) * zm / K.fy, zm);
		t.cameraValid[size_t(i)] = valid;
	}
	t.depthCoverage = float(accepted) / float(kLandmarkCount);
	if (accepted < int(options.minValidDepthFraction * kLandmarkCount))
		return false;
	/* dlib fits one shape to the whole face: a hand over one eye moves the mouth's landmarks too (on
	 * hand_occlusion.json noseSneer and mouthPucker read 1.0 while only an eye was covered), so an occluder
	 * anywhere holds every measurement. */
	t.heldMeasurements = options.occludedLandmarks > 0 && occluded >= options.occludedLandmarks ? kAllMeasurements : 0u;
	if (options.poseAnchorFrames > 0 && t.anchorCount < options.poseAnchorFrames)
		updateAnchor(t);
	/* Frontalise with the anchored pose: the measurements are taken in the generic face's frame. */
	const FacePose posed = compose(t.rawPose, t.anchor);
	const FacePose head = inverse(posed);
	const auto &face = genericFace68();
	/* The person's own mouth depth once their places are learnt (options.personMouthDepth), where at least
	 * half of those frames had depth at the landmark. */
	const int placeFrames = options.personHeadReferenceFrames;
	t.ownMouthDepth = options.personMouthDepth && options.personHeadReference && options.liftOnModel && placeFrames > 0 &&
			  t.personHeadFrames >= placeFrames;
	for (int i = 0; i < kLandmarkCount; ++i) {
		Eigen::Vector3f cam = t.cameraM[size_t(i)];
		if (options.liftOnModel) { /* along the landmark's ray to the posed generic face */
			Eigen::Vector3f onFace = face[size_t(i)];
			if (const size_t m = size_t(i - kFirstMouthLandmark);
			    t.ownMouthDepth && i >= kFirstMouthLandmark && 2 * t.personMouthDepthFrames[m] >= placeFrames)
				onFace.z() += t.personMouthDepthM[m];
			cam *= (posed.rotation * onFace + posed.translationM).z() / cam.z();
		}
		t.lm.headM[size_t(i)] = head.rotation * cam + head.translationM;
	}
	/* dlib's fit of a turned face jumps to another state now and then, for a frame or a few: its nose tip
	 * lands 8-12 mm sideways in the head frame (yaw_left.json: 69 of 936 frames beyond 6 mm of the mid-plane;
	 * facing the camera at most 2.2 mm), and every measurement moves with it. Such a frame is held, as under
	 * an occluder. Against the person's own mean, not the mid-plane: a nose that is not straight must not
	 * hold a visitor's every frame. */
	if (options.maxNoseOffPlaneM > 0.0f && t.anchorCount >= options.poseAnchorFrames) {
		const float x = t.lm.headM[30].x();
		if (t.noseFrames >= options.poseAnchorFrames && std::fabs(x - t.noseMeanXM) > options.maxNoseOffPlaneM) {
			t.heldMeasurements = kAllMeasurements;
		} else {
			const float k = std::max(options.noseMeanRate, 1.0f / float(++t.noseFrames));
			t.noseMeanXM += k * (x - t.noseMeanXM);
		}
	}
	return true;
}

void FacePipeline::Impl::learnMouthDepth(Track &t) const noexcept
{
	constexpr float kMaxOffsetM = 0.02f; /* a depth window on the background or a hand, not the mouth */
	const FacePose head = inverse(compose(t.rawPose, t.anchor));
	const auto &face = genericFace68();
	for (size_t m = 0; m < kMouthLandmarks; ++m) {
		const size_t i = kFirstMouthLandmark + m;
		if (!t.cameraValid[i])
			continue;
		const float dz = (head.rotation * t.cameraM[i] + head.translationM).z() - face[i].z();
		if (std::fabs(dz) < kMaxOffsetM)
			t.personMouthDepthM[m] += (dz - t.personMouthDepthM[m]) / float(++t.personMouthDepthFrames[m]);
	}
}

void FacePipeline::Impl::updateAnchor(Track &t) noexcept
{
	/* The generic face fitted to this frame's rigid landmarks, expressed in the ICP reference's frame. */
	FacePose fit;
	if (!fitRigid(genericFace68(), t.cameraM, t.cameraValid, options.poseAnchorRejectM, &fit))
		return;
	/* With the head turned, the far nostrils' depth windows reach past the nose's silhouette onto the cheek
	 * behind (9 mm deep at -25 deg yaw): leave them out. The far side is the deeper one of the fitted face. */
	const auto &face = genericFace68();
	const float dz = (fit.rotation * (face[35] - face[31])).z();
	if (options.poseAnchorFarNostrilDeg > 0.0f &&
	    std::fabs(dz) > std::sin(options.poseAnchorFarNostrilDeg / kRadToDeg) * (face[35] - face[31]).norm()) {
		std::array<bool, kLandmarkCount> valid = t.cameraValid;
		for (int i : dz > 0 ? std::array<int, 2>{34, 35} : std::array<int, 2>{31, 32})
			valid[size_t(i)] = false;
		FacePose near;
		if (fitRigid(face, t.cameraM, valid, options.poseAnchorRejectM, &near))
			fit = near;
	}
	const FacePose a = compose(inverse(t.rawPose), fit);
	Eigen::Vector4d q = Eigen::Quaternionf(a.rotation).normalized().coeffs().cast<double>();
	if (t.anchorCount > 0 && q.dot(t.anchorQuatSum) < 0)
		q = -q; /* same hemisphere as the running sum */
	t.anchorQuatSum += q;
	t.anchorTranslationSum += a.translationM.cast<double>();
	++t.anchorCount;
	const Eigen::Vector4d mean = t.anchorQuatSum.normalized();
	t.anchor.rotation = Eigen::Quaternionf(float(mean[3]), float(mean[0]), float(mean[1]), float(mean[2])).toRotationMatrix();
	t.anchor.translationM = (t.anchorTranslationSum / double(t.anchorCount)).cast<float>();
	if (options.poseAnchorSymmetry && t.anchorCount == options.poseAnchorFrames)
		refineAnchorBySymmetry(t);
}

/*
 * A face is mirror-symmetric about its mid-sagittal plane, x = 0 in the generic face's frame, whatever pose
 * it was first seen in; the landmark fit is not: with the person turned from the start it overestimated the
 * turn (yaw_left / yaw_right: +2.7 / -3.1 deg of yaw, +4.2 deg of roll at -25 deg). So the reference cloud's
 * face is mirrored about the anchor's plane and fitted back onto the cloud. With the anchor off by D (a
 * rotation about an axis in the plane, a shift across it), the mirror image lands D^2 away: half the fit
 * corrects the anchor. Pitch and shifts within the plane leave the mirror image in place; they stay the
 * landmarks'. Runs once per person; the cloud buffer is free at this stage.
 */
void FacePipeline::Impl::refineAnchorBySymmetry(Track &t) noexcept
{
	/* The face in the generic face's frame (it looks along -z): the part the landmarks span, plus the forehead. */
	constexpr float kHalfWidthM = 0.065f, kBottomM = -0.085f, kTopM = 0.085f, kBackM = -0.06f;
	constexpr int kRounds = 2;
	const IcpOptions &io = options.icp;
	const size_t n = t.reference.size();
	const size_t stride = std::max<size_t>(1, n / std::max<size_t>(1, cloud.capacity()));
	for (int round = 0; round < kRounds; ++round) {
		const FacePose toGeneric = inverse(t.anchor);
		cloud.clear();
		for (size_t i = 0; i < n && cloud.size() < cloud.capacity(); i += stride) {
			const Eigen::Vector3f g = toGeneric.rotation * t.reference.point(int(i)) + toGeneric.translationM;
			if (std::fabs(g.x()) > kHalfWidthM || g.y() < kBottomM || g.y() > kTopM || g.z() > kBackM)
				continue;
			cloud.push_back(t.anchor.rotation * Eigen::Vector3f(-g.x(), g.y(), g.z()) + t.anchor.translationM);
		}
		if (cloud.size() < 100)
			return;
		FacePose fit;
		alignIcp(cloud, t.reference, io.firstFrameIterations, 2.0f * io.rejectDistanceM / 3.0f, io, &fit);
		const IcpResult r = alignIcp(cloud, t.reference, io.firstFrameIterations, io.rejectDistanceM / 3.0f, io, &fit);
		if (r.inliers < int(cloud.size()) / 3)
			return; /* too little overlap to say */
		const Eigen::AngleAxisf full(fit.rotation);
		FacePose half;
		half.rotation = Eigen::AngleAxisf(0.5f * full.angle(), full.axis()).toRotationMatrix();
		half.translationM = (Eigen::Matrix3f::Identity() + half.rotation).inverse() * fit.translationM;
		log().debug("pose anchor symmetry, round {}: {:.2f} deg, {:.1f} mm, {} of {} points", round,
			    0.5f * full.angle() * kRadToDeg, 1000.0f * half.translationM.norm(), r.inliers, cloud.size());
		t.anchor = compose(inverse(half), t.anchor);
	}
}

bool FacePipeline::Impl::liftWithPnp(Track &t) noexcept
{
	const ColorIntrinsics &K = options.intrinsics;
	for (int i = 0; i < kLandmarkCount; ++i)
		imagePoints.at<cv::Point2f>(i) = cv::Point2f(t.points[size_t(i)].x(), t.points[size_t(i)].y());
	if (!t.pnpValid) {
		/* Start in front of the camera: without a guess the DLT start may land on the point-mirrored
		 * twin behind it (same projection, z < 0). */
		t.rvec.setTo(0.0);
		t.tvec.at<double>(0) = 0.0;
		t.tvec.at<double>(1) = 0.0;
		t.tvec.at<double>(2) = 0.7;
	}
	try {
		if (!cv::solvePnP(objectPoints, imagePoints, cameraMatrix, cv::noArray(), t.rvec, t.tvec, true,
				  cv::SOLVEPNP_ITERATIVE))
			return false;
	} catch (const cv::Exception &) {
		return false;
	}
	t.pnpValid = t.tvec.at<double>(2) > 0.1;
	if (!t.pnpValid)
		return false;
	cv::Mat Rcv;
	cv::Rodrigues(t.rvec, Rcv);
	/* OpenCV's camera has y down: flip y on both sides (F R F, F t). */
	const Eigen::Matrix3f F = Eigen::Vector3f(1, -1, 1).asDiagonal();
	Eigen::Matrix3f R;
	for (int a = 0; a < 3; ++a)
		for (int b = 0; b < 3; ++b)
			R(a, b) = float(Rcv.at<double>(a, b));
	FacePose pose;
	pose.rotation = F * R * F;
	pose.translationM = F * Eigen::Vector3f(float(t.tvec.at<double>(0)), float(t.tvec.at<double>(1)),
						float(t.tvec.at<double>(2)));
	if (!(pose.translationM.z() > 0.1f))
		return false;
	/* PnP poses the generic face; the track's poses live in its ICP reference's frame (anchor = identity
	 * for RGB-only tracks). */
	const FacePose generic = pose;
	pose = compose(generic, inverse(t.anchor));
	t.rawPose = pose;
	if (!t.poseValid) {
		t.pose = pose;
		t.poseValid = true;
	} else {
		const float a = std::clamp(options.poseSmoothing, 0.0f, 1.0f);
		t.pose.translationM += a * (pose.translationM - t.pose.translationM);
		t.pose.rotation = Eigen::Quaternionf(t.pose.rotation).slerp(a, Eigen::Quaternionf(pose.rotation))
					  .normalized()
					  .toRotationMatrix();
	}
	/* Lift each landmark along its ray to the depth of the posed generic face. */
	const Eigen::Matrix3f Rt = generic.rotation.transpose();
	const auto &face = genericFace68();
	for (int i = 0; i < kLandmarkCount; ++i) {
		const float zm = (generic.rotation * face[size_t(i)] + generic.translationM).z();
		const Eigen::Vector2f &p = t.points[size_t(i)];
		const Eigen::Vector3f cam((p.x() - K.cx) * zm / K.fx, -(p.y() - K.cy) * zm / K.fy, zm);
		t.lm.headM[size_t(i)] = Rt * (cam - generic.translationM);
	}
	return true;
}

/* The neutral bias at the reported pose (what analyze writes) and the face's size in pixels (pose_bias.h). */
void FacePipeline::Impl::correctBias(Track &t, float innerEyeM) const noexcept
{
	const FacePose head = compose(t.pose, t.anchor);
	const float z = head.translationM.z();
	const float iedPx = z > 0.1f ? innerEyeM * options.intrinsics.fx / z : 0.0f;
	PoseBiasOptions bias = options.poseBias;
	bias.ownMouthDepth = t.ownMouthDepth;
	correctPoseBias(&t.meas, head.yawRad() * kRadToDeg, head.pitchRad() * kRadToDeg, iedPx, bias);
}

void FacePipeline::Impl::landmarkTrack(Track &t) noexcept
{
	t.faceFound = false;
	t.measValid = false;
	t.heldMeasurements = 0;
	t.ownMouthDepth = false; /* set by liftWithDepth() */
	const int w = ctx.frame->width, h = ctx.frame->height;
	bool lifted = false;
	if (ctx.depth) {
		if (t.region < 0)
			return;
		const HeadRegion &r = ctx.regions[size_t(t.region)];
		const float expectedPx = kFaceWidthM * options.intrinsics.fx / std::max(0.3f, r.depthMm * 0.001f);
		if (!fitFace(t, expand(r.box, 0.15f, w, h), expectedPx))
			return;
		t.faceFound = true;
		t.degraded = false;
		t.depthCoverage = 0.0f;
		lifted = t.poseValid && liftWithDepth(t);
		/* Only frames with depth at nearly every landmark teach the person's own places: nearer than the
		 * Kinect's range the pose is biased by degrees, which would misplace them for the rest of the visit. */
		const bool fullDepth =
			lifted && depthReliability(t.depthCoverage, options.sampleCoverageMin, options.sampleCoverageFull) >= 1.0f;
		if (!lifted) /* too many holes at the landmarks: fall back to the RGB-only pose for this frame */
			t.degraded = true;
		else if (t.browHeadFrames < options.browAnchorFrames && fullDepth) {
			const float k = 1.0f / float(++t.browHeadFrames);
			for (int i = 0; i < BrowRefiner::kCount; ++i) {
				Eigen::Vector3f &m = t.browHeadM[size_t(i)];
				m += k * (t.lm.headM[size_t(BrowRefiner::kFirst + i)] - m);
			}
		}
		/* Nor does a held frame (an occluder, one of dlib's jumps). */
		if (options.personHeadReference && fullDepth && !t.heldMeasurements &&
		    t.personHeadFrames < options.personHeadReferenceFrames && t.mouth.yawWeight <= 0.0f &&
		    mouthAtRest(t.expr.weights(), options.personReferenceMaxMouthWeight)) {
			const float k = 1.0f / float(++t.personHeadFrames);
			for (size_t i = 0; i < kLandmarkCount; ++i)
				t.personHeadM[i] += k * (t.lm.headM[i] - t.personHeadM[i]);
			if (options.personMouthDepth)
				learnMouthDepth(t);
		}
	} else {
		const PixelRect roi = t.haveFace ? expand(t.faceBox, 0.5f, w, h) : PixelRect{0, 0, w, h};
		if (!fitFace(t, roi, 0.0f)) {
			if (++t.missed > options.maxMissedFrames)
				t.active = false;
			return;
		}
		t.missed = 0;
		t.faceFound = true;
		t.degraded = true;
	}
	if (!lifted && !liftWithPnp(t))
		return;
	t.seen = true;
	t.faceEverFound |= t.faceFound;
	t.lm.pixels = t.points;
	t.lm.valid = true;
	/* Normalise by the person's typical inner eye distance, not this frame's: dlib pulls the inner eye
	 * corners together by a few percent when the eyes close, which would scale every measurement. The
	 * landmarks are metric (lifted with depth or the PnP pose), so after the first 30 frames the mean need
	 * not follow anything: an average that keeps learning drifts with the expressions (+3.5 % by the end of
	 * expressions.json, which read as browDown on the neutral face). */
	float normaliser = 0.0f;
	if (options.stableNormaliser) {
		const float ied = innerEyeDistanceM(t.lm);
		if (ied > 0.01f && ied < 0.08f) {
			const float rate = t.innerEyeFrames < 30 ? 1.0f / float(++t.innerEyeFrames) : options.normaliserRate;
			const float clamped = t.innerEyeFrames > 1 ? std::clamp(ied, 0.95f * t.innerEyeM, 1.05f * t.innerEyeM) : ied;
			t.innerEyeM += rate * (clamped - t.innerEyeM);
		}
		normaliser = t.innerEyeM;
	}
	/* The person's own references once learnt, on frames posed from depth (the PnP pose's head frame is
	 * the generic face's). */
	const bool own = options.personHeadReference && lifted && options.personHeadReferenceFrames > 0 &&
			 t.personHeadFrames >= options.personHeadReferenceFrames;
	t.measValid = computeMeasurements(t.lm, &t.meas, normaliser, options.definitions, t.mouth,
					  own ? &t.personHeadM : nullptr);
	if (t.measValid)
		correctBias(t, normaliser > 0.0f ? normaliser : innerEyeDistanceM(t.lm));
	const Eigen::Matrix3f R = t.rawPose.rotation * t.anchor.rotation;
	/* eq. 5: n_c = R (0, 0, -1), n_f = (0, 0, -1): their dot product is R(2, 2). */
	t.sampleW = sampleWeight(t.rawPose.translationM.z(), R(2, 2), options.zOptM, options.distanceSlope,
				 options.normalAlpha);
	if (ctx.depth)
		t.sampleW *= depthReliability(t.depthCoverage, options.sampleCoverageMin, options.sampleCoverageFull);
}

void FacePipeline::Impl::detectNewFacesRgb() noexcept
{
	/* RGB-only: look for faces in the whole frame when nobody is tracked, or every N frames. */
	bool anyFace = false;
	for (const auto &t : tracks)
		anyFace |= t.active && t.haveFace;
	if (anyFace && ++rgbDetectCounter % std::max(1, options.redetectEveryFrames) != 0)
		return;
	const GrayView img{gray.data, gray.cols, gray.rows, int(gray.step)};
	const int n = detector->detectFaces(img, PixelRect{0, 0, gray.cols, gray.rows}, 0.0f, faces);
	for (int i = 0; i < n; ++i) {
		const PixelRect &face = faces[size_t(i)];
		bool known = false;
		for (const auto &t : tracks)
			known |= t.active && t.haveFace && iou(t.faceBox, face) > 0.2f;
		if (known)
			continue;
		/* A face within a face width of where a track had one is that person again (after an occlusion
		 * or a drifted fit): only a face that no track can claim is a new person. */
		Track *t = nullptr;
		float bestPx = 1e9f;
		for (auto &c : tracks) {
			if (!c.active || c.faceBox.empty())
				continue;
			const float dx = 0.5f * float(c.faceBox.x0 + c.faceBox.x1 - face.x0 - face.x1);
			const float dy = 0.5f * float(c.faceBox.y0 + c.faceBox.y1 - face.y0 - face.y1);
			const float d = std::hypot(dx, dy);
			if (d < float(std::max(c.faceBox.width(), face.width())) && d < bestPx) {
				bestPx = d;
				t = &c;
			}
		}
		if (!t)
			t = newTrack();
		if (!t)
			break;
		if (detector->fit(img, faces[size_t(i)], &t->points)) {
			rememberDetection(*t, faces[size_t(i)]);
			t->haveFace = true;
		}
	}
}

void FacePipeline::Impl::fixSelection() noexcept
{
	if (const Track *s = find(selectedId); s && reported(*s))
		return;
	/* The selected person left: follow the nearest one instead. */
	selectedId = 0;
	float bestZ = 1e9f;
	for (const auto &t : tracks) {
		if (!reported(t))
			continue;
		const float z = t.poseValid ? t.pose.translationM.z() : 1e8f;
		if (z < bestZ) {
			bestZ = z;
			selectedId = t.id;
		}
	}
}

FacePipeline::FacePipeline() : impl_(std::make_unique<Impl>()) {}
FacePipeline::~FacePipeline() = default;

std::unique_ptr<FacePipeline> FacePipeline::create(const FacePipelineOptions &options,
						   std::unique_ptr<LandmarkDetector> detector)
{
	if (options.width <= 0 || options.height <= 0) {
		log().error("face pipeline: bad frame size {}x{}", options.width, options.height);
		return nullptr;
	}
	if (!detector)
		detector = createDlibLandmarkDetector(options.landmarkModelPath);
	if (!detector)
		return nullptr;
	std::unique_ptr<FacePipeline> p(new FacePipeline());
	Impl &m = *p->impl_;
	m.options = options;
	m.browRefiner = BrowRefiner(options.brows);
	BrowRefinerOptions anchoredBrows = options.brows;
	anchoredBrows.searchIed = options.browAnchorSearchIed;
	m.anchoredBrowRefiner = BrowRefiner(anchoredBrows);
	m.lidRefiner = LidRefiner(options.lids);
	m.detector = std::move(detector);
	m.segmenter = HeadSegmenter(options.segmenter);
	if (m.segmenter.configure(options.width, options.height) < 0) {
		log().error("face pipeline: bad segmenter options");
		return nullptr;
	}
	const std::vector<Eigen::Vector3f> head = makeGenericHeadModel();
	if (m.genericHead.build(head, options.icp) < 0)
		return nullptr;
	/* Only the part of the model a camera sees in front: its centroid starts the first fit. */
	for (const auto &v : head)
		m.genericCentroid += v;
	m.genericCentroid /= float(head.size());
	m.cloud.reserve(size_t(std::max(options.icp.maxDataPoints * 2, options.icp.maxReferencePoints)) + 1);
	m.gray.create(options.height, options.width, CV_8UC1);
	m.objectPoints.create(kLandmarkCount, 1, CV_32FC3);
	m.imagePoints.create(kLandmarkCount, 1, CV_32FC2);
	const auto &face = genericFace68();
	for (int i = 0; i < kLandmarkCount; ++i)
		m.objectPoints.at<cv::Point3f>(i) = cv::Point3f(face[size_t(i)].x(), -face[size_t(i)].y(), face[size_t(i)].z());
	const ColorIntrinsics &K = options.intrinsics;
	m.cameraMatrix = (cv::Mat_<double>(3, 3) << K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1);
	for (auto &t : m.tracks) {
		t.expr.configure(options.expression);
		t.rvec = cv::Mat::zeros(3, 1, CV_64F);
		t.tvec = cv::Mat::zeros(3, 1, CV_64F);
	}
	using us = std::chrono::microseconds;
	m.stages[0] = std::make_unique<LambdaStage>(kFaceStageNames[0], us(600), m, [](Impl &s, FaceFrameContext &c) {
		c.regionCount = 0;
		if (c.depth)
			c.regionCount = s.segmenter.segment(c.frame->depthMm, s.options.intrinsics, c.regions);
		c.depth = c.regionCount > 0;
		s.associate();
	});
	m.stages[1] = std::make_unique<LambdaStage>(kFaceStageNames[1], us(1500), m, [](Impl &s, FaceFrameContext &c) {
		if (!c.depth)
			return;
		for (auto &t : s.tracks)
			if (t.active)
				s.poseTrack(t);
	});
	m.stages[2] = std::make_unique<LambdaStage>(kFaceStageNames[2], us(3500), m, [](Impl &s, FaceFrameContext &c) {
		cv::Mat rgb(c.frame->height, c.frame->width, CV_8UC3, const_cast<uint8_t *>(c.frame->rgb));
		cv::cvtColor(rgb, s.gray, cv::COLOR_RGB2GRAY);
		if (!c.depth)
			s.detectNewFacesRgb();
		for (auto &t : s.tracks)
			if (t.active)
				s.landmarkTrack(t);
	});
	m.stages[3] = std::make_unique<LambdaStage>(kFaceStageNames[3], us(400), m, [](Impl &s, FaceFrameContext &) {
		for (auto &t : s.tracks)
			if (t.active && t.measValid)
				t.expr.update(t.meas, t.sampleW, t.heldMeasurements, headYawDeg(t), s.ctx.depth && t.poseValid && !t.degraded,
					      headPitchDeg(t));
	});
	for (auto &s : m.stages)
		if (s->configure(options.width, options.height) < 0)
			return nullptr;
	return p;
}

const FaceResult &FacePipeline::process(const FaceFrame &frame) noexcept
{
	Impl &m = *impl_;
	FaceResult &res = m.result;
	if (!frame.rgb || frame.width != m.options.width || frame.height != m.options.height) {
		res.personCount = 0;
		return res;
	}
	m.ctx.frame = &frame;
	m.ctx.depth = frame.depthMm && !m.options.rgbOnly;
	const auto t0 = Clock::now();
	auto last = t0;
	for (size_t i = 0; i < m.stages.size(); ++i) {
		m.stages[i]->process(m.ctx);
		const auto now = Clock::now();
		res.stages[i] = {m.stages[i]->name(), std::chrono::duration<double, std::milli>(now - last).count()};
		last = now;
	}
	m.fixSelection();
	res.totalMs = std::chrono::duration<double, std::milli>(last - t0).count();
	res.timestampUs = frame.timestampUs;
	res.depthUsed = m.ctx.depth;
	res.selectedId = m.selectedId;
	res.personCount = 0;
	for (const auto &t : m.tracks) {
		if (!m.reported(t))
			continue;
		PersonResult &p = res.people[size_t(res.personCount++)];
		p.id = t.id;
		p.selected = t.id == m.selectedId;
		p.degraded = t.degraded;
		p.faceFound = t.faceFound;
		p.pose = compose(t.pose, t.anchor);
		p.weights = t.expr.weights();
		p.headBox = t.region >= 0 ? m.ctx.regions[size_t(t.region)].box : t.faceBox;
	}
	/* Stable order for callers: by id. */
	std::sort(res.people.begin(), res.people.begin() + res.personCount,
		  [](const PersonResult &a, const PersonResult &b) { return a.id < b.id; });
	return res;
}

const FaceResult &FacePipeline::lastResult() const { return impl_->result; }

void FacePipeline::selectNext() noexcept
{
	Impl &m = *impl_;
	int best = 0, lowest = 0;
	for (const auto &t : m.tracks) {
		if (!m.reported(t))
			continue;
		if (t.id > m.selectedId && (!best || t.id < best))
			best = t.id;
		if (!lowest || t.id < lowest)
			lowest = t.id;
	}
	m.selectedId = best ? best : lowest;
}

void FacePipeline::selectPrevious() noexcept
{
	Impl &m = *impl_;
	int best = 0, highest = 0;
	for (const auto &t : m.tracks) {
		if (!m.reported(t))
			continue;
		if (t.id < m.selectedId && t.id > best)
			best = t.id;
		highest = std::max(highest, t.id);
	}
	m.selectedId = best ? best : highest;
}

int FacePipeline::selectedId() const noexcept { return impl_->selectedId; }

void FacePipeline::reset() noexcept
{
	for (auto &t : impl_->tracks)
		t.active = false;
	impl_->selectedId = 0;
}

const Landmarks *FacePipeline::landmarks(int id) const
{
	const Track *t = impl_->find(id);
	return t && t->lm.valid ? &t->lm : nullptr;
}

const Measurements *FacePipeline::measurements(int id) const
{
	const Track *t = impl_->find(id);
	return t && t->measValid ? &t->meas : nullptr;
}

const ExpressionEstimator *FacePipeline::expression(int id) const
{
	const Track *t = impl_->find(id);
	return t ? &t->expr : nullptr;
}

} /* namespace facekiosk::pipeline */
