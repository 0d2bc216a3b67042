/* The OSMesa renderer: metric depth, projection, orientation, mirror, colour. Label render. */
#include <cmath>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>

#include "pipeline/render/renderer.h"

namespace facekiosk::pipeline {
namespace {

/* A square in the plane z = zM (camera frame) of half-size halfM, centred on (xM, yM). */
Mesh square(float xM, float yM, float zM, float halfM, std::array<float, 3> rgb)
{
	Mesh m;
	m.positions = {{xM - halfM, yM - halfM, zM}, {xM + halfM, yM - halfM, zM},
		       {xM + halfM, yM + halfM, zM}, {xM - halfM, yM + halfM, zM}};
	m.normals.assign(4, {0, 0, 1});
	m.colors.assign(4, rgb);
	m.triangles = {{0, 1, 2}, {0, 2, 3}};
	return m;
}

Mesh sphere(float radiusM, int rings, int segments)
{
	Mesh m;
	for (int r = 0; r <= rings; ++r) {
		float th = std::numbers::pi_v<float> * r / rings;
		for (int s = 0; s < segments; ++s) {
			float ph = 2 * std::numbers::pi_v<float> * s / segments;
			std::array<float, 3> n{std::sin(th) * std::cos(ph), std::cos(th), std::sin(th) * std::sin(ph)};
			m.normals.push_back(n);
			m.positions.push_back({radiusM * n[0], radiusM * n[1], radiusM * n[2]});
		}
	}
	for (int r = 0; r < rings; ++r)
		for (int s = 0; s < segments; ++s) {
			uint32_t a = r * segments + s, b = r * segments + (s + 1) % segments;
			uint32_t c = a + segments, d = b + segments;
			m.triangles.push_back({a, c, b});
			m.triangles.push_back({b, c, d});
		}
	m.colors.assign(m.positions.size(), {0.8f, 0.5f, 0.4f});
	return m;
}

DrawItem at(int id, float tx, float ty, float tz)
{
	DrawItem it;
	it.meshId = id;
	it.modelToCamera[12] = tx;
	it.modelToCamera[13] = ty;
	it.modelToCamera[14] = tz;
	return it;
}

struct Frame {
	explicit Frame(const CameraIntrinsics &c) : rgba(c.width * c.height * 4), depth(c.width * c.height) {}
	RenderOutput out() { return {rgba, depth}; }
	std::vector<uint8_t> rgba;
	std::vector<float> depth;
};

TEST(OsmesaRenderer, PlaneDepthIsMetricWithinOneMillimetre)
{
	auto r = createRenderer(640, 480);
	ASSERT_NE(r, nullptr);
	/* A wall filling the view at 1.5 m and a closer square at 0.8 m; Kinect-like intrinsics. */
	int wall = r->addMesh(square(0, 0, 0, 5.0f, {0.5f, 0.5f, 0.5f}));
	ASSERT_GE(wall, 0);
	RenderParams p;
	for (float zM : {0.5f, 1.5f, 3.7f}) {
		Frame f(p.camera);
		DrawItem it = at(wall, 0, 0, -zM);
		ASSERT_EQ(r->render(p, std::span(&it, 1), f.out()), 0);
		float maxErr = 0;
		for (float d : f.depth)
			maxErr = std::max(maxErr, std::fabs(d - zM));
		EXPECT_LT(maxErr, 1e-3f) << "at " << zM << " m";
	}
}

TEST(OsmesaRenderer, TiltedPlaneDepthFollowsTheGeometry)
{
	auto r = createRenderer(640, 480);
	ASSERT_NE(r, nullptr);
	/* A plane tilted about the vertical axis: z = -2 + 0.5 x. Per pixel, depth from the ray must match. */
	Mesh m;
	m.positions = {{-3, -3, -2 - 1.5f}, {3, -3, -2 + 1.5f}, {3, 3, -2 + 1.5f}, {-3, 3, -2 - 1.5f}};
	m.triangles = {{0, 1, 2}, {0, 2, 3}};
	int id = r->addMesh(m);
	ASSERT_GE(id, 0);
	RenderParams p;
	Frame f(p.camera);
	DrawItem it = at(id, 0, 0, 0);
	ASSERT_EQ(r->render(p, std::span(&it, 1), f.out()), 0);
	const CameraIntrinsics &c = p.camera;
	float maxErr = 0;
	for (int v = 0; v < c.height; v += 7)
		for (int u = 0; u < c.width; u += 7) {
			/* Ray X = a Z' with Z' = depth: X = (u - cx)/fx * depth, plane: -depth = -2 + 0.5 X. */
			float a = (u - c.cxPx) / c.fxPx;
			float expected = 2.0f / (1.0f + 0.5f * a);
			maxErr = std::max(maxErr, std::fabs(f.depth[v * c.width + u] - expected));
		}
	EXPECT_LT(maxErr, 1e-3f);
}

TEST(OsmesaRenderer, SphereSilhouetteMatchesProjection)
{
	auto r = createRenderer(640, 480);
	ASSERT_NE(r, nullptr);
	const float radiusM = 0.1f, distM = 1.0f;
	int id = r->addMesh(sphere(radiusM, 96, 192));
	ASSERT_GE(id, 0);
	RenderParams p;
	p.camera.cxPx = 300.0f; /* off-centre principal point: the sphere must follow it */
	p.camera.cyPx = 250.0f;
	Frame f(p.camera);
	DrawItem it = at(id, 0.05f, 0.02f, -distM);
	ASSERT_EQ(r->render(p, std::span(&it, 1), f.out()), 0);
	const CameraIntrinsics &c = p.camera;
	double count = 0, su = 0, sv = 0, minDepth = 1e9;
	for (int v = 0; v < c.height; ++v)
		for (int u = 0; u < c.width; ++u) {
			float d = f.depth[v * c.width + u];
			if (d > 0) {
				count++;
				su += u;
				sv += v;
				minDepth = std::min<double>(minDepth, d);
			}
		}
	/* The silhouette of a sphere is close to a disc of radius f r / sqrt(d^2 - r^2). */
	double rpx = c.fxPx * radiusM / std::sqrt(distM * distM - radiusM * radiusM);
	EXPECT_NEAR(std::sqrt(count / std::numbers::pi), rpx, 0.02 * rpx);
	/* Centre: u = cx + fx X / Z, v = cy - fy Y / Z (y up, top row first). */
	EXPECT_NEAR(su / count, c.cxPx + c.fxPx * 0.05 / distM, 1.0);
	EXPECT_NEAR(sv / count, c.cyPx - c.fyPx * 0.02 / distM, 1.0);
	EXPECT_NEAR(minDepth, distM - radiusM, 2e-3);
	/* Lit, not black, and the background colour elsewhere. */
	size_t centre = (static_cast<size_t>(sv / count) * c.width + static_cast<size_t>(su / count)) * 4;
	EXPECT_GT(f.rgba[centre], 80);
	EXPECT_EQ(f.rgba[3], 255);
	EXPECT_EQ(f.depth[0], 0.0f);
}

/* A 10 cm sphere 0.8 m in front of a 320x240 camera. */
struct SphereScene {
	std::unique_ptr<Renderer> r = createRenderer(320, 240);
	RenderParams p;
	DrawItem it;
	int id = -1;
	SphereScene()
	{
		if (r)
			id = r->addMesh(sphere(0.1f, 48, 96));
		p.camera = {320, 240, 400, 400, 159.5f, 119.5f, 0.1f, 10.0f};
		it = at(id, 0, 0, -0.8f);
	}
};

/* A uniform sphere turned about its centre looks the same: the normals must turn with the surface.
 * (They once turned the other way, which lit a turned head's cheek from behind: a seam.) */
TEST(OsmesaRenderer, NormalsTurnWithTheMesh)
{
	SphereScene sc;
	ASSERT_GE(sc.id, 0);
	auto &r = sc.r;
	RenderParams &p = sc.p;
	DrawItem &it = sc.it;
	Frame straight(p.camera);
	ASSERT_EQ(r->render(p, std::span(&it, 1), straight.out()), 0);
	for (float angle : {0.6f, -1.1f, 2.5f}) {
		/* Turned about y, then tipped about x: column-major rotation, same centre. */
		const float c = std::cos(angle), s = std::sin(angle), c2 = std::cos(0.5f * angle), s2 = std::sin(0.5f * angle);
		DrawItem turned = it;
		turned.modelToCamera = {c, s * s2, -s * c2, 0, 0, c2, s2, 0, s, -c * s2, c * c2, 0, 0, 0, -0.8f, 1};
		Frame f(p.camera);
		ASSERT_EQ(r->render(p, std::span(&turned, 1), f.out()), 0);
		double diff = 0;
		int lit = 0;
		for (size_t i = 0; i < f.depth.size(); ++i) {
			if (straight.depth[i] <= 0 || f.depth[i] <= 0)
				continue;
			++lit;
			for (int k = 0; k < 3; ++k)
				diff += std::abs(static_cast<int>(f.rgba[4 * i + k]) - static_cast<int>(straight.rgba[4 * i + k]));
		}
		ASSERT_GT(lit, 5000);
		/* Tessellation differences only; normals turned the wrong way differ by tens of levels. */
		EXPECT_LT(diff / (3.0 * lit), 1.5) << "angle " << angle;
	}
}

/* The key light comes from RenderParams: a sphere lit from the left is brighter on its left, lit
 * from the right on its right; the defaults are the synthetic scenes' lighting. */
TEST(OsmesaRenderer, KeyLightFollowsTheParameters)
{
	SphereScene sc;
	ASSERT_GE(sc.id, 0);
	auto &r = sc.r;
	RenderParams &p = sc.p;
	const DrawItem &it = sc.it;
	EXPECT_EQ(p.keyLightDir, (std::array<float, 3>{-0.45f, 0.55f, 0.75f}));
	EXPECT_EQ(p.lightWeights, (std::array<float, 3>{0.22f, 0.78f, 0.30f}));
	auto leftMinusRight = [&](const Frame &f) {
		double d = 0;
		for (int y = 90; y < 150; ++y)
			for (int x = 0; x < 60; ++x)
				d += f.rgba[4 * (y * 320 + 130 - x)] - f.rgba[4 * (y * 320 + 189 + x)];
		return d / (60 * 60);
	};
	for (float side : {-1.0f, 1.0f}) {
		p.keyLightDir = {side * 0.8f, 0.2f, 0.6f};
		Frame f(p.camera);
		ASSERT_EQ(r->render(p, std::span(&it, 1), f.out()), 0);
		if (side < 0)
			EXPECT_GT(leftMinusRight(f), 10.0);
		else
			EXPECT_LT(leftMinusRight(f), -10.0);
	}
	p.keyLightDir = {0, 0, 0};
	Frame f(p.camera);
	EXPECT_EQ(r->render(p, std::span(&it, 1), f.out()), -EINVAL);
}

TEST(OsmesaRenderer, TopRowFirstAndMirror)
{
	auto r = createRenderer(320, 240);
	ASSERT_NE(r, nullptr);
	/* A red square up and to the right of the optical axis. */
	int id = r->addMesh(square(0.2f, 0.15f, -1.0f, 0.05f, {1, 0, 0}));
	ASSERT_GE(id, 0);
	RenderParams p;
	p.camera = {320, 240, 300, 300, 160, 120, 0.1f, 10.0f};
	p.backgroundRgb = {0, 0, 1};
	DrawItem it = at(id, 0, 0, 0);
	for (bool mirror : {false, true}) {
		p.mirror = mirror;
		Frame f(p.camera);
		ASSERT_EQ(r->render(p, std::span(&it, 1), f.out()), 0);
		int u = mirror ? 320 - 1 - 220 : 220, v = 120 - 45;
		const uint8_t *px = &f.rgba[(v * 320 + u) * 4];
		EXPECT_GT(px[0], 150) << "mirror " << mirror;
		EXPECT_GT(px[0], px[2] + 100) << "red, not blue";
		const uint8_t *bgpx = &f.rgba[(v * 320 + (320 - 1 - u)) * 4];
		EXPECT_GT(bgpx[2], 200) << "background is blue";
		EXPECT_LT(bgpx[0], 10);
		EXPECT_NEAR(f.depth[v * 320 + u], 1.0f, 1e-3f);
	}
}

TEST(OsmesaRenderer, UpdateVerticesMovesTheMesh)
{
	auto r = createRenderer(160, 120);
	ASSERT_NE(r, nullptr);
	Mesh m = square(0, 0, -1.0f, 0.2f, {1, 1, 1});
	int id = r->addMesh(m);
	ASSERT_GE(id, 0);
	for (auto &pos : m.positions)
		pos[2] = -2.0f;
	ASSERT_EQ(r->updateVertices(id, m.positions, {}), 0);
	RenderParams p;
	p.camera = {160, 120, 150, 150, 80, 60, 0.1f, 10.0f};
	Frame f(p.camera);
	DrawItem it = at(id, 0, 0, 0);
	ASSERT_EQ(r->render(p, std::span(&it, 1), f.out()), 0);
	EXPECT_NEAR(f.depth[60 * 160 + 80], 2.0f, 1e-3f);
	/* Depth is optional. */
	RenderOutput colourOnly{f.rgba, {}};
	EXPECT_EQ(r->render(p, std::span(&it, 1), colourOnly), 0);
}

TEST(OsmesaRenderer, RejectsBadInput)
{
	auto r = createRenderer(64, 48);
	ASSERT_NE(r, nullptr);
	Mesh bad = square(0, 0, -1, 0.1f, {1, 1, 1});
	bad.triangles.push_back({0, 1, 7});
	EXPECT_LT(r->addMesh(bad), 0);
	EXPECT_LT(r->addMesh(Mesh{}), 0);
	int id = r->addMesh(square(0, 0, -1, 0.1f, {1, 1, 1}));
	ASSERT_GE(id, 0);
	std::vector<std::array<float, 3>> three(3);
	EXPECT_LT(r->updateVertices(id, three, {}), 0);
	EXPECT_LT(r->updateVertices(id + 5, three, {}), 0);
	RenderParams p;
	p.camera = {128, 96, 100, 100, 64, 48, 0.1f, 10.0f}; /* larger than the maximum */
	std::vector<uint8_t> rgba(128 * 96 * 4);
	DrawItem it = at(id, 0, 0, 0);
	EXPECT_LT(r->render(p, std::span(&it, 1), {rgba, {}}), 0);
	p.camera = {64, 48, 50, 50, 32, 24, 0.1f, 10.0f};
	std::vector<uint8_t> small(10);
	EXPECT_LT(r->render(p, std::span(&it, 1), {small, {}}), 0);
	EXPECT_EQ(createRenderer(0, 10), nullptr);
	EXPECT_EQ(createRenderer(64, 48, RendererOptions{.drawSplits = -1}), nullptr);
	EXPECT_EQ(createRenderer(64, 48, RendererOptions{.drawSplits = 65}), nullptr);
}

/* Split draws (flushed part by part, FBO + read-back) draw what one draw per run draws, colour and depth. */
TEST(OsmesaRenderer, SplitDrawsMatchOneDraw)
{
	RenderParams p;
	p.camera = {160, 120, 150, 150, 80, 60, 0.1f, 10.0f};
	std::vector<Frame> frames;
	for (int splits : {0, 3}) {
		auto r = createRenderer(160, 120, RendererOptions{.drawSplits = splits});
		ASSERT_NE(r, nullptr);
		const int near = r->addMesh(square(-0.05f, 0, -1.0f, 0.1f, {1, 0, 0}));
		const int far = r->addMesh(square(0.05f, 0.02f, -1.2f, 0.15f, {0, 1, 0}));
		ASSERT_GE(near, 0);
		ASSERT_GE(far, 0);
		const DrawItem items[2] = {at(near, 0, 0, 0), at(far, 0, 0, 0)};
		for (bool depth : {false, true}) {
			frames.emplace_back(p.camera);
			RenderOutput out = frames.back().out();
			if (!depth)
				out.depthM = {};
			ASSERT_EQ(r->render(p, items, out), 0);
		}
	}
	EXPECT_EQ(frames[0].rgba, frames[2].rgba) << "colour only";
	EXPECT_EQ(frames[1].rgba, frames[3].rgba) << "with depth";
	EXPECT_EQ(frames[1].depth, frames[3].depth);
	EXPECT_EQ(frames[0].rgba, frames[1].rgba);
	/* Both squares show: the near one in front, the far one beside it. */
	EXPECT_GT(frames[2].rgba[(60 * 160 + 80 - 20) * 4 + 0], 100);
	EXPECT_GT(frames[2].rgba[(60 * 160 + 80 + 20) * 4 + 1], 100);
}

} /* namespace */
} /* namespace facekiosk::pipeline */
