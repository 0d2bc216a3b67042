/* Sparse run-length blendshape mixing with a run-time AVX2 dispatch (docs/avatars.md "Mixing"). */
#include "pipeline/avatar/blendshape_mixer.h"

#include <algorithm>
#include <cerrno>
#include <cstring>

#include <immintrin.h>

namespace facekiosk::pipeline {

namespace {

/* Gaps of up to this many untouched vertices are stored as zeros: a longer run beats a new loop. */
constexpr uint32_t kMaxGapVertices = 6;

using AxpyFn = void (*)(float *__restrict y, const float *__restrict x, uint32_t n, float a);

void axpySse2(float *__restrict y, const float *__restrict x, uint32_t n, float a)
{
	const __m128 va = _mm_set1_ps(a);
	uint32_t i = 0;
	for (; i + 8 <= n; i += 8) {
		__m128 y0 = _mm_add_ps(_mm_loadu_ps(y + i), _mm_mul_ps(va, _mm_loadu_ps(x + i)));
		__m128 y1 = _mm_add_ps(_mm_loadu_ps(y + i + 4), _mm_mul_ps(va, _mm_loadu_ps(x + i + 4)));
		_mm_storeu_ps(y + i, y0);
		_mm_storeu_ps(y + i + 4, y1);
	}
	for (; i + 4 <= n; i += 4)
		_mm_storeu_ps(y + i, _mm_add_ps(_mm_loadu_ps(y + i), _mm_mul_ps(va, _mm_loadu_ps(x + i))));
	for (; i < n; ++i)
		y[i] += a * x[i];
}

__attribute__((target("avx2,fma"))) void axpyAvx2(float *__restrict y, const float *__restrict x, uint32_t n, float a)
{
	const __m256 va = _mm256_set1_ps(a);
	uint32_t i = 0;
	for (; i + 16 <= n; i += 16) {
		__m256 y0 = _mm256_fmadd_ps(va, _mm256_loadu_ps(x + i), _mm256_loadu_ps(y + i));
		__m256 y1 = _mm256_fmadd_ps(va, _mm256_loadu_ps(x + i + 8), _mm256_loadu_ps(y + i + 8));
		_mm256_storeu_ps(y + i, y0);
		_mm256_storeu_ps(y + i + 8, y1);
	}
	for (; i + 8 <= n; i += 8)
		_mm256_storeu_ps(y + i, _mm256_fmadd_ps(va, _mm256_loadu_ps(x + i), _mm256_loadu_ps(y + i)));
	if (i < n) {
		/* The tail (< 8 floats) under a mask: no scalar loop, no read past the end. */
		const __m256i idx = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
		const __m256i mask = _mm256_cmpgt_epi32(_mm256_set1_epi32(static_cast<int>(n - i)), idx);
		__m256 yv = _mm256_maskload_ps(y + i, mask);
		__m256 xv = _mm256_maskload_ps(x + i, mask);
		_mm256_maskstore_ps(y + i, mask, _mm256_fmadd_ps(va, xv, yv));
	}
}

bool cpuHasAvx2()
{
	__builtin_cpu_init();
	return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
}

AxpyFn axpy()
{
	static const AxpyFn kFn = cpuHasAvx2() ? axpyAvx2 : axpySse2;
	return kFn;
}

} /* namespace */

bool BlendshapeMixer::usesAvx2()
{
	return axpy() == axpyAvx2;
}

BlendshapeMixer::BlendshapeMixer(std::span<const std::array<float, 3>> base)
{
	base_.resize(base.size() * 3);
	std::memcpy(base_.data(), base.data(), base_.size() * sizeof(float));
}

int BlendshapeMixer::addShape(std::span<const uint32_t> vertices, std::span<const std::array<float, 3>> deltas)
{
	const size_t n = vertexCount();
	if (vertices.size() != deltas.size())
		return -EINVAL;
	for (size_t k = 0; k < vertices.size(); ++k)
		if (vertices[k] >= n || (k > 0 && vertices[k] <= vertices[k - 1]))
			return -EINVAL;
	Shape s{static_cast<uint32_t>(runs_.size()), 0};
	size_t k = 0;
	while (k < vertices.size()) {
		/* Extend the run while the next moved vertex is at most kMaxGapVertices away. */
		size_t end = k + 1;
		while (end < vertices.size() && vertices[end] - vertices[end - 1] <= kMaxGapVertices + 1)
			++end;
		const uint32_t first = vertices[k], last = vertices[end - 1];
		Run r{first * 3, (last - first + 1) * 3, static_cast<uint32_t>(data_.size())};
		data_.resize(data_.size() + r.length, 0.0f);
		for (size_t j = k; j < end; ++j)
			std::memcpy(&data_[r.data + (vertices[j] - first) * 3], deltas[j].data(), 3 * sizeof(float));
		runs_.push_back(r);
		++s.runCount;
		k = end;
	}
	shapes_.push_back(s);
	return static_cast<int>(shapes_.size() - 1);
}

void BlendshapeMixer::mix(std::span<const float> weights, std::span<std::array<float, 3>> out) const
{
	if (out.size() < vertexCount())
		return;
	float *y = out.data()->data();
	std::memcpy(y, base_.data(), base_.size() * sizeof(float));
	const AxpyFn fn = axpy();
	const size_t count = std::min(weights.size(), shapes_.size());
	for (size_t i = 0; i < count; ++i) {
		const float w = weights[i];
		if (w == 0.0f)
			continue;
		const Shape &s = shapes_[i];
		for (uint32_t r = s.firstRun; r < s.firstRun + s.runCount; ++r) {
			const Run &run = runs_[r];
			fn(y + run.offset, data_.data() + run.data, run.length, w);
		}
	}
}

} /* namespace facekiosk::pipeline */
