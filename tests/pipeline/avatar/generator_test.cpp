/* The blendshape generator: constraints met, locality of the AOI, bad meshes and landmark files. */
#include <cmath>
#include <fstream>

#include <gtest/gtest.h>

#include "pipeline/avatar/avatar_builder.h"
#include "pipeline/avatar/procedural_head.h"
#include "tests/support/test_support.h"

namespace facekiosk::pipeline {
namespace {

const ProceduralHead &smallHead()
{
	static const ProceduralHead kHead = [] {
		HeadStyle s = humanHeadStyle();
		s.rows = 60;
		s.columns = 64;
		return makeProceduralHead(s);
	}();
	return kHead;
}

std::array<std::array<float, 3>, 68> landmarkPositions(const ProceduralHead &h)
{
	std::array<std::array<float, 3>, 68> p;
	for (size_t i = 0; i < 68; ++i)
		p[i] = h.mesh.positions[h.landmarks[i]];
	return p;
}

float norm(const std::array<float, 3> &v)
{
	return std::hypot(v[0], v[1], v[2]);
}

TEST(BlendshapeGenerator, ProceduralHeadIsAManifoldWithDistinctLandmarks)
{
	const ProceduralHead &h = smallHead();
	EXPECT_EQ(checkManifold(h.mesh), "");
	EXPECT_EQ(h.mesh.materials.size(), h.mesh.triangles.size());
	/* Landmark layout: the subject's right (x < 0) first, eyes above the mouth above the chin. */
	auto p = landmarkPositions(h);
	EXPECT_LT(p[36][0], p[39][0]);
	EXPECT_LT(p[39][0], 0.0f);
	EXPECT_GT(p[42][0], 0.0f);
	EXPECT_GT(p[37][1], p[36][1]);
	EXPECT_GT(p[62][1], p[8][1]);
	EXPECT_GT(p[30][2], p[39][2]) << "the nose tip stands out of the face";
	for (size_t i = 0; i < 68; ++i)
		for (size_t j = i + 1; j < 68; ++j)
			EXPECT_NE(h.landmarks[i], h.landmarks[j]) << i << " " << j;
}

TEST(BlendshapeGenerator, MeetsControlsAndStaysLocal)
{
	const ProceduralHead &h = smallHead();
	std::string error;
	auto aoi = BlendshapeGenerator::create(h.mesh, h.landmarks, GeneratorOptions{}, &error);
	ASSERT_NE(aoi, nullptr) << error;
	GeneratorOptions lo;
	lo.method = DeformMethod::Laplacian;
	auto lap = BlendshapeGenerator::create(h.mesh, h.landmarks, lo, &error);
	ASSERT_NE(lap, nullptr) << error;

	const auto &t = defaultControlTemplates()[*blendshapeIndex("browInnerUp_L")];
	auto d = controlDisplacements(t, landmarkPositions(h));
	std::vector<std::array<float, 3>> da, dl;
	ASSERT_EQ(aoi->generate(d, da), 0);
	ASSERT_EQ(lap->generate(d, dl), 0);
	ASSERT_EQ(da.size(), h.mesh.positions.size());
	/* Control points land within 5% of their motion (least-squares constraints). */
	for (size_t i = 0; i < 68; ++i) {
		const auto &g = da[h.landmarks[i]];
		std::array<float, 3> e{g[0] - d[i][0], g[1] - d[i][1], g[2] - d[i][2]};
		EXPECT_LT(norm(e), 0.05f * norm(d[22]) + 1e-5f) << "landmark " << i;
	}
	/* The inner brow rises; the chin and the other brow stay. */
	EXPECT_GT(da[h.landmarks[22]][1], 0.002f);
	EXPECT_LT(norm(da[h.landmarks[8]]), 1e-4f);
	EXPECT_LT(norm(da[h.landmarks[21]]), 1e-4f);
	/* The AOI iteration changes the result (it is not the plain Laplacian). */
	double diff = 0;
	for (size_t v = 0; v < da.size(); ++v)
		diff = std::max<double>(diff, norm({da[v][0] - dl[v][0], da[v][1] - dl[v][1], da[v][2] - dl[v][2]}));
	EXPECT_GT(diff, 1e-5);
	const auto &f = aoi->lastDeformationFactors();
	ASSERT_EQ(f.size(), da.size());
	EXPECT_FLOAT_EQ(f[h.landmarks[22]], 1.0f);
	EXPECT_FLOAT_EQ(f[h.landmarks[8]], 0.0f);

	/* No motion, no deformation. */
	std::array<std::array<float, 3>, 68> zero{};
	ASSERT_EQ(aoi->generate(zero, da), 0);
	for (const auto &v : da)
		ASSERT_LT(norm(v), 1e-7f);
}

TEST(BlendshapeGenerator, BuildsEveryChannel)
{
	const ProceduralHead &h = smallHead();
	std::string error;
	auto a = buildAvatar(h.mesh, h.landmarks, defaultControlTemplates(), AvatarBuildOptions{}, &error);
	ASSERT_TRUE(a) << error;
	ASSERT_EQ(a->shapes.size(), kBlendshapeCount);
	for (size_t i = 0; i < kBlendshapeCount; ++i) {
		EXPECT_EQ(a->shapes[i].name, kBlendshapeNames[i]);
		EXPECT_FALSE(a->shapes[i].vertices.empty()) << a->shapes[i].name;
	}
	/* jawOpen opens the mouth: the lower inner lip drops by about a third of the face size. */
	const AvatarShape &jaw = a->shapes[*blendshapeIndex("jawOpen")];
	float drop = 0;
	for (size_t k = 0; k < jaw.vertices.size(); ++k)
		if (jaw.vertices[k] == h.landmarks[66])
			drop = -jaw.deltasM[k][1];
	auto p = landmarkPositions(h);
	float face = std::hypot(p[36][0] - p[45][0], p[36][1] - p[45][1]);
	EXPECT_NEAR(drop, 0.33f * face, 0.05f * face);
	/* Mirror pairs are mirrored. */
	EXPECT_EQ(mirrorLandmark(36), 45);
	EXPECT_EQ(mirrorLandmark(mirrorLandmark(61)), 61);
	EXPECT_EQ(mirrorLandmark(48), 54);
	EXPECT_EQ(mirrorLandmark(0), 16);
}

TEST(BlendshapeGenerator, RejectsNonManifoldAndBadLandmarks)
{
	Mesh m;
	m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}};
	m.triangles = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}}; /* edge 0-1 in three triangles */
	EXPECT_NE(checkManifold(m).find("not a manifold"), std::string::npos);
	std::string error;
	uint32_t controls[1] = {0};
	EXPECT_EQ(BlendshapeGenerator::create(m, controls, GeneratorOptions{}, &error), nullptr);
	EXPECT_NE(error.find("edge 0-1"), std::string::npos) << error;

	const ProceduralHead &h = smallHead();
	auto lm = h.landmarks;
	lm[12] = static_cast<uint32_t>(h.mesh.positions.size() + 3);
	EXPECT_FALSE(buildAvatar(h.mesh, lm, defaultControlTemplates(), AvatarBuildOptions{}, &error));
	EXPECT_NE(error.find("landmark 12"), std::string::npos) << error;
	EXPECT_NE(error.find("out of range"), std::string::npos) << error;

	Mesh bad = h.mesh;
	bad.triangles[5][1] = 1u << 30;
	EXPECT_FALSE(buildAvatar(bad, h.landmarks, defaultControlTemplates(), AvatarBuildOptions{}, &error));
	EXPECT_NE(error.find("triangle 5"), std::string::npos) << error;
}

TEST(BlendshapeGenerator, LandmarkFileErrorsNameTheFile)
{
	auto dir = test::makeTempDir("landmarks");
	std::string error;
	EXPECT_FALSE(readLandmarkIndices(dir / "absent.json", 100, &error));
	EXPECT_NE(error.find("absent.json"), std::string::npos);
	std::ofstream(dir / "short.json") << "[1, 2, 3]";
	EXPECT_FALSE(readLandmarkIndices(dir / "short.json", 100, &error));
	EXPECT_NE(error.find("short.json: expected 68"), std::string::npos) << error;
	std::string big = "{\"landmarks\": [";
	for (int i = 0; i < 68; ++i)
		big += std::to_string(i * 10) + (i < 67 ? "," : "]}");
	std::ofstream(dir / "big.json") << big;
	EXPECT_FALSE(readLandmarkIndices(dir / "big.json", 500, &error));
	EXPECT_NE(error.find("landmark 50 is vertex 500, out of range"), std::string::npos) << error;
	auto ok = readLandmarkIndices(dir / "big.json", 1000, &error);
	ASSERT_TRUE(ok);
	EXPECT_EQ((*ok)[67], 670u);
	std::ofstream(dir / "ict.json") << "{\"idx_to_landmark_verts\": " << big.substr(14, big.size() - 15) << "}";
	EXPECT_TRUE(readLandmarkIndices(dir / "ict.json", 1000, &error)) << error;
	std::ofstream(dir / "junk.json") << "{not json";
	EXPECT_FALSE(readLandmarkIndices(dir / "junk.json", 1000, &error));
	EXPECT_NE(error.find("not valid JSON"), std::string::npos);
}

TEST(ControlTemplates, JsonRoundTrip)
{
	auto dir = test::makeTempDir("templates");
	std::ofstream(dir / "t.json") << controlTemplatesJson(defaultControlTemplates());
	auto t = readControlTemplates(dir / "t.json");
	ASSERT_TRUE(t);
	ASSERT_EQ(t->size(), kBlendshapeCount);
	const auto &a = (*t)[*blendshapeIndex("eyeBlink_R")], &b = defaultControlTemplates()[*blendshapeIndex("eyeBlink_R")];
	ASSERT_EQ(a.moves.size(), b.moves.size());
	EXPECT_EQ(a.moves[0].toward, b.moves[0].toward);
	EXPECT_FLOAT_EQ(a.moves[0].fraction, b.moves[0].fraction);
	std::ofstream(dir / "bad.json") << R"({"shapes": {"jawOpen": [{"landmark": 99}]}})";
	EXPECT_FALSE(readControlTemplates(dir / "bad.json"));
	std::ofstream(dir / "unknown.json") << R"({"shapes": {"tongueOut": []}})";
	EXPECT_FALSE(readControlTemplates(dir / "unknown.json"));
}

} /* namespace */
} /* namespace facekiosk::pipeline */
