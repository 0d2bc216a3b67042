/* BlendshapeMixer against a plain reference sum, input checks, and no allocation per mix. Label unit. */
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "pipeline/avatar/blendshape_mixer.h"
#include "tests/support/alloc_counter.h"

namespace facekiosk::pipeline {
namespace {

struct Sparse {
	std::vector<uint32_t> vertices;
	std::vector<std::array<float, 3>> deltas;
};

/* Random supports with runs, short gaps (filled with zeros by the mixer) and long gaps, so that run
 * lengths hit every SIMD tail length. */
Sparse randomShape(std::mt19937 &rng, uint32_t vertexCount)
{
	Sparse s;
	std::uniform_int_distribution<int> gap(1, 12), coin(0, 3);
	std::uniform_real_distribution<float> d(-0.01f, 0.01f);
	for (uint32_t v = static_cast<uint32_t>(gap(rng)); v < vertexCount; v += coin(rng) == 0 ? gap(rng) : 1) {
		s.vertices.push_back(v);
		s.deltas.push_back({d(rng), d(rng), d(rng)});
	}
	return s;
}

TEST(BlendshapeMixer, MatchesTheReferenceSum)
{
	constexpr uint32_t kVertices = 1037;
	std::mt19937 rng(7);
	std::vector<std::array<float, 3>> base(kVertices);
	for (uint32_t v = 0; v < kVertices; ++v)
		base[v] = {0.001f * v, -0.002f * v, 0.5f};
	BlendshapeMixer mixer(base);
	std::vector<Sparse> shapes;
	for (int k = 0; k < 67; ++k) {
		shapes.push_back(randomShape(rng, kVertices));
		ASSERT_EQ(mixer.addShape(shapes.back().vertices, shapes.back().deltas), k);
	}
	std::vector<float> w(67);
	std::uniform_real_distribution<float> wd(0.0f, 1.0f);
	for (size_t i = 0; i < w.size(); ++i)
		w[i] = i % 5 == 0 ? 0.0f : wd(rng); /* some zero weights: skipped */
	std::vector<std::array<double, 3>> ref(kVertices);
	for (uint32_t v = 0; v < kVertices; ++v)
		ref[v] = {base[v][0], base[v][1], base[v][2]};
	for (size_t i = 0; i < shapes.size(); ++i)
		for (size_t k = 0; k < shapes[i].vertices.size(); ++k)
			for (int j = 0; j < 3; ++j)
				ref[shapes[i].vertices[k]][j] += w[i] * shapes[i].deltas[k][j];
	std::vector<std::array<float, 3>> out(kVertices);
	mixer.mix(w, out);
	double maxErr = 0;
	for (uint32_t v = 0; v < kVertices; ++v)
		for (int j = 0; j < 3; ++j)
			maxErr = std::max(maxErr, std::fabs(out[v][j] - ref[v][j]));
	EXPECT_LT(maxErr, 1e-5) << "AVX2 kernel: " << BlendshapeMixer::usesAvx2();

	std::vector<float> zero(67, 0.0f);
	mixer.mix(zero, out);
	EXPECT_EQ(out, base) << "all weights zero: exactly the neutral";

	test::AllocCounter counter;
	mixer.mix(w, out);
	EXPECT_EQ(counter.count(), 0u);
}

TEST(BlendshapeMixer, RejectsBadShapes)
{
	std::vector<std::array<float, 3>> base(10);
	BlendshapeMixer mixer(base);
	std::vector<std::array<float, 3>> d(2, {1, 1, 1});
	EXPECT_EQ(mixer.addShape(std::vector<uint32_t>{3, 2}, d), -EINVAL) << "unsorted";
	EXPECT_EQ(mixer.addShape(std::vector<uint32_t>{3, 3}, d), -EINVAL) << "repeated";
	EXPECT_EQ(mixer.addShape(std::vector<uint32_t>{3, 10}, d), -EINVAL) << "out of range";
	EXPECT_EQ(mixer.addShape(std::vector<uint32_t>{3}, d), -EINVAL) << "count mismatch";
	EXPECT_EQ(mixer.addShape(std::vector<uint32_t>{}, std::vector<std::array<float, 3>>{}), 0) << "an empty shape is fine";
	EXPECT_EQ(mixer.shapeCount(), 1u);
}

} /* namespace */
} /* namespace facekiosk::pipeline */
