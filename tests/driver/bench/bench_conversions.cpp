/*
 * Per-frame cost of the driver's conversions on the consumer thread: 11-bit depth unpack, GRBG
 * demosaic (OpenCV), and the pair of them (the "depth unpack + demosaic per frame pair",
 * target < 1 ms), plus raw -> mm and registration for reference. BM_DemosaicPaced compares our
 * demosaic with a plain cv::cvtColor at 30 fps pacing in process CPU time (all threads).
 */
#include <benchmark/benchmark.h>

#include <chrono>
#include <random>
#include <thread>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "driver/conversions.h"
#include "driver/kinect_protocol.h"
#include "driver/registration.h"

using namespace facekiosk::driver;

namespace {

struct Frames {
	std::vector<uint8_t> packed = std::vector<uint8_t>(kDepth11FrameBytes);
	std::vector<uint8_t> bayer = std::vector<uint8_t>(kBayerFrameBytes);
	std::vector<uint16_t> depth = std::vector<uint16_t>(kFramePixels);
	std::vector<uint8_t> rgb = std::vector<uint8_t>(kFramePixels * 3);
	std::vector<uint16_t> mm = std::vector<uint16_t>(kFramePixels);

	Frames()
	{
		std::mt19937 rng(1);
		std::vector<uint16_t> values(kFramePixels);
		for (auto &v : values)
			v = uint16_t(500 + rng() % 600);
		(void)packDepth11(values, packed);
		for (auto &b : bayer)
			b = uint8_t(rng());
	}
};

Frames &frames()
{
	static Frames f;
	return f;
}

void BM_UnpackDepth11(benchmark::State &state)
{
	Frames &f = frames();
	for (auto _ : state) {
		benchmark::DoNotOptimize(unpackDepth11(f.packed, f.depth));
		benchmark::ClobberMemory();
	}
}
BENCHMARK(BM_UnpackDepth11)->Unit(benchmark::kMicrosecond);

void BM_DemosaicGrbg(benchmark::State &state)
{
	Frames &f = frames();
	for (auto _ : state) {
		benchmark::DoNotOptimize(bayerGrbgToRgb(f.bayer, f.rgb, kFrameWidth, kFrameHeight));
		benchmark::ClobberMemory();
	}
}
BENCHMARK(BM_DemosaicGrbg)->Unit(benchmark::kMicrosecond);

/*
 * One demosaic per 33 ms, as at 30 fps, with the process CPU of all threads: what the frame costs
 * including OpenCV's thread pool waking up and spin-waiting afterwards. Arg 1: bayerGrbgToRgb()
 * (on the calling thread); arg 0: a plain cv::cvtColor (split over the pool).
 */
void BM_DemosaicPaced(benchmark::State &state)
{
	Frames &f = frames();
	const cv::Mat src(kFrameHeight, kFrameWidth, CV_8UC1, f.bayer.data());
	cv::Mat dst(kFrameHeight, kFrameWidth, CV_8UC3, f.rgb.data());
	for (auto _ : state) {
		if (state.range(0))
			benchmark::DoNotOptimize(bayerGrbgToRgb(f.bayer, f.rgb, kFrameWidth, kFrameHeight));
		else
			cv::cvtColor(src, dst, cv::COLOR_BayerGB2RGB);
		benchmark::ClobberMemory();
		std::this_thread::sleep_for(std::chrono::milliseconds(33));
	}
}
BENCHMARK(BM_DemosaicPaced)->Arg(0)->Arg(1)->Iterations(60)->MeasureProcessCPUTime()->Unit(benchmark::kMicrosecond);

void BM_FramePair(benchmark::State &state)
{
	Frames &f = frames();
	for (auto _ : state) {
		benchmark::DoNotOptimize(unpackDepth11(f.packed, f.depth));
		benchmark::DoNotOptimize(bayerGrbgToRgb(f.bayer, f.rgb, kFrameWidth, kFrameHeight));
		benchmark::ClobberMemory();
	}
}
BENCHMARK(BM_FramePair)->Unit(benchmark::kMicrosecond);

void BM_DepthToMm(benchmark::State &state)
{
	Frames &f = frames();
	auto reg = Registration::create(defaultCalibration());
	(void)unpackDepth11(f.packed, f.depth);
	for (auto _ : state) {
		benchmark::DoNotOptimize(reg->depthToMm(f.depth, f.mm));
		benchmark::ClobberMemory();
	}
}
BENCHMARK(BM_DepthToMm)->Unit(benchmark::kMicrosecond);

void BM_RegisterDepth(benchmark::State &state)
{
	Frames &f = frames();
	auto reg = Registration::create(defaultCalibration());
	(void)unpackDepth11(f.packed, f.depth);
	for (auto _ : state) {
		benchmark::DoNotOptimize(reg->registerDepth(f.depth, f.mm));
		benchmark::ClobberMemory();
	}
}
BENCHMARK(BM_RegisterDepth)->Unit(benchmark::kMicrosecond);

} /* namespace */

BENCHMARK_MAIN();
