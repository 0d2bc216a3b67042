/*
 * Golden images: the default avatars rendered as docs/images shows them (front, three-quarter and
 * an expression) compared with PNGs in tests/pipeline/avatar/golden/, with a tolerance, because
 * llvmpipe's output can differ slightly between CPUs. A deliberate change of the looks updates the
 * goldens: FACEKIOSK_UPDATE_GOLDEN=1 build/tests/avatar-golden rewrites them in the source tree.
 * Label render.
 */
#include <cstdlib>
#include <filesystem>
#include <ostream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/avatar/avatar_renderer.h"
#include "pipeline/avatar/default_avatars.h"
#include "tests/support/test_support.h"

namespace facekiosk::pipeline {
namespace {

/* Rendered at twice the size and averaged down, as facekiosk-avatar-shots does: single pixels on
 * silhouettes differ less. */
constexpr int kW = 240, kH = 180, kSuper = 2;

struct Shot {
	const char *file;
	const char *avatar;
	float yawRad;
	std::vector<std::pair<const char *, float>> weights;
};

[[maybe_unused]] void PrintTo(const Shot &shot, std::ostream *os)
{
	*os << shot.file;
}

cv::Mat render(const Avatar &avatar, const Shot &shot)
{
	auto r = AvatarRenderer::create(avatar, kW * kSuper, kH * kSuper);
	if (!r)
		return {};
	r->setBackground({0.16f, 0.18f, 0.22f});
	BlendshapeWeights w{};
	for (const auto &[name, value] : shot.weights)
		w[*blendshapeIndex(name)] = value;
	r->setWeights(w);
	r->setHeadPose(shot.yawRad, 0, 0, {0, 0, 0});
	std::vector<uint8_t> rgba(kW * kSuper * kH * kSuper * 4);
	if (r->render(rgba) != 0)
		return {};
	cv::Mat img(kH * kSuper, kW * kSuper, CV_8UC4, rgba.data()), bgr, small;
	cv::cvtColor(img, bgr, cv::COLOR_RGBA2BGR);
	cv::resize(bgr, small, {kW, kH}, 0, 0, cv::INTER_AREA);
	return small;
}

class Golden : public ::testing::TestWithParam<Shot>
{
};

TEST_P(Golden, MatchesWithinTolerance)
{
	const Shot &shot = GetParam();
	static const Avatar kAda = *buildDefaultAvatar("ada");
	static const Avatar kPip = *buildDefaultAvatar("pip");
	cv::Mat actual = render(std::string(shot.avatar) == "ada" ? kAda : kPip, shot);
	ASSERT_FALSE(actual.empty());
	const std::filesystem::path golden = test::sourceDir() / "tests/pipeline/avatar/golden" / shot.file;
	if (const char *u = std::getenv("FACEKIOSK_UPDATE_GOLDEN"); u && std::string(u) == "1") {
		ASSERT_TRUE(cv::imwrite(golden.string(), actual));
		GTEST_SKIP() << "rewrote " << golden;
	}
	cv::Mat expected = cv::imread(golden.string(), cv::IMREAD_COLOR);
	ASSERT_FALSE(expected.empty()) << "cannot read " << golden;
	ASSERT_EQ(expected.size(), actual.size());
	cv::Mat diff, maxDiff;
	cv::absdiff(expected, actual, diff);
	cv::Mat channels[3];
	cv::split(diff, channels);
	cv::max(channels[0], channels[1], maxDiff);
	cv::max(maxDiff, channels[2], maxDiff);
	const double meanLevels = cv::mean(diff)[0] / 3 + cv::mean(diff)[1] / 3 + cv::mean(diff)[2] / 3;
	const double farFraction = cv::countNonZero(maxDiff > 32) / static_cast<double>(kW * kH);
	const std::filesystem::path out = test::makeTempDir("golden") / shot.file;
	/* Tolerance: llvmpipe on another CPU moves edges by a fraction of a pixel (a few far pixels on
	 * the silhouettes and lid lines), a change of the looks moves whole regions. */
	EXPECT_LT(meanLevels, 1.5) << shot.file << ": mean difference in levels; this render: " << out;
	EXPECT_LT(farFraction, 0.004) << shot.file << ": pixels more than 32 levels off; this render: " << out;
	if (HasFailure())
		cv::imwrite(out.string(), actual);
}

INSTANTIATE_TEST_SUITE_P(
	DefaultAvatars, Golden,
	::testing::Values(Shot{"ada-neutral.png", "ada", 0.0f, {}}, Shot{"ada-threequarter.png", "ada", 0.62f, {}},
			  Shot{"ada-smile-jaw.png", "ada", -0.3f, {{"mouthSmile_L", 1.0f}, {"mouthSmile_R", 1.0f}, {"jawOpen", 0.3f}, {"eyeBlink_R", 1.0f}}},
			  Shot{"pip-neutral.png", "pip", 0.0f, {}},
			  Shot{"pip-browraise.png", "pip", 0.3f, {{"browInnerUp_L", 1.0f}, {"browInnerUp_R", 1.0f}, {"browOuterUp_L", 1.0f}, {"browOuterUp_R", 1.0f}}}),
	[](const ::testing::TestParamInfo<Shot> &p) {
		std::string n = p.param.file;
		n = n.substr(0, n.find('.'));
		for (char &c : n)
			if (c == '-')
				c = '_';
		return n;
	});

} /* namespace */
} /* namespace facekiosk::pipeline */
