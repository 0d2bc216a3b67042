#include "pipeline/face/brow_refiner.h"

#include <algorithm>
#include <cmath>

namespace facekiosk::pipeline {

namespace {

/* Bilinear grey value at (x, y); the caller keeps (x, y) at least one pixel inside the image. */
float sample(const GrayView &img, float x, float y)
{
	const int x0 = int(x), y0 = int(y);
	const float fx = x - float(x0), fy = y - float(y0);
	const uint8_t *r0 = img.data + size_t(y0) * size_t(img.stride) + size_t(x0);
	const uint8_t *r1 = r0 + img.stride;
	const float top = float(r0[0]) + fx * (float(r0[1]) - float(r0[0]));
	const float bottom = float(r1[0]) + fx * (float(r1[1]) - float(r1[0]));
	return top + fy * (bottom - top);
}

/* The grey profile along `up` through c: kSamples means of kStripSamples taken along `across`. */
void sampleProfile(const GrayView &img, const Eigen::Vector2f &c, const Eigen::Vector2f &up, const Eigen::Vector2f &across,
		   float step, float stripStep, std::array<float, BrowRefiner::kSamples> *profile)
{
	constexpr int kHalf = BrowRefiner::kHalfSamples, kStrip = BrowRefiner::kStripSamples;
	for (int k = 0; k < BrowRefiner::kSamples; ++k) {
		const Eigen::Vector2f q = c + float(k - kHalf) * step * up;
		float sum = 0.0f;
		for (int m = 0; m < kStrip; ++m) {
			const Eigen::Vector2f r = q + float(m - kStrip / 2) * stripStep * across;
			sum += sample(img, r.x(), r.y());
		}
		(*profile)[size_t(k)] = sum / float(kStrip);
	}
}

/* The sub-pixel position, in samples from the profile's centre, of its strongest bright-above, dark-below
 * edge (up is +k); false without one of minContrast grey levels inside the range. */
bool findUpperEdge(const std::array<float, BrowRefiner::kSamples> &s, int span, float minContrast, float *position,
		   float topmostShare = 0.0f)
{
	constexpr int kSamples = BrowRefiner::kSamples;
	/* edge[k]: the mean of the span above sample k minus the mean of the span below. */
	std::array<float, kSamples> edge{};
	float best = -1.0f;
	int bestK = -1;
	for (int k = span; k < kSamples - span; ++k) {
		float above = 0.0f, below = 0.0f;
		for (int d = 1; d <= span; ++d) {
			above += s[size_t(k + d)];
			below += s[size_t(k - d)];
		}
		edge[size_t(k)] = (above - below) / float(span);
		if (edge[size_t(k)] > best) {
			best = edge[size_t(k)];
			bestK = k;
		}
	}
	/* topmostShare > 0: the uppermost local maximum with that share of the strongest (an open eye's
	 * white above its lower lid is a second edge of the same polarity, below the upper lid's). */
	if (topmostShare > 0.0f && best >= minContrast) {
		for (int k = kSamples - span - 2; k > bestK; --k) {
			if (edge[size_t(k)] >= topmostShare * best && edge[size_t(k)] >= edge[size_t(k - 1)] &&
			    edge[size_t(k)] >= edge[size_t(k + 1)]) {
				bestK = k;
				best = edge[size_t(k)];
				break;
			}
		}
	}
	/* At the end of the range the edge may lie beyond it: not a located band. */
	if (bestK <= span || bestK >= kSamples - span - 1 || best < minContrast)
		return false;
	const float a = edge[size_t(bestK - 1)], b = edge[size_t(bestK)], c = edge[size_t(bestK + 1)];
	const float den = a - 2.0f * b + c;
	const float sub = den < 0.0f ? std::clamp(0.5f * (a - c) / den, -0.5f, 0.5f) : 0.0f;
	*position = float(bestK - BrowRefiner::kHalfSamples) + sub;
	return true;
}

/* The face's axes and the search's sampling, from the eye corners; false for a degenerate face. */
struct SearchFrame {
	float ied = 0.0f;
	Eigen::Vector2f across, up;
	float step = 0.0f, stripStep = 0.0f, reach = 0.0f;
	int span = 1;
};

bool searchFrame(const LandmarkPoints &p, float searchIed, float stripIed, float edgeIed, float minIedPx, SearchFrame *f)
{
	constexpr int kHalf = BrowRefiner::kHalfSamples;
	f->ied = (p[42] - p[39]).norm();
	f->across = p[45] - p[36];
	if (!(f->ied > std::max(2.0f, minIedPx)) || !(f->across.norm() > 2.0f))
		return false;
	f->across.normalize();
	/* Image y points down: the face's up is the eye line turned a quarter anticlockwise on screen. */
	f->up = Eigen::Vector2f(f->across.y(), -f->across.x());
	f->step = searchIed * f->ied / float(kHalf);
	f->stripStep = 2.0f * stripIed * f->ied / float(BrowRefiner::kStripSamples - 1);
	f->span = std::clamp(int(std::lround(edgeIed / searchIed * float(kHalf))), 1, kHalf / 2);
	f->reach = searchIed * f->ied + stripIed * f->ied + 1.0f;
	return true;
}

/* The shared start of both refiners: enabled, an image, and a face that gives a search frame. */
template <class Options>
bool startSearch(const Options &o, const GrayView &img, const LandmarkPoints &p, SearchFrame *f)
{
	return o.enabled && img.data && searchFrame(p, o.searchIed, o.stripIed, o.edgeIed, o.minIedPx, f);
}

/* A profile centred on c stays inside the image. */
bool inside(const GrayView &img, const Eigen::Vector2f &c, float reach)
{
	return c.x() >= reach && c.y() >= reach && c.x() < float(img.width) - reach - 1.0f &&
	       c.y() < float(img.height) - reach - 1.0f;
}

} /* namespace */

int BrowRefiner::refine(const GrayView &img, LandmarkPoints *points) noexcept
{
	shiftsPx_.fill(0.0f);
	LandmarkPoints &p = *points;
	SearchFrame f;
	if (!startSearch(options_, img, p, &f))
		return 0;
	const float ied = f.ied, step = f.step;
	const Eigen::Vector2f up = f.up;
	std::array<float, kSamples> profile{};
	std::array<bool, kCount> found{};
	for (int i = kFirst; i <= kLast; ++i) {
		const Eigen::Vector2f c = p[size_t(i)];
		if (!inside(img, c, f.reach))
			continue;
		sampleProfile(img, c, up, f.across, step, f.stripStep, &profile);
		float position;
		found[size_t(i - kFirst)] = findUpperEdge(profile, f.span, options_.minContrast, &position);
		if (found[size_t(i - kFirst)])
			shiftsPx_[size_t(i - kFirst)] = position * step - options_.edgeOffsetIed * ied;
	}
	int moved = 0;
	for (int first = 0; first < kCount; first += kCount / 2) {
		std::array<float, kCount / 2> s{};
		int n = 0;
		for (int k = first; k < first + kCount / 2; ++k)
			if (found[size_t(k)])
				s[size_t(n++)] = shiftsPx_[size_t(k)];
		if (n < options_.minPointsPerBrow) {
			std::fill(shiftsPx_.begin() + first, shiftsPx_.begin() + first + kCount / 2, 0.0f);
			continue;
		}
		std::nth_element(s.begin(), s.begin() + n / 2, s.begin() + n);
		const float median = s[size_t(n / 2)];
		for (int k = first; k < first + kCount / 2; ++k) {
			float &shift = shiftsPx_[size_t(k)];
			if (!found[size_t(k)] || std::fabs(shift - median) > options_.maxDeviationIed * ied)
				shift = median;
		}
		if (options_.endsFollowNeighbour) {
			/* 17 is the right brow's first point, 26 the left brow's last. */
			const int end = first == 0 ? 0 : kCount - 1, next = first == 0 ? 1 : kCount - 2;
			shiftsPx_[size_t(end)] = shiftsPx_[size_t(next)];
		}
		{
			/* 21 is the right brow's last point, 22 the left brow's first. */
			const int end = first == 0 ? kCount / 2 - 1 : kCount / 2;
			const int next = first == 0 ? end - 1 : end + 1;
			const float w = std::clamp(options_.innerEndNeighbourWeight, 0.0f, 1.0f);
			shiftsPx_[size_t(end)] += w * (shiftsPx_[size_t(next)] - shiftsPx_[size_t(end)]);
		}
		for (int k = first; k < first + kCount / 2; ++k) {
			p[size_t(kFirst + k)] += shiftsPx_[size_t(k)] * up;
			++moved;
		}
	}
	return moved;
}

int LidRefiner::refine(const GrayView &img, LandmarkPoints *points, LidOffsets *offsets,
		       const std::array<float, 2> &lastBlink) noexcept
{
	shiftsPx_.fill(0.0f);
	LandmarkPoints &p = *points;
	SearchFrame f;
	if (!startSearch(options_, img, p, &f))
		return 0;
	constexpr std::array<int, 4> kLid = {37, 38, 43, 44};
	std::array<float, BrowRefiner::kSamples> profile{};
	int moved = 0;
	for (size_t eye = 0; eye < 2; ++eye) {
		/* One profile through the lid's middle, its strip spanning both points: a point's own strip
		 * found other edges (p44 fell 11-12 mm under a smile and under the other eye's blink). */
		const int a = kLid[2 * eye], b = kLid[2 * eye + 1];
		const Eigen::Vector2f c = 0.5f * (p[size_t(a)] + p[size_t(b)]);
		if (!inside(img, c, f.reach))
			continue;
		sampleProfile(img, c, f.up, f.across, f.step, f.stripStep, &profile);
		float position;
		if (!findUpperEdge(profile, f.span, options_.minContrast, &position, options_.topmostShare))
			continue;
		const float edgeIed = position * f.step / f.ied;
		float offsetIed = options_.edgeOffsetIed;
		if (offsets && options_.offsetRate > 0.0f) {
			float &mean = offsets->meanIed[eye];
			const bool learnt = offsets->frames[eye] >= options_.offsetGateFrames;
			/* A closing eye's offset is not the open eye's: it uses the mean but does not teach it. */
			const bool closing = options_.closingBlinkWeight > 0.0f && learnt &&
					     lastBlink[eye] > options_.closingBlinkWeight;
			if (!closing) {
				const bool clamped = options_.offsetGateIed > 0.0f && learnt;
				const float step = clamped ? std::clamp(edgeIed - mean, -options_.offsetGateIed, options_.offsetGateIed)
							   : edgeIed - mean;
				const float k = std::max(options_.offsetRate, 1.0f / float(++offsets->frames[eye]));
				mean += k * step;
			}
			offsetIed = mean;
		}
		const float shift = (edgeIed - offsetIed) * f.ied;
		for (int i : {a, b}) {
			p[size_t(i)] += shift * f.up;
			++moved;
		}
		shiftsPx_[2 * eye] = shiftsPx_[2 * eye + 1] = shift;
	}
	return moved;
}

} /* namespace facekiosk::pipeline */
