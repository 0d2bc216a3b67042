/* Benchmarks: blendshape generation, mixing, and the default avatar's render (docs/avatars.md "Performance"). */
#include <ctime>

#include <benchmark/benchmark.h>

#include "pipeline/avatar/avatar_builder.h"
#include "pipeline/avatar/avatar_renderer.h"
#include "pipeline/avatar/blendshape_mixer.h"
#include "pipeline/avatar/default_avatars.h"

using namespace facekiosk::pipeline;

namespace {

double processCpuSeconds()
{
	timespec t{};
	clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
	return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

const Avatar &ada()
{
	static const Avatar kAda = *buildDefaultAvatar("ada");
	return kAda;
}

/* 67 blendshapes (the paper's count: the 53 templates, then the first 14 again) on a head of about 10k vertices,
 * including the one factorisation; the argument is the thread count. */
void BM_Generate67(benchmark::State &state)
{
	HeadStyle s = humanHeadStyle();
	s.rows = 88; /* 10 159 vertices with the eyes, teeth and neck (session 4; 10 351 before) */
	s.columns = 92;
	ProceduralHead h = makeProceduralHead(s);
	std::array<std::array<float, 3>, 68> lm;
	for (size_t i = 0; i < 68; ++i)
		lm[i] = h.mesh.positions[h.landmarks[i]];
	const auto &templates = defaultControlTemplates();
	std::vector<std::array<std::array<float, 3>, 68>> controls;
	for (size_t k = 0; k < 67; ++k)
		controls.push_back(controlDisplacements(templates[k % templates.size()], lm));
	std::vector<std::vector<std::array<float, 3>>> deltas;
	const int threads = static_cast<int>(state.range(0));
	size_t solves = 0;
	double processCpuS = 0;
	for (auto _ : state) {
		const double cpu0 = processCpuSeconds();
		std::string error;
		auto g = BlendshapeGenerator::create(h.mesh, h.landmarks, GeneratorOptions{}, &error);
		if (g->generateBatch(controls, deltas, threads) < 0)
			state.SkipWithError("generate failed");
		benchmark::DoNotOptimize(deltas.data());
		solves = g->solveCount();
		processCpuS += processCpuSeconds() - cpu0;
	}
	state.counters["vertices"] = static_cast<double>(h.mesh.positions.size());
	state.counters["solves"] = static_cast<double>(solves);
	/* All threads' CPU: what the wall time would be on an idle machine with one core per thread, summed. */
	state.counters["processCpuS"] = processCpuS / static_cast<double>(state.iterations());
}
BENCHMARK(BM_Generate67)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();

BlendshapeWeights someWeights(int frame)
{
	BlendshapeWeights w{};
	for (size_t i = 0; i < w.size(); ++i)
		w[i] = 0.5f + 0.4f * static_cast<float>((i * 7 + frame) % 10) / 10.0f;
	return w;
}

/* Mixing every channel (all 53 non-zero) of the default avatar, positions and normals. */
void BM_MixAllChannels(benchmark::State &state)
{
	auto r = AvatarRenderer::create(ada(), 64, 64);
	int f = 0;
	for (auto _ : state) {
		r->setWeights(someWeights(f++));
		r->mix();
		benchmark::DoNotOptimize(r->positions().data());
	}
	state.counters["vertices"] = static_cast<double>(ada().mesh.positions.size());
	state.counters["avx2"] = BlendshapeMixer::usesAvx2() ? 1 : 0;
	state.counters["storedFloats"] = static_cast<double>(r->mixer().storedFloats());
}
BENCHMARK(BM_MixAllChannels)->Unit(benchmark::kMicrosecond);

/* 67 shapes (the paper's count: ada's 53, then the first 14 again), all non-zero, positions and
 * normals, straight on BlendshapeMixer. */
void BM_Mix67(benchmark::State &state)
{
	const Avatar &a = ada();
	BlendshapeMixer positions(a.mesh.positions), normals(a.mesh.normals);
	for (size_t k = 0; k < 67; ++k) {
		const AvatarShape &s = a.shapes[k % a.shapes.size()];
		/* Normal deltas of the same support, a quarter of the position delta: the cost, not the look. */
		std::vector<std::array<float, 3>> nd(s.deltasM.size());
		for (size_t i = 0; i < nd.size(); ++i)
			nd[i] = {0.25f * s.deltasM[i][0], 0.25f * s.deltasM[i][1], 0.25f * s.deltasM[i][2]};
		if (positions.addShape(s.vertices, s.deltasM) < 0 || normals.addShape(s.vertices, nd) < 0)
			state.SkipWithError("addShape failed");
	}
	std::vector<std::array<float, 3>> outP(a.mesh.positions.size()), outN(a.mesh.positions.size());
	std::vector<float> w(67);
	int f = 0;
	for (auto _ : state) {
		for (size_t i = 0; i < w.size(); ++i)
			w[i] = 0.5f + 0.4f * static_cast<float>((i * 7 + f) % 10) / 10.0f;
		++f;
		positions.mix(w, outP);
		normals.mix(w, outN);
		benchmark::DoNotOptimize(outP.data());
		benchmark::DoNotOptimize(outN.data());
	}
	state.counters["vertices"] = static_cast<double>(a.mesh.positions.size());
	state.counters["storedFloats"] = static_cast<double>(positions.storedFloats() + normals.storedFloats());
}
BENCHMARK(BM_Mix67)->Unit(benchmark::kMicrosecond);

/*
 * One frame: new weights and pose, mix, upload, draw, RGBA out. The third argument: 0 the default
 * (CPU mixing, back faces culled, the frame drawn in two flushed parts into the FBO and read back:
 * kAvatarRendererOptions); 1 the same with GPU mixing (vertex shader); 2 FBO + glReadPixels with one
 * draw per run; 3 the default without culling; 4 one draw per run straight into the output buffer
 * (the default until session 6).
 */
void BM_RenderFrame(benchmark::State &state)
{
	const int w = static_cast<int>(state.range(0)), h = static_cast<int>(state.range(1));
	const int mode = static_cast<int>(state.range(2));
	RendererOptions options = kAvatarRendererOptions;
	options.readBack = mode == 2;
	options.cullBackFaces = mode != 3;
	if (mode == 2 || mode == 4)
		options.drawSplits = 0;
	auto r = AvatarRenderer::create(ada(), w, h, mode == 1 ? MixMode::Gpu : MixMode::Cpu, options);
	if (!r) {
		state.SkipWithError("no renderer");
		return;
	}
	std::vector<uint8_t> rgba(static_cast<size_t>(w) * h * 4);
	int f = 0;
	const double cpu0 = processCpuSeconds();
	for (auto _ : state) {
		r->setWeights(someWeights(f));
		r->setHeadPose(0.01f * (f % 20), 0, 0, {0, 0, 0});
		++f;
		if (r->render(rgba) < 0)
			state.SkipWithError("render failed");
	}
	/* The calling thread plus llvmpipe's rasteriser threads, per frame. */
	state.counters["processCpuMs"] = 1e3 * (processCpuSeconds() - cpu0) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_RenderFrame)
	->ArgNames({"w", "h", "mode"})
	->Args({1280, 720, 0})
	->Args({640, 480, 0})
	->Args({1280, 720, 1})
	->Args({640, 480, 1})
	->Args({1280, 720, 2})
	->Args({640, 480, 2})
	->Args({1280, 720, 3})
	->Args({640, 480, 3})
	->Args({1280, 720, 4})
	->Args({640, 480, 4})
	->Unit(benchmark::kMillisecond);

/* The same frame with unchanged weights (no mixing, no upload): the draw alone, CPU-mixing mode. */
void BM_RenderStatic(benchmark::State &state)
{
	const int w = static_cast<int>(state.range(0)), h = static_cast<int>(state.range(1));
	auto r = AvatarRenderer::create(ada(), w, h);
	std::vector<uint8_t> rgba(static_cast<size_t>(w) * h * 4);
	r->setWeights(someWeights(0));
	int f = 0;
	for (auto _ : state) {
		r->setHeadPose(0.01f * (f++ % 20), 0, 0, {0, 0, 0});
		if (r->render(rgba) < 0)
			state.SkipWithError("render failed");
	}
}
BENCHMARK(BM_RenderStatic)->Args({1280, 720})->Args({640, 480})->Unit(benchmark::kMillisecond);

} /* namespace */

BENCHMARK_MAIN();
