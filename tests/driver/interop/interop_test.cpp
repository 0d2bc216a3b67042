/*
 * Interop with Debian's libfreenect 0.5.3, both ways, byte for byte:
 *  - a libfreenect client streams 11-bit depth and Bayer from facekiosk-emulator replaying a recording
 *    made by FakenectWriter: depth equals the recording, Bayer equals the GRBG mosaic of its RGB;
 *  - fakenect-record records from the emulator; FakenectReader reads that recording and it matches what
 *    the emulator served (this is how a fakenect-record recording is shown to replay in our stack);
 *  - Debian's fakenect replays a FakenectWriter recording into the same libfreenect client.
 * Recordings are generated at test time (30 frames).
 */
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <set>
#include <spawn.h>
#include <string>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>
#include <vector>

#include <gtest/gtest.h>

#include "driver/emulator/device_model.h"
#include "driver/recording/fakenect.h"
#include "tests/support/test_support.h"

extern char **environ;

namespace facekiosk::driver {
namespace {

const test::Requirement kFakenect{"fakenect and fakenect-record (Debian package libfreenect-bin)", [] {
	return test::haveProgram("fakenect") && test::haveProgram("fakenect-record");
}};
const test::Requirement kUmockdev{"umockdev preload (Debian package umockdev)", [] {
	return ::access("/usr/bin/umockdev-wrapper", X_OK) == 0;
}};

constexpr int kFrames = 30;

struct Recording {
	std::map<uint32_t, std::vector<uint16_t>> depth; /* by timestamp */
	std::map<uint32_t, std::vector<uint8_t>> rgb;
};

/* The synthetic scene plus per-pixel noise, so that every byte of every frame is checked. */
Recording makeRecording(const std::filesystem::path &dir)
{
	Recording rec;
	auto writer = FakenectWriter::create(dir);
	EXPECT_TRUE(writer);
	auto scene = emu::makeSyntheticSource();
	std::vector<uint16_t> depth(kFramePixels);
	std::vector<uint8_t> rgb(kFramePixels * 3);
	uint32_t noise = 12345;
	auto next = [&noise] { return noise = noise * 1103515245u + 12345u; };
	for (int f = 0; f < kFrames; f++) {
		EXPECT_TRUE(scene->nextDepth(depth));
		EXPECT_TRUE(scene->nextRgb(rgb));
		for (uint16_t &v : depth) {
			if (v != kDepthRawNoValue)
				v = uint16_t(std::min<uint32_t>(2046, v + (next() >> 28)));
		}
		for (uint8_t &c : rgb)
			c ^= uint8_t(next() >> 29);
		const uint32_t ts = 0x20000000u + uint32_t(f) * kTicksPerFrame30;
		const double wall = 5000.0 + f * 0.005;
		EXPECT_EQ(writer->writeDepth(depth, ts, wall), 0);
		EXPECT_EQ(writer->writeRgb(rgb, ts + 30000, wall + 0.001), 0);
		EXPECT_EQ(writer->writeAccel({0, -819, 0, 0, 0}, ts + 30000, wall + 0.002), 0);
		rec.depth[ts] = depth;
		rec.rgb[ts + 30000] = rgb;
	}
	EXPECT_EQ(writer->writeDeviceJson(formatDeviceJson(defaultCalibration())), 0);
	return rec;
}

std::vector<uint8_t> slurp(const std::filesystem::path &path)
{
	std::ifstream in(path, std::ios::binary);
	return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), {});
}

std::vector<uint8_t> bytesOf(const std::vector<uint16_t> &v)
{
	std::vector<uint8_t> b(v.size() * 2);
	std::memcpy(b.data(), v.data(), b.size());
	return b;
}

std::vector<uint8_t> mosaic(const std::vector<uint8_t> &rgb)
{
	std::vector<uint8_t> bayer(kFramePixels);
	emu::mosaicGrbg(rgb, bayer);
	return bayer;
}

pid_t spawn(const std::vector<std::string> &args, const std::vector<std::string> &extraEnv = {})
{
	std::vector<std::string> env;
	for (char **e = environ; *e; e++)
		env.emplace_back(*e);
	env.insert(env.end(), extraEnv.begin(), extraEnv.end());
	std::vector<char *> argv, envp;
	for (const auto &a : args)
		argv.push_back(const_cast<char *>(a.c_str()));
	argv.push_back(nullptr);
	for (auto &e : env)
		envp.push_back(e.data());
	envp.push_back(nullptr);
	pid_t pid = -1;
	EXPECT_EQ(posix_spawnp(&pid, argv[0], nullptr, nullptr, argv.data(), envp.data()), 0) << args[0];
	return pid;
}

/* \return the exit status, or -1 after killing a process that ran past `timeout` */
int wait(pid_t pid, std::chrono::seconds timeout)
{
	auto deadline = std::chrono::steady_clock::now() + timeout;
	int status = 0;
	while (::waitpid(pid, &status, WNOHANG) == 0) {
		if (std::chrono::steady_clock::now() > deadline) {
			::kill(pid, SIGKILL);
			::waitpid(pid, &status, 0);
			return -1;
		}
		std::this_thread::sleep_for(std::chrono::milliseconds(20));
	}
	return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

size_t countFiles(const std::filesystem::path &dir, char type)
{
	size_t n = 0;
	std::error_code ec;
	for (const auto &e : std::filesystem::directory_iterator(dir, ec))
		n += e.path().filename().string()[0] == type;
	return n;
}

/* Distinct 60 MHz timestamps among fakenect sample files <type>-<wallclock>-<timestamp>.<ext>. */
size_t countTimestamps(const std::filesystem::path &dir, char type)
{
	std::set<std::string> ts;
	std::error_code ec;
	for (const auto &e : std::filesystem::directory_iterator(dir, ec)) {
		std::string name = e.path().filename().string();
		size_t dash = name.rfind('-'), dot = name.rfind('.');
		if (name[0] == type && dash != std::string::npos && dot > dash)
			ts.insert(name.substr(dash + 1, dot - dash - 1));
	}
	return ts.size();
}

/* The dumps of facekiosk-interop-freenect-client: c-<timestamp>.bin. */
void expectClientFrames(const std::filesystem::path &out, const Recording &rec, bool bayer)
{
	EXPECT_EQ(countFiles(out, 'd'), size_t(kFrames));
	EXPECT_EQ(countFiles(out, 'v'), size_t(kFrames));
	for (const auto &[ts, depth] : rec.depth) {
		auto got = slurp(out / ("d-" + std::to_string(ts) + ".bin"));
		ASSERT_EQ(got.size(), kFramePixels * 2) << "depth frame " << ts << " missing";
		EXPECT_TRUE(got == bytesOf(depth)) << "depth frame " << ts << " differs";
	}
	for (const auto &[ts, rgb] : rec.rgb) {
		auto got = slurp(out / ("v-" + std::to_string(ts) + ".bin"));
		ASSERT_EQ(got.size(), bayer ? kFramePixels : kFramePixels * 3) << "video frame " << ts << " missing";
		EXPECT_TRUE(got == (bayer ? mosaic(rgb) : rgb)) << "video frame " << ts << " differs";
	}
}

TEST(Interop, LibfreenectStreamsTheEmulatedRecordingByteIdentically)
{
	auto tmp = test::makeTempDir("interop");
	Recording rec = makeRecording(tmp / "rec");
	std::filesystem::create_directories(tmp / "out");
	/* Looping, so that a frame libfreenect drops (it ignores everything before it marks a stream running,
	 * which a loaded machine can delay) comes round again; every frame received is checked. */
	pid_t pid = spawn({EMULATOR, "--recording", (tmp / "rec").string(), "--loop", "--", FREENECT_CLIENT,
			   (tmp / "out").string(), std::to_string(kFrames), "bayer"});
	ASSERT_EQ(wait(pid, std::chrono::seconds(120)), 0);
	expectClientFrames(tmp / "out", rec, true);
}

TEST(Interop, FakenectRecordOfTheEmulatorReadsBackAsServed)
{
	auto tmp = test::makeTempDir("interop");
	Recording rec = makeRecording(tmp / "rec");
	const auto out = tmp / "recorded";
	pid_t pid = spawn({EMULATOR, "--recording", (tmp / "rec").string(), "--loop", "--", "fakenect-record",
			   out.string()});
	auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
	while ((countTimestamps(out, 'd') < size_t(kFrames) || countTimestamps(out, 'r') < size_t(kFrames)) &&
	       std::chrono::steady_clock::now() < deadline)
		std::this_thread::sleep_for(std::chrono::milliseconds(50));
	std::this_thread::sleep_for(std::chrono::milliseconds(300)); /* let the last file be closed */
	::kill(pid, SIGINT); /* forwarded: fakenect-record closes INDEX.txt on SIGINT */
	ASSERT_EQ(wait(pid, std::chrono::seconds(30)), 0);

	auto reader = FakenectReader::open(out);
	ASSERT_TRUE(reader);
	std::vector<uint16_t> depth(kFramePixels);
	std::vector<uint8_t> rgb(kFramePixels * 3);
	std::set<uint32_t> depthSeen, rgbSeen;
	size_t accelSeen = 0;
	for (const RecordingEntry &e : reader->entries()) {
		if (e.type == SampleType::Depth) {
			ASSERT_EQ(reader->readDepth(e, depth), 0);
			ASSERT_TRUE(rec.depth.count(e.timestamp60MHz)) << "unknown depth timestamp " << e.timestamp60MHz;
			EXPECT_TRUE(depth == rec.depth.at(e.timestamp60MHz)) << e.fileName;
			depthSeen.insert(e.timestamp60MHz);
		} else if (e.type == SampleType::Rgb) {
			ASSERT_EQ(reader->readRgb(e, rgb), 0);
			ASSERT_TRUE(rec.rgb.count(e.timestamp60MHz)) << "unknown rgb timestamp " << e.timestamp60MHz;
			/* fakenect-record stores libfreenect's demosaic of what we served; its colour sites hold
			 * the served Bayer values unchanged. */
			EXPECT_TRUE(mosaic(rgb) == mosaic(rec.rgb.at(e.timestamp60MHz))) << e.fileName;
			rgbSeen.insert(e.timestamp60MHz);
		} else {
			AccelSample a;
			ASSERT_EQ(reader->readAccel(e, &a), 0);
			EXPECT_EQ(a.ay, -819); /* the emulated motor, level */
			EXPECT_EQ(a.tiltStatus, 0);
			accelSeen++;
		}
	}
	EXPECT_EQ(depthSeen.size(), size_t(kFrames)); /* every recorded frame, each byte-identical */
	EXPECT_EQ(rgbSeen.size(), size_t(kFrames));
	EXPECT_GT(accelSeen, 0u);
}

TEST(Interop, LibfreenectSurvivesInjectedFaults)
{
	/* Loss, garbled headers, sequence gaps and a stall on a looping recording: libfreenect still gets
	 * its frames (its own loss handling is what it is; ours is tested in the driver's tests). */
	auto tmp = test::makeTempDir("interop");
	makeRecording(tmp / "rec");
	std::filesystem::create_directories(tmp / "out");
	pid_t pid = spawn({EMULATOR, "--recording", (tmp / "rec").string(), "--loop", "--seed", "7", "--faults",
			   "loss=0.005,corrupt=0.002,gap=0.002,stall=5:300", "--", FREENECT_CLIENT,
			   (tmp / "out").string(), std::to_string(kFrames), "bayer"});
	EXPECT_EQ(wait(pid, std::chrono::seconds(120)), 0);
}

TEST(Interop, FakenectReplaysOurRecordingByteIdentically)
{
	auto tmp = test::makeTempDir("interop");
	Recording rec = makeRecording(tmp / "rec");
	std::filesystem::create_directories(tmp / "out");
	/* Debian's wrapper: LD_LIBRARY_PATH=<libdir>/fakenect, FAKENECT_PATH=<recording>. */
	pid_t pid = spawn({"fakenect", (tmp / "rec").string(), FREENECT_CLIENT, (tmp / "out").string(),
			   std::to_string(kFrames), "rgb"});
	ASSERT_EQ(wait(pid, std::chrono::seconds(120)), 0);
	expectClientFrames(tmp / "out", rec, false);
}

} /* namespace */
} /* namespace facekiosk::driver */
