/* The project's default avatars: procedural heads turned into avatar packages by the generator. */
#include "pipeline/avatar/default_avatars.h"

#include "pipeline/avatar/avatar_builder.h"
#include "pipeline/log.h"

namespace facekiosk::pipeline {

std::vector<std::string> defaultAvatarNames()
{
	return {"ada", "pip"};
}

std::optional<HeadStyle> defaultAvatarStyle(const std::string &name)
{
	if (name == "ada")
		return humanHeadStyle();
	if (name == "pip")
		return stylisedHeadStyle();
	return std::nullopt;
}

std::optional<Avatar> buildDefaultAvatar(const std::string &name)
{
	auto style = defaultAvatarStyle(name);
	if (!style) {
		log().error("no default avatar named \"{}\"", name);
		return std::nullopt;
	}
	ProceduralHead head = makeProceduralHead(*style);
	AvatarBuildOptions o;
	o.name = name;
	o.source = "procedural:" + name;
	std::string error;
	auto a = buildAvatar(head.mesh, head.landmarks, defaultControlTemplates(), o, &error);
	if (!a)
		log().error("default avatar {}: {}", name, error);
	return a;
}

} /* namespace facekiosk::pipeline */
