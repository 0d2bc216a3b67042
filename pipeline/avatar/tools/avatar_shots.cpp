/*
 * facekiosk-avatar-shots OUTDIR: render each default avatar at neutral, in three-quarter view and at key
 * expressions (docs/images/avatar-<name>-<expression>.png, 480x360, 2x supersampled), and a contact
 * sheet per avatar (four shots a row) to SHEET-<name>.png.
 *
 *   facekiosk-avatar-shots OUTDIR [SHEET]
 */
#include <cstdio>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/avatar/avatar_renderer.h"
#include "pipeline/avatar/default_avatars.h"

using namespace facekiosk::pipeline;

namespace {

struct Expression {
	const char *name;
	std::vector<std::pair<const char *, float>> weights;
	float yawRad = 0.0f;
};

const std::vector<Expression> kExpressions = {
	{"neutral", {}},
	{"threequarter", {}, 0.62f},
	{"profile", {}, 1.45f},
	{"threequarter-smile", {{"mouthSmile_L", 1.0f}, {"mouthSmile_R", 1.0f}, {"cheekSquint_L", 0.5f}, {"cheekSquint_R", 0.5f}}, -0.62f},
	{"jawopen", {{"jawOpen", 1.0f}}},
	{"smile", {{"mouthSmile_L", 1.0f}, {"mouthSmile_R", 1.0f}, {"cheekSquint_L", 0.5f}, {"cheekSquint_R", 0.5f}}},
	{"blink", {{"eyeBlink_L", 1.0f}, {"eyeBlink_R", 1.0f}}},
	{"browraise", {{"browInnerUp_L", 1.0f}, {"browInnerUp_R", 1.0f}, {"browOuterUp_L", 1.0f}, {"browOuterUp_R", 1.0f}}},
	{"frown", {{"browDown_L", 1.0f}, {"browDown_R", 1.0f}, {"mouthFrown_L", 1.0f}, {"mouthFrown_R", 1.0f}}},
	{"surprise", {{"jawOpen", 0.45f}, {"browInnerUp_L", 1.0f}, {"browInnerUp_R", 1.0f}, {"browOuterUp_L", 0.8f},
		      {"browOuterUp_R", 0.8f}, {"eyeWide_L", 1.0f}, {"eyeWide_R", 1.0f}}},
	{"pucker", {{"mouthPucker", 1.0f}}},
	{"wink", {{"eyeBlink_L", 1.0f}, {"mouthSmile_L", 0.7f}}, 0.25f},
	{"lookleft", {{"eyeLookOut_L", 1.0f}, {"eyeLookIn_R", 1.0f}}},
	{"lookup", {{"eyeLookUp_L", 1.0f}, {"eyeLookUp_R", 1.0f}}},
};

} /* namespace */

int main(int argc, char **argv)
{
	std::string out = argc > 1 ? argv[1] : ".";
	const int ss = 2, w = 480, h = 360, perRow = 4;
	for (const std::string &name : defaultAvatarNames()) {
		auto avatar = buildDefaultAvatar(name);
		if (!avatar)
			return 1;
		auto r = AvatarRenderer::create(*avatar, w * ss, h * ss);
		if (!r)
			return 1;
		r->setBackground({0.16f, 0.18f, 0.22f});
		std::vector<uint8_t> rgba(w * ss * h * ss * 4);
		std::vector<cv::Mat> tiles;
		for (const Expression &e : kExpressions) {
			BlendshapeWeights wts{};
			for (const auto &[n, v] : e.weights)
				wts[*blendshapeIndex(n)] = v;
			r->setWeights(wts);
			r->setHeadPose(e.yawRad, 0, 0, {0, 0, 0});
			if (r->render(rgba) < 0)
				return 1;
			cv::Mat img(h * ss, w * ss, CV_8UC4, rgba.data()), bgr, small;
			cv::cvtColor(img, bgr, cv::COLOR_RGBA2BGR);
			cv::resize(bgr, small, {w, h}, 0, 0, cv::INTER_AREA);
			cv::imwrite(out + "/avatar-" + name + "-" + e.name + ".png", small);
			cv::putText(small, e.name, {8, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {230, 230, 230}, 1, cv::LINE_AA);
			tiles.push_back(small);
		}
		/* A contact sheet for looking at all renders at once (not for docs: too large). */
		if (argc > 2) {
			while (tiles.size() % perRow)
				tiles.push_back(cv::Mat::zeros(h, w, CV_8UC3));
			std::vector<cv::Mat> rows;
			for (size_t i = 0; i < tiles.size(); i += perRow) {
				cv::Mat row;
				cv::hconcat(std::vector<cv::Mat>(tiles.begin() + i, tiles.begin() + i + perRow), row);
				rows.push_back(row);
			}
			cv::Mat sheet;
			cv::vconcat(rows, sheet);
			cv::imwrite(std::string(argv[2]) + "-" + name + ".png", sheet);
		}
	}
	return 0;
}
