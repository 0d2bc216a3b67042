/*
 * A human-looking head generated in code (no third-party mesh): a lofted skin surface over latitude
 * rings, facial relief added as smooth bumps, eye and mouth openings cut as slits along rings (the
 * lids and lips are the slit's two sides), a mouth-interior bag and eye sockets sewn to the slits,
 * eyeballs, teeth and a neck. The landmark vertices are chosen while building.
 */
#include "pipeline/avatar/procedural_head.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <vector>

#include "pipeline/render/materials.h"

namespace facekiosk::pipeline {

namespace {

using V3 = std::array<double, 3>;
constexpr double kPi = std::numbers::pi;

double smoothstep(double e0, double e1, double x)
{
	double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
	return t * t * (3 - 2 * t);
}

double gauss(double x, double y, double cx, double cy, double sx, double sy)
{
	double dx = (x - cx) / sx, dy = (y - cy) / sy;
	return std::exp(-0.5 * (dx * dx + dy * dy));
}

std::array<float, 3> mixRgb(const std::array<float, 3> &a, const std::array<float, 3> &b, double t)
{
	return {static_cast<float>(a[0] + (b[0] - a[0]) * t), static_cast<float>(a[1] + (b[1] - a[1]) * t),
		static_cast<float>(a[2] + (b[2] - a[2]) * t)};
}

/* A small deterministic hash in [0, 1) for colour variation (hair strands, iris fibres). */
double hash01(int a, int b)
{
	uint32_t h = static_cast<uint32_t>(a) * 374761393u + static_cast<uint32_t>(b) * 668265263u;
	h = (h ^ (h >> 13)) * 1274126177u;
	return static_cast<double>(h ^ (h >> 16)) / 4294967296.0;
}

/* The skin's profile over the polar angle (degrees from the crown): ring height y, half-width,
 * front depth and back depth (metres). Between keys a Catmull-Rom spline interpolates. */
struct ProfileKey {
	double thetaDeg, y, halfWidth, front, back;
};
constexpr ProfileKey kProfile[] = {
	{0, 0.125, 0.000, 0.000, 0.000},   {20, 0.119, 0.031, 0.034, 0.040},
	{40, 0.102, 0.056, 0.062, 0.073},  {60, 0.074, 0.071, 0.082, 0.094},
	{80, 0.041, 0.076, 0.090, 0.101},  {95, 0.014, 0.076, 0.091, 0.099},
	{110, -0.016, 0.073, 0.092, 0.094}, {125, -0.046, 0.067, 0.091, 0.085},
	{140, -0.076, 0.057, 0.087, 0.070}, {155, -0.101, 0.041, 0.078, 0.052},
	{165, -0.113, 0.024, 0.052, 0.036}, {180, -0.119, 0.000, 0.000, 0.000},
};

ProfileKey profileAt(double thetaDeg)
{
	constexpr int n = sizeof(kProfile) / sizeof(kProfile[0]);
	int k = 0;
	while (k < n - 2 && kProfile[k + 1].thetaDeg <= thetaDeg)
		++k;
	const ProfileKey &p1 = kProfile[k], &p2 = kProfile[k + 1];
	const ProfileKey &p0 = kProfile[std::max(k - 1, 0)], &p3 = kProfile[std::min(k + 2, n - 1)];
	double t = std::clamp((thetaDeg - p1.thetaDeg) / (p2.thetaDeg - p1.thetaDeg), 0.0, 1.0);
	auto cr = [t](double a, double b, double c, double d) {
		return 0.5 * ((2 * b) + (-a + c) * t + (2 * a - 5 * b + 4 * c - d) * t * t +
			      (-a + 3 * b - 3 * c + d) * t * t * t);
	};
	return {thetaDeg, cr(p0.y, p1.y, p2.y, p3.y), std::max(0.0, cr(p0.halfWidth, p1.halfWidth, p2.halfWidth, p3.halfWidth)),
		std::max(0.0, cr(p0.front, p1.front, p2.front, p3.front)), std::max(0.0, cr(p0.back, p1.back, p2.back, p3.back))};
}

/* Sample positions in [lo, hi] with a density that is `boost` times higher inside [a, b] (and
 * `boost2` times inside [a2, b2]). */
std::vector<double> warpedSamples(int count, double lo, double hi, double a, double b, double boost, bool periodic,
				  double a2 = 0, double b2 = 0, double boost2 = 1)
{
	constexpr int kFine = 4000;
	std::vector<double> cdf(kFine + 1, 0.0);
	for (int i = 1; i <= kFine; ++i) {
		double x = lo + (hi - lo) * (i - 0.5) / kFine;
		double inside = smoothstep(a - 0.15, a + 0.05, x) * (1 - smoothstep(b - 0.05, b + 0.15, x));
		double inside2 = smoothstep(a2 - 0.15, a2 + 0.05, x) * (1 - smoothstep(b2 - 0.05, b2 + 0.15, x));
		cdf[i] = cdf[i - 1] + 1.0 + (boost - 1.0) * inside + (boost2 - 1.0) * inside2 * (1 - inside);
	}
	std::vector<double> out(count);
	const int denom = periodic ? count : count - 1;
	for (int k = 0; k < count; ++k) {
		double target = cdf[kFine] * k / denom;
		int i = static_cast<int>(std::lower_bound(cdf.begin(), cdf.end(), target) - cdf.begin());
		i = std::clamp(i, 1, kFine);
		double f = (target - cdf[i - 1]) / std::max(1e-12, cdf[i] - cdf[i - 1]);
		out[k] = lo + (hi - lo) * (i - 1 + f) / kFine;
	}
	return out;
}

class HeadBuilder
{
public:
	explicit HeadBuilder(const HeadStyle &s) : s_(s) {}
	ProceduralHead build();

private:
	struct Slit {
		int row = 0, c0 = 0, c1 = 0;  /* ring index and the corner columns */
		std::vector<uint32_t> lower;  /* duplicated vertices of the lower side, columns c0+1..c1-1 */
	};

	uint32_t add(const V3 &p, std::array<float, 3> rgb, Material m);
	void tri(uint32_t a, uint32_t b, uint32_t c, Material m);
	uint32_t grid(int ring, int col) const { return gridBase_ + ring * columns_ + ((col % columns_) + columns_) % columns_; }
	double faceRelief(double x, double y) const;
	double upperLipY(double x) const;
	double lowerLipY(double x) const;
	void buildSkin();
	void openEyes();
	void colourSkin();
	void sewBag(const std::vector<uint32_t> &loop, int rings,
		    const std::function<V3(const V3 &, int ring, double t, int side)> &place,
		    const std::function<std::array<float, 3>(int ring)> &rgb,
		    const std::function<Material(int ring)> &material);
	void buildMouth();
	void snapLipBorder();
	void buildEye(int side);
	void buildTeeth(bool upper);
	void buildNeck();
	void compressHeights(double y0, double blend, double k, double dir);
	void compressLowerFace();
	void liftMouthCorners();
	void bakeOcclusion();
	uint32_t nearestSkin(double x, double y) const;
	std::vector<uint32_t> used_; /* landmark vertices already taken */
	void pickLandmarks();
	int columnNearestX(int ring, double x) const;

	const HeadStyle &s_;
	ProceduralHead head_;
	std::vector<V3> pos_;
	std::vector<std::array<float, 3>> rgb_;
	std::vector<Material> vmat_;
	std::vector<double> theta_, phi_;
	int rings_ = 0, columns_ = 0;
	uint32_t gridBase_ = 0, topPole_ = 0, bottomPole_ = 0, neckFirst_ = 0;
	Slit eye_[2], mouth_;
	double eyeX_ = 0, eyeY_ = 0, eyeHalfW_ = 0, eyeRadius_ = 0, mouthY_ = 0, mouthHalfW_ = 0;
	V3 eyeCentre_[2]{};
};

uint32_t HeadBuilder::add(const V3 &p, std::array<float, 3> rgb, Material m)
{
	pos_.push_back(p);
	rgb_.push_back(rgb);
	vmat_.push_back(m);
	return static_cast<uint32_t>(pos_.size() - 1);
}

void HeadBuilder::tri(uint32_t a, uint32_t b, uint32_t c, Material m)
{
	head_.mesh.triangles.push_back({a, b, c});
	head_.mesh.materials.push_back(static_cast<uint8_t>(m));
}

/* Facial relief in metres along z, as a function of the front-view position. */
double HeadBuilder::faceRelief(double x, double y) const
{
	const double ax = std::fabs(x), ns = s_.noseScale, ls = s_.lipScale, ym = mouthY_;
	const double nb = s_.noseBaseWidth, tl = s_.noseTipLiftM, lf = s_.lipFullness;
	double dz = 0;
	/* Brow ridge, sockets and cheekbones scale together (reliefDepth): with session 4's depths the
	 * eye sat on a flat plane in profile. */
	const double rd = s_.reliefDepth;
	/* The sockets fall off faster towards the nose for ada: deep and wide, they hollowed the
	 * bridge's sides (a pinched bridge). */
	const double socketInner = ax < eyeX_ ? 1.0 - 0.3 * (rd - 1.0) / 0.4 : 1.0;
	dz -= 0.0075 * rd * gauss(ax, y, eyeX_, eyeY_ + 0.001, 0.016 * s_.eyeScale * socketInner, 0.012 * s_.eyeScale); /* sockets */
	dz += 0.0045 * rd * gauss(ax, y, 0.030, 0.025, 0.024, 0.008);  /* brow ridge */
	dz += 0.0020 * gauss(x, y, 0.0, 0.020, 0.012, 0.012);     /* glabella */
	/* Nose: a ridge from the bridge growing to the tip, wings either side, dropping under the tip. */
	double along = smoothstep(0.010, -0.033, y);
	double ridge = (0.0040 + 0.0150 * s_.noseTipScale * along * along) * (1 - smoothstep(-0.034 + tl, -0.044 + tl, y)) * smoothstep(0.030, 0.006, y);
	/* Wider at the bridge for ada (noseBridgeWidth): a narrow ridge read as pinched. */
	double width = 0.0042 * s_.noseBridgeWidth * (1 - along) + 0.0072 * along;
	dz += ns * ridge * std::exp(-0.5 * (x * x) / (width * width));
	/* A shorter nose (noseTipScale < 1) gets a rounder tip: a narrow one read as pointed. */
	const double round = 1 + 0.6 * (1 - s_.noseTipScale);
	/* The tip raised (noseTipLiftM) and the wings closer (noseBaseWidth): a low tip over a broad
	 * base read as a flat nose. */
	dz += ns * 0.0050 * gauss(x, y, 0, -0.032 + tl, 0.0060 * round, 0.0050 * round);  /* tip */
	dz += ns * 0.0060 * gauss(ax, y, 0.0120 * nb, -0.039 + 0.5 * tl, 0.0042 * nb, 0.0042); /* alae */
	dz += 0.0050 * rd * gauss(ax, y, 0.045, -0.019, 0.014, 0.012); /* cheekbones */
	dz -= 0.0020 * gauss(ax, y, 0.030, -0.050, 0.008, 0.012); /* nasolabial hollow */
	/* Under the cheekbone a shallow hollow, so the cheek's silhouette shows the bone (ada). */
	dz -= 0.0050 * (rd - 1) * gauss(ax, y, 0.055, -0.047, 0.011, 0.010);
	dz += 0.0045 * gauss(x, y, 0, ym, 0.030, 0.020);           /* muzzle */
	/* Fuller lips (lipFullness) stand further out over a taller border: thin lips read as small
	 * against the nose. */
	dz += lf * ls * 0.0040 * gauss(x, y, 0, ym + 0.0048 * lf, 0.019 * ls, 0.0042 * lf); /* upper lip */
	dz -= 0.0008 * gauss(x, y, 0, ym + 0.0115, 0.0028, 0.0045);            /* philtrum */
	dz += lf * ls * 0.0048 * gauss(x, y, 0, ym - 0.0058 * lf, 0.016 * ls, 0.0046 * lf); /* lower lip */
	dz -= 0.0012 * gauss(x, y, 0, ym, 0.022 * ls, 0.0009);                 /* lip line */
	dz -= 0.0025 * gauss(x, y, 0, ym - 0.0165 - 0.004 * (lf - 1), 0.015, 0.0040); /* mentolabial sulcus */
	dz += 0.0065 * gauss(x, y, 0, -0.099, 0.016 * s_.chinWidth, 0.011);    /* chin */
	/* The chin brought forward to about the lower lip's vertical (a receding chin in profile). */
	dz += s_.chinForwardM * gauss(x, y, 0, -0.100, 0.020 * s_.chinWidth, 0.013);
	return dz;
}

/* The lips' outer borders in the front view. The upper one has a cupid's bow: two peaks over the
 * philtrum's columns either side of a dip (a plain arch read as a flat blob). */
double HeadBuilder::upperLipY(double x) const
{
	const double mw = mouthHalfW_, ls = s_.lipScale, q = std::max(0.0, 1 - (x / mw) * (x / mw));
	/* The bow's features span a few columns (about 3.5 mm apart over the mouth): narrower, it was jagged. */
	return mouthY_ + 0.0080 * ls * s_.lipFullness * std::pow(q, 0.55) - 0.0017 * gauss(x, 0, 0, 0, 0.0030 * ls, 1) +
	       0.0008 * gauss(std::fabs(x), 0, 0.0068 * ls, 0, 0.0036 * ls, 1);
}

double HeadBuilder::lowerLipY(double x) const
{
	const double mw = mouthHalfW_, q = std::max(0.0, 1 - (x / mw) * (x / mw));
	return mouthY_ - 0.0095 * s_.lipScale * s_.lipFullness * std::pow(q, 0.75);
}

void HeadBuilder::buildSkin()
{
	rings_ = std::max(40, s_.rows);
	columns_ = std::max(48, s_.columns);
	/* Rings over the polar angle, dense from the brows to the chin; columns dense over the face. */
	/* Rings 2.6 times denser over the forehead's hairline too: the fringe's diagonal edge showed
	 * the sparse rings there as steps. */
	theta_ = warpedSamples(rings_ + 2, 0.0, 180.0, 80.0, 162.0, 4.2, false, 38.0, 80.0, 2.6);
	theta_ = std::vector<double>(theta_.begin() + 1, theta_.end() - 1);
	std::vector<double> ph = warpedSamples(columns_, -kPi, kPi, -1.75, 1.75, 3.8, true);
	phi_ = ph;
	const double sc = s_.headScale;
	gridBase_ = static_cast<uint32_t>(pos_.size());
	for (int r = 0; r < rings_; ++r) {
		ProfileKey p = profileAt(theta_[r]);
		double lower = smoothstep(100.0, 150.0, theta_[r]);
		double hw = p.halfWidth * s_.widthScale * (1.0 + (s_.jawWidth - 1.0) * lower);
		for (int c = 0; c < columns_; ++c) {
			double sphi = std::sin(phi_[c]), cphi = std::cos(phi_[c]);
			/* A superellipse cross-section: flatter over the face than at the back. */
			const double ex = 1.0;
			double x = hw * std::copysign(std::pow(std::fabs(sphi), ex), sphi);
			/* Front and back depths blend across the sides: switching at cphi = 0 left a crease
			 * (a kink in the surface) from the temples past the ears to the jaw. */
			/* A forehead that slopes back above the brows, and a shorter back of the skull: in
			 * profile, a vertical forehead and the hair's large back read as a helmet. */
			const double front = p.front - s_.foreheadSetbackM * smoothstep(0.020, 0.085, p.y);
			/* The nape curves in under the occiput (for ada, backDepthScale < 1). */
			const double back = p.back * s_.backDepthScale * (1 - 2.5 * (1 - s_.backDepthScale) * smoothstep(0.0, -0.08, p.y));
			const double depth = back + (front - back) * smoothstep(-0.45, 0.45, cphi);
			double z = depth * std::copysign(std::pow(std::fabs(cphi), ex), cphi) - 0.004;
			double facing = smoothstep(-0.15, 0.65, cphi);
			V3 v{x * sc, p.y * sc, z * sc};
			v[2] += facing * faceRelief(v[0], v[1]);
			/* Ears: a low, soft bump on each side, behind the jaw line. A taller, sharper ridge
			 * reached forward onto the cheek and showed as a crease in three-quarter views. */
			double side = smoothstep(0.80, 0.97, std::fabs(sphi));
			double ear = gauss(v[1], z, -0.014 * sc, -0.020 * sc, 0.014 * sc, 0.008 * sc) -
				     0.35 * gauss(v[1], z, -0.015 * sc, -0.016 * sc, 0.007 * sc, 0.004 * sc);
			v[0] += std::copysign(0.008 * sc * side * ear, sphi);
			add(v, s_.skinRgb, Material::Skin);
		}
	}
	topPole_ = add({0, 0.125 * sc, -0.004 * sc}, s_.hairRgb, Material::Hair);
	bottomPole_ = add({0, -0.119 * sc, -0.004 * sc}, s_.skinRgb, Material::Skin);
}

int HeadBuilder::columnNearestX(int ring, double x) const
{
	int best = 0;
	double bestD = 1e9;
	for (int c = 0; c < columns_; ++c) {
		const V3 &p = pos_[grid(ring, c)];
		if (p[2] <= 0)
			continue;
		double d = std::fabs(p[0] - x);
		if (d < bestD) {
			bestD = d;
			best = c;
		}
	}
	return best;
}

/* Cut a slit along ring `row` between the columns nearest x0 < x1: the lower side gets its own vertices. */
static void cutSlit(std::vector<V3> &pos, std::vector<std::array<float, 3>> &rgb, std::vector<Material> &mat,
		    int row, int c0, int c1, const std::function<uint32_t(int, int)> &grid, std::vector<uint32_t> &lower)
{
	lower.clear();
	for (int c = c0 + 1; c < c1; ++c) {
		uint32_t v = grid(row, c);
		pos.push_back(pos[v]);
		rgb.push_back(rgb[v]);
		mat.push_back(mat[v]);
		lower.push_back(static_cast<uint32_t>(pos.size() - 1));
	}
}

void HeadBuilder::openEyes()
{
	for (int side = 0; side < 2; ++side) {
		const double sign = side == 0 ? -1.0 : 1.0;
		const double cx = sign * eyeX_;
		Slit &sl = eye_[side];
		/* The ring nearest the eye line. */
		int best = 0;
		for (int r = 0; r < rings_; ++r)
			if (std::fabs(pos_[grid(r, 0)][1] - eyeY_) < std::fabs(pos_[grid(best, 0)][1] - eyeY_))
				best = r;
		sl.row = best;
		sl.c0 = columnNearestX(best, cx - eyeHalfW_);
		sl.c1 = columnNearestX(best, cx + eyeHalfW_);
		cutSlit(pos_, rgb_, vmat_, sl.row, sl.c0, sl.c1, [this](int r, int c) { return grid(r, c); }, sl.lower);
		const double x0 = pos_[grid(sl.row, sl.c0)][0], x1 = pos_[grid(sl.row, sl.c1)][0];
		const double es = s_.eyeScale;
		/* Open the slit into an almond: lift the upper side, lower the lower side, fading with distance. */
		auto opening = [&](double x, bool upper) {
			double t = (x - x0) / (x1 - x0);
			if (t <= 0 || t >= 1)
				return 0.0;
			double inner = side == 0 ? 1 - t : t; /* 0 at the inner corner */
			double shape = std::sin(kPi * std::pow(inner, upper ? 0.85 : 1.1));
			return upper ? 0.0061 * es * s_.eyeOpenScale * std::pow(shape, 0.8) : 0.0036 * es * std::pow(shape, 1.1);
		};
		auto shift = [&](uint32_t v, double dy, bool upper) {
			double reach = upper ? 0.016 * es : 0.011 * es;
			double h = opening(pos_[v][0], upper);
			double u = std::clamp(dy / reach, 0.0, 1.0);
			pos_[v][1] += (upper ? 1 : -1) * h * (1 - u) * (1 - u);
		};
		const double ySlit = pos_[grid(sl.row, sl.c0)][1];
		for (int r = 0; r < rings_; ++r) {
			for (int c = sl.c0 - 2; c <= sl.c1 + 2; ++c) {
				uint32_t v = grid(r, c);
				double dy = pos_[v][1] - ySlit;
				if (r <= sl.row)
					shift(v, dy, true);
				else
					shift(v, -dy, false);
			}
		}
		for (uint32_t v : sl.lower)
			shift(v, 0.0, false);

		/* The eyeball sits so that its front stands a little proud of the socket. */
		uint32_t centreV = grid(sl.row - 1, (sl.c0 + sl.c1) / 2);
		V3 ctr{cx, eyeY_, pos_[centreV][2] + 0.0030 * es - eyeRadius_};
		eyeCentre_[side] = ctr;
		/* Wrap the lids onto an ellipsoid just outside the eyeball. */
		const double rx = eyeHalfW_ * 1.2, ry = 0.0135 * es, rz = eyeRadius_ + 0.0007;
		auto wrap = [&](uint32_t v) {
			V3 &p = pos_[v];
			double dx = (p[0] - ctr[0]) / rx, dy = (p[1] - ctr[1]) / ry;
			double e = std::sqrt(dx * dx + dy * dy);
			double w = 1 - smoothstep(0.70, 1.12, e);
			if (w <= 0)
				return;
			double zl = ctr[2] + rz * std::sqrt(std::max(0.0, 1 - e * e));
			p[2] = p[2] + (std::max(zl, p[2] - 0.004) - p[2]) * w;
		};
		for (int r = 0; r < rings_; ++r)
			for (int c = sl.c0 - 6; c <= sl.c1 + 6; ++c)
				wrap(grid(r, c));
		for (uint32_t v : sl.lower)
			wrap(v);
	}
}

void HeadBuilder::colourSkin()
{
	const double hl = s_.hairlineY * s_.headScale;
	for (int r = 0; r < rings_; ++r) {
		for (int c = 0; c < columns_; ++c) {
			uint32_t v = grid(r, c);
			const V3 &p = pos_[v];
			double x = p[0], y = p[1], ax = std::fabs(x);
			double aphi = std::fabs(phi_[c]);
			std::array<float, 3> col = s_.skinRgb;
			Material m = Material::Skin;
			col = mixRgb(col, s_.cheekRgb, 0.55 * gauss(ax, y, 0.046, -0.032, 0.015, 0.013));
			col = mixRgb(col, s_.cheekRgb, 0.35 * gauss(x, y, 0, -0.030 + s_.noseTipLiftM, 0.007, 0.008)); /* nose tip */
			/* Painted occlusion where the lighting alone (no shadows) leaves the face flat: nostrils,
			 * under the nose, the sides of the nose, the lid crease, under the lower lip and the chin. */
			const std::array<float, 3> shade = mixRgb(s_.skinRgb, {0.10f, 0.04f, 0.03f}, 0.55);
			const double ns = s_.noseScale, nb = s_.noseBaseWidth, tl = s_.noseTipLiftM;
			/* Session 8: the nostrils a warm dark, not near-black, and the shade under the nose only
			 * under its middle (0.30 over 7 mm each side, 0.80 nostrils): with the baked occlusion
			 * the nose's base read as one dark grey band, a smudge. The wings lighter on top, where
			 * they face the light, and the skin above the lip lighter (it faces up). */
			col = mixRgb(col, {0.16f, 0.05f, 0.04f}, 0.62 * gauss(ax, y, 0.0066 * ns * nb, -0.0418 + 0.6 * tl, 0.0023 * ns * nb, 0.0014));
			col = mixRgb(col, shade, 0.16 * gauss(x, y, 0, -0.0455 + 0.6 * tl, 0.0045 * ns * nb, 0.0022));
			col = mixRgb(col, mixRgb(s_.skinRgb, {1.0f, 0.86f, 0.78f}, 0.30),
				     0.45 * gauss(ax, y, 0.0125 * ns * nb, -0.0365 + 0.5 * tl, 0.0030 * ns * nb, 0.0024));
			col = mixRgb(col, mixRgb(s_.skinRgb, {1.0f, 0.86f, 0.78f}, 0.22),
				     0.50 * gauss(ax, y, 0.0045, mouthY_ + 0.0155, 0.0060, 0.0030));
			/* Session 7: the sides darker (0.16) and a light line down the ridge to the tip: the nose
			 * read faint in the front view. */
			col = mixRgb(col, shade, 0.26 * gauss(ax, y, 0.0105 * ns * std::sqrt(s_.noseBridgeWidth), -0.022, 0.0035, 0.010));
			col = mixRgb(col, mixRgb(s_.skinRgb, {1.0f, 0.88f, 0.80f}, 0.35),
				     0.55 * gauss(x, y, 0, -0.020 + 0.5 * tl, 0.0028 * ns * std::sqrt(s_.noseBridgeWidth), 0.010));
			col = mixRgb(col, shade, 0.22 * gauss(ax, y, eyeX_, eyeY_ + 0.0095 * s_.eyeScale, 0.011 * s_.eyeScale, 0.0022));
			/* The orbit, under the brow ridge and at the inner corner, where a socket lies in shadow
			 * (the eye read as sitting on a flat plane). */
			/* Under the lower lid, a little lighter: the lid's fold over the eyeball shades a
			 * crescent there that read as tired eyes (most on pip's large eyes). */
			const double es = s_.eyeScale;
			col = mixRgb(col, mixRgb(s_.skinRgb, {1.0f, 0.85f, 0.75f}, 0.25),
				     0.45 * gauss(ax, y, eyeX_, eyeY_ - 0.0135 * es, 0.012 * es, 0.0035 * es));
			const double orbit = 0.12 * (s_.reliefDepth - 1) / 0.4;
			col = mixRgb(col, shade, orbit * gauss(ax, y, eyeX_ - 0.002, eyeY_ + 0.006 * s_.eyeScale, 0.015 * s_.eyeScale, 0.007));
			col = mixRgb(col, shade, orbit * gauss(ax, y, eyeX_ - 0.015 * s_.eyeScale, eyeY_ + 0.002, 0.004, 0.006));
			col = mixRgb(col, shade, 0.30 * gauss(x, y, 0, mouthY_ - 0.0150, 0.011, 0.0028));
			col = mixRgb(col, shade, 0.45 * smoothstep(150.0, 172.0, theta_[r])); /* under the jaw */
			/* Lips: between a cupid's-bow upper border and a round lower border. */
			double mw = mouthHalfW_;
			if (ax < mw && p[2] > 0) {
				double yU = upperLipY(x), yL = lowerLipY(x);
				double in = smoothstep(yU + 0.0011, yU - 0.0011, y) * smoothstep(yL - 0.0011, yL + 0.0011, y); /* over about a ring: no steps */
				if (in > 0.5)
					m = Material::Lips;
				/* The upper lip darker than the lower (it faces down, away from the light), and
				 * a light rim just above its border that draws the cupid's bow. */
				const double upper = smoothstep(mouthY_ - 0.0012, mouthY_ + 0.0012, y);
				col = mixRgb(col, mixRgb(col, {1.0f, 0.86f, 0.76f}, 0.16),
					     gauss(y, 0, yU + 0.0012, 0, 0.0009, 1) * (1 - smoothstep(0.6 * mw, mw, ax)));
				col = mixRgb(col, mixRgb(s_.lipRgb, {0.28f, 0.07f, 0.07f}, 0.42 * upper), in);
			}
			/* Brows: an arc above each eye, thick at the inner end. */
			double t = (ax - 0.013 * s_.eyeSpacing) / (0.046 * s_.eyeSpacing);
			if (t > -0.1 && t < 1.1 && p[2] > 0) {
				double yb = 0.0215 * s_.eyeScale + 0.0055 * std::sin(kPi * std::clamp(t * 0.95, 0.0, 1.0)) - 0.002 * t;
				double th = 0.0032 * s_.browThickness * (1.15 - 0.65 * t);
				/* A soft edge over about a ring: pip's brows sit above the dense rings, where a
				 * crisper edge showed the rings as steps. */
				double in = smoothstep(th * 1.1, th * 0.35, std::fabs(y - yb)) * smoothstep(-0.1, 0.05, t) * smoothstep(1.1, 0.9, t);
				in *= 0.85 + 0.15 * hash01(r, c);
				if (in > 0.5)
					m = Material::Brow;
				col = mixRgb(col, s_.browRgb, in);
			}
			/* Hair, a bob: above a hairline over the forehead that drops over the temples, then
			 * beside the cheeks to the bob's edge, which goes round the back over the ears and the
			 * nape (a bare skull cap with no ears read as a mannequin). */
			const double hb = s_.hairBottomY * s_.headScale;
			/* A side-swept fringe over the subject's left forehead (phi > 0): a straight helmet-like
			 * hairline read as a cap. */
			const double sweep = phi_[c] > 0 ? s_.fringeDropM * s_.headScale : 0.0;
			auto lineAt = [&](double ap) {
				/* Longer in front; for ada shorter at the nape (a graduated bob: a level edge all
				 * round read as a helmet in profile). */
				double bottom = hb - 0.008 * (1 - smoothstep(1.3, 2.4, ap)) + s_.napeRiseM * smoothstep(2.0, 3.0, ap);
				double temple = hl - (hl - 0.030 * s_.headScale) * smoothstep(0.40, 1.00, ap) -
						sweep * smoothstep(0.05, 0.45, ap) * (1 - smoothstep(0.75, 1.05, ap));
				/* For ada set back (hairSideBackRad): in profile the bob's front edge beside the cheek
				 * left a narrow strip of face. */
				const double sb = s_.hairSideBackRad;
				return temple + (bottom - temple) * smoothstep(0.95 + sb, 1.25 + sb, ap);
			};
			const double line = lineAt(aphi);
			/* The distance to the hairline across the surface: where the line drops steeply beside
			 * the cheek, a step in y alone crossed each ring at a different column (a ladder). */
			const double slope = (lineAt(aphi + 0.01) - lineAt(aphi - 0.01)) / (0.02 * 0.075 * s_.headScale);
			const double d = (y - line) / std::sqrt(1 + slope * slope);
			/* Soft over the forehead, over a few rings (no grid steps); a crisper edge at the bob. */
			const double fringe = sweep > 0 ? smoothstep(0.05, 0.45, aphi) * (1 - smoothstep(0.75, 1.05, aphi)) : 0.0;
			const double side = smoothstep(0.8 + s_.hairSideBackRad, 1.1 + s_.hairSideBackRad, aphi), k = (1 - 0.4 * side) * (1 + 0.6 * fringe);
			/* The colour turns before the volume rises: a skin-coloured bulge read as a bald band. */
			double hair = smoothstep(-0.005 * k, 0.003 * k, d);
			double volume = smoothstep(-0.002 * k, 0.018 * k, d);
			/* The colour is blended wherever the ramp is above zero, not only where the volume
			 * starts: cut there, it jumped from skin to 60% hair within one ring (a stair-stepped
			 * hairline). */
			/* Clumps: the hair's thickness dips across the columns, grooves that run from the
			 * crown to the edge, each clump a little different (one smooth shell read as a helmet).
			 * Not over the crown, where the columns converge. The baked occlusion darkens the grooves. */
			const double cw = 2 * kPi * c / s_.hairClumpColumns;
			const double clumpAmp = (0.75 + 0.5 * hash01(static_cast<int>(c / s_.hairClumpColumns), 11)) * smoothstep(22.0, 55.0, theta_[r]);
			const double clump = std::cos(cw + 1.3 * std::sin(0.27 * cw)) * clumpAmp;
			if (hair > 0) {
				double streak = (0.8 + 0.35 * hash01(c, 7) + 0.15 * hash01(r, c)) * (1 + 0.10 * clump);
				/* The shadowed underside of the hair at the bob's edge. */
				streak *= 1 - 0.45 * side * (1 - smoothstep(0.0, 0.012, d));
				col = mixRgb(col, {static_cast<float>(s_.hairRgb[0] * streak), static_cast<float>(s_.hairRgb[1] * streak),
						   static_cast<float>(s_.hairRgb[2] * streak)}, hair);
				if (hair > 0.5)
					m = Material::Hair;
			}
			if (volume > 0) {
				V3 &q = pos_[v];
				/* Out from the head's centre, horizontally below eye level: the bob hangs. */
				V3 dir{q[0], q[1] > 0.01 ? q[1] - 0.01 : 0.15 * (q[1] - 0.01), q[2]};
				double len = std::sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
				/* Less flare at the back: a full bell behind the ears read as a helmet in profile. */
				const double flare = s_.hairFlare * (1 - 0.6 * smoothstep(1.9, 2.9, aphi));
				/* A graduated bob (napeRiseM > 0) also lies closer to the nape towards its edge. */
				const double taper = std::min(0.6, 25.0 * s_.napeRiseM) * smoothstep(1.9, 2.9, aphi) * smoothstep(-0.01, hb, y);
				double thick = s_.hairVolumeM * (1 + flare * smoothstep(0.02, hb, y)) * (1 - taper) *
					       (1 - (1 - s_.backHairScale) * smoothstep(1.6, 2.6, aphi));
				/* The grooves go in, the ridges stay at the shell: ridges standing out widened the
				 * head's silhouette (1.3% more pixels in front, 2% more instructions a frame). */
				thick *= 1 - s_.hairClumpDepth * (clumpAmp - clump);
				double push = thick * volume * volume / std::max(len, 1e-6);
				for (int i = 0; i < 3; ++i)
					q[i] += dir[i] * push;
			}
			rgb_[v] = col;
			vmat_[v] = m;
		}
	}
	/* Lash lines on the upper lids, a softer line on the lower. The upper line is two rings wide
	 * and thickest towards the outer corner: one ring read as no lash line at all. */
	for (int side = 0; side < 2; ++side) {
		const Slit &sl = eye_[side];
		for (int c = sl.c0; c <= sl.c1; ++c) {
			const double t = static_cast<double>(c - sl.c0) / (sl.c1 - sl.c0);
			const double outer = side == 0 ? 1 - t : t; /* 1 at the outer corner */
			rgb_[grid(sl.row, c)] = {0.02f, 0.015f, 0.012f};
			vmat_[grid(sl.row, c)] = Material::Eyelash;
			rgb_[grid(sl.row - 1, c)] = mixRgb(rgb_[grid(sl.row - 1, c)], {0.02f, 0.015f, 0.012f}, 0.92);
			rgb_[grid(sl.row - 2, c)] = mixRgb(rgb_[grid(sl.row - 2, c)], {0.03f, 0.02f, 0.02f},
							   0.25 + 0.40 * smoothstep(0.3, 0.9, outer));
		}
		for (uint32_t v : sl.lower)
			rgb_[v] = mixRgb(rgb_[v], {0.25f, 0.12f, 0.10f}, 0.3);
	}
	/* The line where the lips meet: both sides of the mouth slit darker, most at the corners (a
	 * closed mouth read as one pink blob). */
	for (int c = mouth_.c0; c <= mouth_.c1; ++c) {
		const double t = static_cast<double>(c - mouth_.c0) / (mouth_.c1 - mouth_.c0);
		const double k = 0.75 + 0.2 * smoothstep(0.35, 0.5, std::fabs(t - 0.5));
		const std::array<float, 3> line = mixRgb(s_.lipRgb, {0.10f, 0.025f, 0.025f}, 0.75);
		rgb_[grid(mouth_.row, c)] = mixRgb(rgb_[grid(mouth_.row, c)], line, k);
		if (c > mouth_.c0 && c < mouth_.c1) {
			uint32_t v = mouth_.lower[c - mouth_.c0 - 1];
			rgb_[v] = mixRgb(rgb_[grid(mouth_.row, c)], line, 0.15);
		}
	}
	rgb_[topPole_] = s_.hairRgb;
}

void HeadBuilder::sewBag(const std::vector<uint32_t> &loop, int rings,
			 const std::function<V3(const V3 &, int ring, double t, int side)> &place,
			 const std::function<std::array<float, 3>(int ring)> &rgb,
			 const std::function<Material(int ring)> &material)
{
	/* loop = upper side c0..c1 (n+1 vertices), then the lower side from c1-1 back to c0+1. */
	const int n = static_cast<int>(loop.size()) / 2;
	std::vector<uint32_t> prev = loop;
	for (int r = 1; r <= rings; ++r) {
		std::vector<uint32_t> cur(loop.size());
		for (size_t k = 0; k < loop.size(); ++k) {
			int kk = static_cast<int>(k);
			int side = (kk == 0 || kk == n) ? 0 : (kk < n ? 1 : -1);
			double t = kk <= n ? static_cast<double>(kk) / n : static_cast<double>(2 * n - kk) / n;
			cur[k] = add(place(pos_[loop[k]], r, t, side), rgb(r), material(r));
		}
		for (size_t k = 0; k < loop.size(); ++k) {
			size_t k1 = (k + 1) % loop.size();
			tri(prev[k1], prev[k], cur[k], material(r));
			tri(prev[k1], cur[k], cur[k1], material(r));
		}
		prev = std::move(cur);
	}
}

static std::vector<uint32_t> slitLoop(int c0, int c1, int row, const std::vector<uint32_t> &lower,
				      const std::function<uint32_t(int, int)> &grid)
{
	std::vector<uint32_t> l;
	for (int c = c0; c <= c1; ++c)
		l.push_back(grid(row, c));
	for (int c = c1 - 1; c > c0; --c)
		l.push_back(lower[c - c0 - 1]);
	return l;
}

void HeadBuilder::buildMouth()
{
	Slit &sl = mouth_;
	int best = 0;
	for (int r = 0; r < rings_; ++r)
		if (std::fabs(pos_[grid(r, 0)][1] - mouthY_) < std::fabs(pos_[grid(best, 0)][1] - mouthY_))
			best = r;
	sl.row = best;
	sl.c0 = columnNearestX(best, -mouthHalfW_);
	sl.c1 = columnNearestX(best, mouthHalfW_);
	cutSlit(pos_, rgb_, vmat_, sl.row, sl.c0, sl.c1, [this](int r, int c) { return grid(r, c); }, sl.lower);
	/* The lips roll in (ring 1, lip colour), then the cavity opens up and closes at the back. */
	struct Ring {
		double depth, open, shrink;
	};
	static constexpr Ring kRings[] = {{0.0035, 0.0006, 0.02}, {0.0070, 0.0085, 0.08}, {0.015, 0.015, 0.15},
					  {0.026, 0.013, 0.22}, {0.035, 0.005, 0.30}, {0.039, 0.0, 0.34}};
	const double ym = pos_[grid(sl.row, sl.c0)][1];
	sewBag(
		slitLoop(sl.c0, sl.c1, sl.row, sl.lower, [this](int r, int c) { return grid(r, c); }), 6,
		[&](const V3 &p, int ring, double t, int side) {
			const Ring &k = kRings[ring - 1];
			double open = k.open * std::pow(std::sin(kPi * t), 0.5);
			return V3{p[0] * (1 - k.shrink), ym + side * open, p[2] - k.depth};
		},
		[&](int ring) {
			if (ring == 1)
				return mixRgb(s_.lipRgb, {0.3f, 0.06f, 0.06f}, 0.4);
			return mixRgb({0.16f, 0.035f, 0.035f}, {0.04f, 0.01f, 0.01f}, (ring - 2) / 4.0);
		},
		[](int ring) { return ring == 1 ? Material::Lips : Material::MouthInterior; });
}

void HeadBuilder::buildEye(int side)
{
	const Slit &sl = eye_[side];
	const V3 c = eyeCentre_[side];
	const double re = eyeRadius_;
	/* The socket: from the lid rims into the eyeball, hidden except in the corners. */
	const uint32_t bagFirst = static_cast<uint32_t>(pos_.size());
	const std::vector<uint32_t> rim = slitLoop(sl.c0, sl.c1, sl.row, sl.lower, [this](int r, int cc) { return grid(r, cc); });
	sewBag(
		slitLoop(sl.c0, sl.c1, sl.row, sl.lower, [this](int r, int cc) { return grid(r, cc); }), 2,
		[&](const V3 &p, int ring, double, int) {
			V3 d{p[0] - c[0], p[1] - c[1], p[2] - c[2]};
			double l = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
			double target = re * (ring == 1 ? 0.88 : 0.55);
			return V3{c[0] + d[0] * target / l, c[1] + d[1] * target / l, c[2] + d[2] * target / l};
		},
		[&](int ring) { return ring == 1 ? std::array<float, 3>{0.55f, 0.26f, 0.24f} : std::array<float, 3>{0.2f, 0.08f, 0.08f}; },
		[](int) { return Material::Skin; });
	/* The upper lid's side of the socket lash-dark but in the corners: in a blink the lid slides
	 * forward over the eyeball and its socket side showed as a pink crescent under the lash line. */
	const size_t loopN = rim.size(), half = loopN / 2;
	for (size_t k = 1; k < half; ++k) {
		const double t = static_cast<double>(k) / half;
		const double dark = smoothstep(0.0, 0.25, t) * smoothstep(1.0, 0.75, t);
		for (uint32_t ring = 0; ring < 2; ++ring) {
			std::array<float, 3> &col = rgb_[bagFirst + ring * loopN + k];
			col = mixRgb(col, {0.03f, 0.02f, 0.018f}, 0.9 * dark);
		}
	}

	/* The eyeball: rings of constant angle from the gaze axis, so iris and pupil edges are rings. */
	const double pupil = 0.17 * s_.irisScale, iris = 0.47 * s_.irisScale;
	std::vector<double> alphas;
	/* Coarse where nothing changes (the pupil disc, the hidden back): every triangle costs a frame. */
	for (int i = 1; i <= 3; ++i)
		alphas.push_back(pupil * i / 3);
	for (int i = 1; i <= 6; ++i)
		alphas.push_back(pupil + (iris - pupil) * i / 6);
	/* The sclera: fine where it shows in the opening (the lids hide it beyond about 1.2 rad, even
	 * with the eye turned 30 degrees), coarse towards the hidden back. */
	for (int i = 1; i <= 5; ++i)
		alphas.push_back(iris + (1.25 - iris) * i / 5);
	for (int i = 1; i <= 3; ++i)
		alphas.push_back(1.25 + (kPi - 0.02 - 1.25) * i / 3);
	const int seg = 32;
	uint32_t pole = add({c[0], c[1], c[2] + re}, {0.005f, 0.005f, 0.005f}, Material::Pupil);
	std::vector<uint32_t> prev;
	for (size_t a = 0; a < alphas.size(); ++a) {
		double al = alphas[a];
		std::vector<uint32_t> cur;
		for (int k = 0; k < seg; ++k) {
			double be = 2 * kPi * k / seg;
			V3 p{c[0] + re * std::sin(al) * std::cos(be), c[1] + re * std::sin(al) * std::sin(be), c[2] + re * std::cos(al)};
			std::array<float, 3> col;
			Material m;
			if (al <= pupil + 1e-9) {
				col = {0.005f, 0.005f, 0.005f};
				m = Material::Pupil;
			} else if (al <= iris + 1e-9) {
				double u = (al - pupil) / (iris - pupil);
				double fibre = 0.75 + 0.5 * hash01(k, side);
				col = mixRgb(s_.irisRgb, {static_cast<float>(s_.irisRgb[0] * 1.8), static_cast<float>(s_.irisRgb[1] * 1.6),
							  static_cast<float>(s_.irisRgb[2] * 1.3)}, 0.6 * (1 - u));
				col = mixRgb(col, {0.01f, 0.01f, 0.01f}, smoothstep(0.75, 1.0, u) * 0.8);
				for (float &x : col)
					x = static_cast<float>(x * fibre);
				m = Material::Iris;
			} else {
				/* Off-white: a bright sclera made the eyes stare. */
				col = mixRgb({0.70f, 0.66f, 0.61f}, {0.62f, 0.42f, 0.39f}, smoothstep(0.8, 1.7, al));
				m = Material::EyeWhite;
			}
			cur.push_back(add(p, col, m));
		}
		Material tm = vmat_[cur[0]];
		for (int k = 0; k < seg; ++k) {
			int k1 = (k + 1) % seg;
			if (prev.empty())
				tri(pole, cur[k], cur[k1], tm);
			else {
				tri(prev[k], cur[k], cur[k1], tm);
				tri(prev[k], cur[k1], prev[k1], tm);
			}
		}
		prev = std::move(cur);
	}
	uint32_t back = add({c[0], c[1], c[2] - re}, {0.5f, 0.3f, 0.3f}, Material::EyeWhite);
	for (int k = 0; k < seg; ++k)
		tri(prev[k], back, prev[(k + 1) % seg], Material::EyeWhite);
}

void HeadBuilder::buildTeeth(bool upper)
{
	/* A band along an arch behind the lips; the gaps between teeth are painted darker. */
	const double zLip = pos_[grid(mouth_.row, (mouth_.c0 + mouth_.c1) / 2)][2];
	const double ym = pos_[grid(mouth_.row, mouth_.c0)][1];
	const double radius = 0.023 * s_.lipScale;
	const double zFront = zLip - (upper ? 0.0072 : 0.0085);
	const double yTop = upper ? ym + 0.010 : ym - 0.0016;
	const double yBottom = upper ? ym - 0.0010 : ym - 0.0095;
	const double thick = 0.004;
	const int n = 44; /* 56 before 2026-12-12 evening: the triangles went to the hairline rings */
	const double span = 1.05;
	uint32_t first = static_cast<uint32_t>(pos_.size());
	for (int i = 0; i <= n; ++i) {
		double psi = span * (2.0 * i / n - 1.0);
		double tooth = std::fabs(std::fmod(std::fabs(psi) / 0.19 + 0.5, 1.0) - 0.5); /* 0 at a gap */
		double shade = 0.55 + 0.45 * smoothstep(0.0, 0.12, tooth);
		shade *= 1.0 - 0.35 * smoothstep(0.5, 1.0, std::fabs(psi) / span);
		std::array<float, 3> col = kMaterialLooks[static_cast<size_t>(Material::Teeth)].baseRgb;
		for (float &x : col)
			x = static_cast<float>(x * shade);
		for (int k = 0; k < 4; ++k) {
			double rr = radius - ((k == 2 || k == 3) ? thick : 0.0);
			/* The upper teeth's edge curves up towards the back (the smile arc): a straight edge
			 * across a smiling mouth read as a grimace. */
			const double arc = upper ? 0.0035 * (psi / span) * (psi / span) : 0.0;
			double y = (k == 0 || k == 3) ? (upper ? yTop : yBottom) : (upper ? yBottom + arc : yTop);
			add({rr * std::sin(psi), y, zFront - radius + rr * std::cos(psi)}, col, Material::Teeth);
		}
	}
	for (int i = 0; i < n; ++i)
		for (int k = 0; k < 3; ++k) {
			uint32_t a = first + i * 4 + k, b = a + 1, a1 = a + 4, b1 = b + 4;
			if (upper) {
				tri(a, b, a1, Material::Teeth);
				tri(a1, b, b1, Material::Teeth);
			} else {
				tri(a, a1, b, Material::Teeth);
				tri(a1, b1, b, Material::Teeth);
			}
		}
}

void HeadBuilder::buildNeck()
{
	const double sc = s_.headScale;
	const int seg = 36, rings = 7; /* straight but for the flare at the bottom */
	uint32_t first = static_cast<uint32_t>(pos_.size());
	neckFirst_ = first;
	/* Narrower than the jaw (a neck as wide as the jaw read as a mannequin), set back under the
	 * skull, darker just under the jaw where it would lie in the head's shadow. */
	const double halfW = 0.060 * sc * s_.widthScale * s_.jawWidth * s_.neckWidth;
	const double halfD = 0.040 * sc * (1 + 0.5 * (s_.neckWidth - 0.62)); /* deeper with the width: a flat neck in profile */
	const std::array<float, 3> shadow = mixRgb(s_.skinRgb, {0.10f, 0.05f, 0.04f}, 0.6);
	for (int r = 0; r <= rings; ++r) {
		double y = (-0.045 - 0.130 * r / rings) * sc;
		double flare = 1.0 + 0.45 * smoothstep(-0.14 * sc, -0.175 * sc, y);
		double dark = 0.75 * (1 - smoothstep(-0.105 * sc, -0.150 * sc, y));
		/* Tilted: the neck leans forward into the head (further back at the bottom), so in
		 * profile the throat meets the underside of the jaw at an angle (a vertical cylinder
		 * read as a post). */
		const double zc = (-0.022 + s_.neckTilt * (y / sc + 0.105)) * sc;
		/* The two neck muscles (sternocleidomastoid) run from behind the ears down to the
		 * throat's front: a low ridge each side, a plain tube read as a post. */
		const double muscleAt = 1.55 - 1.15 * smoothstep(-0.095 * sc, -0.170 * sc, y);
		/* Session 8: darker towards the bottom of the frame and at the sides, as if under the
		 * head's and the collar's shade: a neck lit evenly all the way down read as a long post. */
		const double low = 0.45 * smoothstep(-0.115 * sc, -0.170 * sc, y);
		for (int k = 0; k < seg; ++k) {
			double a = 2 * kPi * k / seg;
			const double da = std::fabs(std::remainder(a, 2 * kPi)) - muscleAt;
			const double muscle = 1 + 0.07 * std::exp(-0.5 * da * da / (0.26 * 0.26));
			const double sides = 0.30 * std::pow(std::fabs(std::sin(a)), 3.0);
			add({halfW * flare * muscle * std::sin(a), y, zc + halfD * (1 + 0.15 * (flare - 1)) * muscle * std::cos(a)},
			    mixRgb(s_.skinRgb, shadow, std::min(1.0, dark + low + sides * (1 - dark))), Material::Skin);
		}
	}
	for (int r = 0; r < rings; ++r)
		for (int k = 0; k < seg; ++k) {
			uint32_t a = first + r * seg + k, b = first + r * seg + (k + 1) % seg;
			tri(a, a + seg, b, Material::Skin);
			tri(b, a + seg, b + seg, Material::Skin);
		}
}

/* A resting smile: the mouth corners a little up (a straight mouth read as glum). The teeth stay. */
void HeadBuilder::liftMouthCorners()
{
	const double lift = s_.mouthCornerLiftM * s_.headScale;
	if (lift == 0)
		return;
	for (size_t v = 0; v < pos_.size(); ++v) {
		if (vmat_[v] == Material::Teeth)
			continue;
		V3 &p = pos_[v];
		p[1] += lift * gauss(std::fabs(p[0]), p[1], mouthHalfW_, mouthY_, 0.009, 0.008);
	}
}

/* Compress heights beyond y0 (below it for dir = -1, above for +1) by k, blended in over `blend`. */
void HeadBuilder::compressHeights(double y0, double blend, double k, double dir)
{
	if (k == 1.0)
		return;
	for (V3 &p : pos_) {
		const double reach = dir * (p[1] - y0);
		if (reach <= 0)
			continue;
		/* y' = y0 + dir * the integral from y0 to y of the local scale (1 at y0, k past the blend). */
		constexpr int kSteps = 32;
		double acc = 0, h = reach / kSteps;
		for (int i = 0; i < kSteps; ++i)
			acc += h * (1 - (1 - k) * smoothstep(0.0, blend, (i + 0.5) * h));
		p[1] = y0 + dir * acc;
	}
}

/* A shorter lower face (pip, ada): compress heights below the eyes, smoothly. */
void HeadBuilder::compressLowerFace()
{
	compressHeights(-0.018 * s_.headScale, 0.015 * s_.headScale, s_.lowerFaceScale, -1);
	/* A lower skull (ada): a tall cranium over the face made the face look small. Above the
	 * hairline's middle, so the forehead keeps its height. */
	compressHeights(0.050 * s_.headScale, 0.020 * s_.headScale, s_.craniumScale, 1);
}

/* Session 8: the ring nearest the upper lip's border moved onto it, column by column (by up to 0.4
 * of the gap to the next ring), with the relief's depth at the new height: the lip colour's edge then
 * runs along a ring, a smooth curve, where it crossed the rings in steps (the cupid's bow was
 * jagged at 4x and in the 1280x720 frame). Not near the corners, where the border meets the slit. */
void HeadBuilder::snapLipBorder()
{
	const Slit &sl = mouth_;
	for (int c = sl.c0 + 1; c < sl.c1; ++c) {
		const double x = pos_[grid(sl.row, c)][0];
		const double w = 1 - smoothstep(0.60 * mouthHalfW_, 0.85 * mouthHalfW_, std::fabs(x));
		if (w <= 0)
			continue;
		const double yU = upperLipY(x);
		int best = sl.row - 1;
		for (int r = std::max(1, sl.row - 8); r < sl.row; ++r)
			if (std::fabs(pos_[grid(r, c)][1] - yU) < std::fabs(pos_[grid(best, c)][1] - yU))
				best = r;
		V3 &p = pos_[grid(best, c)];
		const double up = pos_[grid(best - 1, c)][1] - p[1], down = p[1] - pos_[grid(best + 1, c)][1];
		const double y = p[1] + w * std::clamp(yU - p[1], -0.4 * down, 0.4 * up);
		p[2] += faceRelief(p[0], y) - faceRelief(p[0], p[1]);
		p[1] = y;
	}
}

/* Ambient occlusion baked into the vertex colours (the renderer has no shadows, so every hollow was
 * lit like a cheek): each vertex, as a disk of a third of its triangles' area, occludes the vertices
 * within kReach that see it above their tangent plane, by the disk's form factor (Bunnell's
 * disk-to-point approximation, one pass). Concave places darken (eye sockets, the sides and the
 * underside of the nose, the nasolabial fold, the lip corners, under the lower lip, the hair's
 * grooves, under the jaw and the bob); flat and convex ones keep their colour. Shadowed skin turns a
 * little warmer (light scattered under the skin is red). Nothing is computed per frame. */
void HeadBuilder::bakeOcclusion()
{
	const auto &tris = head_.mesh.triangles;
	/* Not the neck: its rings are 19 mm apart, so where it enters the head the occlusion jumped from
	 * vertex to vertex (a jagged seam under the jaw); the neck's shade under the jaw is painted. */
	const size_t n = neckFirst_ ? neckFirst_ : pos_.size();
	std::vector<V3> nrm(n, V3{0, 0, 0});
	std::vector<double> area(n, 0.0);
	for (const auto &t : tris) {
		if (t[0] >= n || t[1] >= n || t[2] >= n)
			continue;
		const V3 &a = pos_[t[0]], &b = pos_[t[1]], &c = pos_[t[2]];
		const V3 e1{b[0] - a[0], b[1] - a[1], b[2] - a[2]}, e2{c[0] - a[0], c[1] - a[1], c[2] - a[2]};
		const V3 cr{e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
		const double ar = 0.5 * std::sqrt(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]);
		for (uint32_t v : t) {
			for (int i = 0; i < 3; ++i)
				nrm[v][i] += cr[i];
			area[v] += ar / 3;
		}
	}
	for (V3 &q : nrm) {
		const double l = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
		if (l > 0)
			for (double &x : q)
				x /= l;
	}
	/* A uniform grid of kReach cells: each vertex looks at the 27 around its own. */
	const double kReach = 0.016 * s_.headScale;
	V3 lo{1e9, 1e9, 1e9}, hi{-1e9, -1e9, -1e9};
	for (size_t v = 0; v < n; ++v)
		for (int i = 0; i < 3; ++i) {
			const V3 &p = pos_[v];
			lo[i] = std::min(lo[i], p[i]);
			hi[i] = std::max(hi[i], p[i]);
		}
	int dim[3];
	for (int i = 0; i < 3; ++i)
		dim[i] = std::max(1, static_cast<int>((hi[i] - lo[i]) / kReach) + 1);
	auto cellOf = [&](const V3 &p, int i) { return std::clamp(static_cast<int>((p[i] - lo[i]) / kReach), 0, dim[i] - 1); };
	std::vector<std::vector<uint32_t>> cells(static_cast<size_t>(dim[0]) * dim[1] * dim[2]);
	for (uint32_t v = 0; v < n; ++v)
		if (area[v] > 0)
			cells[(static_cast<size_t>(cellOf(pos_[v], 2)) * dim[1] + cellOf(pos_[v], 1)) * dim[0] + cellOf(pos_[v], 0)].push_back(v);
	const V3 noseBase = pos_[head_.landmarks[33]];
	const double noseBaseW = std::fabs(pos_[head_.landmarks[35]][0] - pos_[head_.landmarks[31]][0]);
	for (uint32_t v = 0; v < n; ++v) {
		if (area[v] <= 0 || vmat_[v] == Material::MouthInterior)
			continue;
		const V3 &p = pos_[v], &nv = nrm[v];
		const int cx = cellOf(p, 0), cy = cellOf(p, 1), cz = cellOf(p, 2);
		double occ = 0, convex = 0, weight = 0;
		for (int z = std::max(0, cz - 1); z <= std::min(dim[2] - 1, cz + 1); ++z)
			for (int y = std::max(0, cy - 1); y <= std::min(dim[1] - 1, cy + 1); ++y)
				for (int x = std::max(0, cx - 1); x <= std::min(dim[0] - 1, cx + 1); ++x)
					for (uint32_t e : cells[(static_cast<size_t>(z) * dim[1] + y) * dim[0] + x]) {
						const V3 d{pos_[e][0] - p[0], pos_[e][1] - p[1], pos_[e][2] - p[2]};
						const double r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
						if (r2 < 1e-12 || r2 > kReach * kReach)
							continue;
						const double r = std::sqrt(r2);
						const double cosR = (nv[0] * d[0] + nv[1] * d[1] + nv[2] * d[2]) / r;
						/* How far the neighbours fall below the tangent plane: convexity. */
						const double near = (1 - r / kReach) * area[e];
						convex -= near * cosR;
						weight += near;
						if (cosR <= 0.05)
							continue;
						/* Two-sided: a lid occludes the eyeball with its back. */
						const double cosE = std::fabs(nrm[e][0] * d[0] + nrm[e][1] * d[1] + nrm[e][2] * d[2]) / r;
						const double fall = 1 - r / kReach;
						occ += area[e] * cosE * (cosR - 0.05) / (kPi * r2 + area[e]) * fall * fall;
					}
		/* Session 8: light bounced off the upper lip onto the nose's underside, which faces down,
		 * away from the key light: lit by the ambient and the fill alone, the nose's base read as
		 * a dark grey band in front. Skin that faces down near the base is lighter and warmer. */
		if (vmat_[v] == Material::Skin && p[2] > 0 && nv[1] < 0) {
			const double bounce = -nv[1] * gauss(p[0], p[1], 0, noseBase[1] + 0.004 * s_.headScale, 0.6 * noseBaseW, 0.005 * s_.headScale);
			rgb_[v] = {static_cast<float>(rgb_[v][0] * (1 + 0.95 * bounce)), static_cast<float>(rgb_[v][1] * (1 + 0.68 * bounce)),
				   static_cast<float>(rgb_[v][2] * (1 + 0.58 * bounce))};
		}
		/* Session 8: convex skin a little lighter (the cheekbones, the nose's tip and ridge, the
		 * chin, the brow ridge): the hollows were darkened, the high points were not, so under the
		 * frontal key the face read flat. Up to 10%, from a mean fall of 0.06 to 0.25 of the distance. */
		if (vmat_[v] == Material::Skin && weight > 0)
			for (float &x : rgb_[v])
				x = static_cast<float>(x * (1 + 0.10 * smoothstep(0.06, 0.25, convex / weight)));
		const double ao = 1 - std::exp(-s_.occlusionGain * occ);
		/* The eyeballs a fifth as much, untinted: under the lids they turned grey-red (bloodshot). */
		const bool eye = vmat_[v] == Material::EyeWhite || vmat_[v] == Material::Iris || vmat_[v] == Material::Pupil;
		const double k = s_.occlusionStrength * ao * (eye ? 0.2 : 1.0), warm = eye ? 0.0 : 1.0;
		std::array<float, 3> &c = rgb_[v];
		/* Warmer in the shade: red loses least. Session 8: more so (red 0.72 of the others' loss,
		 * was 0.80; blue 1.08, was 1.05; 0.65 and 1.10 reddened the lids): the shade under the nose read
		 * as a grey-brown smudge. */
		c = {static_cast<float>(c[0] * (1 - (1 - 0.28 * warm) * k)), static_cast<float>(c[1] * (1 - k)),
		     static_cast<float>(c[2] * (1 - (1 + 0.08 * warm) * k))};
		for (float &x : c)
			x = std::max(x, 0.0f);
	}
}

uint32_t HeadBuilder::nearestSkin(double x, double y) const
{
	uint32_t best = 0;
	double bestD = 1e9;
	for (int r = 0; r < rings_; ++r)
		for (int c = 0; c < columns_; ++c) {
			uint32_t v = grid(r, c);
			const V3 &p = pos_[v];
			if (p[2] < 0.02 || std::find(used_.begin(), used_.end(), v) != used_.end())
				continue;
			double d = (p[0] - x) * (p[0] - x) + (p[1] - y) * (p[1] - y);
			if (d < bestD) {
				bestD = d;
				best = v;
			}
		}
	return best;
}

void HeadBuilder::pickLandmarks()
{
	auto &lm = head_.landmarks;
	const double sc = s_.headScale;
	/* Eyes: corners and lid points on the slits. */
	auto upperAt = [this](const Slit &sl, double f) { return grid(sl.row, sl.c0 + static_cast<int>(std::lround(f * (sl.c1 - sl.c0)))); };
	auto lowerAt = [](const Slit &sl, double f) {
		int c = sl.c0 + static_cast<int>(std::lround(f * (sl.c1 - sl.c0)));
		c = std::clamp(c, sl.c0 + 1, sl.c1 - 1);
		return sl.lower[c - sl.c0 - 1];
	};
	const Slit &er = eye_[0], &el = eye_[1];
	lm[36] = grid(er.row, er.c0);
	lm[37] = upperAt(er, 1.0 / 3);
	lm[38] = upperAt(er, 2.0 / 3);
	lm[39] = grid(er.row, er.c1);
	lm[40] = lowerAt(er, 2.0 / 3);
	lm[41] = lowerAt(er, 1.0 / 3);
	lm[42] = grid(el.row, el.c0);
	lm[43] = upperAt(el, 1.0 / 3);
	lm[44] = upperAt(el, 2.0 / 3);
	lm[45] = grid(el.row, el.c1);
	lm[46] = lowerAt(el, 2.0 / 3);
	lm[47] = lowerAt(el, 1.0 / 3);
	const Slit &m = mouth_;
	lm[60] = grid(m.row, m.c0);
	lm[61] = upperAt(m, 0.25);
	lm[62] = upperAt(m, 0.5);
	lm[63] = upperAt(m, 0.75);
	lm[64] = grid(m.row, m.c1);
	lm[65] = lowerAt(m, 0.75);
	lm[66] = lowerAt(m, 0.5);
	lm[67] = lowerAt(m, 0.25);
	for (int i = 36; i < 48; ++i)
		used_.push_back(lm[i]);
	for (int i = 60; i < 68; ++i)
		used_.push_back(lm[i]);
	auto take = [this](uint32_t v) {
		used_.push_back(v);
		return v;
	};
	/* Jaw contour 0..16, the subject's right (x < 0) to left, through the chin (8). */
	for (int i = 0; i <= 16; ++i) {
		double g = kPi * i / 16;
		double w = 0.070 * sc * s_.widthScale * (1.0 + (s_.jawWidth - 1.0) * std::sin(g));
		lm[i] = take(nearestSkin(-w * std::cos(g) * (1 - 0.12 * std::sin(g)), -0.005 * sc - 0.100 * sc * std::sin(g)));
	}
	/* Brows 17..21 (right, outer to inner), 22..26 (left, inner to outer). */
	for (int i = 0; i < 5; ++i) {
		double t = 1.0 - i / 4.0;
		double x = (0.013 + 0.046 * t * 0.95) * s_.eyeSpacing;
		double y = 0.0215 * s_.eyeScale + 0.0055 * std::sin(kPi * std::clamp(t * 0.95, 0.0, 1.0)) - 0.002 * t;
		lm[17 + i] = take(nearestSkin(-x, y));
		lm[26 - i] = take(nearestSkin(x, y));
	}
	const double ns = s_.noseScale;
	const double bridge[4] = {0.002, -0.009, -0.020, -0.031};
	for (int i = 0; i < 4; ++i)
		lm[27 + i] = take(nearestSkin(0, bridge[i] * (i ? ns : 1.0)));
	const double nx[5] = {-0.0125, -0.0065, 0, 0.0065, 0.0125}, nyv[5] = {-0.041, -0.044, -0.046, -0.044, -0.041};
	for (int i = 0; i < 5; ++i)
		lm[31 + i] = take(nearestSkin(nx[i] * ns * s_.noseBaseWidth, nyv[i]));
	/* Mouth: outer lip borders 48..59, inner lip on the slit 60..67. */
	const double mw = mouthHalfW_, ym = mouthY_;
	lm[48] = take(nearestSkin(-mw - 0.0015, ym));
	lm[54] = take(nearestSkin(mw + 0.0015, ym));
	const double ux[5] = {-0.62, -0.25, 0, 0.25, 0.62};
	for (int i = 0; i < 5; ++i) {
		lm[49 + i] = take(nearestSkin(ux[i] * mw, upperLipY(ux[i] * mw) - 0.0008));
		lm[59 - i] = take(nearestSkin(ux[i] * mw, lowerLipY(ux[i] * mw) + 0.0008));
	}
}

ProceduralHead HeadBuilder::build()
{
	eyeX_ = 0.0315 * s_.eyeSpacing * s_.headScale;
	eyeY_ = 0.0;
	eyeHalfW_ = 0.0145 * s_.eyeScale * s_.headScale;
	eyeRadius_ = 0.0120 * std::sqrt(s_.eyeScale) * s_.headScale;
	mouthY_ = -0.066 * s_.headScale;
	mouthHalfW_ = 0.0245 * s_.lipScale * s_.headScale;

	buildSkin();
	/* Skin quads; slits are cut afterwards by redirecting the quads below a slit to the lower side. */
	openEyes();
	buildMouth(); /* cuts the mouth slit (no triangles reference it yet) and sews the bag */
	snapLipBorder();

	auto lowerSide = [this](int r, int c) -> uint32_t {
		const Slit *slits[3] = {&eye_[0], &eye_[1], &mouth_};
		int cc = ((c % columns_) + columns_) % columns_;
		for (const Slit *sl : slits)
			if (sl->row == r && cc > sl->c0 && cc < sl->c1)
				return sl->lower[cc - sl->c0 - 1];
		return grid(r, cc);
	};
	for (int c = 0; c < columns_; ++c)
		tri(topPole_, grid(0, c), grid(0, c + 1), Material::Skin);
	for (int r = 0; r + 1 < rings_; ++r)
		for (int c = 0; c < columns_; ++c) {
			uint32_t a = lowerSide(r, c), b = grid(r + 1, c), cc = lowerSide(r, c + 1), d = grid(r + 1, c + 1);
			tri(a, b, cc, Material::Skin);
			tri(cc, b, d, Material::Skin);
		}
	for (int c = 0; c < columns_; ++c)
		tri(bottomPole_, grid(rings_ - 1, c + 1), grid(rings_ - 1, c), Material::Skin);

	colourSkin();
	buildEye(0);
	buildEye(1);
	buildTeeth(true);
	buildTeeth(false);
	liftMouthCorners();
	pickLandmarks();
	compressLowerFace();
	buildNeck(); /* after compressLowerFace(): the neck keeps its length and leaves the frame */
	bakeOcclusion(); /* last: on the final positions */

	/* Skin triangles take their material from their vertices (lips, brows, hair, lashes). */
	for (size_t t = 0; t < head_.mesh.triangles.size(); ++t) {
		if (head_.mesh.materials[t] != static_cast<uint8_t>(Material::Skin))
			continue;
		const auto &tr = head_.mesh.triangles[t];
		head_.mesh.materials[t] = static_cast<uint8_t>(vmat_[tr[0]] == Material::Eyelash ? vmat_[tr[1]] : vmat_[tr[0]]);
	}
	Mesh &m = head_.mesh;
	m.positions.resize(pos_.size());
	m.colors = rgb_;
	for (size_t i = 0; i < pos_.size(); ++i)
		m.positions[i] = {static_cast<float>(pos_[i][0]), static_cast<float>(pos_[i][1]), static_cast<float>(pos_[i][2])};
	for (int e = 0; e < 2; ++e)
		head_.eyeCentreM[e] = {static_cast<float>(eyeCentre_[e][0]), static_cast<float>(eyeCentre_[e][1]),
				       static_cast<float>(eyeCentre_[e][2])};
	return std::move(head_);
}

} /* namespace */

HeadStyle humanHeadStyle()
{
	return HeadStyle{};
}

HeadStyle stylisedHeadStyle()
{
	HeadStyle s;
	s.name = "pip";
	s.rows = 106;
	s.columns = 102;
	s.widthScale = 1.10f;
	s.jawWidth = 0.95f;
	s.eyeScale = 1.35f;
	s.eyeSpacing = 1.08f;
	s.noseScale = 0.55f;
	s.lipScale = 0.85f;
	s.hairVolumeM = 0.013f;
	s.hairFlare = 0.6f;
	s.hairlineY = 0.055f;
	s.hairBottomY = -0.060f;
	s.browThickness = 1.4f;
	s.lowerFaceScale = 0.85f;
	s.irisScale = 1.25f;
	s.neckWidth = 0.70f;
	s.fringeDropM = 0.0f;
	s.mouthCornerLiftM = 0.0022f;
	s.reliefDepth = 1.0f;
	s.noseBridgeWidth = 1.0f;
	s.foreheadSetbackM = 0.0f;
	s.chinWidth = 1.0f;
	s.noseTipScale = 1.0f;
	/* Session 6: a smaller hair block behind, higher at the nape, and a neck that leans (pip's
	 * profile read as a square box of hair on a vertical post). */
	s.backDepthScale = 0.94f;
	s.napeRiseM = 0.014f;
	s.neckTilt = 0.22f;
	s.backHairScale = 0.7f;
	s.lipFullness = 1.2f; /* session 6: her thin lips read as a line in the smile */
	s.noseBaseWidth = 1.0f;
	s.noseTipLiftM = 0.0f;
	s.chinForwardM = 0.0f;
	s.craniumScale = 1.0f;
	s.eyeOpenScale = 1.0f;
	s.hairSideBackRad = 0.0f;
	s.skinRgb = {0.75f, 0.52f, 0.40f};
	s.cheekRgb = {0.85f, 0.36f, 0.32f};
	s.lipRgb = {0.62f, 0.16f, 0.20f};
	s.hairRgb = {0.55f, 0.14f, 0.03f};
	s.browRgb = {0.35f, 0.08f, 0.02f};
	s.irisRgb = {0.05f, 0.18f, 0.45f};
	return s;
}

ProceduralHead makeProceduralHead(const HeadStyle &style)
{
	return HeadBuilder(style).build();
}

} /* namespace facekiosk::pipeline */
