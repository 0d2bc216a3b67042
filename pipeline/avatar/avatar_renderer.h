#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "pipeline/avatar/avatar_package.h"
#include "pipeline/avatar/blendshape_mixer.h"
#include "pipeline/blendshapes.h"
#include "pipeline/render/renderer.h"

namespace facekiosk::pipeline {

/** \brief Where the blendshapes are mixed: CPU (BlendshapeMixer, the default: measured faster here) or
 * the vertex shader (Renderer::setMorphTargets). docs/PERFORMANCE.md compares them. */
enum class MixMode { Cpu, Gpu };

/** \brief The renderer set-up of avatars: back faces culled (the procedural heads are closed and wound
 * outwards; an imported mesh that is not can pass {}), the frame drawn in two flushed parts so that
 * binning the second overlaps rasterising the first (measured faster than one draw per run straight
 * into the output buffer: docs/PERFORMANCE.md). */
inline constexpr RendererOptions kAvatarRendererOptions{.readBack = false, .cullBackFaces = true, .drawSplits = 2};

/**
 * \brief Draws one avatar each frame: blendshape mixing on the CPU (sparse deltas, normals mixed the
 * same way) or on the GPU, head pose, mirror mode and background, into an RGBA buffer. Everything is
 * allocated in create(); setWeights(), setHeadPose() and render() allocate nothing.
 *
 * \context Bound to the thread that created it (it owns a GL context).
 */
class AvatarRenderer
{
public:
	/** \return nullptr on failure (logged) */
	static std::unique_ptr<AvatarRenderer> create(const Avatar &avatar, int width, int height,
						      MixMode mixMode = MixMode::Cpu,
						      const RendererOptions &rendererOptions = kAvatarRendererOptions);

	/** \brief The channel weights, kBlendshapeNames order; values are clamped to [0, 1]. */
	void setWeights(const BlendshapeWeights &weights);
	/** \brief Head rotation (radians: yaw about y, pitch about x, roll about z) and translation (metres). */
	void setHeadPose(float yawRad, float pitchRad, float rollRad, const std::array<float, 3> &translationM);
	void setMirror(bool mirror) { params_.mirror = mirror; }
	void setBackground(const std::array<float, 3> &rgb) { params_.backgroundRgb = rgb; }
	/** \brief Camera and lighting; the default frames the head at 0.62 m, lit by the portrait lighting. */
	RenderParams &params() { return params_; }

	/** \brief Mix the current weights into positions() on the CPU (render() calls it when the weights
	 * changed in MixMode::Cpu; in MixMode::Gpu only callers that want positions() do). */
	void mix();
	/** \brief Render into `rgba` (width*height*4 bytes, top row first) and optionally `depthM`. \return 0 or -errno */
	[[nodiscard]] int render(std::span<uint8_t> rgba, std::span<float> depthM = {});

	/** \brief The mixed positions of the last mix() (e.g. to project the landmarks). */
	std::span<const std::array<float, 3>> positions() const { return positions_; }
	/** \brief The model-to-camera transform of the current pose (column-major). */
	const std::array<float, 16> &modelToCamera() const { return item_.modelToCamera; }
	const std::array<uint32_t, 68> &landmarks() const { return landmarks_; }

	/** \brief The position mixer (one shape per channel, kBlendshapeNames order). */
	const BlendshapeMixer &mixer() const { return *mixer_; }

private:
	AvatarRenderer() = default;

	std::unique_ptr<Renderer> renderer_;
	RenderParams params_;
	DrawItem item_;
	std::array<uint32_t, 68> landmarks_{};
	std::vector<std::array<float, 3>> positions_, normals_;
	std::unique_ptr<BlendshapeMixer> mixer_, normalMixer_;
	BlendshapeWeights weights_{};
	MixMode mixMode_ = MixMode::Cpu;
	bool dirty_ = true;
	bool upload_ = false;
};

} /* namespace facekiosk::pipeline */
