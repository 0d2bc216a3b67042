/*
 * The pose- and size-bias correction's cost per person and frame (pipeline/face/pose_bias.h): the 20
 * measurements corrected at a pose that changes every iteration, with the default terms and with both.
 */
#include <benchmark/benchmark.h>

#include "pipeline/face/pose_bias.h"

using namespace facekiosk::pipeline;

static void BM_CorrectPoseBias(benchmark::State &state)
{
	PoseBiasOptions options;
	options.size = state.range(0) != 0;
	Measurements m{};
	float yaw = -25.0f;
	for (auto _ : state) {
		correctPoseBias(&m, yaw, 10.0f, 15.0f, options);
		benchmark::DoNotOptimize(m);
		yaw = yaw > 25.0f ? -25.0f : yaw + 0.1f;
	}
}
BENCHMARK(BM_CorrectPoseBias)->Arg(0)->Arg(1);

BENCHMARK_MAIN();
