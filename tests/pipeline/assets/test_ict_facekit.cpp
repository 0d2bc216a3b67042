#include <cmath>

#include <gtest/gtest.h>

#include "pipeline/assets/ict_facekit.h"
#include "tests/pipeline/assets/ict_fixture.h"
#include "tests/support/test_support.h"

using namespace facekiosk::pipeline;

namespace {

using facekiosk::test::ictFaceKit;

float dist(const std::array<float, 3> &a, const std::array<float, 3> &b)
{
	return std::hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
}

} /* namespace */

TEST(IctFaceKit, LoadsNeutralInMetresWithLandmarks)
{
	const IctFaceKit &k = ictFaceKit();
	ASSERT_EQ(k.neutral.positions.size(), 26719u);
	EXPECT_EQ(k.landmarkVertices[36], 1507u);
	EXPECT_EQ(k.landmarkVertices[45], 3721u);
	EXPECT_EQ(k.landmarkVertices[30], kIctNoseTipVertex);
	const auto &nose = k.neutral.positions[kIctNoseTipVertex];
	for (int i = 0; i < 3; ++i)
		EXPECT_NEAR(nose[i], kIctNoseTipM[i], 1e-4f);
	/* FACE_DATA.md: outer eye corners 8.92 cm apart, inner 3.69 cm. */
	const auto &p = k.neutral.positions;
	EXPECT_NEAR(dist(p[k.landmarkVertices[36]], p[k.landmarkVertices[45]]), 0.0892f, 0.0005f);
	EXPECT_NEAR(dist(p[k.landmarkVertices[39]], p[k.landmarkVertices[42]]), 0.0369f, 0.0005f);
	EXPECT_EQ(k.neutral.normals.size(), p.size());
	EXPECT_EQ(k.neutral.colors.size(), p.size());
	EXPECT_EQ(k.neutral.materials.size(), k.neutral.triangles.size());
}

TEST(IctFaceKit, MaterialsColourTheMouthApartFromSkin)
{
	const IctFaceKit &k = ictFaceKit();
	std::array<int, static_cast<std::size_t>(Material::Count)> count{};
	for (uint8_t m : k.neutral.materials)
		++count[m];
	EXPECT_GT(count[static_cast<int>(Material::MouthInterior)], 2000);
	EXPECT_GT(count[static_cast<int>(Material::Teeth)], 4490);
	EXPECT_GT(count[static_cast<int>(Material::EyeWhite)], 1600);
	EXPECT_GT(count[static_cast<int>(Material::Iris)], 1500);
	EXPECT_GT(count[static_cast<int>(Material::Lips)], 100);
	EXPECT_GT(count[static_cast<int>(Material::Brow)], 50);
	/* Lip centre vertices are lip-coloured, the mouth socket is dark. */
	const auto &c = k.neutral.colors;
	const auto lip = c[k.landmarkVertices[51]];
	const auto skin = c[k.landmarkVertices[30]];
	EXPECT_NE(lip, skin);
	const auto socket = c[kIctSubMeshes[2].firstVertex];
	EXPECT_LT(socket[0] + socket[1] + socket[2], 0.5f * (skin[0] + skin[1] + skin[2]));
}

TEST(IctFaceKit, ShapesAreDeltasFromNeutral)
{
	const IctFaceKit &k = ictFaceKit();
	const std::size_t jaw = *blendshapeIndex("jawOpen");
	EXPECT_GT(k.shapes[jaw].vertices.size(), 1000u);
	BlendshapeWeights w{};
	w[jaw] = 1.0f;
	std::vector<std::array<float, 3>> pos;
	k.mix(w, pos);
	const auto &lm = k.landmarkVertices;
	/* FACE_DATA.md (frontal orthographic): jawOpen = 1 opens the inner lips to 0.909 of the inner eye distance. */
	auto dist2d = [](const std::array<float, 3> &a, const std::array<float, 3> &b) {
		return std::hypot(a[0] - b[0], a[1] - b[1]);
	};
	const float open = dist2d(pos[lm[62]], pos[lm[66]]) / dist2d(pos[lm[39]], pos[lm[42]]);
	EXPECT_NEAR(open, 0.909f, 0.03f);
	const auto dense = k.denseDelta(jaw);
	EXPECT_NEAR(dense[lm[8]][1], pos[lm[8]][1] - k.neutral.positions[lm[8]][1], 1e-6f);
	/* eyeBlink_R moves iBUG 36-41 (the subject's right eye), not 42-47. */
	const std::size_t blinkR = *blendshapeIndex("eyeBlink_R");
	const auto blink = k.denseDelta(blinkR);
	EXPECT_GT(std::fabs(blink[lm[37]][1]), 0.002f);
	EXPECT_EQ(blink[lm[43]][1], 0.0f);
}
