#pragma once

#include <array>
#include <optional>
#include <string_view>

namespace facekiosk::pipeline {

/**
 * \brief The blendshape channels, by ARKit name as ICT-FaceKit spells them. `_L` is the subject's left
 * (image right when the face looks at the camera). ARKit's browInnerUp and cheekPuff are split into
 * L/R, as in ICT-FaceKit; tongueOut is absent. The order is fixed: it is the column order of
 * weights.csv / truth.csv and the channel order of avatar packages.
 */
inline constexpr std::array<std::string_view, 53> kBlendshapeNames = {
	"browDown_L", "browDown_R", "browInnerUp_L", "browInnerUp_R", "browOuterUp_L", "browOuterUp_R",
	"cheekPuff_L", "cheekPuff_R", "cheekSquint_L", "cheekSquint_R", "eyeBlink_L", "eyeBlink_R",
	"eyeLookDown_L", "eyeLookDown_R", "eyeLookIn_L", "eyeLookIn_R", "eyeLookOut_L", "eyeLookOut_R",
	"eyeLookUp_L", "eyeLookUp_R", "eyeSquint_L", "eyeSquint_R", "eyeWide_L", "eyeWide_R",
	"jawForward", "jawLeft", "jawOpen", "jawRight", "mouthClose", "mouthDimple_L", "mouthDimple_R",
	"mouthFrown_L", "mouthFrown_R", "mouthFunnel", "mouthLeft", "mouthLowerDown_L", "mouthLowerDown_R",
	"mouthPress_L", "mouthPress_R", "mouthPucker", "mouthRight", "mouthRollLower", "mouthRollUpper",
	"mouthShrugLower", "mouthShrugUpper", "mouthSmile_L", "mouthSmile_R", "mouthStretch_L",
	"mouthStretch_R", "mouthUpperUp_L", "mouthUpperUp_R", "noseSneer_L", "noseSneer_R",
};

inline constexpr std::size_t kBlendshapeCount = kBlendshapeNames.size();

/** \brief One weight per channel in kBlendshapeNames order, each in [0, 1]. */
using BlendshapeWeights = std::array<float, kBlendshapeCount>;

/** \brief The channel index of an ARKit/ICT name. \return nullopt for an unknown name */
constexpr std::optional<std::size_t> blendshapeIndex(std::string_view name)
{
	for (std::size_t i = 0; i < kBlendshapeNames.size(); ++i) {
		if (kBlendshapeNames[i] == name)
			return i;
	}
	return std::nullopt;
}

} /* namespace facekiosk::pipeline */
