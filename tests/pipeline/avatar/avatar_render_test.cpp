/* The default avatars rendered: dlib finds the human head, expressions change the right regions,
 * mirror flips, and a frame allocates nothing. Label render. */
#include <cmath>

#include <dlib/image_processing/frontal_face_detector.h>
#include <gtest/gtest.h>

#include "pipeline/avatar/avatar_renderer.h"
#include "pipeline/avatar/default_avatars.h"
#include "pipeline/render/materials.h"
#include "tests/support/alloc_counter.h"

namespace facekiosk::pipeline {
namespace {

constexpr int kW = 640, kH = 480;

const Avatar &ada()
{
	static const Avatar kAda = *buildDefaultAvatar("ada");
	return kAda;
}

std::array<float, 2> project(AvatarRenderer &r, uint32_t landmark)
{
	const auto &m = r.modelToCamera();
	const auto &p = r.positions()[r.landmarks()[landmark]];
	float x = m[0] * p[0] + m[4] * p[1] + m[8] * p[2] + m[12];
	float y = m[1] * p[0] + m[5] * p[1] + m[9] * p[2] + m[13];
	float z = m[2] * p[0] + m[6] * p[1] + m[10] * p[2] + m[14];
	const CameraIntrinsics &c = r.params().camera;
	return {c.cxPx + c.fxPx * x / -z, c.cyPx - c.fyPx * y / -z};
}

double meanLuma(const std::vector<uint8_t> &rgba, std::array<float, 2> centre, int half)
{
	double s = 0;
	int n = 0;
	for (int y = static_cast<int>(centre[1]) - half; y <= static_cast<int>(centre[1]) + half; ++y)
		for (int x = static_cast<int>(centre[0]) - half; x <= static_cast<int>(centre[0]) + half; ++x) {
			const uint8_t *p = &rgba[(y * kW + x) * 4];
			s += 0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2];
			++n;
		}
	return s / n;
}

TEST(AvatarRender, DlibFindsTheHumanHead)
{
	auto r = AvatarRenderer::create(ada(), kW, kH);
	ASSERT_NE(r, nullptr);
	/* The synthetic visitor's framing: the head smaller in the frame, as in front of a Kinect. */
	r->params().camera.fxPx = r->params().camera.fyPx = 525.0f;
	r->setHeadPose(0, 0, 0, {0, 0, 0.0f});
	std::vector<uint8_t> rgba(kW * kH * 4);
	ASSERT_EQ(r->render(rgba), 0);
	dlib::array2d<dlib::rgb_pixel> img(kH, kW);
	for (int y = 0; y < kH; ++y)
		for (int x = 0; x < kW; ++x) {
			const uint8_t *p = &rgba[(y * kW + x) * 4];
			img[y][x] = dlib::rgb_pixel(p[0], p[1], p[2]);
		}
	dlib::frontal_face_detector detector = dlib::get_frontal_face_detector();
	std::vector<dlib::rectangle> faces = detector(img);
	ASSERT_EQ(faces.size(), 1u) << "dlib's HOG detector must find the procedural head";
	auto nose = project(*r, 30);
	EXPECT_TRUE(faces[0].contains(dlib::point(static_cast<long>(nose[0]), static_cast<long>(nose[1]))));
	auto le = project(*r, 36), re = project(*r, 45);
	EXPECT_GT(faces[0].width(), 1.2 * (re[0] - le[0])) << "the box spans the face";
}

TEST(AvatarRender, ExpressionsChangeTheirRegions)
{
	auto r = AvatarRenderer::create(ada(), kW, kH);
	ASSERT_NE(r, nullptr);
	std::vector<uint8_t> neutral(kW * kH * 4), shaped(kW * kH * 4);
	ASSERT_EQ(r->render(neutral), 0);
	auto forehead = project(*r, 27);
	forehead[1] -= 60;

	BlendshapeWeights w{};
	w[*blendshapeIndex("jawOpen")] = 1.0f;
	r->setWeights(w);
	ASSERT_EQ(r->render(shaped), 0);
	auto mouthOpen = project(*r, 62);
	mouthOpen[1] += 0.5f * (project(*r, 66)[1] - mouthOpen[1]);
	/* The open mouth shows its dark interior where the closed one showed lip; the forehead does not
	 * change. (Compared at the open mouth's centre: the closed mouth's own centre lies on the dark
	 * line where the lips meet.) */
	EXPECT_LT(meanLuma(shaped, mouthOpen, 4), meanLuma(neutral, mouthOpen, 4) - 40);
	EXPECT_NEAR(meanLuma(shaped, forehead, 10), meanLuma(neutral, forehead, 10), 2.0);

	/* A blink covers the iris and pupil with the lid: the eye centre brightens to skin. */
	w = {};
	r->setWeights(w);
	ASSERT_EQ(r->render(neutral), 0);
	auto eye = project(*r, 37);
	eye[1] = 0.5f * (project(*r, 37)[1] + project(*r, 41)[1]);
	eye[0] = 0.5f * (project(*r, 37)[0] + project(*r, 38)[0]);
	w[*blendshapeIndex("eyeBlink_L")] = 1.0f;
	w[*blendshapeIndex("eyeBlink_R")] = 1.0f;
	r->setWeights(w);
	ASSERT_EQ(r->render(shaped), 0);
	EXPECT_GT(meanLuma(shaped, eye, 2), meanLuma(neutral, eye, 2) + 30);

	/* A smile lifts the mouth corners. */
	w = {};
	w[*blendshapeIndex("mouthSmile_L")] = 1.0f;
	w[*blendshapeIndex("mouthSmile_R")] = 1.0f;
	float cornerBefore = project(*r, 54)[1];
	r->setWeights(w);
	r->mix();
	EXPECT_LT(project(*r, 54)[1], cornerBefore - 3.0f) << "image y decreases upwards";
}

double meanAbsDiff(const std::vector<uint8_t> &a, const std::vector<uint8_t> &b)
{
	double d = 0;
	for (size_t i = 0; i < a.size(); ++i)
		d += std::abs(a[i] - b[i]);
	return d / static_cast<double>(a.size());
}

BlendshapeWeights expression()
{
	BlendshapeWeights w{};
	w[*blendshapeIndex("jawOpen")] = 0.7f;
	w[*blendshapeIndex("mouthSmile_L")] = 0.8f;
	w[*blendshapeIndex("eyeBlink_R")] = 0.6f;
	w[*blendshapeIndex("browInnerUp_L")] = 1.0f;
	return w;
}

TEST(AvatarRender, GpuMixingAndReadBackMatchTheDefaultPath)
{
	auto cpu = AvatarRenderer::create(ada(), kW, kH);
	auto gpu = AvatarRenderer::create(ada(), kW, kH, MixMode::Gpu);
	RendererOptions readBack = kAvatarRendererOptions;
	readBack.readBack = true;
	readBack.drawSplits = 0;
	auto fbo = AvatarRenderer::create(ada(), kW, kH, MixMode::Cpu, readBack);
	auto twoSided = AvatarRenderer::create(ada(), kW, kH, MixMode::Cpu, RendererOptions{});
	/* One draw per run straight into the output buffer: the default before the split draws. */
	RendererOptions oneDraw = kAvatarRendererOptions;
	oneDraw.drawSplits = 0;
	auto direct = AvatarRenderer::create(ada(), kW, kH, MixMode::Cpu, oneDraw);
	ASSERT_TRUE(cpu && gpu && fbo && twoSided && direct);
	std::vector<uint8_t> a(kW * kH * 4), b(kW * kH * 4), c(kW * kH * 4), d(kW * kH * 4), e(kW * kH * 4);
	std::vector<uint8_t> neutral(kW * kH * 4);
	ASSERT_EQ(cpu->render(neutral), 0);
	for (bool mirror : {false, true}) {
		for (AvatarRenderer *r : {cpu.get(), gpu.get(), fbo.get(), twoSided.get(), direct.get()}) {
			r->setWeights(expression());
			r->setHeadPose(mirror ? -0.4f : 0.2f, -0.05f, 0.03f, {0, 0, 0});
			r->setMirror(mirror);
		}
		ASSERT_EQ(cpu->render(a), 0);
		ASSERT_EQ(gpu->render(b), 0);
		ASSERT_EQ(fbo->render(c), 0);
		ASSERT_EQ(twoSided->render(d), 0);
		ASSERT_EQ(direct->render(e), 0);
		const double change = meanAbsDiff(a, neutral);
		EXPECT_GT(change, 2.0) << "the expression and pose change the picture";
		EXPECT_LT(meanAbsDiff(a, b), 0.05 * change) << "GPU mixing draws what CPU mixing draws";
		EXPECT_LT(meanAbsDiff(a, c), 0.01) << "split draws = one draw per run, FBO + glReadPixels";
		EXPECT_LT(meanAbsDiff(a, e), 0.01) << "split draws = one draw per run straight into the buffer";
		/* Culling back faces hides nothing that shows: every one-sided surface faces outwards. */
		EXPECT_LT(meanAbsDiff(a, d), 0.01) << "mirror " << mirror;
	}
	/* The GPU path leaves positions() to mix() on request: asked, it agrees with the CPU mixer. */
	gpu->mix();
	cpu->mix();
	EXPECT_EQ(std::vector(gpu->positions().begin(), gpu->positions().end()),
		  std::vector(cpu->positions().begin(), cpu->positions().end()));
}

/* The mean position of one eye's pupil vertices (x > 0: the subject's left). */
std::array<double, 3> pupilCentre(const AvatarRenderer &r, bool left)
{
	const Mesh &m = ada().mesh;
	std::array<double, 3> c{0, 0, 0};
	int n = 0;
	for (size_t t = 0; t < m.triangles.size(); ++t) {
		if (m.materials[t] != static_cast<uint8_t>(Material::Pupil))
			continue;
		for (uint32_t v : m.triangles[t]) {
			if ((m.positions[v][0] > 0) != left)
				continue;
			for (int k = 0; k < 3; ++k)
				c[k] += r.positions()[v][k];
			++n;
		}
	}
	for (double &x : c)
		x /= std::max(n, 1);
	return c;
}

TEST(AvatarRender, EyeLookTurnsTheEyeballs)
{
	auto r = AvatarRenderer::create(ada(), 64, 64);
	ASSERT_NE(r, nullptr);
	r->mix();
	const auto left0 = pupilCentre(*r, true), right0 = pupilCentre(*r, false);
	struct Case {
		const char *shape;
		bool left;
		int axis;
		double sign;
	};
	/* Mesh frame: x the subject's left, y up. Out turns the left eye to +x, the right eye to -x. */
	const Case cases[] = {{"eyeLookUp_L", true, 1, 1}, {"eyeLookDown_R", false, 1, -1}, {"eyeLookOut_L", true, 0, 1},
			      {"eyeLookIn_L", true, 0, -1}, {"eyeLookOut_R", false, 0, -1}, {"eyeLookIn_R", false, 0, 1}};
	for (const Case &c : cases) {
		BlendshapeWeights w{};
		w[*blendshapeIndex(c.shape)] = 1.0f;
		r->setWeights(w);
		r->mix();
		const auto moved = pupilCentre(*r, c.left), other = pupilCentre(*r, !c.left);
		const auto &before = c.left ? left0 : right0, &otherBefore = c.left ? right0 : left0;
		/* 25-30 degrees on a 12 mm eyeball: the pupil travels about 5 mm. */
		EXPECT_GT(c.sign * (moved[c.axis] - before[c.axis]), 0.004) << c.shape;
		EXPECT_NEAR(other[c.axis], otherBefore[c.axis], 1e-6) << c.shape << " leaves the other eye alone";
	}
}

TEST(AvatarRender, MirrorFlipsAndFramesDoNotAllocate)
{
	auto r = AvatarRenderer::create(ada(), kW, kH);
	ASSERT_NE(r, nullptr);
	std::vector<uint8_t> a(kW * kH * 4), b(kW * kH * 4);
	r->setHeadPose(0.3f, 0.1f, 0.05f, {0.01f, 0, 0});
	ASSERT_EQ(r->render(a), 0);
	r->setMirror(true);
	ASSERT_EQ(r->render(b), 0);
	double diff = 0;
	for (int y = 0; y < kH; ++y)
		for (int x = 0; x < kW; ++x)
			for (int k = 0; k < 3; ++k)
				diff += std::abs(a[(y * kW + x) * 4 + k] - b[(y * kW + (kW - 1 - x)) * 4 + k]);
	EXPECT_LT(diff / (kW * kH * 3), 1.5);

	BlendshapeWeights w{};
	test::AllocCounter counter;
	for (int f = 0; f < 5; ++f) {
		w[*blendshapeIndex("jawOpen")] = 0.2f * f;
		w[*blendshapeIndex("mouthSmile_L")] = 0.1f * f;
		r->setWeights(w);
		r->setHeadPose(0.05f * f, 0, 0, {0, 0, 0});
		ASSERT_EQ(r->render(a), 0);
	}
	EXPECT_EQ(counter.count(), 0u);

	auto gpu = AvatarRenderer::create(ada(), kW, kH, MixMode::Gpu);
	ASSERT_NE(gpu, nullptr);
	ASSERT_EQ(gpu->render(a), 0);
	test::AllocCounter gpuCounter;
	for (int f = 0; f < 3; ++f) {
		w[*blendshapeIndex("jawOpen")] = 0.3f * f;
		gpu->setWeights(w);
		ASSERT_EQ(gpu->render(a), 0);
	}
	EXPECT_EQ(gpuCounter.count(), 0u) << "GPU mixing";
}

} /* namespace */
} /* namespace facekiosk::pipeline */
