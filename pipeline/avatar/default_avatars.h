#pragma once

#include <optional>
#include <string>
#include <vector>

#include "pipeline/avatar/avatar_package.h"
#include "pipeline/avatar/procedural_head.h"

namespace facekiosk::pipeline {

/** \brief The default avatars' names, in order: "ada" (human, the synthetic visitor) and "pip" (stylised). */
std::vector<std::string> defaultAvatarNames();

/** \brief The head style of a default avatar. \return nullopt for an unknown name */
std::optional<HeadStyle> defaultAvatarStyle(const std::string &name);

/**
 * \brief Build a default avatar with the generator: the procedural head, the built-in templates,
 * the AOI method. \return nullopt on failure (logged)
 */
std::optional<Avatar> buildDefaultAvatar(const std::string &name);

} /* namespace facekiosk::pipeline */
