#include "pipeline/face/sample_set.h"

#include <algorithm>
#include <cmath>

namespace facekiosk::pipeline {

float sampleWeight(float tzM, float cosFaceToCamera, float zOptM, float distanceSlope, float alpha) noexcept
{
	const float wt = 1.0f - std::fabs(tzM - zOptM) * distanceSlope;
	const float wr = std::pow(std::max(cosFaceToCamera, 0.0f), alpha);
	return std::clamp(wt * wr, 0.0f, 1.0f);
}

float compensationOffset(float w, float sigma) noexcept
{
	if (w <= 1.0f / 3.0f || w >= 1.0f)
		return -1.0f;
	const float a = 2.0f * std::log(2.0f * w / (1.0f - w));
	return a > 0.0f ? sigma * std::sqrt(a) : -1.0f;
}

void SampleSet::configure(const SampleSetOptions &options)
{
	options_ = options;
	options_.capacity = std::max(options_.capacity, 3);
	samples_.assign(size_t(options_.capacity), Sample{});
	reset();
}

void SampleSet::reset()
{
	size_ = 0;
	sequence_ = 0;
	totalWeight_ = 0.0;
}

void SampleSet::add(float value, float weight) noexcept
{
	if (!std::isfinite(value))
		return;
	const float w = options_.weighting ? std::clamp(weight, 0.0f, 1.0f) : 1.0f;
	if (w >= 1.0f || !options_.compensation) {
		if (w > 1.0f / 3.0f || !options_.weighting)
			insert(value, w);
		return;
	}
	/* Below 1/3 a compensation sample would outweigh the observation: the sample is invalid. */
	const float sigma = -std::log(w) * options_.compensationScale;
	const float d = compensationOffset(w, sigma);
	if (d < 0.0f)
		return;
	insert(value, w);
	insert(value - d, 0.5f * (1.0f - w));
	insert(value + d, 0.5f * (1.0f - w));
}

void SampleSet::insert(float value, float weight) noexcept
{
	totalWeight_ += weight;
	Sample *begin = samples_.data(), *end = begin + size_;
	Sample *pos = std::lower_bound(begin, end, value, [](const Sample &s, float v) { return s.value < v; });
	if (size_ < samples_.size()) {
		std::move_backward(pos, end, end + 1);
		*pos = Sample{value, weight, sequence_++};
		++size_;
		return;
	}
	if (!options_.merging) {
		/* FIFO: drop the oldest, then insert sorted. */
		Sample *oldest = std::min_element(begin, end, [](const Sample &a, const Sample &b) {
			return a.sequence < b.sequence;
		});
		if (oldest < pos) {
			std::move(oldest + 1, pos, oldest);
			--pos;
		} else {
			std::move_backward(pos, oldest, oldest + 1);
		}
		*pos = Sample{value, weight, sequence_++};
		return;
	}
	/* Merge into the nearest neighbour (eq. 6, 7); the merged value lies between the two, so order holds. */
	Sample *nn = pos;
	if (pos == end || (pos != begin && value - (pos - 1)->value <= pos->value - value))
		nn = pos - 1;
	const float w3 = nn->weight + weight;
	nn->value = w3 > 0.0f ? (nn->value * nn->weight + value * weight) / w3 : value;
	nn->weight = w3;
	nn->sequence = sequence_++;
}

UniRange estimateUnidirectional(std::span<const Sample> s, const RangeOptions &o) noexcept
{
	UniRange r;
	const size_t n = s.size();
	if (n < 3)
		return r;
	const float width = s[n - 1].value - s[0].value;
	const float gap = o.gapFraction * width;
	double total = 0.0;
	for (const Sample &x : s)
		total += x.weight;
	const double stop = o.stopWeightFraction * total;
	const size_t maxScan = std::max<size_t>(1, size_t(std::ceil(o.maxScanFraction * n)));
	auto scan = [&](auto at) {
		size_t start = 0;
		double count = 0.0;
		for (size_t i = 0; i < n; ++i) {
			if (i > 0 && std::fabs(at(i).value - at(i - 1).value) > gap) {
				start = i;
				count = 0.0;
			}
			count += at(i).weight;
			if (count >= stop || i + 1 >= maxScan)
				break;
		}
		return at(start).value;
	};
	r.min = scan([&](size_t i) -> const Sample & { return s[i]; });
	r.max = scan([&](size_t i) -> const Sample & { return s[n - 1 - i]; });
	r.valid = r.max > r.min;
	return r;
}

BiRange estimateBidirectional(std::span<const Sample> s, std::span<Sample> scratch) noexcept
{
	BiRange r;
	size_t n = s.size();
	if (n < 3 || scratch.size() < n)
		return r;
	std::copy(s.begin(), s.end(), scratch.begin());
	while (n > 3) {
		size_t best = 0;
		float bestGap = scratch[1].value - scratch[0].value;
		for (size_t i = 1; i + 1 < n; ++i) {
			const float g = scratch[i + 1].value - scratch[i].value;
			if (g < bestGap) {
				bestGap = g;
				best = i;
			}
		}
		Sample &a = scratch[best];
		const Sample &b = scratch[best + 1];
		const float w = a.weight + b.weight;
		a.value = w > 0.0f ? (a.value * a.weight + b.value * b.weight) / w : 0.5f * (a.value + b.value);
		a.weight = w;
		std::move(scratch.begin() + best + 2, scratch.begin() + n, scratch.begin() + best + 1);
		--n;
	}
	r.min = scratch[0].value;
	r.rest = scratch[1].value;
	r.max = scratch[2].value;
	r.valid = r.min < r.rest && r.rest < r.max;
	return r;
}

float unidirectionalWeight(float g, const UniRange &r) noexcept
{
	const float span = r.max - r.min;
	return span > 0.0f ? (g - r.min) / span : 0.0f;
}

float bidirectionalWeight(float g, const BiRange &r) noexcept
{
	if (g >= r.rest)
		return r.max > r.rest ? (g - r.rest) / (r.max - r.rest) : 0.0f;
	return r.rest > r.min ? (g - r.rest) / (r.rest - r.min) : 0.0f;
}

} /* namespace facekiosk::pipeline */
