/* facekiosk run: the appliance itself, the same as facekioskd (same options). */
#include "appliance/cli/commands.h"
#include "appliance/daemon.h"

namespace facekiosk::appliance::cli {

int run(int argc, char **argv)
{
	return runDaemon(argc, argv);
}

} /* namespace facekiosk::appliance::cli */
