#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "pipeline/blendshapes.h"

namespace facekiosk::pipeline {

/**
 * \brief How one landmark moves in one blendshape. The displacement is
 *   offset * faceSize + fraction * (position[toward] - position[landmark])
 * in the face frame (x = the subject's left, y up, z out of the face). faceSize is the distance
 * between the outer eye corners (iBUG 36 and 45). The relative part lets a template close an eye
 * or bring the lips together whatever the mesh's own eye opening or lip gap.
 */
struct ControlMove {
	int landmark = 0;                     /* iBUG 0..67 */
	std::array<float, 3> offset{0, 0, 0}; /* in units of faceSize */
	int toward = -1;                      /* iBUG landmark, or -1 */
	float fraction = 0.0f;
};

/** \brief One blendshape's template: the landmarks that move (the others stay put). */
struct ControlTemplate {
	std::string name; /* ARKit/ICT name (kBlendshapeNames) */
	std::vector<ControlMove> moves;
};

/** \brief The project's own templates, one per kBlendshapeNames channel, in that order. */
const std::vector<ControlTemplate> &defaultControlTemplates();

/** \brief The iBUG-68 left/right mirror of a landmark index. */
int mirrorLandmark(int landmark);

/**
 * \brief Read templates from JSON: {"faceSize": "outer-eye-corners", "shapes": {"jawOpen": [{"landmark": 8,
 * "offset": [0, -0.3, -0.05]}, {"landmark": 40, "toward": 38, "fraction": 0.9}], ...}}.
 * Shapes absent from the file keep the default template. \return nullopt on error (logged with the file name)
 */
std::optional<std::vector<ControlTemplate>> readControlTemplates(const std::filesystem::path &path);

/** \brief The templates as that JSON (what `facekiosk avatar-build --dump-templates` prints). */
std::string controlTemplatesJson(const std::vector<ControlTemplate> &templates);

/**
 * \brief A template applied to landmark positions (metres): displacement of each of the 68 landmarks.
 */
std::array<std::array<float, 3>, 68> controlDisplacements(const ControlTemplate &t,
							   std::span<const std::array<float, 3>, 68> landmarkPositionsM);

} /* namespace facekiosk::pipeline */
