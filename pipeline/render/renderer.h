#pragma once

#include <array>
#include <cerrno>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "pipeline/mesh.h"

namespace facekiosk::pipeline {

/** \brief A pinhole camera: image size in pixels, focal lengths and principal point in pixels, clip planes in metres. */
struct CameraIntrinsics {
	int width = 640;
	int height = 480;
	float fxPx = 594.2f;
	float fyPx = 591.0f;
	float cxPx = 320.0f;
	float cyPx = 240.0f;
	float nearM = 0.1f;
	float farM = 10.0f;
};

/** \brief One mesh drawn with a model-to-camera transform (column-major 4x4; camera looks down -z, y up). */
struct DrawItem {
	int meshId = -1;
	std::array<float, 16> modelToCamera{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
};

struct RenderParams {
	CameraIntrinsics camera;
	std::array<float, 3> backgroundRgb{0.08f, 0.09f, 0.12f};
	float lightIntensity = 1.0f;
	bool mirror = false; /* flip horizontally, as a mirror shows the visitor */
	/* Lighting, camera space: the direction towards the key light (the renderer normalises it) and
	 * the ambient, key and fill weights. The defaults are the synthetic scenes' (pipeline/synth);
	 * the avatars use the portrait lighting below. */
	std::array<float, 3> keyLightDir{-0.45f, 0.55f, 0.75f};
	std::array<float, 3> lightWeights{0.22f, 0.78f, 0.30f};
};

/* The avatars' lighting: the key from further to the side and less fill, so that a nose reads in a
 * front view (docs/avatars.md). */
inline constexpr std::array<float, 3> kPortraitKeyLightDir{-0.55f, 0.55f, 0.63f};
inline constexpr std::array<float, 3> kPortraitLightWeights{0.20f, 0.80f, 0.22f};

/**
 * \brief Where a render lands. Buffers are borrowed for the call and must hold width*height entries,
 * top row first. `depthM`, when not null, receives the metric distance along the optical axis of the
 * nearest surface per pixel, or 0 where nothing was drawn.
 */
struct RenderOutput {
	std::span<uint8_t> rgba;     /* width*height*4 bytes */
	std::span<float> depthM;     /* optional: width*height floats */
};

/**
 * \brief Blendshape deltas for mixing in the vertex shader, grouped by vertex: the entries of vertex v
 * are [vertexStart[v], vertexStart[v + 1]); entry e moves its vertex by weight[shape[e]] * delta.
 */
struct MorphTargets {
	size_t shapeCount = 0;
	std::vector<uint32_t> vertexStart;               /* vertexCount + 1 offsets */
	std::vector<uint32_t> shape;                     /* per entry */
	std::vector<std::array<float, 3>> positionDeltas; /* per entry, metres */
	std::vector<std::array<float, 3>> normalDeltas;   /* per entry */
};

struct RendererOptions {
	/* Render into a framebuffer object and glReadPixels the colour out even when no depth is asked
	 * for (the pre-2026-12 path, kept to measure against drawing straight into the output buffer). */
	bool readBack = false;
	/* Skip the back faces of triangles whose material is one-sided (everything except the mouth's
	 * inside, teeth, tongue and lips): for closed meshes wound counter-clockwise seen from outside.
	 * Meshes without materials are always drawn two-sided. */
	bool cullBackFaces = false;
	/* Draw the frame's triangles in this many parts, each handed to llvmpipe's rasteriser threads
	 * (glFlush) as soon as it is binned, so that binning the next part overlaps rasterising the
	 * last (docs/PERFORMANCE.md, session 6). Such frames are drawn into the framebuffer object
	 * and read back: a flush of OSMesa's own buffer waits for the rasteriser and copies out a partial
	 * frame. 0: one draw per run, straight into the output buffer (unless readBack). */
	int drawSplits = 0;
};

/**
 * \brief The offscreen renderer interface. The OSMesa backend (render/osmesa_renderer.cpp, the only
 * file that includes GL/osmesa.h) implements it; an EGL-surfaceless backend can replace it.
 *
 * \context A renderer is bound to the thread that created it (GL contexts are per thread).
 */
class Renderer
{
public:
	virtual ~Renderer() = default;

	/** \brief Upload a mesh; its topology is fixed afterwards. \return a mesh id >= 0, or -errno */
	[[nodiscard]] virtual int addMesh(const Mesh &mesh) = 0;
	/** \brief Replace a mesh's vertex positions (and normals if given), e.g. after blendshape mixing. \return 0 or -errno */
	[[nodiscard]] virtual int updateVertices(int meshId, std::span<const std::array<float, 3>> positions,
						 std::span<const std::array<float, 3>> normals) = 0;
	/**
	 * \brief Mix blendshapes on the GPU for this mesh from now on (positions and normals uploaded by
	 * addMesh()/updateVertices() are the neutral). \return 0, or -ENOTSUP when the backend cannot
	 */
	[[nodiscard]] virtual int setMorphTargets(int /*meshId*/, const MorphTargets & /*targets*/) { return -ENOTSUP; }
	/** \brief The weights of the mesh's morph targets (shapeCount entries). \return 0 or -errno */
	[[nodiscard]] virtual int setMorphWeights(int /*meshId*/, std::span<const float> /*weights*/) { return -ENOTSUP; }
	/** \brief Render the items into `out`. \return 0 or -errno */
	[[nodiscard]] virtual int render(const RenderParams &params, std::span<const DrawItem> items,
					 const RenderOutput &out) = 0;
};

/** \brief Create the default backend (OSMesa, GL 3.3 core on llvmpipe). \return nullptr on failure, logged */
std::unique_ptr<Renderer> createRenderer(int maxWidth, int maxHeight);
std::unique_ptr<Renderer> createRenderer(int maxWidth, int maxHeight, const RendererOptions &options);

} /* namespace facekiosk::pipeline */
