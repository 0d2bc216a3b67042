#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/blendshapes.h"
#include "pipeline/mesh.h"
#include "pipeline/render/materials.h"

namespace facekiosk::pipeline {

/**
 * ICT-FaceKit (light), the generic blendshape head (../shared/data/ict-facekit, MIT, never committed).
 *
 * The head frame, metres: ICT's own axes and origin scaled from centimetres. x = the subject's left,
 * y up, z out of the face (the face looks along +z). The origin is ICT's: inside the head on the
 * mid-sagittal plane, 13.1 cm behind the nose tip and 3.3 cm below the eye corners. It is the point whose
 * position a scenario's pose and truth.csv's tx, ty, tz give (docs/synth.md).
 */

/** \brief Where the neutral nose tip (iBUG 30, vertex 4857) lies in the head frame, metres. */
inline constexpr std::array<float, 3> kIctNoseTipM{0.0f, 0.00406f, 0.13069f};
/** \brief The vertex of iBUG landmark 30 (nose tip). */
inline constexpr uint32_t kIctNoseTipVertex = 4857;

/**
 * \brief A sub-mesh: the archive README.md's 17, with the eyeballs split into sclera and iris and the
 * left/right overlay pairs merged (ranges 0-based: first index and count).
 */
struct IctSubMesh {
	const char *name;
	uint32_t firstVertex, vertexCount;
	uint32_t firstPolygon, polygonCount;
	Material material;
	bool overlay; /* lacrimal fluid, eye blend, eye occlusion: transparent in ICT's shaders; left out */
};

/** \brief The sub-meshes in file order. */
extern const std::array<IctSubMesh, 16> kIctSubMeshes;

/** \brief A blendshape stored sparsely: only vertices the shape moves (|delta| > 1e-7 m). */
struct SparseDelta {
	std::vector<uint32_t> vertices;
	std::vector<std::array<float, 3>> deltasM;
};

struct IctFaceKit {
	/**
	 * The neutral head in metres: all 26719 vertices (ICT order, so ICT vertex ids stay valid), the
	 * triangles of the opaque sub-meshes (overlays dropped), `materials` per triangle, `colors` per
	 * vertex from kMaterialLooks (lips and brows painted on the face so that landmark detectors find
	 * them), `normals` per vertex.
	 */
	Mesh neutral;
	/** The 53 expression shapes, in kBlendshapeNames order, as deltas from the neutral, metres. */
	std::array<SparseDelta, kBlendshapeCount> shapes;
	/** iBUG/Multi-PIE 68 landmark vertex ids (vertex_indices.json idx_to_landmark_verts). */
	std::array<uint32_t, 68> landmarkVertices{};
	/** Per vertex, the index into kIctSubMeshes it belongs to. */
	std::vector<uint8_t> vertexSubMesh;
	/** The extracted FaceXModel directory the model was read from. */
	std::filesystem::path modelDir;

	/** \brief Dense delta of one shape (all vertices; zero where the shape does not move). */
	std::vector<std::array<float, 3>> denseDelta(std::size_t shape) const;
	/** \brief positions = neutral + sum_i weights[i] * delta_i (positions resized once to the vertex count). */
	void mix(const BlendshapeWeights &weights, std::vector<std::array<float, 3>> &positions) const;
};

/** \brief $FACEKIOSK_CACHE_DIR, else $XDG_CACHE_HOME/facekiosk, else ~/.cache/facekiosk (else /tmp/facekiosk-cache). */
std::filesystem::path facekioskCacheDir();

/** \brief The archive below a shared-data directory: <sharedDir>/data/ict-facekit/ICT-FaceKit_subset.tar.xz. */
std::filesystem::path ictArchivePath(const std::filesystem::path &sharedDir);

/**
 * \brief Extract the archive with `tar` into `cacheDir` once (atomically, safe when processes race),
 * verify the files the loader needs and reuse the extraction while the archive's size and mtime match.
 * \return the FaceXModel directory, or nullopt (archive missing or tar failed; logged)
 */
std::optional<std::filesystem::path> extractIctFaceKit(const std::filesystem::path &archive,
						       const std::filesystem::path &cacheDir = facekioskCacheDir());

/**
 * \brief Load ICT-FaceKit from the archive (`path` ends in .tar.xz: extracted into the cache first) or
 * from an extracted FaceXModel directory. \return nullptr on error, logged
 */
std::unique_ptr<IctFaceKit> loadIctFaceKit(const std::filesystem::path &path);

} /* namespace facekiosk::pipeline */
