#pragma once

/*
 * The subcommands of build/bin/facekiosk. Each lives in cmd_<name>.cpp, parses its own arguments
 * (argv[0] is the subcommand's name) and returns the process exit status: 0 on success, 1 on a
 * runtime failure, 2 on a usage error.
 */
namespace facekiosk::appliance::cli {

int probe(int argc, char **argv);       /* stream N frames from a Kinect and report statistics */
int synth(int argc, char **argv);       /* render a scenario into a fakenect recording + truth.csv */
int analyze(int argc, char **argv);     /* run the vision pipeline over a recording or video */
int avatarBuild(int argc, char **argv); /* generate an avatar package from a neutral mesh */
int run(int argc, char **argv);         /* the appliance itself (same as facekioskd) */

} /* namespace facekiosk::appliance::cli */
