#include "pipeline/face/lip_refiner.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace facekiosk::pipeline {

namespace {

/* Samples along the mouth's axis and across it: fixed, so that the search scales with the face. */
constexpr int kAlong = 32;
constexpr int kAcross = 16;

/* R / (R + G), bilinear in R and G: redder is higher, and shading scales both alike. */
float pseudoHue(const RgbView &im, Eigen::Vector2f p)
{
	const float x = std::clamp(p.x(), 0.0f, float(im.width - 2));
	const float y = std::clamp(p.y(), 0.0f, float(im.height - 2));
	const int x0 = int(x), y0 = int(y);
	const float fx = x - float(x0), fy = y - float(y0);
	const uint8_t *a = im.data + size_t(y0) * size_t(im.stride) + size_t(x0) * 3;
	const uint8_t *b = a + im.stride;
	auto mix = [&](int c) {
		const float top = float(a[c]) + fx * (float(a[c + 3]) - float(a[c]));
		const float bottom = float(b[c]) + fx * (float(b[c + 3]) - float(b[c]));
		return top + fy * (bottom - top);
	};
	const float r = mix(0), g = mix(1);
	return r / (r + g + 1.0f);
}

Eigen::Vector2f mid(const LandmarkPoints &p, int a, int b) { return 0.5f * (p[size_t(a)] + p[size_t(b)]); }

/*
 * The corner `k` of the mouth whose other corner is `other`: where the lip band across the mouth's axis
 * thins to endFraction of its thickness further in. \return false when that is not clear
 */
bool refineCorner(const RgbView &im, const LipRefinerOptions &o, const LandmarkPoints &p, int k, int other,
		  float skin, float contrast, Eigen::Vector2f *out)
{
	const Eigen::Vector2f c = p[size_t(k)];
	const Eigen::Vector2f axis = c - p[size_t(other)];
	const float widthPx = axis.norm();
	const Eigen::Vector2f d = axis / widthPx, n(-d.y(), d.x());
	const float along0 = -o.alongFraction * widthPx;
	const float alongStep = 2.0f * o.alongFraction * widthPx / float(kAlong - 1);
	const float across0 = -o.acrossFraction * widthPx;
	const float acrossStep = 2.0f * o.acrossFraction * widthPx / float(kAcross - 1);
	const float invContrast = 1.0f / contrast;
	std::array<float, kAlong> thickness{}, centre{};
	for (int i = 0; i < kAlong; ++i) {
		const Eigen::Vector2f base = c + (along0 + float(i) * alongStep) * d;
		float mass = 0.0f, moment = 0.0f;
		for (int j = 0; j < kAcross; ++j) {
			const float t = across0 + float(j) * acrossStep;
			const float u = std::clamp((pseudoHue(im, base + t * n) - skin) * invContrast, 0.0f, 1.0f);
			mass += u;
			moment += u * t;
		}
		thickness[size_t(i)] = mass * acrossStep;
		centre[size_t(i)] = mass > 0.0f ? moment / mass : 0.0f;
	}
	/* The lips' thickness well inside the corner (the inner quarter of the search) sets the scale. */
	float inner = 0.0f;
	for (int i = 0; i < kAlong / 4; ++i)
		inner = std::max(inner, thickness[size_t(i)]);
	if (inner < 1.0f)
		return false; /* no lip band where the lips should be */
	const float threshold = o.endFraction * inner;
	int end = -1;
	for (int i = kAlong / 4; i < kAlong; ++i)
		if (thickness[size_t(i)] < threshold) {
			end = i;
			break;
		}
	if (end < 1)
		return false; /* the band runs past the search: no end seen */
	const float t0 = thickness[size_t(end - 1)], t1 = thickness[size_t(end)];
	const float s = along0 + (float(end - 1) + (t0 - threshold) / std::max(1e-6f, t0 - t1)) * alongStep;
	/* Across: the band's centre just inside its end, weighted by thickness. */
	float w = 0.0f, acc = 0.0f;
	for (int i = std::max(0, end - 3); i < end; ++i) {
		w += thickness[size_t(i)];
		acc += thickness[size_t(i)] * centre[size_t(i)];
	}
	const Eigen::Vector2f refined = c + s * d + (acc / w) * n;
	if ((refined - c).norm() > o.maxShiftFraction * widthPx)
		return false;
	*out = refined;
	return true;
}

} /* namespace */

float lipFarWeight(const LipRefinerOptions &o, float yawDeg) noexcept
{
	const float yaw = std::fabs(yawDeg);
	if (o.fullDeg <= o.startDeg)
		return yaw >= o.fullDeg ? 1.0f : 0.0f;
	return std::clamp((yaw - o.startDeg) / (o.fullDeg - o.startDeg), 0.0f, 1.0f);
}

LipRefineResult refineMouthCorners(const RgbView &im, const LipRefinerOptions &o, float yawDeg,
				   LandmarkPoints *points) noexcept
{
	LipRefineResult r;
	if (!o.enabled || !im.data || im.width < 2 || im.height < 2)
		return r;
	float weight48 = 1.0f, weight54 = 1.0f;
	if (!o.bothCorners) {
		r.farWeight = lipFarWeight(o, yawDeg);
		weight48 = yawDeg < 0.0f ? r.farWeight : 0.0f;
		weight54 = yawDeg > 0.0f ? r.farWeight : 0.0f;
		if (weight48 <= 0.0f && weight54 <= 0.0f)
			return r; /* facing the camera: dlib's corners */
	}
	LandmarkPoints &p = *points;
	if ((p[54] - p[48]).norm() < float(std::max(2, o.minMouthWidthPx)))
		return r;
	/* Lip: halfway between the outer and inner contours of both lips. Skin: between nose and upper lip, and the chin. */
	constexpr std::array<std::array<int, 2>, 6> kLip = {{{50, 61}, {51, 62}, {52, 63}, {58, 67}, {57, 66}, {56, 65}}};
	float lip = 0.0f;
	for (const auto &q : kLip)
		lip += pseudoHue(im, mid(p, q[0], q[1]));
	lip /= float(kLip.size());
	const float skin = 0.25f * (pseudoHue(im, mid(p, 33, 51)) + pseudoHue(im, mid(p, 32, 50)) +
				    pseudoHue(im, mid(p, 34, 52)) + pseudoHue(im, p[57] + 0.4f * (p[8] - p[57])));
	r.contrast = lip - skin;
	if (!(r.contrast >= o.minContrast))
		return r;
	Eigen::Vector2f c48, c54;
	r.refined48 = weight48 > 0.0f && refineCorner(im, o, p, 48, 54, skin, r.contrast, &c48);
	r.refined54 = weight54 > 0.0f && refineCorner(im, o, p, 54, 48, skin, r.contrast, &c54);
	if (r.refined48) {
		r.corner48 = c48;
		p[48] += weight48 * (c48 - p[48]);
		r.weight48 = weight48;
	}
	if (r.refined54) {
		r.corner54 = c54;
		p[54] += weight54 * (c54 - p[54]);
		r.weight54 = weight54;
	}
	return r;
}

} /* namespace facekiosk::pipeline */
