#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/mesh.h"

namespace facekiosk::pipeline {

/** \brief One blendshape of an avatar, stored sparsely: the vertices it moves and by how much (metres). */
struct AvatarShape {
	std::string name; /* ARKit/ICT name (kBlendshapeNames); unknown names are kept but not driven */
	std::vector<uint32_t> vertices;
	std::vector<std::array<float, 3>> deltasM;
};

/**
 * \brief An avatar: the neutral mesh (positions in metres, normals, colours, per-triangle materials),
 * its 68 landmark vertices, the blendshapes by name, and free-form JSON metadata (generator, method,
 * options, source mesh).
 */
struct Avatar {
	std::string name;
	Mesh mesh;
	std::array<uint32_t, 68> landmarks{};
	std::vector<AvatarShape> shapes;
	std::string metadataJson = "{}";
};

/** \brief The package version this build writes and reads. */
inline constexpr uint32_t kAvatarPackageVersion = 1;

/**
 * \brief Write an avatar package (.fkavatar; layout in docs/avatars.md): an 32-byte header (magic
 * "FKAVATAR", version, payload size, CRC-32 of the payload) and the payload. Written to a temporary
 * file and renamed, so readers never see half a package. \return 0 or -errno (logged)
 */
[[nodiscard]] int writeAvatarPackage(const std::filesystem::path &path, const Avatar &avatar);

/**
 * \brief Read and validate an avatar package: magic, version, size, checksum, and every count and
 * index in the payload. \param error receives "<file>: <problem>" on failure (also logged once)
 * \return nullopt on failure
 */
std::optional<Avatar> readAvatarPackage(const std::filesystem::path &path, std::string *error = nullptr);

} /* namespace facekiosk::pipeline */
