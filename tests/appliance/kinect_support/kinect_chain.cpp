#include "tests/appliance/kinect_support/kinect_chain.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sched.h>
#include <sstream>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

#include "appliance/display.h"
#include "appliance/wiring.h"

namespace facekiosk::test {

namespace {

constexpr const char *kChildEnv = "FACEKIOSK_KINECT_CHAIN_CHILD";

/* $FACEKIOSK_BUILD_DIR (ctest sets it), else the build tree this executable lives in (bin/ or tests/). */
std::filesystem::path buildTree()
{
	if (const char *env = std::getenv("FACEKIOSK_BUILD_DIR"))
		return env;
	std::error_code ec;
	return std::filesystem::read_symlink("/proc/self/exe", ec).parent_path().parent_path();
}

std::string quoted(const std::string &s)
{
	std::string out = "'";
	for (char c : s)
		out += c == '\'' ? std::string("'\\''") : std::string(1, c);
	return out + "'";
}

} /* namespace */

std::filesystem::path kinectChainRecording()
{
	return buildTree() / "kinect-chain-recording";
}

std::filesystem::path emulatorProgram()
{
	return buildTree() / "bin" / "facekiosk-emulator";
}

bool underEmulator()
{
	return std::getenv(kChildEnv) && std::getenv("UMOCKDEV_DIR");
}

int rerunUnderEmulator(const std::string &faults, const std::vector<std::string> &args, int emulatorPriority)
{
	/* The emulator and, through it, the re-run inherit this policy; the appliance sets its own threads'. */
	sched_param sp{};
	sp.sched_priority = emulatorPriority;
	if (emulatorPriority > 0 && sched_setscheduler(0, SCHED_FIFO, &sp) < 0)
		std::fprintf(stderr, "kinect chain: the emulator runs at normal priority (SCHED_FIFO refused)\n");
	std::string cmd = quoted(emulatorProgram().string()) + " --recording " + quoted(kinectChainRecording().string()) +
			  " --pace --loop";
	if (!faults.empty())
		cmd += " --faults " + quoted(faults);
	std::error_code ec;
	cmd += " -- " + quoted(std::filesystem::read_symlink("/proc/self/exe", ec).string());
	for (const std::string &a : args)
		cmd += " " + quoted(a);
	setenv(kChildEnv, "1", 1);
	std::fflush(stdout);
	int status = std::system(cmd.c_str());
	unsetenv(kChildEnv);
	sp.sched_priority = 0;
	(void)sched_setscheduler(0, SCHED_OTHER, &sp);
	return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

ScratchDir::ScratchDir(const std::string &tag)
{
	std::string templ = (std::filesystem::temp_directory_path() / ("facekiosk-" + tag + "-XXXXXX")).string();
	if (mkdtemp(templ.data()))
		path_ = templ;
}

ScratchDir::~ScratchDir()
{
	std::error_code ec;
	if (!path_.empty() && !std::getenv("FACEKIOSK_KEEP_TMP"))
		std::filesystem::remove_all(path_, ec);
}

bool StallableExpression::process(const appliance::SensorFrame &frame, appliance::PipelineResult *out) noexcept
{
	while (stalled_.load())
		std::this_thread::sleep_for(std::chrono::milliseconds(5));
	return inner_->process(frame, out);
}

KinectChain makeKinectChain(const appliance::Config &config)
{
	KinectChain chain;
	auto source = appliance::createKinectFrameSource(config);
	auto expression = std::make_unique<StallableExpression>(appliance::createFaceExpressionSource(config));
	chain.source = source.get();
	chain.expression = expression.get();
	chain.components.source = std::move(source);
	chain.components.expression = std::move(expression);
	chain.components.avatar = appliance::createAvatarView(config);
	chain.components.display = appliance::createDisplay(config);
	return chain;
}

std::vector<TruthRow> readTruth(const std::filesystem::path &csv)
{
	std::ifstream in(csv);
	std::string line;
	std::vector<TruthRow> rows;
	if (!std::getline(in, line))
		return rows;
	std::vector<std::string> header;
	std::stringstream hs(line);
	for (std::string h; std::getline(hs, h, ',');)
		header.push_back(h);
	auto column = [&](const char *name) {
		return int(std::find(header.begin(), header.end(), name) - header.begin());
	};
	const int frame = column("frame"), person = column("person"), tx = column("tx"), jaw = column("jawOpen");
	while (std::getline(in, line)) {
		std::vector<std::string> f;
		std::stringstream ls(line);
		for (std::string v; std::getline(ls, v, ',');)
			f.push_back(v);
		if (int(f.size()) < int(header.size()))
			continue;
		rows.push_back({std::atoi(f[frame].c_str()), std::atoi(f[person].c_str()), std::strtof(f[tx].c_str(), nullptr),
				std::strtof(f[jaw].c_str(), nullptr)});
	}
	return rows;
}

double correlation(const std::vector<double> &a, const std::vector<double> &b)
{
	const size_t n = std::min(a.size(), b.size());
	if (n < 2)
		return 0;
	double ma = 0, mb = 0;
	for (size_t i = 0; i < n; ++i) {
		ma += a[i];
		mb += b[i];
	}
	ma /= double(n);
	mb /= double(n);
	double sab = 0, saa = 0, sbb = 0;
	for (size_t i = 0; i < n; ++i) {
		sab += (a[i] - ma) * (b[i] - mb);
		saa += (a[i] - ma) * (a[i] - ma);
		sbb += (b[i] - mb) * (b[i] - mb);
	}
	return saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : 0;
}

double rssKb()
{
	std::ifstream in("/proc/self/status");
	std::string key;
	while (in >> key) {
		if (key == "VmRSS:") {
			double kb = 0;
			in >> kb;
			return kb;
		}
	}
	return 0;
}

} /* namespace facekiosk::test */
