#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

namespace facekiosk::pipeline {

/**
 * \brief Sparse CPU blendshape mixing: out = base + sum_i w_i delta_i over any number of shapes.
 *
 * Each shape's per-vertex deltas are stored as runs of consecutive vertices (short gaps are filled
 * with zeros), so mixing one shape is a few contiguous axpy loops over the interleaved xyz floats.
 * The loops use AVX2+FMA when the CPU has them (checked at run time; the build stays at Debian's
 * amd64 baseline) and SSE2 otherwise. Shapes with weight 0 cost nothing. All memory is allocated by
 * addShape(); mix() allocates nothing.
 */
class BlendshapeMixer
{
public:
	/** \brief An empty mixer for `vertexCount` vertices with the given base (neutral) values. */
	explicit BlendshapeMixer(std::span<const std::array<float, 3>> base);

	/**
	 * \brief Add one shape: `deltas[k]` moves vertex `vertices[k]` (indices ascending, in range).
	 * \return the shape's index, or -EINVAL for bad input
	 */
	[[nodiscard]] int addShape(std::span<const uint32_t> vertices, std::span<const std::array<float, 3>> deltas);

	/** \brief out = base + sum_i weights[i] * shape_i; `weights` has shapeCount() entries, `out` vertexCount(). */
	void mix(std::span<const float> weights, std::span<std::array<float, 3>> out) const;

	size_t shapeCount() const { return shapes_.size(); }
	size_t vertexCount() const { return base_.size() / 3; }
	/** \brief Floats stored over all shapes (deltas plus gap padding): what mix() reads at most. */
	size_t storedFloats() const { return data_.size(); }
	/** \brief Whether mix() uses the AVX2+FMA kernel on this CPU. */
	static bool usesAvx2();

private:
	struct Run {
		uint32_t offset; /* first float in the interleaved xyz array */
		uint32_t length; /* floats */
		uint32_t data;   /* first float in data_ */
	};
	struct Shape {
		uint32_t firstRun, runCount;
	};
	std::vector<float> base_;
	std::vector<float> data_;
	std::vector<Run> runs_;
	std::vector<Shape> shapes_;
};

} /* namespace facekiosk::pipeline */
