/*
 * An accuracy floor for the whole face pipeline on a short synthetic scenario: ICT-FaceKit rendered by the
 * synth scene (pipeline/synth), the Kinect depth model, dlib's landmarks, then the weights and the pose
 * against the scenario's truth. The thresholds sit below the measured values (docs/ACCURACY.md) with a
 * margin, so that a regression fails CI while noise does not: jawOpen, the blinks and the smiles (r >= 0.9,
 * MAE <= 0.1; measured 0.97-0.98 and 0.03-0.04) and the head pose (median within 2.5 deg and 5 mm).
 * A second scenario stands the person turned by +-25 deg from the first frame, where the pose anchor must
 * not take the turned face for a frontal one (the Must-show: within 2 deg and 5 mm). The first scenario is
 * also run with four other faces (lower floors for the smiles and the pose).
 * Skips without ../shared or dlib's model.
 */
#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "pipeline/face/face_pipeline.h"
#include "pipeline/synth/kinect_model.h"
#include "pipeline/synth/scene.h"
#include "tests/pipeline/assets/ict_fixture.h"
#include "tests/support/test_support.h"

using namespace facekiosk::pipeline;

namespace {

const facekiosk::test::Requirement kModel{"dlib's 68-point model (libdlib-data)", [] {
						  return std::filesystem::exists(std::string(kDefaultDlibModelPath));
					  }};

/* 6 s at 15 fps: neutral, then jawOpen, both blinks, a smile, browInnerUp, each up, held and down. */
constexpr const char *kScenario = R"({"seed": 5, "duration_s": 6.0, "fps": 15, "people": [{"id": 1, "keyframes": [
	{"t": 0, "pose": {"x": 0.02, "y": -0.01, "z": 0.85, "yaw": 0, "pitch": 0, "roll": 0},
	 "weights": {"jawOpen": 0, "eyeBlink_L": 0, "eyeBlink_R": 0, "mouthSmile_L": 0, "mouthSmile_R": 0,
		     "browInnerUp_L": 0, "browInnerUp_R": 0}},
	{"t": 2.0, "weights": {"jawOpen": 0}}, {"t": 2.4, "weights": {"jawOpen": 1}}, {"t": 2.7, "weights": {"jawOpen": 1}},
	{"t": 3.1, "weights": {"jawOpen": 0, "eyeBlink_L": 0, "eyeBlink_R": 0}},
	{"t": 3.4, "weights": {"eyeBlink_L": 1, "eyeBlink_R": 1}}, {"t": 3.6, "weights": {"eyeBlink_L": 1, "eyeBlink_R": 1}},
	{"t": 3.9, "weights": {"eyeBlink_L": 0, "eyeBlink_R": 0, "mouthSmile_L": 0, "mouthSmile_R": 0}},
	{"t": 4.3, "weights": {"mouthSmile_L": 1, "mouthSmile_R": 1}}, {"t": 4.6, "weights": {"mouthSmile_L": 1, "mouthSmile_R": 1}},
	{"t": 5.0, "weights": {"mouthSmile_L": 0, "mouthSmile_R": 0, "browInnerUp_L": 0, "browInnerUp_R": 0}},
	{"t": 5.3, "weights": {"browInnerUp_L": 1, "browInnerUp_R": 1}},
	{"t": 5.7, "weights": {"browInnerUp_L": 0, "browInnerUp_R": 0}}]}]})";

constexpr double kScoreFromS = 1.5; /* the prior alone before that */

/* Turned from the first frame and held, 3 s at 15 fps: the anchor's 30 frames are in after 2 s. A blink and
 * a smile on the way, so that the landmarks move as they do in use. */
std::string turnedScenario(int yawDeg)
{
	return R"({"seed": 7, "duration_s": 3.0, "fps": 15, "people": [{"id": 1, "keyframes": [
	{"t": 0, "pose": {"x": -0.03, "y": 0.01, "z": 0.9, "yaw": )" + std::to_string(yawDeg) +
	       R"(, "pitch": 0, "roll": 0}, "weights": {"eyeBlink_L": 0, "eyeBlink_R": 0, "mouthSmile_L": 0, "mouthSmile_R": 0}},
	{"t": 1.0, "weights": {"eyeBlink_L": 1, "eyeBlink_R": 1}}, {"t": 1.3, "weights": {"eyeBlink_L": 0, "eyeBlink_R": 0}},
	{"t": 2.0, "weights": {"mouthSmile_L": 0.8, "mouthSmile_R": 0.8}}]}]})";
}
constexpr double kTurnedScoreFromS = 2.1;

double pearson(const std::vector<double> &a, const std::vector<double> &b)
{
	const double n = double(a.size());
	double ma = 0, mb = 0;
	for (size_t i = 0; i < a.size(); ++i)
		ma += a[i], mb += b[i];
	ma /= n, mb /= n;
	double sab = 0, saa = 0, sbb = 0;
	for (size_t i = 0; i < a.size(); ++i) {
		sab += (a[i] - ma) * (b[i] - mb);
		saa += (a[i] - ma) * (a[i] - ma);
		sbb += (b[i] - mb) * (b[i] - mb);
	}
	return saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : 0.0;
}

double median(std::vector<double> v)
{
	std::sort(v.begin(), v.end());
	return v.empty() ? 1e9 : v[v.size() / 2];
}

struct Channel {
	explicit Channel(const char *n) : name(n) {}
	const char *name;
	std::vector<double> truth, estimate;
	double mae() const
	{
		double s = 0;
		for (size_t i = 0; i < truth.size(); ++i)
			s += std::fabs(truth[i] - estimate[i]);
		return truth.empty() ? 1e9 : s / double(truth.size());
	}
};

struct ScenarioRun {
	int scored = 0, found = 0;
	std::vector<Channel> channels;
	std::vector<double> positionMm, angleDeg;
	std::vector<double> yawErrorDeg, pitchErrorDeg, rollErrorDeg; /* signed: estimate - truth */
	double neutralMax = 0.0;
};

/* Render the scenario frame by frame, run the pipeline and compare with the truth from scoreFromS on. */
ScenarioRun runScenario(const char *json, double scoreFromS, const FacePipelineOptions &options, std::vector<Channel> channels)
{
	ScenarioRun out;
	out.channels = std::move(channels);
	std::string error;
	const auto scenario = parseScenario(json, error);
	EXPECT_TRUE(scenario) << error;
	if (!scenario)
		return out;
	auto scene = SceneRenderer::create(*scenario, facekiosk::test::ictFaceKit());
	auto pipeline = FacePipeline::create(options);
	EXPECT_TRUE(scene && pipeline);
	if (!scene || !pipeline)
		return out;
	SynthFrame frame;
	std::vector<uint16_t> depthMm(640 * 480);
	std::vector<TruthRow> truth;
	constexpr double kDeg = 180.0 / std::numbers::pi;
	const int64_t frameUs = int64_t(std::lround(1e6 / scenario->fps));
	for (int f = 0; f < scenario->frameCount(); ++f) {
		EXPECT_EQ(scene->render(f, frame), 0);
		for (size_t i = 0; i < depthMm.size(); ++i)
			depthMm[i] = uint16_t(std::lround(kinectRawToMm(frame.depth11[i])));
		const FaceResult &r = pipeline->process({frame.rgb.data(), depthMm.data(), 640, 480, int64_t(f) * frameUs});
		scene->truth(f, truth);
		EXPECT_EQ(truth.size(), 1u);
		if (f / scenario->fps < scoreFromS || truth.size() != 1)
			continue;
		++out.scored;
		if (r.personCount != 1)
			continue;
		++out.found;
		const PersonResult &p = r.people[0];
		const TruthRow &t = truth[0];
		out.positionMm.push_back(1000.0 * (p.pose.translationM.cast<double>() - Eigen::Vector3d(t.pose.xM, t.pose.yM, t.pose.zM)).norm());
		const double yawError = p.pose.yawRad() * kDeg - t.pose.yawDeg, rollError = p.pose.rollRad() * kDeg - t.pose.rollDeg;
		const double pitchError = p.pose.pitchRad() * kDeg - t.pose.pitchDeg;
		out.angleDeg.push_back(std::max({std::fabs(yawError), std::fabs(pitchError), std::fabs(rollError)}));
		out.yawErrorDeg.push_back(yawError);
		out.pitchErrorDeg.push_back(pitchError);
		out.rollErrorDeg.push_back(rollError);
		for (Channel &c : out.channels) {
			const size_t k = *blendshapeIndex(c.name);
			c.truth.push_back(t.weights[k]);
			c.estimate.push_back(p.weights[k]);
		}
		if (std::all_of(t.weights.begin(), t.weights.end(), [](float w) { return w == 0.0f; }))
			out.neutralMax = std::max(out.neutralMax, double(*std::max_element(p.weights.begin(), p.weights.end())));
	}
	return out;
}

} /* namespace */

TEST(FaceAccuracy, ShortSyntheticScenarioMeetsTheFloor)
{
	/* The channels the full scenarios meet r >= 0.9 on (docs/ACCURACY.md). browInnerUp since session 5's
	 * brow refinement and rigid brow reference (r 0.97 / 0.97 here, 0.69 / 0.78 without them). */
	const ScenarioRun r = runScenario(kScenario, kScoreFromS, FacePipelineOptions{},
			  {Channel("jawOpen"), Channel("eyeBlink_L"), Channel("eyeBlink_R"), Channel("mouthSmile_L"),
			   Channel("mouthSmile_R"), Channel("browInnerUp_L"), Channel("browInnerUp_R")});
	ASSERT_GT(r.scored, 0);
	EXPECT_GE(r.found, r.scored - 2) << "the person is tracked in (almost) every scored frame";
	for (const Channel &c : r.channels) {
		const double rc = pearson(c.truth, c.estimate);
		std::printf("%-14s r %.3f MAE %.3f\n", c.name, rc, c.mae());
		EXPECT_GE(rc, 0.9) << c.name;
		EXPECT_LE(c.mae(), 0.1) << c.name;
	}
	/* Reported, not asserted: the neutral target is not met yet (docs/ACCURACY.md). */
	std::printf("neutral max %.3f, position median %.1f mm, angle median %.2f deg\n", r.neutralMax,
		    median(r.positionMm), median(r.angleDeg));
	EXPECT_LE(median(r.positionMm), 5.0);
	EXPECT_LE(median(r.angleDeg), 2.5);
}

/* The same scenario with another face: seven of the nine accuracy scenarios use only the generic face,
 * from which the population prior was measured (docs/ACCURACY.md, "Beyond the evaluation's faces"). The
 * jaw and the blinks must hold for any face. The smiles and the pose depend on the face, so their floors
 * are lower. Those floors sit under the measured values, so that a regression fails; they are not the
 * target. The identities are the calibration renders' faces. */
class AnotherFace : public ::testing::TestWithParam<double>
{
};

TEST_P(AnotherFace, StillReadsTheJawTheBlinksAndTheSmiles)
{
	std::string json = kScenario;
	const std::string id = R"("id": 1, )";
	json.replace(json.find(id), id.size(), id + R"("identity": )" + std::to_string(GetParam()) + ", ");
	const ScenarioRun r = runScenario(json.c_str(), kScoreFromS, FacePipelineOptions{},
			  {Channel("jawOpen"), Channel("eyeBlink_L"), Channel("eyeBlink_R"), Channel("mouthSmile_L"),
			   Channel("mouthSmile_R")});
	ASSERT_GT(r.scored, 0);
	EXPECT_GE(r.found, r.scored - 2);
	/* Measured (session 11, the four faces): jaw 0.957-0.968, blinks 0.938-0.980, smiles 0.916-0.975, MAE
	 * at most 0.107; the pose's median 1.5-5.2 deg and 3.4-10.6 mm (the Must-show's 2 deg / 5 mm is not
	 * met for three of them: the face's shape tilts the anchor, docs/ACCURACY.md). */
	for (const Channel &c : r.channels) {
		const double rc = pearson(c.truth, c.estimate);
		std::printf("identity %+.1f %-14s r %.3f MAE %.3f\n", GetParam(), c.name, rc, c.mae());
		const bool smile = std::string(c.name).starts_with("mouthSmile");
		EXPECT_GE(rc, smile ? 0.85 : 0.9) << c.name;
		EXPECT_LE(c.mae(), 0.15) << c.name;
	}
	std::printf("identity %+.1f: neutral max %.3f, position median %.1f mm, angle median %.2f deg\n", GetParam(),
		    r.neutralMax, median(r.positionMm), median(r.angleDeg));
	EXPECT_LE(median(r.angleDeg), 7.0);
	EXPECT_LE(median(r.positionMm), 15.0);
}

INSTANTIATE_TEST_SUITE_P(FaceAccuracy, AnotherFace, ::testing::Values(0.7, -1.2, 1.8, -0.4));

const std::vector<const char *> kFrownSmileUpper = {"mouthFrown_L", "mouthFrown_R", "mouthSmile_L",
						      "mouthSmile_R", "mouthUpperUp_L", "mouthUpperUp_R"};
const std::vector<const char *> kMouthChannels = {"mouthFrown_L", "mouthFrown_R", "mouthSmile_L", "mouthSmile_R",
						  "mouthUpperUp_L", "mouthUpperUp_R", "mouthStretch_L", "mouthStretch_R",
						  "mouthLeft", "mouthRight"};

/* The largest of these channels' weights over the scored frames of a run. */
static double largestWeight(const char *json, double scoreFromS, const FacePipelineOptions &options, const char *label,
			    const std::vector<const char *> &names = kMouthChannels)
{
	std::vector<Channel> channels;
	for (const char *n : names)
		channels.push_back(Channel(n));
	const ScenarioRun r = runScenario(json, scoreFromS, options, channels);
	EXPECT_GE(r.found, r.scored - 1);
	double most = 0.0;
	const char *which = "";
	for (const Channel &c : r.channels)
		for (float e : c.estimate)
			if (e > most)
				most = e, which = c.name;
	std::printf("%s: the largest of the channels' weights %.3f (%s) over %d scored frames\n", label, most, which,
		    r.scored);
	return most;
}

/* A turned face's mouth references are the person's own places facing the camera
 * (FacePipelineOptions::personHeadReference, session 12). Identity 0.7 faces the camera for 2.6 s (the
 * references need 30 frames), turns to 25 deg and holds still, neutral throughout: with the generic face's
 * references its corners and upper lip moved by the face's difference from it (on cal_crosstalk_a the
 * turned neutral face read mouthFrown 1.0). */
TEST(FaceAccuracy, ATurnedNeutralFaceOfAnotherShapeKeepsItsMouthNeutral)
{
	constexpr const char *kJson = R"({"seed": 12, "duration_s": 6.0, "fps": 15, "people": [{"id": 1, "identity": 0.7,
	"keyframes": [{"t": 0, "pose": {"x": 0.0, "y": 0.0, "z": 0.9, "yaw": 0, "pitch": 0, "roll": 0}, "weights": {"jawOpen": 0}},
	{"t": 2.6, "pose": {"yaw": 0}}, {"t": 3.6, "pose": {"yaw": 25}}]}]})";
	auto mouthMax = [&](bool own) {
		FacePipelineOptions options;
		options.personHeadReference = own;
		return largestWeight(kJson, 3.6, options, own ? "own references on " : "own references off", kFrownSmileUpper);
	};
	const double own = mouthMax(true), generic = mouthMax(false);
	EXPECT_LE(own, 0.1);
	EXPECT_GE(generic - own, 0.2) << "the person's own references are what keep the mouth neutral";
}

/* The person's places are learnt only while the mouth is at rest (personReferenceMaxMouthWeight, session
 * 13). This visitor smiles with the jaw half open through most of their first 2 s facing the camera (30
 * frames at 15 fps), then rests, turns to 25 deg and holds still: places learnt from that smile moved the
 * turned face's references and it read a frown. */
TEST(FaceAccuracy, PlacesLearntWhileSmilingDoNotMakeTheTurnedFaceFrown)
{
	constexpr const char *kJson = R"({"seed": 13, "duration_s": 7.0, "fps": 15, "people": [{"id": 1, "identity": 0.7,
	"keyframes": [{"t": 0, "pose": {"x": 0.0, "y": 0.0, "z": 0.9, "yaw": 0, "pitch": 0, "roll": 0},
	"weights": {"jawOpen": 0, "mouthSmile_L": 0, "mouthSmile_R": 0}},
	{"t": 0.2, "weights": {"jawOpen": 0, "mouthSmile_L": 0, "mouthSmile_R": 0}},
	{"t": 0.6, "weights": {"jawOpen": 0.5, "mouthSmile_L": 0.8, "mouthSmile_R": 0.8}},
	{"t": 2.0, "weights": {"jawOpen": 0.5, "mouthSmile_L": 0.8, "mouthSmile_R": 0.8}},
	{"t": 2.4, "weights": {"jawOpen": 0, "mouthSmile_L": 0, "mouthSmile_R": 0}},
	{"t": 4.6, "pose": {"yaw": 0}}, {"t": 5.6, "pose": {"yaw": 25}}]}]})";
	FacePipelineOptions gated, everyFrame;
	everyFrame.personReferenceMaxMouthWeight = 1.0f;
	const double atRest = largestWeight(kJson, 5.6, gated, "places learnt at rest");
	const double any = largestWeight(kJson, 5.6, everyFrame, "places learnt on every frame");
	EXPECT_LE(atRest, 0.2);
	EXPECT_GE(any - atRest, 0.25) << "learning only at rest is what keeps the turned mouth neutral";
}

/* The person's own mouth depth in the lift (personMouthDepth, session 13, the default since session 15):
 * identity 0.7's mouth lies at another depth than the generic face's, so lifted onto the generic face it
 * moved sideways on the turned head, and the half widths read a stretch. */
TEST(FaceAccuracy, TheOwnMouthDepthKeepsATurnedFaceOfAnotherShapeFromStretching)
{
	constexpr const char *kJson = R"({"seed": 12, "duration_s": 6.0, "fps": 15, "people": [{"id": 1, "identity": 0.7,
	"keyframes": [{"t": 0, "pose": {"x": 0.0, "y": 0.0, "z": 0.9, "yaw": 0, "pitch": 0, "roll": 0}, "weights": {"jawOpen": 0}},
	{"t": 2.6, "pose": {"yaw": 0}}, {"t": 3.6, "pose": {"yaw": 25}}]}]})";
	FacePipelineOptions own, generic;
	ASSERT_TRUE(own.personMouthDepth) << "the default";
	generic.personMouthDepth = false;
	const double withOwn = largestWeight(kJson, 3.6, own, "own mouth depth");
	const double withGeneric = largestWeight(kJson, 3.6, generic, "generic mouth depth");
	EXPECT_LE(withOwn, 0.15);
	EXPECT_GE(withGeneric - withOwn, 0.25) << "the person's own mouth depth is what keeps the mouth neutral";
}

/* The same lift on a pitched face: the generic face's mouth corners, at another depth than the rendered
 * face's, move up or down by the difference times sin(pitch), and pitched down by 15 deg a neutral face read
 * a frown (head_pose.json's neutral frames at -15 deg: mouthFrown_R 0.30, docs/ACCURACY.md "Session 15
 * result"). Identity 0, the generic face itself: dlib places the corners where the render shows them, not at
 * the mesh's landmark vertices. */
TEST(FaceAccuracy, TheOwnMouthDepthKeepsAPitchedNeutralFaceFromFrowning)
{
	constexpr const char *kJson = R"({"seed": 13, "duration_s": 13.0, "fps": 15, "people": [{"id": 1, "identity": 0.0,
	"keyframes": [{"t": 0, "pose": {"x": 0.0, "y": 0.0, "z": 0.9, "yaw": 0, "pitch": 0, "roll": 0}, "weights": {"jawOpen": 0}},
	{"t": 10.5, "pose": {"pitch": 0}}, {"t": 11.5, "pose": {"pitch": -15}}]}]})";
	FacePipelineOptions own, generic;
	generic.personMouthDepth = false;
	const double withOwn = largestWeight(kJson, 11.5, own, "own mouth depth, pitched", kFrownSmileUpper);
	const double withGeneric = largestWeight(kJson, 11.5, generic, "generic mouth depth, pitched", kFrownSmileUpper);
	/* Measured (session 15): 0.014 (mouthSmile_L) with the own depth, 0.130 (mouthFrown_R) without. */
	EXPECT_LE(withOwn, 0.05);
	EXPECT_GE(withGeneric - withOwn, 0.08) << "the person's own mouth depth is what keeps the pitched mouth neutral";
}

/* An open jaw looking up by 15 deg moves the mouth corners down against the inner lips, where facing the
 * camera it does not: head_pose.json's jaw at +15 deg read mouthFrown_L 0.80. The cross-talk model's pitched
 * rows (ExpressionOptions::crosstalkPitch, session 15) take it away. */
TEST(FaceAccuracy, AnOpenJawLookingUpIsNotAFrown)
{
	constexpr const char *kJson = R"({"seed": 14, "duration_s": 14.0, "fps": 15, "people": [{"id": 1, "identity": 0.0,
	"keyframes": [{"t": 0, "pose": {"x": 0.0, "y": 0.0, "z": 0.9, "yaw": 0, "pitch": 0, "roll": 0}, "weights": {"jawOpen": 0}},
	{"t": 10.5, "pose": {"pitch": 0}}, {"t": 11.5, "pose": {"pitch": 15}}, {"t": 12.0, "weights": {"jawOpen": 0}},
	{"t": 12.5, "weights": {"jawOpen": 1}}, {"t": 13.0, "weights": {"jawOpen": 1}}, {"t": 13.5, "weights": {"jawOpen": 0}}]}]})";
	const std::vector<const char *> frowns = {"mouthFrown_L", "mouthFrown_R"};
	FacePipelineOptions pitched, unpitched;
	unpitched.expression.crosstalkPitch = false;
	const double with = largestWeight(kJson, 11.5, pitched, "pitched cross-talk rows", frowns);
	const double without = largestWeight(kJson, 11.5, unpitched, "no pitched rows", frowns);
	EXPECT_LE(with, 0.15);
	EXPECT_GE(without - with, 0.3) << "the pitched rows are what keep the jaw from frowning";
}

class TurnedFromTheStart : public ::testing::TestWithParam<int>
{
};

/* Without the symmetry correction of the anchor the full yaw scenarios read 2.9-3.8 deg (docs/ACCURACY.md,
 * Head pose); here it fails the yaw (+25) and roll (-25) limits, and without leaving out the far nostrils
 * the pitch limit at -25. */
TEST_P(TurnedFromTheStart, HeadPoseWithinTwoDegreesAndFiveMillimetres)
{
	const std::string json = turnedScenario(GetParam());
	const ScenarioRun r = runScenario(json.c_str(), kTurnedScoreFromS, FacePipelineOptions{}, {});
	ASSERT_GT(r.scored, 0);
	EXPECT_GE(r.found, r.scored - 1);
	std::printf("yaw %+d deg: angle median %.2f deg (yaw error %+.2f, pitch %+.2f, roll %+.2f), position median %.1f mm over %zu frames\n",
		    GetParam(), median(r.angleDeg), median(r.yawErrorDeg), median(r.pitchErrorDeg), median(r.rollErrorDeg),
		    median(r.positionMm), r.angleDeg.size());
	EXPECT_LE(median(r.angleDeg), 2.0);
	EXPECT_LE(median(r.positionMm), 5.0);
	/* The anchor's own fault was an overestimated turn with a roll: both stay near 0. */
	EXPECT_LE(std::fabs(median(r.yawErrorDeg)), 0.6);
	EXPECT_LE(std::fabs(median(r.rollErrorDeg)), 0.6);
	/* The far nostrils' depth read the cheek behind the nose: -1.1 deg of pitch at -25 deg with them. */
	EXPECT_LE(std::fabs(median(r.pitchErrorDeg)), 0.7);
}

INSTANTIATE_TEST_SUITE_P(FaceAccuracy, TurnedFromTheStart, ::testing::Values(25, -25),
			 [](const ::testing::TestParamInfo<int> &i) { return i.param > 0 ? "Yaw25" : "YawMinus25"; });

/* The far brow of a turned face (FacePipelineOptions::browAnchor): at -25 deg, a smile slides dlib's far brow
 * points along the brow and its inner raise went unread (browInnerUp_R r 0.31 on yaw_right.json before
 * session 8). Turned from the first frame; the person's brow positions are in after 2 s (30 frames). */
TEST(FaceAccuracy, TheFarBrowOfATurnedFaceReadsItsInnerRaise)
{
	constexpr const char *kJson = R"({"seed": 9, "duration_s": 5.4, "fps": 15, "people": [{"id": 1, "keyframes": [
	{"t": 0, "pose": {"x": 0.0, "y": 0.0, "z": 0.9, "yaw": -25, "pitch": 0, "roll": 0},
	 "weights": {"browInnerUp_R": 0, "mouthSmile_L": 0, "mouthSmile_R": 0}},
	{"t": 2.3, "weights": {"browInnerUp_R": 0}}, {"t": 2.7, "weights": {"browInnerUp_R": 1}},
	{"t": 3.1, "weights": {"browInnerUp_R": 1}}, {"t": 3.5, "weights": {"browInnerUp_R": 0, "mouthSmile_L": 0}},
	{"t": 3.9, "weights": {"mouthSmile_L": 1}}, {"t": 4.3, "weights": {"mouthSmile_L": 1}},
	{"t": 4.7, "weights": {"mouthSmile_L": 0}}]}]})";
	auto run = [&](bool anchor) {
		FacePipelineOptions options;
		options.browAnchor = anchor;
		const ScenarioRun r = runScenario(kJson, 2.1, options, {Channel("browInnerUp_R")});
		EXPECT_GE(r.found, r.scored - 1);
		const Channel &c = r.channels[0];
		const double rc = c.truth.empty() ? 0.0 : pearson(c.truth, c.estimate);
		std::printf("brow anchor %s: browInnerUp_R r %.3f MAE %.3f over %zu frames\n", anchor ? "on " : "off", rc,
			    c.mae(), c.truth.size());
		return rc;
	};
	const double anchored = run(true), plain = run(false);
	EXPECT_GE(anchored, 0.8);
	EXPECT_GE(anchored - plain, 0.2) << "the anchored search is what reads the far brow";
}
