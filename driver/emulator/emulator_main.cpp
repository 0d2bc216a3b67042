/*
 * facekiosk-emulator [--recording DIR] [--pace] [--loop] [--faults SPEC] [--seed N] [--verbose] -- COMMAND [ARGS...]
 *
 * Runs COMMAND with an emulated Kinect v1 (camera 045e:02ae + motor 045e:02b0) visible to unmodified
 * libusb through umockdev, and exits with COMMAND's status (128 + signal if it was killed).
 */
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>
#include <unistd.h>
#include <csignal>
#include <sys/wait.h>
#include <vector>

#include <glib-unix.h>
#include <glib.h>

#include "driver/emulator/device_model.h"
#include "driver/emulator/umockdev_kinect.h"
#include "driver/log.h"

extern char **environ;

namespace facekiosk::driver::emu {
namespace {

struct Args {
	std::string recording;
	bool pace = false;
	bool loop = false;
	bool verbose = false;
	std::string faults;
	uint64_t seed = 1;
	std::vector<std::string> command;
};

void usage()
{
	std::fprintf(stderr,
		     "usage: facekiosk-emulator [--recording DIR] [--pace] [--loop] [--faults SPEC] [--seed N] "
		     "[--verbose] -- COMMAND [ARGS...]\n"
		     "  SPEC: comma-separated loss=P,corrupt=P,gap=P,stall=N:MS,unplug=N,replug=MS\n");
}

/* \return 0, or the exit status for a usage error */
int parseArgs(int argc, char **argv, Args *args)
{
	int i = 1;
	for (; i < argc; i++) {
		std::string_view a = argv[i];
		auto value = [&](std::string *out) {
			if (i + 1 >= argc)
				return false;
			*out = argv[++i];
			return true;
		};
		std::string seed;
		if (a == "--") {
			i++;
			break;
		} else if (a == "--recording") {
			if (!value(&args->recording))
				return 2;
		} else if (a == "--faults") {
			if (!value(&args->faults))
				return 2;
		} else if (a == "--seed") {
			if (!value(&seed))
				return 2;
			char *end = nullptr;
			args->seed = std::strtoull(seed.c_str(), &end, 0);
			if (!end || *end)
				return 2;
		} else if (a == "--pace") {
			args->pace = true;
		} else if (a == "--loop") {
			args->loop = true;
		} else if (a == "--verbose" || a == "-v") {
			args->verbose = true;
		} else if (a == "--help" || a == "-h") {
			usage();
			std::exit(0);
		} else {
			return 2;
		}
	}
	for (; i < argc; i++)
		args->command.emplace_back(argv[i]);
	return args->command.empty() ? 2 : 0;
}

struct Run {
	GMainLoop *loop = nullptr;
	GPid child = 0;
	int status = 1;
};

int runMain(int argc, char **argv)
{
	Args args;
	if (parseArgs(argc, argv, &args)) {
		usage();
		return 2;
	}
	if (args.verbose)
		log().set_level(spdlog::level::debug);
	auto faults = parseFaultSpec(args.faults);
	if (!faults)
		return 2;
	std::unique_ptr<FrameSource> source = args.recording.empty() ? makeSyntheticSource()
								     : makeRecordingSource(args.recording, args.loop);
	if (!source)
		return 1;
	DeviceOptions options;
	options.faults = *faults;
	options.seed = args.seed;
	auto model = DeviceModel::create(std::move(source), options);
	if (!model)
		return 1;
	auto kinect = UmockdevKinect::create(*model, {args.pace}, g_main_context_default());
	if (!kinect)
		return 1;

	/* COMMAND inherits the preload (see main()) and this testbed. */
	std::vector<std::string> env;
	for (char **e = environ; *e; e++) {
		if (std::strncmp(*e, "UMOCKDEV_DIR=", 13))
			env.emplace_back(*e);
	}
	env.push_back("UMOCKDEV_DIR=" + kinect->rootDir());
	std::vector<char *> envp, argvp;
	for (auto &e : env)
		envp.push_back(e.data());
	envp.push_back(nullptr);
	for (auto &a : args.command)
		argvp.push_back(a.data());
	argvp.push_back(nullptr);

	Run run;
	run.loop = g_main_loop_new(nullptr, FALSE);
	GError *err = nullptr;
	if (!g_spawn_async(nullptr, argvp.data(), envp.data(),
			   GSpawnFlags(G_SPAWN_SEARCH_PATH_FROM_ENVP | G_SPAWN_SEARCH_PATH | G_SPAWN_DO_NOT_REAP_CHILD |
				       G_SPAWN_CHILD_INHERITS_STDIN),
			   nullptr, nullptr, &run.child, &err)) {
		log().error("emulator: cannot run {}: {}", args.command[0], err->message);
		g_error_free(err);
		return 127;
	}
	g_child_watch_add(
		run.child,
		[](GPid pid, gint status, gpointer user) {
			auto *r = static_cast<Run *>(user);
			r->status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
			g_spawn_close_pid(pid);
			r->child = 0;
			g_main_loop_quit(r->loop);
		},
		&run);
	/* Pass termination requests on to COMMAND (the same signal: fakenect-record stops cleanly on SIGINT)
	 * and keep serving until it exits. */
	struct Forward {
		Run *run;
		int sig;
	} forwards[] = {{&run, SIGINT}, {&run, SIGTERM}, {&run, SIGHUP}};
	for (Forward &f : forwards) {
		g_unix_signal_add(
			f.sig,
			[](gpointer user) -> gboolean {
				auto *fw = static_cast<Forward *>(user);
				if (fw->run->child > 0)
					::kill(fw->run->child, fw->sig);
				return G_SOURCE_CONTINUE;
			},
			&f);
	}
	g_main_loop_run(run.loop);
	g_main_loop_unref(run.loop);

	const DeviceStats &s = model->stats();
	const UmockdevStats &u = kinect->stats();
	log().info("emulator: COMMAND exited {}; frames sent depth {} colour {} (skipped to align {} / {}); packets "
		   "lost {} corrupt {} gaps {}; stalls {} unplugs {} replugs {}; URBs control {} iso {} discarded {}",
		   run.status, s.framesSent[0], s.framesSent[1], s.alignSkips[0], s.alignSkips[1],
		   s.lostPackets[0] + s.lostPackets[1],
		   s.corruptPackets[0] + s.corruptPackets[1], s.seqGaps[0] + s.seqGaps[1], s.stallEvents, u.unplugs,
		   u.replugs, u.controlUrbs, u.isoUrbs, u.discardedUrbs);
	return run.status;
}

} /* namespace */
} /* namespace facekiosk::driver::emu */

int main(int argc, char **argv)
{
	/*
	 * The emulator runs under libumockdev-preload itself: umockdev sends uevents through libudev, which
	 * only sees the testbed from inside the preload. Re-exec once with it prepended to LD_PRELOAD.
	 */
	const char *preload = std::getenv("LD_PRELOAD");
	if (!preload || !std::strstr(preload, "libumockdev-preload")) {
		const std::string lib = facekiosk::driver::emu::umockdevPreloadPath();
		if (lib.empty()) {
			std::fprintf(stderr, "facekiosk-emulator: libumockdev-preload.so.0 not found (install umockdev)\n");
			return 1;
		}
		std::string value = lib + (preload && *preload ? std::string(":") + preload : std::string());
		::setenv("LD_PRELOAD", value.c_str(), 1);
#if defined(__SANITIZE_ADDRESS__)
		/* The preload now comes before the ASan runtime, which ASan refuses unless told. */
		const char *asan = std::getenv("ASAN_OPTIONS");
		std::string options = std::string(asan && *asan ? asan : "") + (asan && *asan ? ":" : "") +
				      "verify_asan_link_order=0";
		::setenv("ASAN_OPTIONS", options.c_str(), 1);
#endif
		::execv("/proc/self/exe", argv);
		std::fprintf(stderr, "facekiosk-emulator: cannot re-exec under the umockdev preload: %s\n",
			     std::strerror(errno));
		return 1;
	}
	return facekiosk::driver::emu::runMain(argc, argv);
}
