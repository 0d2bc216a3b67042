#pragma once

#include <array>
#include <cstdint>

namespace facekiosk::pipeline {

/**
 * \brief The material tags of Mesh::materials (one per triangle). The renderer takes each material's
 * specular look from kMaterialLooks; a mesh without colours also takes its base colour from there.
 */
enum class Material : uint8_t {
	Skin = 0,
	Lips,
	Teeth,
	MouthInterior,
	EyeWhite,
	Iris,
	Pupil,
	Brow,
	Hair,
	Tongue,
	Eyelash,
	Count,
};

struct MaterialLook {
	std::array<float, 3> baseRgb; /* linear RGB, used when a mesh has no per-vertex colours */
	float specular;               /* Blinn-Phong specular strength */
	float shininess;              /* Blinn-Phong exponent */
};

/* Wet surfaces (eyes, teeth, lips) shine; skin a little; hair and the mouth interior hardly. */
inline constexpr std::array<MaterialLook, static_cast<std::size_t>(Material::Count)> kMaterialLooks = {{
	{{0.62f, 0.40f, 0.30f}, 0.12f, 24.0f}, /* Skin */
	{{0.55f, 0.18f, 0.17f}, 0.30f, 40.0f}, /* Lips */
	{{0.85f, 0.82f, 0.74f}, 0.45f, 60.0f}, /* Teeth */
	{{0.10f, 0.02f, 0.02f}, 0.05f, 10.0f}, /* MouthInterior */
	/* A crisp, bright catch-light on iris and pupil (the cornea), a soft sheen on the white
	 * (session 7: 0.60 at 90 and 0.80 at 120 drew a faint smear: dull eyes). */
	{{0.86f, 0.85f, 0.82f}, 0.50f, 60.0f}, /* EyeWhite */
	{{0.16f, 0.28f, 0.12f}, 2.20f, 420.0f}, /* Iris */
	{{0.01f, 0.01f, 0.01f}, 2.20f, 420.0f}, /* Pupil */
	{{0.08f, 0.05f, 0.03f}, 0.02f, 8.0f},  /* Brow */
	{{0.10f, 0.06f, 0.04f}, 0.07f, 30.0f}, /* Hair: a broad white highlight greyed the brown */
	{{0.60f, 0.22f, 0.22f}, 0.30f, 30.0f}, /* Tongue */
	{{0.03f, 0.02f, 0.02f}, 0.02f, 8.0f},  /* Eyelash */
}};

} /* namespace facekiosk::pipeline */
