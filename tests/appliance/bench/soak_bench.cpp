/*
 * The appliance soak: the runtime at 30 fps (synthetic camera, synthetic pipeline, built-in avatar, null
 * display) for FACEKIOSK_SOAK_S seconds (default 5; the soak is 600). Reports, as counters:
 * RSS growth after a 10 s (or 20 %) warm-up, sensor frames dropped by the source, mailbox drops, the
 * sensor-to-present latency p50/p99 from the daemon's own per-frame timestamps, and the frame rate.
 *   FACEKIOSK_SOAK_S=600 build/bin/facekiosk-bench-appliance-soak --benchmark_repetitions=1
 */
#include <algorithm>
#include <benchmark/benchmark.h>
#include <cstdlib>
#include <fstream>
#include <thread>

#include "appliance/app.h"
#include "appliance/synthetic.h"

using namespace facekiosk::appliance;

namespace {

double rssKb()
{
	std::ifstream in("/proc/self/status");
	std::string key;
	while (in >> key) {
		if (key == "VmRSS:") {
			double kb;
			in >> kb;
			return kb;
		}
	}
	return 0;
}

void BM_Soak(benchmark::State &state)
{
	const char *env = std::getenv("FACEKIOSK_SOAK_S");
	const int seconds = env ? std::max(2, std::atoi(env)) : 5;
	const int warmupS = std::min(10, std::max(1, seconds / 5));
	for (auto _ : state) {
		Config config;
		config.camera.source = "synthetic";
		config.display.backend = "none";
		config.buttons.backend = "none";
		config.metrics.textfile = "";
		config.runtime.durationS = seconds;
		if (const char *rt = std::getenv("FACEKIOSK_SOAK_RT"))
			config.runtime.realtimePriority = std::atoi(rt);
		Components c;
		auto source = std::make_unique<SyntheticFrameSource>(30);
		SyntheticFrameSource *camera = source.get();
		c.source = std::move(source);
		c.expression = std::make_unique<SyntheticExpressionSource>();
		c.avatar = std::make_unique<BuiltinAvatarView>(config.avatar.names);
		c.display = createNullDisplay();
		auto app = App::create(config, std::move(c));
		if (!app) {
			state.SkipWithError("App::create failed");
			return;
		}
		double rssAfterWarmup = 0;
		std::thread probe([&] {
			std::this_thread::sleep_for(std::chrono::seconds(warmupS));
			rssAfterWarmup = rssKb();
		});
		int status = app->run();
		probe.join();
		double rssEnd = rssKb();
		std::vector<double> latency;
		for (const FrameRecord &r : app->frameRecords()) {
			if (r.sequence)
				latency.push_back(double(r.presentNs - r.capturedNs) * 1e-6);
		}
		std::sort(latency.begin(), latency.end());
		auto q = [&](double p) { return latency.empty() ? 0.0 : latency[size_t(p * double(latency.size() - 1))]; };
		state.counters["status"] = status;
		state.counters["seconds"] = seconds;
		state.counters["fps"] = double(app->presentedFrames()) / seconds;
		state.counters["rss_growth_kb"] = rssEnd - rssAfterWarmup;
		state.counters["source_frames"] = double(camera->framesProduced());
		state.counters["dropped_mailbox"] = double(app->metrics().framesDroppedMailbox.load());
		state.counters["dropped_driver"] = double(app->metrics().framesDroppedDriver.load());
		state.counters["latency_p50_ms"] = q(0.5);
		state.counters["latency_p99_ms"] = q(0.99);
	}
}

BENCHMARK(BM_Soak)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

} /* namespace */

BENCHMARK_MAIN();
