#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/mesh.h"

namespace facekiosk::pipeline {

/**
 * \brief A Wavefront OBJ file read into a Mesh.
 *
 * Polygons are triangulated as fans (a quad a b c d gives a b c and a c d), so polygon i of the file
 * becomes triangles [polygonFirstTriangle[i], polygonFirstTriangle[i + 1]). `mesh.materials` holds, per
 * triangle, the index into `materialNames` of the `usemtl` in force (0 and an empty name before any).
 * Texture coordinates and normals in the file are ignored (normals are recomputed where needed).
 */
struct ObjMesh {
	Mesh mesh;
	std::vector<std::string> materialNames;
	std::vector<uint32_t> polygonFirstTriangle; /* one entry per polygon, plus the total at the end */
};

struct ObjReadOptions {
	float scale = 1.0f;         /* applied to positions, e.g. 0.01 for centimetre files */
	bool positionsOnly = false; /* skip faces (blendshape targets share the base mesh's topology) */
};

/** \brief Read an OBJ file (v and f records; at most 255 materials). \return nullopt on error, logged */
std::optional<ObjMesh> readObj(const std::filesystem::path &path, const ObjReadOptions &options = {});

/**
 * \brief Write `mesh` as OBJ: v records (with the vertex colour appended when the mesh has colours),
 * vn when it has normals, and f records grouped by `usemtl materialNames[materials[t]]` when both are set.
 * \return 0 or -errno
 */
[[nodiscard]] int writeObj(const std::filesystem::path &path, const Mesh &mesh,
			   const std::vector<std::string> &materialNames = {});

/** \brief Area-weighted vertex normals of `mesh` into `normals` (resized to the vertex count). */
void computeVertexNormals(const std::vector<std::array<float, 3>> &positions,
			  const std::vector<std::array<uint32_t, 3>> &triangles,
			  std::vector<std::array<float, 3>> &normals);

} /* namespace facekiosk::pipeline */
