/* The per-frame avatar: sparse CPU blendshape mixing, pose, and the Renderer backend. */
#include "pipeline/avatar/avatar_renderer.h"

#include <algorithm>
#include <cmath>

#include "pipeline/assets/obj_io.h"
#include "pipeline/log.h"

namespace facekiosk::pipeline {

namespace {

constexpr float kHeadDistanceM = 0.62f;
constexpr float kNormalThreshold = 2e-3f;

} /* namespace */

namespace {

/* One shape's entries for the GPU path: the union of the vertices whose position or normal it moves. */
void appendMorphEntries(uint32_t shape, std::span<const uint32_t> pv, std::span<const std::array<float, 3>> pd,
			std::span<const uint32_t> nv, std::span<const std::array<float, 3>> nd,
			std::vector<std::pair<uint32_t, uint32_t>> &keys, MorphTargets &t)
{
	size_t i = 0, j = 0;
	while (i < pv.size() || j < nv.size()) {
		const uint32_t v = std::min(i < pv.size() ? pv[i] : UINT32_MAX, j < nv.size() ? nv[j] : UINT32_MAX);
		const bool hasP = i < pv.size() && pv[i] == v, hasN = j < nv.size() && nv[j] == v;
		keys.push_back({v, static_cast<uint32_t>(t.shape.size())});
		t.shape.push_back(shape);
		t.positionDeltas.push_back(hasP ? pd[i++] : std::array<float, 3>{0, 0, 0});
		t.normalDeltas.push_back(hasN ? nd[j++] : std::array<float, 3>{0, 0, 0});
	}
}

/* Regroup the entries by vertex (CSR), as the vertex shader reads them. */
MorphTargets groupByVertex(const MorphTargets &byShape, std::vector<std::pair<uint32_t, uint32_t>> &keys, size_t vertexCount)
{
	std::stable_sort(keys.begin(), keys.end(), [](const auto &x, const auto &y) { return x.first < y.first; });
	MorphTargets t;
	t.shapeCount = byShape.shapeCount;
	t.vertexStart.assign(vertexCount + 1, 0);
	for (const auto &[v, e] : keys) {
		++t.vertexStart[v + 1];
		t.shape.push_back(byShape.shape[e]);
		t.positionDeltas.push_back(byShape.positionDeltas[e]);
		t.normalDeltas.push_back(byShape.normalDeltas[e]);
	}
	for (size_t v = 0; v < vertexCount; ++v)
		t.vertexStart[v + 1] += t.vertexStart[v];
	return t;
}

} /* namespace */

std::unique_ptr<AvatarRenderer> AvatarRenderer::create(const Avatar &avatar, int width, int height, MixMode mixMode,
						       const RendererOptions &rendererOptions)
{
	std::unique_ptr<AvatarRenderer> a(new AvatarRenderer());
	a->mixMode_ = mixMode;
	a->renderer_ = createRenderer(width, height, rendererOptions);
	if (!a->renderer_)
		return nullptr;
	const Mesh &mesh = avatar.mesh;
	const size_t n = mesh.positions.size();
	if (mesh.normals.size() != n) {
		log().error("avatar {}: the mesh has no normals", avatar.name);
		return nullptr;
	}
	a->positions_ = mesh.positions;
	a->normals_ = mesh.normals;
	a->landmarks_ = avatar.landmarks;
	a->mixer_ = std::make_unique<BlendshapeMixer>(mesh.positions);
	a->normalMixer_ = std::make_unique<BlendshapeMixer>(mesh.normals);
	/* Per shape, the change of the vertex normals too, so mixing needs no normal recomputation. */
	std::array<const AvatarShape *, kBlendshapeCount> byChannel{};
	for (const AvatarShape &s : avatar.shapes)
		if (auto idx = blendshapeIndex(s.name); idx && !s.vertices.empty())
			byChannel[*idx] = &s;
	std::vector<std::array<float, 3>> shaped, shapedNormals, normalDeltas;
	std::vector<uint32_t> normalVertices;
	MorphTargets byShape;
	byShape.shapeCount = kBlendshapeCount;
	std::vector<std::pair<uint32_t, uint32_t>> morphKeys;
	for (const AvatarShape *s : byChannel) {
		normalVertices.clear();
		normalDeltas.clear();
		if (s) {
			shaped = mesh.positions;
			for (size_t k = 0; k < s->vertices.size(); ++k)
				for (int j = 0; j < 3; ++j)
					shaped[s->vertices[k]][j] += s->deltasM[k][j];
			computeVertexNormals(shaped, mesh.triangles, shapedNormals);
			for (size_t v = 0; v < n; ++v) {
				std::array<float, 3> d{shapedNormals[v][0] - mesh.normals[v][0], shapedNormals[v][1] - mesh.normals[v][1],
						       shapedNormals[v][2] - mesh.normals[v][2]};
				if (std::fabs(d[0]) > kNormalThreshold || std::fabs(d[1]) > kNormalThreshold ||
				    std::fabs(d[2]) > kNormalThreshold) {
					normalVertices.push_back(static_cast<uint32_t>(v));
					normalDeltas.push_back(d);
				}
			}
		}
		if (a->mixer_->addShape(s ? std::span(s->vertices) : std::span<const uint32_t>{},
					s ? std::span(s->deltasM) : std::span<const std::array<float, 3>>{}) < 0 ||
		    a->normalMixer_->addShape(normalVertices, normalDeltas) < 0) {
			log().error("avatar {}: shape {} has unsorted or out-of-range vertex indices", avatar.name, s ? s->name : "?");
			return nullptr;
		}
		if (mixMode == MixMode::Gpu && s)
			appendMorphEntries(static_cast<uint32_t>(a->mixer_->shapeCount() - 1), s->vertices, s->deltasM, normalVertices,
					   normalDeltas, morphKeys, byShape);
	}
	int id = a->renderer_->addMesh(mesh);
	if (id < 0)
		return nullptr;
	a->item_.meshId = id;
	if (mixMode == MixMode::Gpu) {
		if (int ret = a->renderer_->setMorphTargets(id, groupByVertex(byShape, morphKeys, n)); ret < 0) {
			log().error("avatar {}: the renderer cannot mix on the GPU ({})", avatar.name, ret);
			return nullptr;
		}
	}
	CameraIntrinsics &cam = a->params_.camera;
	cam.width = width;
	cam.height = height;
	cam.fxPx = cam.fyPx = 2.0f * static_cast<float>(height);
	cam.cxPx = 0.5f * static_cast<float>(width) - 0.5f;
	cam.cyPx = 0.5f * static_cast<float>(height) - 0.5f;
	a->params_.keyLightDir = kPortraitKeyLightDir;
	a->params_.lightWeights = kPortraitLightWeights;
	a->setHeadPose(0, 0, 0, {0, 0, 0});
	return a;
}

void AvatarRenderer::setWeights(const BlendshapeWeights &weights)
{
	for (size_t i = 0; i < kBlendshapeCount; ++i) {
		float w = std::isfinite(weights[i]) ? std::clamp(weights[i], 0.0f, 1.0f) : 0.0f;
		if (w != weights_[i]) {
			weights_[i] = w;
			dirty_ = true;
		}
	}
}

void AvatarRenderer::setHeadPose(float yawRad, float pitchRad, float rollRad, const std::array<float, 3> &t)
{
	/* R = Ry(yaw) Rx(pitch) Rz(roll); the head sits kHeadDistanceM in front of the camera, eyes a little above centre. */
	const float cy = std::cos(yawRad), sy = std::sin(yawRad), cp = std::cos(pitchRad), sp = std::sin(pitchRad);
	const float cr = std::cos(rollRad), sr = std::sin(rollRad);
	const float r[3][3] = {{cy * cr + sy * sp * sr, -cy * sr + sy * sp * cr, sy * cp},
			       {cp * sr, cp * cr, -sp},
			       {-sy * cr + cy * sp * sr, sy * sr + cy * sp * cr, cy * cp}};
	auto &m = item_.modelToCamera;
	for (int col = 0; col < 3; ++col)
		for (int row = 0; row < 3; ++row)
			m[col * 4 + row] = r[row][col];
	m[3] = m[7] = m[11] = 0;
	m[12] = t[0];
	m[13] = t[1] + 0.012f;
	m[14] = t[2] - kHeadDistanceM;
	m[15] = 1;
}

void AvatarRenderer::mix()
{
	mixer_->mix(weights_, positions_);
	normalMixer_->mix(weights_, normals_);
	if (mixMode_ == MixMode::Cpu) {
		dirty_ = false;
		upload_ = true;
	}
}

int AvatarRenderer::render(std::span<uint8_t> rgba, std::span<float> depthM)
{
	if (dirty_ && mixMode_ == MixMode::Gpu) {
		if (int ret = renderer_->setMorphWeights(item_.meshId, weights_); ret < 0)
			return ret;
		dirty_ = false;
	} else if (dirty_) {
		mix();
	}
	if (upload_) {
		if (int ret = renderer_->updateVertices(item_.meshId, positions_, normals_); ret < 0)
			return ret;
		upload_ = false;
	}
	return renderer_->render(params_, std::span(&item_, 1), {rgba, depthM});
}

} /* namespace facekiosk::pipeline */
