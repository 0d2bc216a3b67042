#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace facekiosk::pipeline {

/**
 * \brief An indexed triangle mesh, the one mesh type shared by the avatar generator, the renderer and
 * the synthetic-scene renderer.
 *
 * Units: positions in metres in the mesh's own frame (x right, y up, z towards the viewer, the OBJ and
 * OpenGL convention); colours linear RGB in [0, 1]. `normals` and `colors` are either empty or have one
 * entry per vertex. `materials` optionally tags each triangle (e.g. skin, lips, teeth, mouth interior,
 * eye) so that renders can colour regions apart; empty means one material.
 */
struct Mesh {
	std::vector<std::array<float, 3>> positions;
	std::vector<std::array<float, 3>> normals;
	std::vector<std::array<float, 3>> colors;
	std::vector<std::array<uint32_t, 3>> triangles;
	std::vector<uint8_t> materials;
};

} /* namespace facekiosk::pipeline */
