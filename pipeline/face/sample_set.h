#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace facekiosk::pipeline {

struct Sample {
	float value = 0.0f;
	float weight = 0.0f;
	uint32_t sequence = 0; /* insertion order, for the no-merging (FIFO) ablation */
};

struct SampleSetOptions {
	int capacity = 128;           /* paper: silent */
	bool compensation = true;     /* eq. 5.2: two compensation samples per observation */
	float compensationScale = 0.05f; /* sigma = -ln(w) * scale, in measurement units (paper: unitless) */
	bool merging = true;          /* eq. 6, 7; false: a full set drops its oldest sample */
	bool weighting = true;        /* false: every observation has weight 1 (ablation) */
};

/** \brief Sample weight, eq. 4 and 5: (1 - |tz - zOpt| * 0.2) * max(cos, 0)^alpha, clamped to [0, 1]. */
float sampleWeight(float tzM, float cosFaceToCamera, float zOptM = 0.5f, float distanceSlope = 0.2f,
		   float alpha = 0.5f) noexcept;

/**
 * \brief A fixed-capacity 1-D weighted sample set, kept sorted by value (paper 3.2.1). \context one thread
 */
class SampleSet
{
public:
	void configure(const SampleSetOptions &options);
	void reset();
	/** \brief Add an observation of weight w (eq. 4, 5): with compensation samples, or dropped if w < 1/3. */
	void add(float value, float weight) noexcept;
	/** \brief Insert one sample, merging it into its nearest neighbour when the set is full (eq. 6, 7). */
	void insert(float value, float weight) noexcept;
	std::span<const Sample> samples() const { return {samples_.data(), size_}; }
	double totalWeight() const { return totalWeight_; }
	const SampleSetOptions &options() const { return options_; }

private:
	SampleSetOptions options_;
	std::vector<Sample> samples_;
	size_t size_ = 0;
	uint32_t sequence_ = 0;
	double totalWeight_ = 0.0;
};

/** \brief Compensation offset, eq. 5.2: sigma * sqrt(2 ln(2w / (1 - w))); nullopt-like -1 when w <= 1/3. */
float compensationOffset(float weight, float sigma) noexcept;

struct RangeOptions {
	float gapFraction = 0.01f;     /* a gap above 1% of the set's width restarts the scan (paper) */
	float stopWeightFraction = 0.03f; /* k: stop when this share of the weight is counted */
	float maxScanFraction = 0.15f; /* m: or when this share of the samples is scanned */
};

struct UniRange {
	float min = 0.0f, max = 0.0f;
	bool valid = false;
};
struct BiRange {
	float min = 0.0f, rest = 0.0f, max = 0.0f;
	bool valid = false;
};

/** \brief Unidirectional range, paper 6.1: trimmed ends of the sorted set, counting weight. */
UniRange estimateUnidirectional(std::span<const Sample> sorted, const RangeOptions &options) noexcept;
/** \brief Bidirectional range, paper 6.2: merge nearest neighbours until three remain. `scratch` >= sorted. */
BiRange estimateBidirectional(std::span<const Sample> sorted, std::span<Sample> scratch) noexcept;

/** \brief eq. 8: (g - min) / (max - min), unclamped. */
float unidirectionalWeight(float g, const UniRange &r) noexcept;
/** \brief eq. 9: (g - rest) / (max - rest) above rest, (g - rest) / (rest - min) below, unclamped. */
float bidirectionalWeight(float g, const BiRange &r) noexcept;

} /* namespace facekiosk::pipeline */
