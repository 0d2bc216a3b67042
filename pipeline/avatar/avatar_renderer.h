#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "pipeline/avatar/avatar_package.h"
#include "pipeline/blendshapes.h"
#include "pipeline/render/renderer.h"

namespace facekiosk::pipeline {

/**
 * \brief Draws one avatar each frame: blendshape mixing on the CPU (sparse deltas, normals mixed the
 * same way), head pose, mirror mode and background, into an RGBA buffer. Everything is allocated in
 * create(); setWeights(), setHeadPose() and render() allocate nothing.
 *
 * \context Bound to the thread that created it (it owns a GL context).
 */
class AvatarRenderer
{
public:
	/** \return nullptr on failure (logged) */
	static std::unique_ptr<AvatarRenderer> create(const Avatar &avatar, int width, int height);

	/** \brief The channel weights, kBlendshapeNames order; values are clamped to [0, 1]. */
	void setWeights(const BlendshapeWeights &weights);
	/** \brief Head rotation (radians: yaw about y, pitch about x, roll about z) and translation (metres). */
	void setHeadPose(float yawRad, float pitchRad, float rollRad, const std::array<float, 3> &translationM);
	void setMirror(bool mirror) { params_.mirror = mirror; }
	void setBackground(const std::array<float, 3> &rgb) { params_.backgroundRgb = rgb; }
	/** \brief Camera and lighting; the default frames the head at 0.62 m. */
	RenderParams &params() { return params_; }

	/** \brief Mix the current weights into the mesh (render() calls it when the weights changed). */
	void mix();
	/** \brief Render into `rgba` (width*height*4 bytes, top row first) and optionally `depthM`. \return 0 or -errno */
	[[nodiscard]] int render(std::span<uint8_t> rgba, std::span<float> depthM = {});

	/** \brief The mixed positions of the last mix() (e.g. to project the landmarks). */
	std::span<const std::array<float, 3>> positions() const { return positions_; }
	/** \brief The model-to-camera transform of the current pose (column-major). */
	const std::array<float, 16> &modelToCamera() const { return item_.modelToCamera; }
	const std::array<uint32_t, 68> &landmarks() const { return landmarks_; }

private:
	struct Channel {
		std::vector<uint32_t> vertices;
		std::vector<std::array<float, 3>> deltasM;
		std::vector<uint32_t> normalVertices;
		std::vector<std::array<float, 3>> normalDeltas;
	};
	AvatarRenderer() = default;

	std::unique_ptr<Renderer> renderer_;
	RenderParams params_;
	DrawItem item_;
	std::array<uint32_t, 68> landmarks_{};
	std::vector<std::array<float, 3>> neutral_, neutralNormals_, positions_, normals_;
	std::array<Channel, kBlendshapeCount> channels_;
	BlendshapeWeights weights_{};
	bool dirty_ = true;
	bool upload_ = false;
};

} /* namespace facekiosk::pipeline */
