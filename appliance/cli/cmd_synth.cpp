/* facekiosk synth: not implemented yet (placeholder until its issue lands). */
#include <cstdio>

#include "appliance/cli/commands.h"

namespace facekiosk::appliance::cli {

int synth(int, char **)
{
	std::fprintf(stderr, "facekiosk synth: not implemented yet\n");
	return 1;
}

} /* namespace facekiosk::appliance::cli */
