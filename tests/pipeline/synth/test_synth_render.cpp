#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "pipeline/synth/scene.h"
#include "tests/pipeline/assets/ict_fixture.h"
#include "tests/support/test_support.h"

using namespace facekiosk::pipeline;

namespace {

using facekiosk::test::ictFaceKit;

Scenario scenario(const std::string &json)
{
	std::string error;
	auto s = parseScenario(json, error);
	EXPECT_TRUE(s) << error;
	return s ? *s : Scenario{};
}

/* A head-frame point through the pose and the colour intrinsics: pixel (u, v) and depth z. */
std::array<double, 3> project(const HeadPose &pose, const std::array<float, 3> &p)
{
	const auto r = headRotation(pose);
	const double x = pose.xM + r[0] * p[0] + r[1] * p[1] + r[2] * p[2];
	const double y = pose.yM + r[3] * p[0] + r[4] * p[1] + r[5] * p[2];
	const double z = pose.zM + r[6] * p[0] + r[7] * p[1] + r[8] * p[2];
	const auto &c = kKinectColorIntrinsics;
	return {c.cxPx + c.fxPx * x / z, c.cyPx - c.fyPx * y / z, z};
}

float luminance(const std::vector<uint8_t> &rgb, int u, int v)
{
	const std::size_t i = 3 * (static_cast<std::size_t>(v) * 640 + u);
	return 0.3f * rgb[i] + 0.59f * rgb[i + 1] + 0.11f * rgb[i + 2];
}

} /* namespace */

TEST(SynthRender, NoseTipLandsWhereThePoseSays)
{
	const Scenario s = scenario(R"({"seed": 3, "duration_s": 0.1, "people": [{"id": 1, "keyframes": [
		{"t": 0, "pose": {"x": 0.05, "y": -0.03, "z": 0.8, "yaw": 10, "pitch": -5, "roll": 3}}]}]})");
	auto scene = SceneRenderer::create(s, ictFaceKit());
	ASSERT_TRUE(scene);
	SynthFrame f;
	ASSERT_EQ(scene->render(0, f), 0);
	const HeadPose pose = evaluate(s.people[0], 0).pose;
	const auto nose = project(pose, kIctNoseTipM);
	const int u = static_cast<int>(std::lround(nose[0])), v = static_cast<int>(std::lround(nose[1]));
	ASSERT_GT(u, 10);
	ASSERT_LT(u, 630);
	/* The z-buffer holds the nose tip at its depth, and it is the nearest point around it. */
	EXPECT_NEAR(f.depthM[v * 640 + u], nose[2], 0.003);
	float nearest = 10.0f;
	int nu = 0, nv = 0;
	for (int y = v - 40; y <= v + 40; ++y) {
		for (int x = u - 40; x <= u + 40; ++x) {
			const float z = f.depthM[y * 640 + x];
			if (z > 0 && z < nearest) {
				nearest = z;
				nu = x;
				nv = y;
			}
		}
	}
	EXPECT_NEAR(nu, u, 4);
	EXPECT_NEAR(nv, v, 4);
	/* The raw frame encodes that depth (noise sigma 0.5 raw). */
	const uint16_t raw = f.depth11[v * 640 + u];
	ASSERT_NE(raw, kKinectRawNoValue);
	EXPECT_NEAR(kinectRawToMm(raw), nose[2] * 1000.0, 8.0);
	/* Background and image corners: no surface, no value. */
	EXPECT_EQ(f.depth11[0], kKinectRawNoValue);
	EXPECT_EQ(f.depthM[0], 0.0f);
	/* The face is lit and brighter than the background. */
	EXPECT_GT(luminance(f.rgb, u, v + 20), luminance(f.rgb, 5, 5) + 30);
}

TEST(SynthRender, OpenMouthIsDarkAndOccluderHidesTheFace)
{
	const Scenario s = scenario(R"({"duration_s": 1, "depth": {"sigma_raw": 0}, "people": [{"id": 1, "keyframes": [
		{"t": 0, "pose": {"z": 0.7}, "weights": {"jawOpen": 1.0}}]}],
		"occluders": [{"t0": 0.5, "t1": 1, "x": 0.0, "y": 0.0, "z": 0.55, "r": 0.03}]})");
	auto scene = SceneRenderer::create(s, ictFaceKit());
	ASSERT_TRUE(scene);
	SynthFrame f;
	ASSERT_EQ(scene->render(0, f), 0);
	BlendshapeWeights w{};
	w[*blendshapeIndex("jawOpen")] = 1.0f;
	std::vector<std::array<float, 3>> pos;
	ictFaceKit().mix(w, pos);
	const auto &lm = ictFaceKit().landmarkVertices;
	std::array<float, 3> mouth;
	for (int k = 0; k < 3; ++k)
		mouth[k] = 0.5f * (pos[lm[62]][k] + pos[lm[66]][k]);
	const HeadPose pose = evaluate(s.people[0], 0).pose;
	const auto m = project(pose, mouth);
	const auto cheek = project(pose, pos[lm[3]]);
	/* Mean over 5x5 pixels: the mouth opening (interior, tongue) against the cheek. */
	auto mean = [&](int u, int v) {
		float sum = 0;
		for (int y = v - 2; y <= v + 2; ++y)
			for (int x = u - 2; x <= u + 2; ++x)
				sum += luminance(f.rgb, x, y);
		return sum / 25.0f;
	};
	const float dark = mean(static_cast<int>(m[0]), static_cast<int>(m[1]));
	const float skin = mean(static_cast<int>(cheek[0]) + 15, static_cast<int>(cheek[1]));
	EXPECT_LT(dark, 0.6f * skin) << "mouth " << dark << " skin " << skin;

	/* Frame 15 (t = 0.5 s): the sphere at 0.55 m covers the nose. */
	ASSERT_EQ(scene->render(15, f), 0);
	const auto nose = project(pose, kIctNoseTipM);
	EXPECT_NEAR(f.depthM[static_cast<int>(nose[1]) * 640 + static_cast<int>(nose[0])], 0.55 - 0.03, 0.003);
}

TEST(SynthRender, TruthRowsFollowPresence)
{
	const Scenario s = scenario(R"({"duration_s": 2, "fps": 30, "people": [
		{"id": 7, "keyframes": [{"t": 0, "weights": {"eyeBlink_L": 0.5}}]},
		{"id": 9, "enter_s": 1, "keyframes": [{"t": 0, "pose": {"x": 0.3}}]}]})");
	auto scene = SceneRenderer::create(s, ictFaceKit());
	ASSERT_TRUE(scene);
	std::vector<TruthRow> rows;
	scene->truth(29, rows);
	ASSERT_EQ(rows.size(), 1u);
	EXPECT_EQ(rows[0].person, 7);
	scene->truth(30, rows);
	ASSERT_EQ(rows.size(), 2u);
	EXPECT_EQ(rows[1].person, 9);
	EXPECT_EQ(rows[1].frame, 30);
	EXPECT_EQ(rows[1].timestampUs, 1000000);
	EXPECT_EQ(synthTimestamp60MHz(s, 30), 60000000u);
	EXPECT_DOUBLE_EQ(rows[1].pose.xM, 0.3);
	EXPECT_FLOAT_EQ(rows[0].weights[*blendshapeIndex("eyeBlink_L")], 0.5f);
}
