/* The procedural head (no ICT-FaceKit needed): what the build-time demo recording renders. */
#include <gtest/gtest.h>

#include "pipeline/synth/scene.h"

using namespace facekiosk::pipeline;

TEST(SynthProcedural, HeadRendersAtItsPoseWithWorkingShapes)
{
	auto head = proceduralSynthHead();
	ASSERT_TRUE(head);
	EXPECT_FALSE(head->shapes[*blendshapeIndex("jawOpen")].vertices.empty());
	EXPECT_FALSE(head->shapes[*blendshapeIndex("eyeBlink_L")].vertices.empty());

	std::string error;
	auto s = parseScenario(R"({"duration_s": 0.1, "head": "procedural", "people": [{"id": 1, "keyframes": [
		{"t": 0, "pose": {"x": -0.04, "y": 0.02, "z": 0.75}}]}]})", error);
	ASSERT_TRUE(s) << error;
	auto scene = SceneRenderer::create(*s, *head);
	ASSERT_TRUE(scene);
	SynthFrame f;
	ASSERT_EQ(scene->render(0, f), 0);
	/* At zero rotation the nose tip (head frame p) is at (x + px, y + py, z - pz) in the camera frame. */
	const auto &p = head->neutral.positions[head->landmarkVertices[30]];
	const double x = -0.04 + p[0], y = 0.02 + p[1], z = 0.75 - p[2];
	const auto &c = kKinectColorIntrinsics;
	const int u = static_cast<int>(std::lround(c.cxPx + c.fxPx * x / z));
	const int v = static_cast<int>(std::lround(c.cyPx - c.fyPx * y / z));
	EXPECT_NEAR(f.depthM[v * 640 + u], z, 0.004);
	EXPECT_NE(f.depth11[v * 640 + u], kKinectRawNoValue);
}
