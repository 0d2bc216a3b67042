/* build/bin/facekiosk: dispatch to a subcommand (appliance/cli/cmd_<name>.cpp). */
#include <cstdio>
#include <cstring>
#include <exception>

#include "appliance/cli/commands.h"

namespace {

struct Command {
	const char *name;
	int (*entry)(int argc, char **argv);
	const char *summary;
};

constexpr Command kCommands[] = {
	{"probe", facekiosk::appliance::cli::probe, "open the Kinect, stream frames, report per-stream statistics"},
	{"synth", facekiosk::appliance::cli::synth, "render a scenario (JSON) into a fakenect recording and truth.csv"},
	{"analyze", facekiosk::appliance::cli::analyze, "run the vision pipeline over a recording or a video file"},
	{"avatar-build", facekiosk::appliance::cli::avatarBuild, "generate an avatar package from a neutral mesh"},
	{"run", facekiosk::appliance::cli::run, "run the kiosk appliance (the same as facekioskd)"},
};

void usage(FILE *out)
{
	std::fprintf(out, "usage: facekiosk <command> [options]   (facekiosk <command> --help for its options)\n\ncommands:\n");
	for (const Command &c : kCommands)
		std::fprintf(out, "  %-13s %s\n", c.name, c.summary);
}

} /* namespace */

int main(int argc, char **argv)
{
	if (argc < 2) {
		usage(stderr);
		return 2;
	}
	if (!std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h") || !std::strcmp(argv[1], "help")) {
		usage(stdout);
		return 0;
	}
	for (const Command &c : kCommands) {
		if (!std::strcmp(argv[1], c.name)) {
			try {
				return c.entry(argc - 1, argv + 1);
			} catch (const std::exception &e) {
				/* Project code does not throw; this catches third-party and std failures once. */
				std::fprintf(stderr, "facekiosk %s: fatal: %s\n", c.name, e.what());
				return 1;
			}
		}
	}
	std::fprintf(stderr, "facekiosk: unknown command '%s'\n", argv[1]);
	usage(stderr);
	return 2;
}
