#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/avatar/avatar_package.h"
#include "pipeline/avatar/blendshape_generator.h"
#include "pipeline/avatar/control_templates.h"
#include "pipeline/mesh.h"

namespace facekiosk::pipeline {

struct AvatarBuildOptions {
	std::string name = "avatar";
	std::string source;         /* recorded in the metadata, e.g. the OBJ file name */
	GeneratorOptions generator;
};

/**
 * \brief Generate every template's blendshape on `neutral` and assemble the avatar. Components
 * without control points stay put, except teeth, tongue and mouth interior (by Mesh::materials),
 * which follow their nearest controlled vertex so the lower teeth open with the jaw.
 * \param error receives a one-line problem (non-manifold mesh, landmark out of range, ...)
 * \return nullopt on failure
 */
std::optional<Avatar> buildAvatar(const Mesh &neutral, const std::array<uint32_t, 68> &landmarks,
				  const std::vector<ControlTemplate> &templates, const AvatarBuildOptions &options,
				  std::string *error);

/**
 * \brief Read 68 landmark vertex indices from JSON: a bare array, {"landmarks": [...]}, or ICT-FaceKit's
 * vertex_indices.json ("idx_to_landmark_verts"). Checks the count and, given `vertexCount` > 0, the range.
 * \param error receives "<file>: <problem>" \return nullopt on failure
 */
std::optional<std::array<uint32_t, 68>> readLandmarkIndices(const std::filesystem::path &path, size_t vertexCount,
								  std::string *error);

} /* namespace facekiosk::pipeline */
