/*
 * The boot test of the installed appliance: tests/vm/prepare.sh builds the .deb, the cached Debian 12
 * guest image and gpio-sim.ko; this test boots the image under qemu-system-x86_64 (TCG) with the
 * 9p share, answers the guest's screendump request over QMP, and checks the "FKVM-RESULT" lines
 * that tests/vm/guest-run.sh prints on the serial console. One boot serves every check.
 *
 * Environment: FACEKIOSK_VM=0 skips the test; FACEKIOSK_VM_DEB reuses a built .deb;
 * FACEKIOSK_VM_FULL_BUILD=1 compiles the package from scratch instead of packaging this build tree;
 * FACEKIOSK_VM_CACHE moves the image cache; FACEKIOSK_VM_TIMEOUT_S bounds the boot (default 1200);
 * FACEKIOSK_VM_AVATARS=ada,pip,builtin runs the service checks with that avatar.names (prepare.sh).
 */
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "tests/support/test_support.h"

extern char **environ;

namespace facekiosk::test {
namespace {

namespace fs = std::filesystem;
using Seconds = std::chrono::duration<double>;

bool enabled()
{
	const char *v = std::getenv("FACEKIOSK_VM");
	return !v || (std::strcmp(v, "0") != 0 && std::strcmp(v, "off") != 0);
}

const Requirement kEnabled{"FACEKIOSK_VM not set to 0 (the boot test is switched off)", enabled};
const Requirement kRoot{"root (debootstrap, chroot and mkfs.ext4 -d of the guest image)", [] { return geteuid() == 0; }};
const Requirement kTools{"qemu-system-x86_64, debootstrap, mkfs.ext4, dpkg-buildpackage, lintian (tools/apt-packages.txt)", [] {
	return haveProgram("qemu-system-x86_64") && haveProgram("debootstrap") && haveProgram("mkfs.ext4") &&
	       haveProgram("dpkg-buildpackage") && haveProgram("lintian");
}};
const Requirement kKernel{"linux-source-6.1 and linux-headers-*-amd64 (gpio-sim for the guest kernel)", [] {
	if (!fs::exists("/usr/src/linux-source-6.1.tar.xz"))
		return false;
	std::error_code ec;
	for (const auto &e : fs::directory_iterator("/usr/src", ec))
		if (e.path().filename().string().starts_with("linux-headers-") &&
		    e.path().filename().string().ends_with("-amd64"))
			return true;
	return false;
}};
const Requirement kServer{"the USB/IP server build/bin/facekiosk-usbip-kinect", [] {
	return fs::exists(buildDir() / "bin" / "facekiosk-usbip-kinect");
}};

struct Result {
	std::string status, message;
};

/* What the one boot produced: shared by every test of the suite. */
struct Boot {
	bool prepared = false;
	std::string prepareError;
	int qemuStatus = -1;
	bool timedOut = false;
	std::optional<int> harnessRc;
	std::map<std::string, Result> results;
	std::map<std::string, double> guestTimes; /* FKVM-TIME uptime */
	double wallS = 0, prepareS = 0;
	fs::path work, screendumpPng, screendumpPpm;
	bool screendumpTaken = false;
};

Boot *gBoot = nullptr;

std::map<std::string, std::string> readEnvFile(const fs::path &p)
{
	std::map<std::string, std::string> m;
	std::ifstream in(p);
	for (std::string line; std::getline(in, line);) {
		auto eq = line.find('=');
		if (eq != std::string::npos)
			m[line.substr(0, eq)] = line.substr(eq + 1);
	}
	return m;
}

/* A QMP command on a fresh connection (greeting, qmp_capabilities, the command). */
bool qmp(const fs::path &sock, const std::string &command)
{
	int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
	if (fd < 0)
		return false;
	sockaddr_un sa{};
	sa.sun_family = AF_UNIX;
	std::snprintf(sa.sun_path, sizeof(sa.sun_path), "%s", sock.c_str());
	timeval tv{30, 0};
	::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
	bool ok = ::connect(fd, reinterpret_cast<sockaddr *>(&sa), sizeof(sa)) == 0;
	auto readReply = [&](const char *want) {
		std::string got;
		char buf[4096];
		while (got.find(want) == std::string::npos && got.find("\"error\"") == std::string::npos) {
			ssize_t n = ::recv(fd, buf, sizeof(buf), 0);
			if (n <= 0)
				return false;
			got.append(buf, size_t(n));
		}
		return got.find("\"error\"") == std::string::npos;
	};
	auto sendLine = [&](const std::string &s) { return ::send(fd, s.data(), s.size(), MSG_NOSIGNAL) == ssize_t(s.size()); };
	ok = ok && readReply("\"QMP\"");
	ok = ok && sendLine("{\"execute\":\"qmp_capabilities\"}\n") && readReply("\"return\"");
	ok = ok && sendLine(command + "\n") && readReply("\"return\"");
	::close(fd);
	return ok;
}

void parseLine(const std::string &line, Boot &b)
{
	std::istringstream in(line.substr(line.find("FKVM-")));
	std::string tag;
	in >> tag;
	if (tag == "FKVM-RESULT") {
		std::string name, status, message;
		in >> name >> status;
		std::getline(in, message);
		b.results[name] = {status, message.empty() ? message : message.substr(1)};
	} else if (tag == "FKVM-TIME") {
		std::string what;
		double t = 0;
		in >> what >> t;
		b.guestTimes[what] = t;
	} else if (tag.rfind("FKVM-RC=", 0) == 0) {
		b.harnessRc = std::atoi(tag.c_str() + 8);
	}
}

void runBoot(Boot &b)
{
	const auto t0 = std::chrono::steady_clock::now();
	b.work = buildDir() / "vm";
	fs::create_directories(b.work);
	const fs::path server = buildDir() / "bin" / "facekiosk-usbip-kinect";
	const std::string prep = "\"" + (sourceDir() / "tests/vm/prepare.sh").string() + "\" \"" + b.work.string() +
				 "\" \"" + server.string() + "\" \"" + buildDir().string() + "\"";
	if (std::system(prep.c_str()) != 0) {
		b.prepareError = "tests/vm/prepare.sh failed (logs in " + b.work.string() + ")";
		return;
	}
	b.prepared = true;
	b.prepareS = Seconds(std::chrono::steady_clock::now() - t0).count();
	auto env = readEnvFile(b.work / "prepare.env");
	const fs::path image = env["image"];
	const fs::path share = b.work / "share";
	const fs::path serial = b.work / "serial.log", qmpSock = b.work / "qmp.sock";
	b.screendumpPng = b.work / "vm-screendump.png";
	b.screendumpPpm = b.work / "vm-screendump.ppm";
	fs::remove(serial);
	fs::remove(qmpSock);
	fs::remove(b.screendumpPng);
	fs::remove(b.screendumpPpm);

	const std::vector<std::string> args = {
		"qemu-system-x86_64", "-accel", "tcg,thread=multi", "-smp", "2", "-m", "2048", "-cpu", "max",
		"-machine", "q35", "-no-reboot", "-display", "none", "-vga", "std", "-monitor", "none",
		"-kernel", (image / "vmlinuz").string(), "-initrd", (image / "initrd.img").string(),
		"-append", "root=/dev/vda rw console=ttyS0,115200 panic=-1 facekiosk.vm=1 "
			   "systemd.mask=serial-getty@ttyS0.service systemd.show_status=0 loglevel=4",
		"-drive", "file=" + (image / "disk.img").string() + ",if=virtio,format=raw,snapshot=on",
		"-virtfs", "local,path=" + share.string() + ",mount_tag=host,security_model=none,id=host",
		"-nic", "none", "-serial", "file:" + serial.string(),
		"-qmp", "unix:" + qmpSock.string() + ",server=on,wait=off"};
	std::vector<char *> argv;
	for (const std::string &a : args)
		argv.push_back(const_cast<char *>(a.c_str()));
	argv.push_back(nullptr);
	posix_spawn_file_actions_t fa;
	posix_spawn_file_actions_init(&fa);
	const std::string qemuLog = (b.work / "qemu.log").string();
	posix_spawn_file_actions_addopen(&fa, 1, qemuLog.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
	posix_spawn_file_actions_adddup2(&fa, 1, 2);
	pid_t pid = -1;
	const auto boot0 = std::chrono::steady_clock::now();
	if (posix_spawnp(&pid, argv[0], &fa, nullptr, argv.data(), environ) != 0) {
		b.prepareError = "cannot start qemu-system-x86_64";
		return;
	}
	posix_spawn_file_actions_destroy(&fa);

	const char *tmo = std::getenv("FACEKIOSK_VM_TIMEOUT_S");
	const double timeoutS = tmo ? std::atof(tmo) : 1200;
	std::ofstream timed(b.work / "serial-timed.log");
	std::ifstream in;
	std::string partial;
	for (;;) {
		int status = 0;
		const bool exited = waitpid(pid, &status, WNOHANG) == pid;
		if (!in.is_open())
			in.open(serial);
		if (in.is_open()) {
			in.clear();
			std::string chunk((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
			partial += chunk;
			for (size_t nl; (nl = partial.find('\n')) != std::string::npos; partial.erase(0, nl + 1)) {
				std::string line = partial.substr(0, nl);
				if (!line.empty() && line.back() == '\r')
					line.pop_back();
				const double t = Seconds(std::chrono::steady_clock::now() - boot0).count();
				char stamp[32];
				std::snprintf(stamp, sizeof(stamp), "[%7.2f] ", t);
				timed << stamp << line << '\n' << std::flush;
				if (line.find("FKVM-") == std::string::npos)
					continue;
				parseLine(line, b);
				if (line.find("FKVM-SCREENDUMP") != std::string::npos) {
					/* The PNG is the artifact; the PPM is what this test reads back. */
					b.screendumpTaken =
						qmp(qmpSock, "{\"execute\":\"screendump\",\"arguments\":{\"filename\":\"" +
								     b.screendumpPng.string() + "\",\"format\":\"png\"}}") &&
						qmp(qmpSock, "{\"execute\":\"screendump\",\"arguments\":{\"filename\":\"" +
								     b.screendumpPpm.string() + "\"}}");
					std::ofstream(share / "screendump.done") << (b.screendumpTaken ? "ok\n" : "failed\n");
				}
			}
		}
		if (exited) {
			b.qemuStatus = status;
			break;
		}
		if (Seconds(std::chrono::steady_clock::now() - boot0).count() > timeoutS) {
			b.timedOut = true;
			kill(pid, SIGKILL);
			waitpid(pid, &b.qemuStatus, 0);
			break;
		}
		std::this_thread::sleep_for(std::chrono::milliseconds(200));
	}
	b.wallS = Seconds(std::chrono::steady_clock::now() - boot0).count();
	std::ofstream(b.work / "timings.txt", std::ios::app)
		<< "boot+checks " << int(b.wallS) << " s\n";
	std::printf("vm: prepare %.0f s, boot and checks %.0f s; artifacts in %s\n", b.prepareS, b.wallS,
		    b.work.c_str());
	for (const auto &[what, t] : b.guestTimes)
		std::printf("vm: guest uptime at %s: %.1f s\n", what.c_str(), t);
}

class VmBoot : public testing::Test
{
protected:
	static void SetUpTestSuite()
	{
		if (!gBoot) {
			gBoot = new Boot;
			runBoot(*gBoot);
		}
	}
	const Boot &boot() const { return *gBoot; }
};

TEST_F(VmBoot, GuestRanTheHarnessAndPoweredOff)
{
	ASSERT_TRUE(boot().prepared) << boot().prepareError;
	EXPECT_FALSE(boot().timedOut) << "QEMU still running after the timeout; see serial-timed.log";
	ASSERT_TRUE(boot().harnessRc) << "no FKVM-RC line on the serial console";
	EXPECT_EQ(*boot().harnessRc, 0);
	EXPECT_TRUE(WIFEXITED(boot().qemuStatus) && WEXITSTATUS(boot().qemuStatus) == 0);
}

class VmCheck : public VmBoot, public testing::WithParamInterface<const char *>
{
};

TEST_P(VmCheck, Passes)
{
	ASSERT_TRUE(boot().prepared) << boot().prepareError;
	auto it = boot().results.find(GetParam());
	ASSERT_NE(it, boot().results.end()) << "the guest reported no result for " << GetParam();
	const Result &r = it->second;
	std::printf("vm: %s %s: %s\n", GetParam(), r.status.c_str(), r.message.c_str());
	if (r.status == "SKIP")
		GTEST_SKIP() << r.message;
	EXPECT_EQ(r.status, "PASS") << r.message;
}

/* In the order guest-run.sh runs them. */
INSTANTIATE_TEST_SUITE_P(Guest, VmCheck,
			 testing::Values("install-purge", "unit", "gpio", "usbip", "gspca", "stream", "face", "buttons",
					 "screendump", "watchdog", "replug", "units"),
			 [](const testing::TestParamInfo<const char *> &i) {
				 std::string n = i.param;
				 std::replace(n.begin(), n.end(), '-', '_');
				 return n;
			 });

/* The PPM (P6) screendump: the avatar fills a good part of the screen with more than a few colours. */
TEST_F(VmBoot, ScreendumpShowsMoreThanAConsole)
{
	ASSERT_TRUE(boot().prepared) << boot().prepareError;
	ASSERT_TRUE(boot().screendumpTaken) << "no screendump was taken";
	EXPECT_TRUE(fs::exists(boot().screendumpPng));
	auto it = boot().results.find("screendump");
	if (it != boot().results.end() && it->second.status == "SKIP")
		GTEST_SKIP() << "kept as an artifact only: " << it->second.message;
	std::ifstream in(boot().screendumpPpm, std::ios::binary);
	std::string magic;
	int w = 0, h = 0, maxv = 0;
	in >> magic >> w >> h >> maxv;
	in.get();
	ASSERT_EQ(magic, "P6");
	ASSERT_GT(w * h, 0);
	std::vector<unsigned char> px(size_t(w) * size_t(h) * 3);
	in.read(reinterpret_cast<char *>(px.data()), std::streamsize(px.size()));
	ASSERT_EQ(in.gcount(), std::streamsize(px.size()));
	/* A text console is mostly one background colour with few others; a rendered, shaded head is not. */
	std::map<unsigned, size_t> histogram;
	for (size_t i = 0; i < px.size(); i += 3)
		histogram[(unsigned(px[i]) << 16) | (unsigned(px[i + 1]) << 8) | px[i + 2]]++;
	size_t top = 0;
	for (const auto &[colour, n] : histogram)
		top = std::max(top, n);
	const double background = double(top) / double(w * h);
	std::printf("vm: screendump %dx%d, %zu colours, most common colour %.0f%% of the pixels\n", w, h,
		    histogram.size(), 100 * background);
	EXPECT_GT(histogram.size(), 64u);
	EXPECT_LT(background, 0.9);
}

} /* namespace */
} /* namespace facekiosk::test */
