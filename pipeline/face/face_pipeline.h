#pragma once

#include <array>
#include <memory>
#include <string>
#include <string_view>

#include "pipeline/face/brow_refiner.h"
#include "pipeline/face/expression.h"
#include "pipeline/face/face_types.h"
#include "pipeline/face/head_segmenter.h"
#include "pipeline/face/icp.h"
#include "pipeline/face/landmark_detector.h"
#include "pipeline/face/lip_refiner.h"
#include "pipeline/face/pose_bias.h"

namespace facekiosk::pipeline {

inline constexpr int kMaxPeople = 4;
inline constexpr int kFaceStageCount = 4;
/** \brief Stage names, in order, as --stats and the benchmarks report them. */
inline constexpr std::array<std::string_view, kFaceStageCount> kFaceStageNames = {"segment", "pose", "landmarks",
										   "expression"};

struct FacePipelineOptions {
	int width = 640;
	int height = 480;
	ColorIntrinsics intrinsics;
	SegmenterOptions segmenter;
	IcpOptions icp;
	ExpressionOptions expression;
	float poseSmoothing = 0.7f;       /* EMA weight of the new ICP pose (paper: a moving average) */
	int redetectEveryFrames = 150;    /* RGB-only: face detection every N frames (and on loss); with depth only on loss */
	int maxMissedFrames = 20;         /* a track survives this many frames without its head (occlusions) */
	float trackMatchDistanceM = 0.25f;
	float minValidDepthFraction = 0.5f; /* of the landmarks: below it, the frame is processed RGB-only */
	/* With depth, a frame's sample weight is scaled by its landmarks' depth coverage: 0 below
	 * sampleCoverageMin (and for frames lifted without depth), 1 from sampleCoverageFull. A poorly covered
	 * face has a biased pose, and its measurements would teach a wrong rest (docs/ACCURACY.md, distance). */
	float sampleCoverageMin = 0.7f;
	float sampleCoverageFull = 0.85f;
	bool rgbOnly = false;             /* ignore depth entirely (video files) */
	/* A head region on which no face was ever found is not reported as a person (nor selectable): at a
	 * pitch of -15 deg the synthetic visitor's shoulder split off as a second head, posed at yaw -90 deg
	 * for 4 s (head_pose.json); a coat or the back of a head would do the same to a kiosk. */
	bool reportFacelessHeads = false;
	int landmarkDepthRadius = 2;      /* landmark depth = median of the valid depths in a 5x5 window */
	/* Occlusion (a hand): a brow, eye or mouth landmark whose depth lies this far in front of the face's
	 * median is on an occluder; with occludedLandmarks of them, every measurement is held this frame,
	 * neither sampled nor updated, so the weights keep their last values, and after
	 * ExpressionOptions::occlusionHoldFrames relax towards rest (0: off). */
	float occluderInFrontMm = 40.0f;
	int occludedLandmarks = 2;
	/* The ICP reference's frame comes from the generic head's fit at the first frame; the generic face's
	 * rigid landmarks (nose, eye corners) lifted with depth then anchor the head frame over this many frames
	 * (0: off, the ICP fit alone). */
	int poseAnchorFrames = 30;
	float poseAnchorRejectM = 0.01f;  /* landmarks farther than this from the first fit are left out */
	/* Once the anchor's frames are in, correct its yaw, roll and sideways offset with the face's mirror
	 * symmetry (the reference cloud mirrored about the anchor's mid-sagittal plane, fitted back onto itself):
	 * a person who stands turned from the start biases the landmark fit by the turn (docs/pipeline.md). */
	bool poseAnchorSymmetry = true;
	float poseAnchorFarNostrilDeg = 12.0f; /* turned further than this, the far nostrils leave the anchor fit (0: never) */
	/* Frontalisation: lift each landmark along its ray to the posed generic face (true), or to its own
	 * depth (false). A landmark's own Kinect depth is noisy by millimetres, which a turned head rotates
	 * into the frontal plane where the measurements are taken; the depth still poses the head. */
	bool liftOnModel = true;
	/* Divide the measurements by the person's slowly averaged inner eye distance (true) or by each frame's
	 * (false, the paper's literal reading). */
	bool stableNormaliser = true;
	float normaliserRate = 0.0f; /* EMA rate of the stable normaliser after its first 30 frames (0: frozen) */
	/* The eyelid and browDown definitions; ExpressionOptions::defaultMeasurementConfigs() gives the prior
	 * that goes with each. */
	MeasurementDefinitions definitions;
	/* The neutral face's modelled bias at the estimated yaw, pitch and face size, subtracted from the
	 * measurements (session 6, pose_bias.h; pose = size = false: the measurements before it). */
	PoseBiasOptions poseBias;
	/* The brow points moved onto the brow's upper edge in the image after the landmark fit (enabled =
	 * false: dlib's points, the behaviour before session 5; docs/pipeline.md "Brows"). */
	BrowRefinerOptions brows;
	/* On a turned face the brows' inner browAnchorPoints points take their height from a search centred on
	 * the person's own brow positions (their head-frame mean over the first browAnchorFrames frames with
	 * depth at nearly every landmark) projected with each frame's head pose, not on dlib's points; blended in
	 * with the mouth corners' yaw ramp (LipRefinerOptions startDeg, fullDeg). dlib slides a turned face's
	 * inner brow points along and across the brow (the far brow's p20, p21 by 5-9 mm under either smile at
	 * -25 deg yaw, the near brow's p22 3 mm outwards at the top of its own raise), where browRefiner's search
	 * then reads another part of the brow, or none (browInnerUp_R r 0.31 at -25 deg). The points keep dlib's
	 * place along the eye line: browDown's inward pull is read there, and all five anchored lost browDown.
	 * With depth only; false: before session 8 (docs/ACCURACY.md, session 8). */
	bool browAnchor = true;
	int browAnchorFrames = 30;
	int browAnchorPoints = 2;          /* from each brow's inner end: 21, 20 (right brow) and 22, 23 (left) */
	float browAnchorSearchIed = 0.5f;  /* the search's half-length around the projected brow point */
	bool browAnchorFarOnly = false;    /* the far brow alone (session 8's first version) */
	/* On a turned face the references of the mouth, the lids, the upper lip and the brows move towards
	 * head-frame places (MeasurementDefinitions): the person's own, their head-frame landmarks averaged over
	 * their first personHeadReferenceFrames frames facing the camera (yaw within LipRefinerOptions::startDeg)
	 * with depth at nearly every landmark, not held; before that, and false: the generic face's, which
	 * differ from every other face by its shape, so that turning read as an expression (a neutral face at
	 * 25 deg: mouthFrown 1.0 on identity 0.7; docs/ACCURACY.md, session 12). The brows' reference takes the
	 * person's sideways place and keeps the generic face's height. With depth only. */
	bool personHeadReference = true;
	int personHeadReferenceFrames = 30;
	/* Only frames whose last mouth and jaw weights are all at most this teach the person's places (and
	 * their mouth's depth, below): a visitor who opens the jaw or smiles while facing the camera would
	 * otherwise teach that mouth as the rest (1: every frame; session 13). */
	float personReferenceMaxMouthWeight = 0.25f;
	/* liftOnModel with the person's own mouth depth (session 13; on since session 15): each mouth landmark
	 * (48-67) is lifted to the posed generic face's landmark moved along the head's depth axis by the
	 * person's mean depth offset from it, measured with the Kinect's depth over the same frames as
	 * personHeadReference. The generic face's depth alone puts a mouth that lies deeper or shallower on this
	 * face sideways by the difference times sin(yaw) on a turned head (halfWidthL at +25 deg: -0.146 of the
	 * inner eye distance on identity 0.7), and up or down by it times sin(pitch) (the corners read a frown
	 * at -15 deg of pitch). The pose-bias table's mouth rows fitted on this lift are used with it
	 * (PoseBiasOptions::ownMouthDepth). false: the generic face's depth, before session 15.
	 * docs/ACCURACY.md, "Session 15 result". */
	bool personMouthDepth = true;
	/* With depth, a frame whose frontalised nose tip (p30) lies farther than this sideways from the person's
	 * mean place (an EMA at noseMeanRate over the frames not held) holds every measurement: dlib's fit of a
	 * turned face jumps to another state for a frame or a few (0: never; docs/ACCURACY.md, session 8). */
	float maxNoseOffPlaneM = 0.006f;
	float noseMeanRate = 0.02f;
	LidRefinerOptions lids;
	/* The outer mouth corners moved to where the image's lip colour ends, after each landmark fit
	 * (docs/pipeline.md; lips.enabled = false: dlib's corners). */
	LipRefinerOptions lips;
	/* Landmark tracking: the next frame's face box is the last detection's, moved and scaled with the rigid
	 * landmarks (true), or the last landmarks' bounds with the detection's offsets (false). */
	bool rigidBox = true;
	/* With depth, how far the tracked box is pulled towards the last detection's box moved and scaled by
	 * the head pose since then, in which the fitted landmarks play no part (0: rigidBox's box alone; 1: the
	 * pose's box alone), scaled from 0 at boxPoseYawStartDeg of head yaw to 1 at boxPoseYawFullDeg (full <=
	 * start: at every yaw). A box made from the last fit feeds each fit into the next: on a still face the
	 * rounded box and dlib's fit fell into a cycle of 10 frames in which the far brow moved 5 mm and browEye
	 * 0.2 ied. Session 4 kept the landmarks' box (facing the camera it helped dlib close the eyes); since
	 * session 10 the pose's box is the default at every yaw, with fitBoxes = 3 (docs/ACCURACY.md). */
	float boxPoseWeight = 1.0f;
	float boxPoseYawStartDeg = 0.0f;
	float boxPoseYawFullDeg = 0.0f;
	/* Each landmark fit is the mean of this many fits (1-5) in boxes shifted diagonally by boxJitter of the
	 * box's size, the box itself among them when the count is odd: dlib's fit moves with the box by a pixel,
	 * and the mean moves less (1: one fit in the box itself, before session 10). */
	int fitBoxes = 3;
	float boxJitter = 0.02f;
	/* The tracked box keeps its last place while every edge of the new one lies within this many pixels of
	 * it (0: a new box every frame, the default). Tried in session 10 against the cycle above and not kept:
	 * each hold keeps its own error (docs/ACCURACY.md). */
	int boxDeadbandPx = 0;
	float zOptM = 0.5f;               /* eq. 4 */
	float distanceSlope = 0.2f;       /* eq. 4 */
	float normalAlpha = 0.5f;         /* eq. 5 */
	std::string landmarkModelPath = std::string(kDefaultDlibModelPath);
};

struct StageTiming {
	std::string_view name;
	double ms = 0.0;
};

/** \brief The result of one frame: every tracked person, the selection and per-stage timings. */
struct FaceResult {
	int64_t timestampUs = 0;
	int personCount = 0;
	std::array<PersonResult, kMaxPeople> people{};
	int selectedId = 0; /* 0: nobody */
	std::array<StageTiming, kFaceStageCount> stages{};
	double totalMs = 0.0;
	bool depthUsed = false;
};

struct FaceFrameContext;

/**
 * \brief The face pipeline: depth head segmentation, ICP head pose, landmarks, measurements, sample sets,
 * ranges and blendshape weights, for up to kMaxPeople people with stable ids. \context pipeline thread
 */
class FacePipeline
{
public:
	/** \brief \p detector nullptr: dlib's (libdlib-data). \return nullptr on failure (logged) */
	static std::unique_ptr<FacePipeline> create(const FacePipelineOptions &options,
						    std::unique_ptr<LandmarkDetector> detector = nullptr);
	~FacePipeline();

	/** \brief Process one frame. Allocates nothing in steady state. */
	const FaceResult &process(const FaceFrame &frame) noexcept;
	const FaceResult &lastResult() const;

	/** \brief Select the tracked person with the next higher / lower id (wraps). */
	void selectNext() noexcept;
	void selectPrevious() noexcept;
	int selectedId() const noexcept;
	/** \brief Forget every person (new ids, fresh sample sets). */
	void reset() noexcept;

	/** \brief Diagnostics of the person with this id: landmarks, measurements, expression state. */
	const Landmarks *landmarks(int id) const;
	const Measurements *measurements(int id) const;
	const ExpressionEstimator *expression(int id) const;

	struct Impl; /* internal: public only so that the stages in face_pipeline.cpp can name it */

private:
	FacePipeline();
	std::unique_ptr<Impl> impl_;
};

} /* namespace facekiosk::pipeline */
