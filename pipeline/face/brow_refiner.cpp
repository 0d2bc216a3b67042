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

} /* namespace */

bool BrowRefiner::findEdge(const std::array<float, kSamples> &s, int span, float *position) const noexcept
{
	/* edge[k]: the mean of the span above sample k minus the mean of the span below (up is +k). */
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
	/* At the end of the range the edge may lie beyond it: not a located band. */
	if (bestK <= span || bestK >= kSamples - span - 1 || best < options_.minContrast)
		return false;
	const float a = edge[size_t(bestK - 1)], b = edge[size_t(bestK)], c = edge[size_t(bestK + 1)];
	const float den = a - 2.0f * b + c;
	const float sub = den < 0.0f ? std::clamp(0.5f * (a - c) / den, -0.5f, 0.5f) : 0.0f;
	*position = float(bestK - kHalfSamples) + sub;
	return true;
}

int BrowRefiner::refine(const GrayView &img, LandmarkPoints *points) noexcept
{
	shiftsPx_.fill(0.0f);
	if (!options_.enabled || !img.data)
		return 0;
	LandmarkPoints &p = *points;
	const float ied = (p[42] - p[39]).norm();
	Eigen::Vector2f across = p[45] - p[36];
	if (!(ied > std::max(2.0f, options_.minIedPx)) || !(across.norm() > 2.0f))
		return 0;
	across.normalize();
	/* Image y points down: the face's up is the eye line turned a quarter anticlockwise on screen. */
	const Eigen::Vector2f up(across.y(), -across.x());
	const float step = options_.searchIed * ied / float(kHalfSamples);
	const float stripStep = 2.0f * options_.stripIed * ied / float(kStripSamples - 1);
	const int span = std::clamp(int(std::lround(options_.edgeIed / options_.searchIed * float(kHalfSamples))), 1,
				    kHalfSamples / 2);
	const float reach = options_.searchIed * ied + options_.stripIed * ied + 1.0f;
	std::array<float, kSamples> profile{};
	std::array<bool, kCount> found{};
	for (int i = kFirst; i <= kLast; ++i) {
		const Eigen::Vector2f c = p[size_t(i)];
		if (c.x() < reach || c.y() < reach || c.x() >= float(img.width) - reach - 1.0f ||
		    c.y() >= float(img.height) - reach - 1.0f)
			continue;
		for (int k = 0; k < kSamples; ++k) {
			const Eigen::Vector2f q = c + float(k - kHalfSamples) * step * up;
			float sum = 0.0f;
			for (int m = 0; m < kStripSamples; ++m) {
				const Eigen::Vector2f r = q + float(m - kStripSamples / 2) * stripStep * across;
				sum += sample(img, r.x(), r.y());
			}
			profile[size_t(k)] = sum / float(kStripSamples);
		}
		float position;
		found[size_t(i - kFirst)] = findEdge(profile, span, &position);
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

} /* namespace facekiosk::pipeline */
