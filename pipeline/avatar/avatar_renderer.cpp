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

std::unique_ptr<AvatarRenderer> AvatarRenderer::create(const Avatar &avatar, int width, int height)
{
	std::unique_ptr<AvatarRenderer> a(new AvatarRenderer());
	a->renderer_ = createRenderer(width, height);
	if (!a->renderer_)
		return nullptr;
	const Mesh &mesh = avatar.mesh;
	const size_t n = mesh.positions.size();
	if (mesh.normals.size() != n) {
		log().error("avatar {}: the mesh has no normals", avatar.name);
		return nullptr;
	}
	a->neutral_ = mesh.positions;
	a->neutralNormals_ = mesh.normals;
	a->positions_ = mesh.positions;
	a->normals_ = mesh.normals;
	a->landmarks_ = avatar.landmarks;
	/* Per shape, the change of the vertex normals too, so mixing needs no normal recomputation. */
	std::vector<std::array<float, 3>> shaped, shapedNormals;
	for (const AvatarShape &s : avatar.shapes) {
		auto idx = blendshapeIndex(s.name);
		if (!idx || s.vertices.empty())
			continue;
		Channel &c = a->channels_[*idx];
		c.vertices = s.vertices;
		c.deltasM = s.deltasM;
		shaped = mesh.positions;
		for (size_t k = 0; k < s.vertices.size(); ++k)
			for (int j = 0; j < 3; ++j)
				shaped[s.vertices[k]][j] += s.deltasM[k][j];
		computeVertexNormals(shaped, mesh.triangles, shapedNormals);
		for (size_t v = 0; v < n; ++v) {
			std::array<float, 3> d{shapedNormals[v][0] - mesh.normals[v][0], shapedNormals[v][1] - mesh.normals[v][1],
					       shapedNormals[v][2] - mesh.normals[v][2]};
			if (std::fabs(d[0]) > kNormalThreshold || std::fabs(d[1]) > kNormalThreshold || std::fabs(d[2]) > kNormalThreshold) {
				c.normalVertices.push_back(static_cast<uint32_t>(v));
				c.normalDeltas.push_back(d);
			}
		}
	}
	int id = a->renderer_->addMesh(mesh);
	if (id < 0)
		return nullptr;
	a->item_.meshId = id;
	CameraIntrinsics &cam = a->params_.camera;
	cam.width = width;
	cam.height = height;
	cam.fxPx = cam.fyPx = 2.0f * static_cast<float>(height);
	cam.cxPx = 0.5f * static_cast<float>(width) - 0.5f;
	cam.cyPx = 0.5f * static_cast<float>(height) - 0.5f;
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
	std::copy(neutral_.begin(), neutral_.end(), positions_.begin());
	std::copy(neutralNormals_.begin(), neutralNormals_.end(), normals_.begin());
	for (size_t i = 0; i < kBlendshapeCount; ++i) {
		const float w = weights_[i];
		if (w == 0.0f)
			continue;
		const Channel &c = channels_[i];
		for (size_t k = 0; k < c.vertices.size(); ++k) {
			auto &p = positions_[c.vertices[k]];
			const auto &d = c.deltasM[k];
			p[0] += w * d[0];
			p[1] += w * d[1];
			p[2] += w * d[2];
		}
		for (size_t k = 0; k < c.normalVertices.size(); ++k) {
			auto &p = normals_[c.normalVertices[k]];
			const auto &d = c.normalDeltas[k];
			p[0] += w * d[0];
			p[1] += w * d[1];
			p[2] += w * d[2];
		}
	}
	dirty_ = false;
	upload_ = true;
}

int AvatarRenderer::render(std::span<uint8_t> rgba, std::span<float> depthM)
{
	if (dirty_)
		mix();
	if (upload_) {
		if (int ret = renderer_->updateVertices(item_.meshId, positions_, normals_); ret < 0)
			return ret;
		upload_ = false;
	}
	return renderer_->render(params_, std::span(&item_, 1), {rgba, depthM});
}

} /* namespace facekiosk::pipeline */
