#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "pipeline/mesh.h"

namespace facekiosk::pipeline {

/**
 * \brief The look of a procedural head: proportions, resolution and colours (linear RGB).
 *
 * Two presets ship: humanHeadStyle() (the synthetic visitor and the default "ada" avatar) and
 * stylisedHeadStyle() (the cartoon default avatar "pip"). Lengths are metres.
 */
struct HeadStyle {
	std::string name = "ada";
	int rows = 114;    /* latitude rings of the skin (denser over the face and the hairline) */
	int columns = 106; /* vertices per ring (denser over the face) */
	float headScale = 1.0f;
	float widthScale = 1.0f;  /* x */
	float jawWidth = 0.96f;   /* lower-face width factor */
	float eyeScale = 1.15f;   /* eye opening and eyeball size (ada: 1.0, then 1.07, read as small eyes) */
	float eyeSpacing = 1.0f;
	float noseScale = 1.0f;
	float lipScale = 0.95f;   /* the mouth's width (and the lips', teeth's size; ada: 1 read as wide) */
	float hairVolumeM = 0.008f; /* hair thickness over the crown (ada: 10 mm read as a helmet in profile) */
	float hairlineY = 0.068f;   /* front hairline height above eye level */
	float hairBottomY = -0.072f; /* the bob's lower edge at the sides and back (hides the ears) */
	float hairFlare = 0.35f;     /* extra thickness towards the bob's edge, times hairVolumeM (ada: 0.6 read as a bell in profile) */
	float fringeDropM = 0.011f;  /* a side-swept fringe lowers the hairline over the left forehead */
	float browThickness = 1.5f;
	float lowerFaceScale = 0.88f; /* height of the face below the eyes (ada: a shorter philtrum and chin; 0.91 still read long) */
	float irisScale = 1.15f;     /* iris and pupil angular size (ada: 1.0 showed much white) */
	float neckWidth = 0.74f;     /* neck width over the jaw width (ada: 0.62 read as too thin, 0.80 as thick) */
	float mouthCornerLiftM = 0.0008f; /* a resting smile */
	float reliefDepth = 1.4f;     /* brow ridge, eye sockets and cheekbones: the face's depth in profile */
	float noseBridgeWidth = 1.35f; /* the nose ridge's width at the bridge */
	float foreheadSetbackM = 0.010f; /* the forehead slopes back above the brows by up to this much */
	float backDepthScale = 0.85f;    /* the skull's depth behind the ears (ada: 0.92, 0.90 still read as a helmet) */
	float napeRiseM = 0.020f;        /* the bob's edge higher at the nape than at the sides */
	float neckTilt = 0.32f;          /* the neck's forward lean (z per y; ada: 0.20 read as a vertical post) */
	float chinWidth = 1.25f;         /* the chin's width (a narrow chin made the face long) */
	float noseTipScale = 0.74f;      /* the nose's projection towards the tip (ada: 1, then 0.8, read as long and pointed in profile) */
	float backHairScale = 0.5f;      /* the hair's thickness behind the ears (ada: a large mass in profile) */
	float lipFullness = 1.3f;        /* the lips' height and projection (ada: 1 read as thin lips against the nose) */
	float noseBaseWidth = 0.82f;     /* the nose wings' and nostrils' spread (ada: 1 read as a broad, flat base) */
	float noseTipLiftM = 0.0025f;    /* the nose tip and its underside raised (a tip that turns up a little) */
	float chinForwardM = 0.008f;     /* the chin brought forward (ada: a receding chin in profile) */
	float eyeOpenScale = 1.15f;      /* the lids' opening, on top of eyeScale (ada: the lids covered much of the iris) */
	float hairSideBackRad = 0.20f;   /* the bob's front edge beside the cheeks set back (ada: in profile it hid the cheek) */
	float craniumScale = 0.80f;      /* height of the skull above the forehead (ada: a tall skull made the face small) */
	float hairClumpColumns = 5.0f;  /* columns per hair clump (the grooves' spacing) */
	float hairClumpDepth = 0.14f;   /* the grooves' depth between the clumps, over the hair's thickness (times up to 2.5) */
	float occlusionStrength = 0.60f; /* baked ambient occlusion: the darkening of a fully occluded vertex */
	float occlusionGain = 5.0f;      /* baked ambient occlusion: form-factor sum to occlusion, 1 - exp(-gain sum) */
	std::array<float, 3> skinRgb{0.62f, 0.40f, 0.30f};
	std::array<float, 3> cheekRgb{0.66f, 0.33f, 0.27f};
	std::array<float, 3> lipRgb{0.52f, 0.19f, 0.17f};
	std::array<float, 3> hairRgb{0.075f, 0.038f, 0.018f};
	std::array<float, 3> browRgb{0.035f, 0.02f, 0.012f};
	std::array<float, 3> irisRgb{0.13f, 0.22f, 0.09f};
};

HeadStyle humanHeadStyle();
HeadStyle stylisedHeadStyle();

/**
 * \brief A generated head: one mesh (skin with eye and mouth openings, eyelids, a mouth-interior bag,
 * eyeballs with iris and pupil, teeth; Mesh::materials tags each triangle with a pipeline::Material)
 * and the vertex index of each iBUG-68 landmark on it.
 *
 * Frame, metres: origin between the eyes at eye level inside the head, x = the subject's left,
 * y up, z out of the face (ICT's axes); the neck hangs below.
 */
struct ProceduralHead {
	Mesh mesh;
	std::array<uint32_t, 68> landmarks{};
	std::array<float, 3> eyeCentreM[2]{}; /* right (x < 0), left eyeball centres */
};

ProceduralHead makeProceduralHead(const HeadStyle &style);

} /* namespace facekiosk::pipeline */
