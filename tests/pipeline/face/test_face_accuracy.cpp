/*
 * An accuracy floor for the whole face pipeline on a short synthetic scenario: ICT-FaceKit rendered by the
 * synth scene (pipeline/synth), the Kinect depth model, dlib's landmarks, then the weights and the pose
 * against the scenario's truth. The thresholds sit below the measured values (docs/ACCURACY.md) with a
 * margin, so that a regression fails CI while noise does not: jawOpen, the blinks and the smiles (r >= 0.9,
 * MAE <= 0.1; measured 0.97-0.98 and 0.03-0.04) and the head pose (median within 2.5 deg and 5 mm).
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

} /* namespace */

TEST(FaceAccuracy, ShortSyntheticScenarioMeetsTheFloor)
{
	std::string error;
	const auto scenario = parseScenario(kScenario, error);
	ASSERT_TRUE(scenario) << error;
	auto scene = SceneRenderer::create(*scenario, facekiosk::test::ictFaceKit());
	ASSERT_TRUE(scene);
	FacePipelineOptions options;
	auto pipeline = FacePipeline::create(options);
	ASSERT_TRUE(pipeline);

	/* The channels the full scenarios meet r >= 0.9 on (docs/ACCURACY.md); the brows are not asserted: in a
	 * 6 s scenario their ranges are still the prior's. */
	std::vector<Channel> channels = {{"jawOpen", {}, {}},      {"eyeBlink_L", {}, {}},   {"eyeBlink_R", {}, {}},
					 {"mouthSmile_L", {}, {}}, {"mouthSmile_R", {}, {}}};
	std::vector<double> positionMm, angleDeg;
	double neutralMax = 0.0;
	int scored = 0, found = 0;
	SynthFrame frame;
	std::vector<uint16_t> depthMm(640 * 480);
	std::vector<TruthRow> truth;
	constexpr double kDeg = 180.0 / std::numbers::pi;
	for (int f = 0; f < scenario->frameCount(); ++f) {
		ASSERT_EQ(scene->render(f, frame), 0);
		for (size_t i = 0; i < depthMm.size(); ++i)
			depthMm[i] = uint16_t(std::lround(kinectRawToMm(frame.depth11[i])));
		const FaceResult &r = pipeline->process({frame.rgb.data(), depthMm.data(), 640, 480, int64_t(f) * 66667});
		scene->truth(f, truth);
		ASSERT_EQ(truth.size(), 1u);
		if (f / scenario->fps < kScoreFromS)
			continue;
		++scored;
		if (r.personCount != 1)
			continue;
		++found;
		const PersonResult &p = r.people[0];
		const TruthRow &t = truth[0];
		positionMm.push_back(1000.0 * (p.pose.translationM.cast<double>() - Eigen::Vector3d(t.pose.xM, t.pose.yM, t.pose.zM)).norm());
		angleDeg.push_back(std::max({std::fabs(p.pose.yawRad() * kDeg - t.pose.yawDeg),
					     std::fabs(p.pose.pitchRad() * kDeg - t.pose.pitchDeg),
					     std::fabs(p.pose.rollRad() * kDeg - t.pose.rollDeg)}));
		for (Channel &c : channels) {
			const size_t k = *blendshapeIndex(c.name);
			c.truth.push_back(t.weights[k]);
			c.estimate.push_back(p.weights[k]);
		}
		if (std::all_of(t.weights.begin(), t.weights.end(), [](float w) { return w == 0.0f; }))
			neutralMax = std::max(neutralMax, double(*std::max_element(p.weights.begin(), p.weights.end())));
	}
	ASSERT_GT(scored, 0);
	EXPECT_GE(found, scored - 2) << "the person is tracked in (almost) every scored frame";
	for (const Channel &c : channels) {
		const double r = pearson(c.truth, c.estimate);
		std::printf("%-14s r %.3f MAE %.3f\n", c.name, r, c.mae());
		EXPECT_GE(r, 0.9) << c.name;
		EXPECT_LE(c.mae(), 0.1) << c.name;
	}
	/* Reported, not asserted: the neutral target is not met yet (docs/ACCURACY.md). */
	std::printf("neutral max %.3f, position median %.1f mm, angle median %.2f deg\n", neutralMax,
		    median(positionMm), median(angleDeg));
	EXPECT_LE(median(positionMm), 5.0);
	EXPECT_LE(median(angleDeg), 2.5);
}
