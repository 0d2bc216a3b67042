/*
 * facekiosk-render-frames PACKAGE W H MODE FRAMES: render FRAMES frames of an avatar package as
 * facekiosk-bench-avatar's BM_RenderFrame does (new weights and pose each frame; MODE 0 the default,
 * 3 without back-face culling), for instruction counts that do not depend on the machine's load:
 *
 *   LP_NUM_THREADS=0 valgrind --tool=callgrind --toggle-collect='facekiosk::pipeline::AvatarRenderer::render*' \
 *       build/bin/facekiosk-render-frames build/share/facekiosk/avatars/ada.fkavatar 640 480 0 20
 *
 * (the difference of two frame counts, divided by their difference, leaves out the first frame's
 * shader compilation; docs/PERFORMANCE.md). Prints the wall and process CPU time per frame.
 */
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>
#include <vector>

#include "pipeline/avatar/avatar_package.h"
#include "pipeline/avatar/avatar_renderer.h"

using namespace facekiosk::pipeline;

namespace {

double nowMs(clockid_t clock)
{
	timespec t{};
	clock_gettime(clock, &t);
	return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
}

} /* namespace */

int main(int argc, char **argv)
{
	if (argc != 6) {
		std::fprintf(stderr, "usage: facekiosk-render-frames PACKAGE W H MODE FRAMES\n");
		return 2;
	}
	std::string error;
	auto avatar = readAvatarPackage(argv[1], &error);
	if (!avatar) {
		std::fprintf(stderr, "%s\n", error.c_str());
		return 1;
	}
	const int w = std::atoi(argv[2]), h = std::atoi(argv[3]), mode = std::atoi(argv[4]), frames = std::atoi(argv[5]);
	RendererOptions options = kAvatarRendererOptions;
	options.cullBackFaces = mode != 3;
	auto r = AvatarRenderer::create(*avatar, w, h, MixMode::Cpu, options);
	if (!r || frames <= 0)
		return 1;
	std::vector<uint8_t> rgba(static_cast<size_t>(w) * h * 4);
	const double wall0 = nowMs(CLOCK_MONOTONIC), cpu0 = nowMs(CLOCK_PROCESS_CPUTIME_ID);
	for (int f = 0; f < frames; ++f) {
		/* The weights and pose of BM_RenderFrame's frame f. */
		BlendshapeWeights weights{};
		for (size_t i = 0; i < weights.size(); ++i)
			weights[i] = 0.5f + 0.4f * static_cast<float>((i * 7 + f) % 10) / 10.0f;
		r->setWeights(weights);
		r->setHeadPose(0.01f * (f % 20), 0, 0, {0, 0, 0});
		if (r->render(rgba) < 0)
			return 1;
	}
	std::printf("%d frames %dx%d mode %d: wall %.3f ms, process CPU %.3f ms per frame\n", frames, w, h, mode,
		    (nowMs(CLOCK_MONOTONIC) - wall0) / frames, (nowMs(CLOCK_PROCESS_CPUTIME_ID) - cpu0) / frames);
	return 0;
}
