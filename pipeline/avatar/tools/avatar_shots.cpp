/* facekiosk-avatar-shots: render the procedural heads to PNG (docs/images/avatar-*.png). */
#include <cstdio>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/avatar/procedural_head.h"
#include "pipeline/render/renderer.h"

using namespace facekiosk::pipeline;

namespace {

std::vector<cv::Mat> gSheet;

int shoot(Renderer &r, int meshId, const std::string &path, float yawRad, bool landmarks, const ProceduralHead &head)
{
	RenderParams p;
	const int ss = 2; /* supersample for the docs */
	p.camera = {480 * ss, 360 * ss, 760.0f * ss, 760.0f * ss, 240.0f * ss, 170.0f * ss, 0.1f, 10.0f};
	p.backgroundRgb = {0.16f, 0.18f, 0.22f};
	std::vector<uint8_t> rgba(p.camera.width * p.camera.height * 4);
	DrawItem it;
	it.meshId = meshId;
	float c = std::cos(yawRad), s = std::sin(yawRad);
	it.modelToCamera = {c, 0, -s, 0, 0, 1, 0, 0, s, 0, c, 0, 0, 0.015f, -0.62f, 1};
	if (r.render(p, std::span(&it, 1), {rgba, {}}) < 0)
		return 1;
	cv::Mat img(p.camera.height, p.camera.width, CV_8UC4, rgba.data()), bgr, small;
	cv::cvtColor(img, bgr, cv::COLOR_RGBA2BGR);
	if (landmarks) {
		for (uint32_t v : head.landmarks) {
			const auto &q = head.mesh.positions[v];
			float x = c * q[0] + s * q[2], y = q[1] + 0.015f, z = -s * q[0] + c * q[2] - 0.62f;
			cv::circle(bgr, {static_cast<int>(p.camera.cxPx + p.camera.fxPx * x / -z), static_cast<int>(p.camera.cyPx - p.camera.fyPx * y / -z)},
				   3, {0, 0, 255}, -1);
		}
	}
	cv::resize(bgr, small, {480, 360}, 0, 0, cv::INTER_AREA);
	gSheet.push_back(small.clone());
	return cv::imwrite(path, small) ? 0 : 1;
}

} /* namespace */

int main(int argc, char **argv)
{
	std::string out = argc > 1 ? argv[1] : ".";
	auto r = createRenderer(960, 720);
	if (!r)
		return 1;
	for (const HeadStyle &st : {humanHeadStyle(), stylisedHeadStyle()}) {
		ProceduralHead head = makeProceduralHead(st);
		std::printf("%s: %zu vertices, %zu triangles\n", st.name.c_str(), head.mesh.positions.size(), head.mesh.triangles.size());
		int id = r->addMesh(head.mesh);
		if (id < 0)
			return 1;
		shoot(*r, id, out + "/shot-" + st.name + "-front.png", 0.0f, false, head);
		shoot(*r, id, out + "/shot-" + st.name + "-side.png", 0.6f, false, head);
		shoot(*r, id, out + "/shot-" + st.name + "-landmarks.png", 0.0f, true, head);
	}
	cv::Mat rows[2], sheet;
	cv::hconcat(std::vector<cv::Mat>(gSheet.begin(), gSheet.begin() + 3), rows[0]);
	cv::hconcat(std::vector<cv::Mat>(gSheet.begin() + 3, gSheet.begin() + 6), rows[1]);
	cv::vconcat(rows, 2, sheet);
	cv::imwrite(out + "/sheet.png", sheet);
	return 0;
}
