/*
 * Driver CPU per second of paced 30 fps depth + colour streaming, ours against libfreenect, side by
 * side: each iteration starts two emulated Kinects (facekiosk-emulator --pace, one per client) and
 * runs driver_cpu_client (KinectDevice + libusb, unpack + demosaic on the consumer thread) and
 * freenect_cpu_client (Debian's libfreenect, DEPTH_11BIT + VIDEO_RGB) at the same time. Each client
 * reports its own getrusage user+sys from its first frame to its last. Counters: CPU seconds per
 * second of streaming for each, and their ratio (target: ours <= 0.5 x libfreenect).
 */
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <string>

namespace {

struct ClientResult {
	bool ok = false;
	double cpuS = 0, wallS = 0;
	int depth = 0, rgb = 0;
};

FILE *startClient(const char *client, int frames)
{
	const std::string cmd = std::string(EMULATOR) + " --pace -- " + client + " " + std::to_string(frames) +
				" 2>/dev/null";
	return popen(cmd.c_str(), "r");
}

ClientResult finish(FILE *f)
{
	ClientResult r;
	if (!f)
		return r;
	char line[256];
	while (std::fgets(line, sizeof line, f))
		if (std::sscanf(line, "cpu_s=%lf wall_s=%lf frames_depth=%d frames_rgb=%d", &r.cpuS, &r.wallS, &r.depth,
				&r.rgb) == 4)
			r.ok = true;
	r.ok = pclose(f) == 0 && r.ok && r.wallS > 0;
	return r;
}

void BM_DriverCpuVsLibfreenect(benchmark::State &state)
{
	const int frames = int(state.range(0));
	double ours = 0, theirs = 0, oursPerPair = 0, theirsPerPair = 0;
	int n = 0;
	for (auto _ : state) {
		FILE *a = startClient(DRIVER_CLIENT, frames);
		FILE *b = startClient(FREENECT_CLIENT, frames);
		const ClientResult ra = finish(a), rb = finish(b);
		if (!ra.ok || !rb.ok) {
			state.SkipWithError("a client failed (emulator, umockdev or libfreenect missing?)");
			return;
		}
		state.SetIterationTime(ra.wallS);
		ours += ra.cpuS / ra.wallS;
		theirs += rb.cpuS / rb.wallS;
		/* Per frame pair too: under load the emulator may not hold 30 fps for both clients equally. */
		oursPerPair += 1000 * ra.cpuS / std::min(ra.depth, ra.rgb);
		theirsPerPair += 1000 * rb.cpuS / std::min(rb.depth, rb.rgb);
		n++;
	}
	state.counters["ours_cpu_s_per_s"] = ours / n;
	state.counters["freenect_cpu_s_per_s"] = theirs / n;
	state.counters["ratio"] = theirs > 0 ? ours / theirs : 0;
	state.counters["ours_cpu_ms_per_pair"] = oursPerPair / n;
	state.counters["freenect_cpu_ms_per_pair"] = theirsPerPair / n;
	state.counters["ratio_per_pair"] = theirsPerPair > 0 ? oursPerPair / theirsPerPair : 0;
}
BENCHMARK(BM_DriverCpuVsLibfreenect)->Arg(150)->Iterations(1)->UseManualTime()->Unit(benchmark::kSecond);

} /* namespace */

BENCHMARK_MAIN();
