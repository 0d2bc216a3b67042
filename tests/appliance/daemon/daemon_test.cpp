/*
 * build/bin/facekioskd as a process: each bad configuration gives one clear line and exit status 2; a run
 * on the synthetic camera and the file sink under a test NOTIFY_SOCKET sends READY=1, WATCHDOG=1 and
 * STOPPING=1 and stops cleanly on SIGTERM; the fake line source (a FIFO) drives the buttons.
 */
#include <chrono>
#include <csignal>
#include <fcntl.h>
#include <fstream>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

#include "tests/appliance/support/notify_listener.h"
#include "tests/support/test_support.h"

using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

fs::path daemonPath()
{
	return facekiosk::test::buildDir() / "bin/facekioskd";
}

const facekiosk::test::Requirement kDaemon{"build/bin/facekioskd (build the facekioskd target)",
					   [] { return fs::exists(daemonPath()); }};

struct Result {
	int status = -1;
	std::string out, err;
};

/* Run the daemon to completion with `args`; stdout and stderr captured through files. */
Result runDaemon(const std::vector<std::string> &args, const fs::path &dir)
{
	std::string cmd = daemonPath().string();
	for (const std::string &a : args)
		cmd += " '" + a + "'";
	cmd += " >" + (dir / "out.txt").string() + " 2>" + (dir / "err.txt").string();
	Result r;
	int s = std::system(cmd.c_str());
	r.status = WIFEXITED(s) ? WEXITSTATUS(s) : -1;
	std::ifstream o(dir / "out.txt"), e(dir / "err.txt");
	r.out.assign(std::istreambuf_iterator<char>(o), {});
	r.err.assign(std::istreambuf_iterator<char>(e), {});
	return r;
}

void write(const fs::path &p, const std::string &text)
{
	std::ofstream(p) << text;
}

} /* namespace */

TEST(Daemon, BadConfigurationsGiveOneLine)
{
	auto dir = facekiosk::test::makeTempDir("daemon");
	struct Case {
		std::string toml;
		std::vector<std::string> extra;
		std::string expect; /* the whole stderr line */
	};
	std::string cfg = (dir / "k.toml").string();
	const std::vector<Case> cases = {
		{"[display]\nfsp = 30\n", {}, "facekioskd: " + cfg + ":2: unknown key 'display.fsp'\n"},
		{"[display]\nfps = \"30\"\n", {}, "facekioskd: " + cfg + ":2: display.fps: expected an integer, got a string\n"},
		{"[display]\n\nfps = 1000\n", {}, "facekioskd: " + cfg + ":3: display.fps: 1000 is out of range [1, 120]\n"},
		{"[avatar]\nnames = [\"builtin\", \"nobody\"]\ndirectory = \"" + dir.string() + "\"\n", {},
		 "facekioskd: avatar.names: avatar 'nobody' not found (" + (dir / "nobody").string() + ")\n"},
		{"", {"--set", "camera.retry_interval_ms=5"}, "facekioskd: --set camera.retry_interval_ms: 5 is out of range [100, 60000]\n"},
	};
	for (const Case &c : cases) {
		write(cfg, c.toml);
		std::vector<std::string> args{"--config", cfg};
		args.insert(args.end(), c.extra.begin(), c.extra.end());
		Result r = runDaemon(args, dir);
		EXPECT_EQ(r.status, 2) << c.toml;
		EXPECT_EQ(r.err, c.expect);
	}
	Result missing = runDaemon({"--config", (dir / "absent.toml").string()}, dir);
	EXPECT_EQ(missing.status, 2);
	EXPECT_EQ(missing.err, "facekioskd: " + (dir / "absent.toml").string() +
				       ": cannot read the configuration file: No such file or directory\n");

	write(cfg, "[display]\nfps = 25\n");
	Result ok = runDaemon({"--config", cfg, "--check"}, dir);
	EXPECT_EQ(ok.status, 0) << ok.err;
	EXPECT_EQ(ok.out, "configuration OK\n");
}

TEST(Daemon, PrintConfigRoundTripsTheShippedFile)
{
	auto dir = facekiosk::test::makeTempDir("daemon");
	std::string shipped = (facekiosk::test::sourceDir() / "config/facekiosk.toml").string();
	Result r = runDaemon({"--config", shipped, "--print-config"}, dir);
	ASSERT_EQ(r.status, 0) << r.err;
	write(dir / "printed.toml", r.out);
	Result again = runDaemon({"--config", (dir / "printed.toml").string(), "--print-config"}, dir);
	EXPECT_EQ(again.status, 0) << again.err;
	EXPECT_EQ(again.out, r.out);
}

TEST(Daemon, RunsUnderNotifySocketAndStopsOnSigterm)
{
	auto dir = facekiosk::test::makeTempDir("daemon");
	facekiosk::test::NotifyListener notify((dir / "notify.sock").string());
	ASSERT_TRUE(notify.ok());
	std::string fifo = (dir / "buttons.fifo").string();
	std::string video = (dir / "out.avi").string();
	std::string prom = (dir / "facekiosk.prom").string();
	/* The default avatars (ada, pip, builtin) from the packages the build made, as installed. */
	const std::string avatars = (facekiosk::test::buildDir() / "share/facekiosk/avatars").string();
	write(dir / "k.toml", "[camera]\nsource = \"synthetic\"\n[buttons]\nbackend = \"fake\"\nfake_path = \"" + fifo +
				      "\"\n[metrics]\ninterval_s = 1\ntextfile = \"" + prom + "\"\n[avatar]\ndirectory = \"" +
				      avatars + "\"\n");
	pid_t pid = fork();
	ASSERT_GE(pid, 0);
	if (pid == 0) {
		setenv("NOTIFY_SOCKET", notify.path().c_str(), 1);
		setenv("WATCHDOG_USEC", "500000", 1);
		setenv("WATCHDOG_PID", std::to_string(getpid()).c_str(), 1);
		int devnull = open("/dev/null", O_WRONLY);
		dup2(devnull, 1);
		execl(daemonPath().c_str(), "facekioskd", "--config", (dir / "k.toml").c_str(), "--display",
		      ("file:" + video).c_str(), static_cast<char *>(nullptr));
		_exit(127);
	}
	/* Wait for READY=1 (start-up draws the GL avatars once: seconds on a loaded machine), then press
	 * "next avatar" through the FIFO. */
	for (int i = 0; i < 600 && notify.times("READY=1").empty(); ++i)
		std::this_thread::sleep_for(50ms);
	ASSERT_EQ(notify.times("READY=1").size(), 1u);
	/* Start-up in phases, each extending systemd's start timeout, all before READY=1 (docs/threading.md). */
	const int64_t readyNs = notify.times("READY=1").front();
	const std::vector<int64_t> extended = notify.times("EXTEND_TIMEOUT_USEC=60000000");
	ASSERT_FALSE(extended.empty());
	EXPECT_LT(extended.back(), readyNs);
	ASSERT_EQ(notify.times("STATUS=starting: loading the face model").size(), 1u);
	EXPECT_LT(notify.times("STATUS=starting: loading the face model").front(), readyNs);
	std::this_thread::sleep_for(500ms);
	{
		int fd = open(fifo.c_str(), O_WRONLY | O_NONBLOCK);
		ASSERT_GE(fd, 0);
		std::string press = "FACEKIOSK_NEXT_AVATAR 0\n";
		ASSERT_EQ(::write(fd, press.data(), press.size()), ssize_t(press.size()));
		std::this_thread::sleep_for(100ms);
		std::string release = "FACEKIOSK_NEXT_AVATAR 1\n";
		ASSERT_EQ(::write(fd, release.data(), release.size()), ssize_t(release.size()));
		close(fd);
	}
	std::this_thread::sleep_for(2500ms);
	ASSERT_EQ(kill(pid, SIGTERM), 0);
	int status = 0;
	ASSERT_EQ(waitpid(pid, &status, 0), pid);
	ASSERT_TRUE(WIFEXITED(status));
	EXPECT_EQ(WEXITSTATUS(status), 0);

	EXPECT_GE(notify.times("WATCHDOG=1").size(), 5u);
	EXPECT_EQ(notify.times("STOPPING=1").size(), 1u);
	for (const auto &m : notify.messages())
		EXPECT_EQ(m.pid, pid) << m.text;
	EXPECT_TRUE(fs::exists(video) && fs::file_size(video) > 0);
	std::ifstream in(prom);
	std::string text((std::istreambuf_iterator<char>(in)), {});
	EXPECT_NE(text.find("facekiosk_button_presses_total{button=\"next_avatar\"} 1\n"), std::string::npos) << text;
	EXPECT_NE(text.find("facekiosk_process_starts_total 1\n"), std::string::npos);
}
