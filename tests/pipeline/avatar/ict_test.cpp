/* The paper's claim on ICT-FaceKit (read from ../shared at run time; skips when absent): the AOI
 * method reproduces artist shapes from their landmark motion better than the plain least-squares
 * Laplacian. The full 53-shape table is build/bin/facekiosk-ict-eval (docs/avatars.md). */
#include <cmath>

#include <gtest/gtest.h>

#include "pipeline/assets/ict_facekit.h"
#include "pipeline/avatar/blendshape_generator.h"
#include "tests/support/test_support.h"

namespace facekiosk::pipeline {
namespace {

const test::Requirement kIct{"ICT-FaceKit archive in ../shared/data/ict-facekit",
			     [] { return std::filesystem::exists(ictArchivePath(test::sharedDir())); }};

double rmsMm(const std::vector<std::array<float, 3>> &a, const std::vector<std::array<float, 3>> &b)
{
	const IctSubMesh &face = kIctSubMeshes[0];
	double s = 0;
	for (uint32_t v = face.firstVertex; v < face.firstVertex + face.vertexCount; ++v)
		s += std::pow(a[v][0] - b[v][0], 2) + std::pow(a[v][1] - b[v][1], 2) + std::pow(a[v][2] - b[v][2], 2);
	return 1000.0 * std::sqrt(s / face.vertexCount);
}

TEST(IctAccuracy, AoiBeatsLeastSquaresLaplacian)
{
	auto ict = loadIctFaceKit(ictArchivePath(test::sharedDir()));
	ASSERT_NE(ict, nullptr);
	std::string error;
	auto aoi = BlendshapeGenerator::create(ict->neutral, ict->landmarkVertices, GeneratorOptions{}, &error);
	ASSERT_NE(aoi, nullptr) << error;
	GeneratorOptions lo;
	lo.method = DeformMethod::Laplacian;
	auto lsq = BlendshapeGenerator::create(ict->neutral, ict->landmarkVertices, lo, &error);
	ASSERT_NE(lsq, nullptr) << error;
	const std::vector<std::array<float, 3>> zero(ict->neutral.positions.size(), {0, 0, 0});
	for (const char *name : {"jawOpen", "eyeBlink_L", "mouthSmile_R"}) {
		auto artist = ict->denseDelta(*blendshapeIndex(name));
		std::array<std::array<float, 3>, 68> control;
		for (size_t i = 0; i < 68; ++i)
			control[i] = artist[ict->landmarkVertices[i]];
		std::vector<std::array<float, 3>> da, dl;
		ASSERT_EQ(aoi->generate(control, da), 0);
		ASSERT_EQ(lsq->generate(control, dl), 0);
		double none = rmsMm(zero, artist), eA = rmsMm(da, artist), eL = rmsMm(dl, artist);
		std::printf("%s: motion %.2f mm, AOI %.2f mm, Laplacian LSQ %.2f mm RMS\n", name, none, eA, eL);
		EXPECT_LT(eA, 0.75 * none) << name; /* much closer to the artist than no motion at all */
		EXPECT_LT(eA, eL) << name;
	}
}

} /* namespace */
} /* namespace facekiosk::pipeline */
