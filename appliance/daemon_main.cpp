/* build/bin/facekioskd: the appliance daemon (the unit's ExecStart). Everything is in runDaemon(). */
#include <cstdio>
#include <exception>

#include "appliance/daemon.h"

int main(int argc, char **argv)
{
	try {
		return facekiosk::appliance::runDaemon(argc, argv);
	} catch (const std::exception &e) {
		/* Project code does not throw; a third-party or std failure ends here once, and systemd restarts us. */
		std::fprintf(stderr, "facekioskd: fatal: %s\n", e.what());
		return 1;
	} catch (...) {
		std::fprintf(stderr, "facekioskd: fatal: unknown exception\n");
		return 1;
	}
}
