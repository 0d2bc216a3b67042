#include "pipeline/face/expression.h"

#include "pipeline/face/crosstalk.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

namespace facekiosk::pipeline {

namespace {

/*
 * The population prior: the ICT-FaceKit generic face measured with these definitions (frontal, neutral and
 * each shape at weight 1; see docs/pipeline.md for how). Real neutral faces spread around these
 * (FACE_DATA.md: brow-eye 0.41-0.71), which the person's own samples correct after a few seconds.
 */
using M = Measurement;
constexpr std::array<ShapeDrive, 26> kDrives = {{
	{"jawOpen", M::MouthOpen, +1},
	{"eyeBlink_L", M::EyelidL, -1},
	{"eyeBlink_R", M::EyelidR, -1},
	{"eyeWide_L", M::EyelidL, +1},
	{"eyeWide_R", M::EyelidR, +1},
	{"browDown_L", M::BrowEyeL, -1},
	{"browDown_R", M::BrowEyeR, -1},
	{"browInnerUp_L", M::BrowInnerL, +1},
	{"browInnerUp_R", M::BrowInnerR, +1},
	{"browOuterUp_L", M::BrowOuterL, +1},
	{"browOuterUp_R", M::BrowOuterR, +1},
	{"mouthSmile_L", M::CornerL, -1},
	{"mouthSmile_R", M::CornerR, -1},
	{"mouthFrown_L", M::CornerL, +1},
	{"mouthFrown_R", M::CornerR, +1},
	{"mouthStretch_L", M::HalfWidthL, +1},
	{"mouthStretch_R", M::HalfWidthR, +1},
	{"mouthPucker", M::MouthWidth, -1},
	{"mouthLeft", M::MouthShiftX, +1},
	{"mouthRight", M::MouthShiftX, -1},
	{"jawLeft", M::LipOffsetX, +1},
	{"jawRight", M::LipOffsetX, -1},
	{"noseSneer_L", M::NostrilL, -1},
	{"noseSneer_R", M::NostrilR, -1},
	{"mouthUpperUp_L", M::UpperLipL, -1},
	{"mouthUpperUp_R", M::UpperLipR, -1},
}};

float lerp(float a, float b, float t) { return a + (b - a) * t; }

float median3(float a, float b, float c) { return std::max(std::min(a, b), std::min(std::max(a, b), c)); }

/* The weighted median of a sorted sample set. */
float weightedMedian(std::span<const Sample> s, double total)
{
	double acc = 0.0;
	for (const Sample &x : s) {
		acc += x.weight;
		if (acc >= 0.5 * total)
			return x.value;
	}
	return s.empty() ? 0.0f : s.back().value;
}

} /* namespace */

std::array<MeasurementConfig, kMeasurementCount>
ExpressionOptions::defaultMeasurementConfigs(const MeasurementDefinitions &defs)
{
	std::array<MeasurementConfig, kMeasurementCount> c{};
	auto set = [&](M m, RangeKind k, float rest, float low, float high) { c[size_t(m)] = {k, {rest, low, high}}; };
	/* The face is symmetric: the left and right measurement of a pair share their prior. */
	auto pair = [&](M left, M right, RangeKind k, float rest, float low, float high) {
		set(left, k, rest, low, high);
		set(right, k, rest, low, high);
	};
	set(M::MouthOpen, RangeKind::UniUp, 0.021f, 0.02f, 0.888f);
	set(M::MouthWidth, RangeKind::Bi, 1.375f, 0.252f, 0.216f);
	set(M::LipOffsetX, RangeKind::Bi, 0.0f, 0.168f, 0.168f);
	if (defs.browDistance)
		pair(M::BrowEyeL, M::BrowEyeR, RangeKind::Bi, 1.145f, 0.107f, 0.113f);
	else
		pair(M::BrowEyeL, M::BrowEyeR, RangeKind::Bi, 0.587f, 0.064f, 0.145f);
	pair(M::BrowInnerL, M::BrowInnerR, RangeKind::Bi, 0.588f, 0.046f, 0.079f);
	pair(M::BrowOuterL, M::BrowOuterR, RangeKind::Bi, 0.395f, 0.030f, 0.147f);
	if (defs.upperLidFromBridge)
		pair(M::EyelidL, M::EyelidR, RangeKind::UniDown, 0.345f, 0.210f, 0.080f);
	else
		pair(M::EyelidL, M::EyelidR, RangeKind::UniDown, 0.225f, 0.195f, 0.072f);
	pair(M::NostrilL, M::NostrilR, RangeKind::Bi, 1.192f, 0.165f, 0.073f);
	pair(M::CornerL, M::CornerR, RangeKind::Bi, 0.046f, 0.233f, 0.115f);
	pair(M::HalfWidthL, M::HalfWidthR, RangeKind::Bi, 0.687f, 0.126f, 0.190f);
	set(M::MouthShiftX, RangeKind::Bi, 0.0f, 0.10f, 0.10f);
	pair(M::UpperLipL, M::UpperLipR, RangeKind::Bi, 0.331f, 0.119f, 0.040f);
	return c;
}

std::array<MeasurementConfig, kMeasurementCount> ExpressionOptions::defaultMeasurementConfigs()
{
	return defaultMeasurementConfigs(MeasurementDefinitions{});
}

std::span<const ShapeDrive> shapeDrives() { return kDrives; }

void ExpressionEstimator::configure(const ExpressionOptions &options)
{
	options_ = options;
	relaxPerFrame_ = options_.occlusionRelaxFrames > 0.0f ? std::exp(-1.0f / options_.occlusionRelaxFrames) : 1.0f;
	for (auto &s : sets_)
		s.configure(options_.samples);
	scratch_.assign(size_t(options_.samples.capacity), Sample{});
	for (size_t i = 0; i < kDrives.size(); ++i)
		driveIndex_[i] = int(blendshapeIndex(kDrives[i].shape).value_or(0));
	/* Every driven "<name>_L" with its "<name>_R" */
	pairCount_ = 0;
	for (const ShapeDrive &d : kDrives) {
		if (!d.shape.ends_with("_L") || pairCount_ >= int(pairIndex_.size()))
			continue;
		std::string right(d.shape);
		right.back() = 'R';
		const auto l = blendshapeIndex(d.shape), r = blendshapeIndex(right);
		if (l && r)
			pairIndex_[size_t(pairCount_++)] = {int(*l), int(*r)};
	}
	crosstalkTargets_ = crosstalkTargets(crosstalkModel());
	lateralIndex_ = {int(blendshapeIndex("mouthLeft").value_or(0)), int(blendshapeIndex("mouthRight").value_or(0))};
	reset();
}

void ExpressionEstimator::reset()
{
	for (auto &s : sets_)
		s.reset();
	for (int i = 0; i < kMeasurementCount; ++i) {
		const PriorRange &p = options_.measurements[size_t(i)].prior;
		ranges_[size_t(i)] = {p.rest, p.rest - p.lowSpan, p.rest + p.highSpan};
		runMin_[size_t(i)] = runMax_[size_t(i)] = runMedian_[size_t(i)] = p.rest;
	}
	normalised_.fill(0.0f);
	noise_.fill(0.0f);
	last_.fill(0.0f);
	smoothed_.fill(0.0f);
	heldFrames_.fill(0);
	deferred_ = 0;
	weights_.fill(0.0f);
	raw_.fill(0.0f);
	speed_.fill(0.0f);
	for (auto &q : yawRest_)
		q.fill(0.0f);
	for (auto &n : yawRestFrames_)
		n.fill(0);
	frames_ = 0;
	ownWeight_ = 0.0;
	ownBlend_ = 0.0f;
}

void ExpressionEstimator::estimateRanges() noexcept
{
	const float a = std::clamp(float((ownWeight_ - options_.ownWeightStart) /
					 std::max(1e-3f, options_.ownWeightFull - options_.ownWeightStart)),
				   0.0f, 1.0f);
	ownBlend_ = a;
	for (int i = 0; i < kMeasurementCount; ++i) {
		const MeasurementConfig &cfg = options_.measurements[size_t(i)];
		const PriorRange &p = cfg.prior;
		float rest = p.rest, low = p.lowSpan, high = p.highSpan;
		bool learned = false;
		if (options_.estimator == RangeEstimator::MedianTrimmed) {
			const auto samples = sets_[size_t(i)].samples();
			const UniRange u = estimateUnidirectional(samples, options_.range);
			if (u.valid) {
				double total = 0.0;
				for (const Sample &x : samples)
					total += x.weight;
				rest = std::clamp(weightedMedian(samples, total), u.min, u.max);
				low = rest - u.min;
				high = u.max - rest;
				learned = true;
			}
		} else if (options_.estimator == RangeEstimator::Paper) {
			const auto samples = sets_[size_t(i)].samples();
			if (cfg.kind == RangeKind::Bi) {
				const BiRange b = estimateBidirectional(samples, scratch_);
				if (b.valid) {
					rest = b.rest;
					low = b.rest - b.min;
					high = b.max - b.rest;
					learned = true;
				}
			} else {
				const UniRange u = estimateUnidirectional(samples, options_.range);
				if (u.valid) {
					learned = true;
					if (cfg.kind == RangeKind::UniUp) {
						rest = u.min;
						high = u.max - u.min;
					} else {
						rest = u.max;
						low = u.max - u.min;
					}
				}
			}
		} else {
			rest = runMedian_[size_t(i)];
			low = rest - runMin_[size_t(i)];
			high = runMax_[size_t(i)] - rest;
			if (options_.estimator == RangeEstimator::RunningMinMax && cfg.kind != RangeKind::Bi) {
				if (cfg.kind == RangeKind::UniUp)
					rest = runMin_[size_t(i)], high = runMax_[size_t(i)] - rest;
				else
					rest = runMax_[size_t(i)], low = rest - runMin_[size_t(i)];
			}
			learned = true;
		}
		if (!learned) {
			rest = p.rest, low = p.lowSpan, high = p.highSpan;
		}
		/* Never trust a span narrower than part of the population's: it would amplify noise. */
		/* A measurement cleaned of the key shapes' cross-talk rarely moves: its learned span is the jitter
		 * (not the brows' distance, corrected too but browDown's own source). */
		const float minFraction = options_.crosstalk && ((crosstalkTargets_ & ~kCrosstalkSecondStageMask) >> i & 1u) != 0
						  ? std::max(options_.minSpanFraction, options_.crosstalkMinSpanFraction)
						  : options_.minSpanFraction;
		const float lowFraction = cfg.kind == RangeKind::UniUp ? options_.restSideMinSpanFraction : minFraction;
		float highFraction = cfg.kind == RangeKind::UniDown ? options_.restSideMinSpanFraction : minFraction;
		/* The corners' frown side, which the cross-talk correction also cleans, as rarely exercised. */
		if (options_.crosstalk && (kCrosstalkOtherSideMask >> i & 1u) != 0 && cfg.kind == RangeKind::Bi)
			highFraction = std::max(highFraction, options_.crosstalkMinSpanFraction * options_.frownSpanShare);
		low = std::max(low, lowFraction * p.lowSpan);
		high = std::max(high, highFraction * p.highSpan);
		rest = lerp(p.rest, rest, a);
		low = lerp(p.lowSpan, low, a);
		high = lerp(p.highSpan, high, a);
		ranges_[size_t(i)] = {rest, rest - low, rest + high};
	}
}

float ExpressionEstimator::farSideVisibility(float yawDeg) const noexcept
{
	const float span = std::max(1e-3f, options_.farSideFullDeg - options_.farSideStartDeg);
	return 1.0f - std::clamp((std::fabs(yawDeg) - options_.farSideStartDeg) / span, 0.0f, 1.0f);
}

CrosstalkRamp ExpressionEstimator::crosstalkRamp() const noexcept
{
	return {options_.farSideStartDeg, options_.farSideFullDeg, options_.crosstalkPitchStartDeg,
		options_.crosstalkPitchFullDeg, options_.crosstalkPitch};
}

void ExpressionEstimator::normalise(int i, float raw, bool held) noexcept
{
	if (held) {
		/* The last value seen, then towards rest (ExpressionOptions::occlusionRelaxFrames). */
		if (++heldFrames_[size_t(i)] > options_.occlusionHoldFrames)
			normalised_[size_t(i)] *= relaxPerFrame_;
		return;
	}
	const bool returning = heldFrames_[size_t(i)] > 0; /* its value before the occlusion is stale */
	heldFrames_[size_t(i)] = 0;
	const Range &r = ranges_[size_t(i)];
	/* Noise: frame-to-frame steps of a still face are landmark jitter; sigma = 0.886 E|step| for
	 * Gaussian noise. Expressions move slowly against 30 fps, so they barely enter it. */
	if (frames_ > 1) {
		const float step = std::min(std::fabs(raw - last_[size_t(i)]),
					   options_.noiseStepClamp * std::max(noise_[size_t(i)], 1e-4f));
		noise_[size_t(i)] += options_.noiseRate * (0.886f * step - noise_[size_t(i)]);
		const PriorRange &prior = options_.measurements[size_t(i)].prior;
		noise_[size_t(i)] = std::max(noise_[size_t(i)], options_.noiseFloor * (prior.lowSpan + prior.highSpan));
	} else {
		noise_[size_t(i)] = options_.noiseInitial * (r.high - r.low);
		smoothed_[size_t(i)] = raw;
		last_[size_t(i)] = beforeLast_[size_t(i)] = raw;
		used_[size_t(i)] = raw;
	}
	/* The noise estimate above keeps the raw steps: a median-filtered one would narrow the dead zone. */
	float value = options_.spikeMedian ? median3(beforeLast_[size_t(i)], last_[size_t(i)], raw) : raw;
	beforeLast_[size_t(i)] = last_[size_t(i)];
	last_[size_t(i)] = raw;
	const uint32_t bit = 1u << i;
	if (options_.spikeJumpSigmas > 0.0f && !returning && !(deferred_ & bit) &&
	    std::fabs(value - used_[size_t(i)]) > options_.spikeJumpSigmas * noise_[size_t(i)]) {
		value = used_[size_t(i)];
		deferred_ |= bit;
	} else {
		deferred_ &= ~bit;
	}
	used_[size_t(i)] = value;
	float &g = smoothed_[size_t(i)];
	g += options_.measurementSmoothing * (value - g);
	/* Within a few noise sigmas of rest reads as rest, then the span is what remains (eq. 8/9). */
	const float dzUnits = options_.noiseDeadZoneSigmas * noise_[size_t(i)];
	const float d = g - r.rest;
	deviation_[size_t(i)] = d;
	deadZoneUnits_[size_t(i)] = dzUnits;
	normalised_[size_t(i)] = std::copysign(magnitude(i, d, dzUnits), d);
}

float ExpressionEstimator::magnitude(int i, float d, float dzUnits) const noexcept
{
	const Range &r = ranges_[size_t(i)];
	const float span = d >= 0 ? r.high - r.rest : r.rest - r.low;
	float n = span > dzUnits ? std::max(0.0f, std::fabs(d) - dzUnits) / (span - dzUnits) : 0.0f;
	/* Jitter during an expression inflates the noise estimate: a dead zone wider than the span read a
	 * brow far beyond its range as 0 (browInnerUp_L on expressions.json at 23 s). */
	if (options_.beyondRangeReadsFull && std::fabs(d) >= span)
		n = 1.0f;
	n = std::min(n, 1.0f);
	const float dz = std::min(0.9f, options_.deadZone + options_.earlyDeadZone * (1.0f - ownBlend_));
	return std::max(0.0f, (n - dz) / (1.0f - dz));
}

void ExpressionEstimator::correctYawRest(Measurements &m, float yawDeg, float pitchDeg, bool learn, uint32_t heldBits) noexcept
{
	const ExpressionOptions &o = options_;
	constexpr int kFacing = 4;
	const int yawBin = yawDeg < -o.yawRestSplitDeg ? 0 : yawDeg > o.yawRestSplitDeg ? 2 : 1;
	const bool pitchBins = o.yawRestPitchSplitDeg > 0.0f;
	const int pitchBin = !pitchBins ? 1 : pitchDeg < -o.yawRestPitchSplitDeg ? 0 : pitchDeg > o.yawRestPitchSplitDeg ? 2 : 1;
	const int bin = 3 * yawBin + pitchBin;
	/* The bin whose difference from facing is applied: the current one, or with the yaw-only bins the
	 * current side's, by how far the head is turned or pitched towards that bin's centre. */
	const int side = pitchBins ? bin : 3 * (yawDeg < 0.0f ? 0 : 2) + 1;
	const float yawShare = std::min(std::fabs(yawDeg), o.yawRestFullDeg) / o.yawRestFullDeg;
	const float pitchShare = pitchBins ? std::min(std::fabs(pitchDeg), o.yawRestPitchFullDeg) / o.yawRestPitchFullDeg : 0.0f;
	const float share = pitchBins ? std::max(yawBin != 1 ? yawShare : 0.0f, pitchBin != 1 ? pitchShare : 0.0f) : yawShare;
	for (int i = 0; i < kMeasurementCount; ++i) {
		auto &q = yawRest_[size_t(i)];
		auto &n = yawRestFrames_[size_t(i)];
		const float v = m[size_t(i)];
		if (learn && (heldBits >> i & 1u) == 0) {
			/* Every bin starts at the person's first value, so the correction starts at 0 and grows only as
			 * the bins' medians (a fixed-step sign update, as RunningMinMax's) move apart: an expression in
			 * the first frames moves them all alike, and a short one moves a median little. */
			if (std::all_of(n.begin(), n.end(), [](int c) { return c == 0; }))
				q.fill(v);
			++n[size_t(bin)];
			q[size_t(bin)] += o.yawRestStep * (v > q[size_t(bin)] ? 1.0f : -1.0f);
		}
		if (side != kFacing && n[kFacing] >= o.yawRestMinFrames && n[size_t(side)] >= o.yawRestMinFrames)
			m[size_t(i)] -= share * (q[size_t(side)] - q[kFacing]);
	}
}

void ExpressionEstimator::update(const Measurements &measured, float sampleWeight, uint32_t heldMask, float yawDeg,
				 bool yawFromDepth, float pitchDeg) noexcept
{
	const uint32_t heldBits = frames_ > 0 ? heldMask : 0u; /* the first frame initialises every measurement */
	Measurements m = measured;
	if (options_.yawRest && yawFromDepth)
		correctYawRest(m, yawDeg, pitchDeg, sampleWeight > 0.0f, heldBits);
	auto held = [&](int i) { return (heldBits >> i & 1u) != 0; };
	const float visibility = farSideVisibility(yawDeg);
	const bool leftFar = yawDeg > 0.0f;
	/* The far side's landmarks sit on a foreshortened, self-occluded face: their samples teach wrong ends. */
	uint32_t unsampled = 0;
	if (visibility < options_.farSideSampleMinVisibility)
		unsampled = leftFar ? kLeftMeasurements : kRightMeasurements;
	const bool sampled = options_.estimator == RangeEstimator::Paper || options_.estimator == RangeEstimator::MedianTrimmed;
	/* Weight 0 is a frame that must not teach the ranges (no depth under the landmarks), even without weighting. */
	const bool teaches = sampleWeight > 0.0f;
	const int frame = frames_;
	auto teach = [&](int i, float g) {
		if (held(i) || !teaches || (unsampled >> i & 1u) != 0)
			return;
		if (sampled) {
			sets_[size_t(i)].add(g, sampleWeight);
			return;
		}
		float &mn = runMin_[size_t(i)], &mx = runMax_[size_t(i)], &med = runMedian_[size_t(i)];
		if (frame == 0)
			mn = mx = med = g;
		/* streaming median by a fixed-step sign update (O(1) memory, as a remedian) */
		med += 0.002f * (g > med ? 1.0f : -1.0f) + 0.02f * (g - med) * (frame < 30);
		mn = std::min(mn, g);
		mx = std::max(mx, g);
		if (options_.estimator == RangeEstimator::MedianDecay) {
			mn += (med - mn) * options_.decayPerUpdate;
			mx += (med - mx) * options_.decayPerUpdate;
		}
	};
	/* With the cross-talk model on, its targets wait until the key shapes are weighed (crosstalk.h). */
	const uint32_t later = options_.crosstalk ? crosstalkTargets_ : 0u;
	for (int i = 0; i < kMeasurementCount; ++i)
		if ((later >> i & 1u) == 0)
			teach(i, m[size_t(i)]);
	if (teaches)
		ownWeight_ += options_.samples.weighting ? std::clamp(sampleWeight, 0.0f, 1.0f) : 1.0f;
	if (frames_ % std::max(1, options_.rangeUpdateInterval) == 0)
		estimateRanges();
	++frames_;

	for (int i = 0; i < kMeasurementCount; ++i)
		if ((later >> i & 1u) == 0)
			normalise(i, m[size_t(i)], held(i));
	/* Weights read on the prior ranges are a guess (a neutral face's blink 0.9 at 1 s): their correction
	 * would be as well. */
	std::array<float, kCrosstalkSourceCount> sources{};
	const float trust = options_.crosstalkAfterLearning ? ownBlend_ : 1.0f;
	auto weigh = [&](uint32_t readyMask) {
		for (int k = 0; k < kCrosstalkSourceCount; ++k) {
			const CrosstalkSource &src = kCrosstalkSources[size_t(k)];
			const bool ready = (readyMask >> int(src.measurement) & 1u) != 0;
			sources[size_t(k)] = ready ? trust * std::clamp(float(src.side) * normalised_[size_t(src.measurement)], 0.0f, 1.0f) : 0.0f;
		}
	};
	/* The brows' distance first, by the other sources; then the targets no source drives, by all nine. */
	const CrosstalkRamp ramp = crosstalkRamp();
	Measurements corrected = m;
	for (const uint32_t pass : {later & kCrosstalkSecondStageMask, later & ~kCrosstalkSecondStageMask}) {
		if (pass == 0)
			continue;
		weigh(kAllMeasurements & ~pass); /* the brows' distance is not weighed yet in its own pass */
		correctCrosstalk(&corrected, pass, sources, yawDeg, pitchDeg, crosstalkModel(), ramp);
		for (int i = 0; i < kMeasurementCount; ++i) {
			if ((pass >> i & 1u) == 0)
				continue;
			teach(i, corrected[size_t(i)]);
			normalise(i, corrected[size_t(i)], held(i));
		}
	}
	if (options_.crosstalk)
		weigh(kAllMeasurements);
	raw_.fill(0.0f);
	for (size_t k = 0; k < kDrives.size(); ++k) {
		const ShapeDrive &d = kDrives[k];
		float v = d.gain * float(d.side) * normalised_[size_t(d.measurement)];
		/* A corner is a source (the smile) and also drives the frown, its other side; an eyelid the blink
		 * and eyeWide: that side alone loses the other sources' predicted movement (crosstalk.h). */
		if (options_.crosstalk && d.side > 0 && (kCrosstalkOtherSideMask >> int(d.measurement) & 1u) != 0 &&
		    !held(int(d.measurement))) {
			const int i = int(d.measurement);
			const float predicted = crosstalkPrediction(i, sources, yawDeg, pitchDeg, crosstalkModel(), ramp);
			/* Only a predicted frown is taken away: the model's small movements towards the smile side
			 * would otherwise read as a frown wherever the dead zone had kept the corner at rest. The
			 * deviation, not the weight: a frown beyond the range with the jaw open still reads. */
			const float left = deviation_[size_t(i)] - std::max(0.0f, predicted);
			v = left > 0.0f ? d.gain * magnitude(i, left, deadZoneUnits_[size_t(i)]) : 0.0f;
		}
		raw_[size_t(driveIndex_[k])] = std::max(raw_[size_t(driveIndex_[k])], std::clamp(v, 0.0f, 1.0f));
	}
	if (options_.farSideBlend && visibility < 1.0f) {
		for (int p = 0; p < pairCount_; ++p) {
			const int far = pairIndex_[size_t(p)][leftFar ? 0 : 1], near = pairIndex_[size_t(p)][leftFar ? 1 : 0];
			raw_[size_t(far)] = lerp(raw_[size_t(near)], raw_[size_t(far)], visibility);
		}
	}
	if (options_.farSideDampLateral)
		for (int i : lateralIndex_)
			raw_[size_t(i)] *= visibility;
	filterWeights();
}

namespace {

/* A first-order low-pass's weight of the new sample at cutoff fc (Hz) for samples dt seconds apart. */
float lowPassAlpha(float cutoffHz, float dtS)
{
	const float tau = 1.0f / (2.0f * std::numbers::pi_v<float> * cutoffHz);
	return 1.0f / (1.0f + tau / dtS);
}

} /* namespace */

void ExpressionEstimator::filterWeights() noexcept
{
	if (frames_ == 1) { /* a new person: nothing to smooth against */
		weights_ = raw_;
		speed_.fill(0.0f);
		return;
	}
	if (options_.oneEuroMinCutoffHz <= 0.0f) {
		for (size_t i = 0; i < kBlendshapeCount; ++i)
			weights_[i] += options_.smoothing * (raw_[i] - weights_[i]);
		return;
	}
	const float dtS = 1.0f / options_.frameRateHz;
	const float aSpeed = lowPassAlpha(options_.oneEuroDerivativeCutoffHz, dtS);
	for (size_t i = 0; i < kBlendshapeCount; ++i) {
		/* Signed, then low-passed: a zigzag of landmark noise cancels out, a sustained movement adds up. */
		speed_[i] += aSpeed * ((raw_[i] - weights_[i]) / dtS - speed_[i]);
		const float cutoffHz = options_.oneEuroMinCutoffHz + options_.oneEuroBeta * std::fabs(speed_[i]);
		weights_[i] += lowPassAlpha(cutoffHz, dtS) * (raw_[i] - weights_[i]);
	}
}

} /* namespace facekiosk::pipeline */
