#include <gtest/gtest.h>

#include "pipeline/synth/scenario.h"

using namespace facekiosk::pipeline;

namespace {

std::string parseError(const std::string &json)
{
	std::string error;
	auto s = parseScenario(json, error);
	EXPECT_FALSE(s) << json;
	return error;
}

const std::size_t kJaw = *blendshapeIndex("jawOpen");
const std::size_t kSmileL = *blendshapeIndex("mouthSmile_L");

} /* namespace */

TEST(Scenario, ParsesTheIssueExample)
{
	const std::string json = R"({"seed": 1, "duration_s": 20, "fps": 30, "people": [{"id": 1, "identity": 0.0,
		"enter_s": 0, "leave_s": 20, "keyframes": [{"t": 0.0, "pose": {"x": 0, "y": 0, "z": 0.9, "yaw": 0,
		"pitch": 0, "roll": 0}, "weights": {"jawOpen": 0.0}}]}], "occluders": [{"t0": 5, "t1": 6, "x": 0.0,
		"y": -0.05, "z": 0.7, "r": 0.04}], "lighting": {"intensity": 1.0}})";
	std::string error;
	auto s = parseScenario(json, error);
	ASSERT_TRUE(s) << error;
	EXPECT_EQ(s->seed, 1u);
	EXPECT_EQ(s->frameCount(), 600);
	ASSERT_EQ(s->people.size(), 1u);
	EXPECT_EQ(s->people[0].id, 1);
	EXPECT_DOUBLE_EQ(s->people[0].leaveS, 20.0);
	ASSERT_EQ(s->occluders.size(), 1u);
	EXPECT_DOUBLE_EQ(s->occluders[0].yM, -0.05);
	EXPECT_DOUBLE_EQ(s->occluders[0].rM, 0.04);
	EXPECT_DOUBLE_EQ(s->lightIntensity, 1.0);
	EXPECT_EQ(s->head, HeadSource::Auto);
}

TEST(Scenario, DefaultsAndExtensions)
{
	std::string error;
	auto s = parseScenario(R"({"duration_s": 2, "head": "procedural", "depth": {"sigma_raw": 0, "shadows": false},
		"people": [{"id": 4, "keyframes": [{"t": 0}]}]})", error);
	ASSERT_TRUE(s) << error;
	EXPECT_EQ(s->seed, 0u);
	EXPECT_DOUBLE_EQ(s->fps, 30.0);
	EXPECT_EQ(s->frameCount(), 60);
	EXPECT_EQ(s->head, HeadSource::Procedural);
	EXPECT_FALSE(s->noise.shadows);
	EXPECT_DOUBLE_EQ(s->noise.sigmaRaw, 0.0);
	EXPECT_DOUBLE_EQ(s->people[0].leaveS, 2.0);
	const PersonState st = evaluate(s->people[0], 1.0);
	EXPECT_DOUBLE_EQ(st.pose.zM, kDefaultPose[kPoseZ]);
	EXPECT_DOUBLE_EQ(st.pose.yawDeg, 0.0);
	for (float w : st.weights)
		EXPECT_EQ(w, 0.0f);
}

TEST(Scenario, ChannelsInterpolateIndependently)
{
	std::string error;
	auto s = parseScenario(R"({"duration_s": 10, "people": [{"id": 1, "keyframes": [
		{"t": 0, "pose": {"x": 0.1, "z": 1.0}},
		{"t": 2, "pose": {"yaw": 20}, "weights": {"jawOpen": 1.0}},
		{"t": 4, "pose": {"z": 2.0}, "weights": {"mouthSmile_L": 0.5}},
		{"t": 6, "weights": {"jawOpen": 0.0, "mouthSmile_L": 1.0}}]}]})", error);
	ASSERT_TRUE(s) << error;
	const ScenarioPerson &p = s->people[0];
	/* z: set at 0 and 4, linear between, held after. */
	EXPECT_NEAR(evaluate(p, 1.0).pose.zM, 1.25, 1e-9);
	EXPECT_NEAR(evaluate(p, 9.0).pose.zM, 2.0, 1e-9);
	/* x: set once, held. */
	EXPECT_NEAR(evaluate(p, 5.0).pose.xM, 0.1, 1e-9);
	/* yaw: first set at 2: holds that value before (the starting pose), holds after. */
	EXPECT_NEAR(evaluate(p, 0.5).pose.yawDeg, 20.0, 1e-9);
	EXPECT_NEAR(evaluate(p, 8.0).pose.yawDeg, 20.0, 1e-9);
	/* jawOpen: 0 until first set at t=2, then 1 -> 0 between 2 and 6. */
	EXPECT_EQ(evaluate(p, 1.9).weights[kJaw], 0.0f);
	EXPECT_NEAR(evaluate(p, 2.0).weights[kJaw], 1.0f, 1e-6f);
	EXPECT_NEAR(evaluate(p, 5.0).weights[kJaw], 0.25f, 1e-6f);
	EXPECT_NEAR(evaluate(p, 7.0).weights[kJaw], 0.0f, 1e-6f);
	/* mouthSmile_L: 0 before 4, 0.5 -> 1 between 4 and 6. */
	EXPECT_EQ(evaluate(p, 3.0).weights[kSmileL], 0.0f);
	EXPECT_NEAR(evaluate(p, 5.0).weights[kSmileL], 0.75f, 1e-6f);
	EXPECT_NEAR(evaluate(p, 6.5).weights[kSmileL], 1.0f, 1e-6f);
}

TEST(Scenario, PresenceWindow)
{
	std::string error;
	auto s = parseScenario(R"({"duration_s": 10, "people": [{"id": 2, "enter_s": 2, "leave_s": 5, "keyframes": [{"t": 0}]}]})",
			       error);
	ASSERT_TRUE(s) << error;
	EXPECT_FALSE(isPresent(s->people[0], 1.99));
	EXPECT_TRUE(isPresent(s->people[0], 2.0));
	EXPECT_TRUE(isPresent(s->people[0], 4.99));
	EXPECT_FALSE(isPresent(s->people[0], 5.0));
}

TEST(Scenario, ErrorsNameTheKey)
{
	EXPECT_EQ(parseError("{"), "(top level): not valid JSON");
	EXPECT_EQ(parseError(R"({"fps": 30})"), "duration_s: missing (required)");
	EXPECT_EQ(parseError(R"({"duration_s": "long"})"), "duration_s: expected a number");
	EXPECT_EQ(parseError(R"({"duration_s": 1, "speed": 2})"), "speed: unknown key");
	EXPECT_EQ(parseError(R"({"duration_s": 1, "fps": 0})"), "fps: out of range [1, 120]: 0");
	EXPECT_EQ(parseError(R"({"duration_s": 1, "people": [{"keyframes": [{"t": 0}]}]})"), "people[0].id: missing (required)");
	EXPECT_EQ(parseError(R"({"duration_s": 1, "people": [{"id": 1}]})"), "people[0].keyframes: expected a non-empty array");
	EXPECT_EQ(parseError(R"({"duration_s": 1, "people": [{"id": 1, "keyframes": [{"t": 0, "weights": {"jawOpn": 1}}]}]})"),
		  "people[0].keyframes[0].weights.jawOpn: unknown blendshape (names as in pipeline/blendshapes.h)");
	EXPECT_EQ(parseError(R"({"duration_s": 1, "people": [{"id": 1, "keyframes": [{"t": 0, "weights": {"jawOpen": 1.5}}]}]})"),
		  "people[0].keyframes[0].weights.jawOpen: out of range [0, 1]: 1.5");
	EXPECT_EQ(parseError(R"({"duration_s": 1, "people": [{"id": 1, "keyframes": [{"t": 0, "pose": {"yaw": "left"}}]}]})"),
		  "people[0].keyframes[0].pose.yaw: expected a number");
	EXPECT_EQ(parseError(R"({"duration_s": 1, "people": [{"id": 1, "keyframes": [{"t": 0, "pose": {"w": 1}}]}]})"),
		  "people[0].keyframes[0].pose.w: unknown key");
	EXPECT_EQ(parseError(R"({"duration_s": 1, "people": [{"id": 1, "keyframes": [{"t": 1}, {"t": 0.5}]}]})"),
		  "people[0].keyframes[1].t: keyframes must be in time order");
	EXPECT_EQ(parseError(R"({"duration_s": 1, "people": [{"id": 1, "keyframes": [{"t": 0}]}, {"id": 1, "keyframes": [{"t": 0}]}]})"),
		  "people[1].id: duplicate id 1");
	EXPECT_EQ(parseError(R"({"duration_s": 1, "people": [{"id": 1, "enter_s": 3, "leave_s": 2, "keyframes": [{"t": 0}]}]})"),
		  "people[0].leave_s: before enter_s");
	EXPECT_EQ(parseError(R"({"duration_s": 1, "occluders": [{"t0": 0, "t1": 1, "r": 0}]})"),
		  "occluders[0].r: out of range [0.001, 2]: 0");
	EXPECT_EQ(parseError(R"({"duration_s": 1, "lighting": {"intensity": -1}})"), "lighting.intensity: out of range [0, 10]: -1");
	EXPECT_EQ(parseError(R"({"duration_s": 1, "head": "robot"})"), "head: expected \"ict\", \"procedural\" or \"auto\"");
	EXPECT_EQ(parseError(R"({"duration_s": 1, "depth": {"shadows": 1}})"), "depth.shadows: expected true or false");
}

TEST(Scenario, HeadRotationConvention)
{
	/* Zero pose: the face (head +z) looks at the camera (camera -z); the subject's left is image right. */
	auto r = headRotation({});
	EXPECT_NEAR(r[8], -1.0, 1e-12);
	EXPECT_NEAR(r[0], 1.0, 1e-12);
	/* yaw > 0: the nose (head +z) turns towards image right (+x). */
	r = headRotation({.yawDeg = 30});
	EXPECT_NEAR(r[2], 0.5, 1e-9);
	/* pitch > 0: the nose rises (+y). */
	r = headRotation({.pitchDeg = 30});
	EXPECT_NEAR(r[5], 0.5, 1e-9);
	/* roll > 0: the top of the head (head +y) tips towards image right. */
	r = headRotation({.rollDeg = 30});
	EXPECT_NEAR(r[1], 0.5, 1e-9);
	/* The GL transform maps the head origin to (x, y, -z). */
	const auto m = headToGlCamera({.xM = 0.1, .yM = -0.2, .zM = 1.5, .yawDeg = 10});
	EXPECT_FLOAT_EQ(m[12], 0.1f);
	EXPECT_FLOAT_EQ(m[13], -0.2f);
	EXPECT_FLOAT_EQ(m[14], -1.5f);
}
