/* facekiosk avatar-build: not implemented yet (placeholder until its issue lands). */
#include <cstdio>

#include "appliance/cli/commands.h"

namespace facekiosk::appliance::cli {

int avatarBuild(int, char **)
{
	std::fprintf(stderr, "facekiosk avatar-build: not implemented yet\n");
	return 1;
}

} /* namespace facekiosk::appliance::cli */
