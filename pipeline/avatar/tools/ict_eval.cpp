/*
 * facekiosk-ict-eval: the paper's claim, measured on ICT-FaceKit. For each of the 53 artist shapes,
 * the displacements of its 68 landmark vertices drive the generator on the ICT neutral mesh; the
 * result is compared vertex by vertex with the artist shape over the face area (vertices 0..9408):
 * RMS and maximum error in mm, for the AOI-constrained Laplacian, the plain Laplacian with
 * least-squares constraints (the paper's baseline) and the plain Laplacian with exact constraints.
 *
 *   facekiosk-ict-eval [--shared DIR] [--markdown FILE] [--csv FILE] [--images DIR] [--iterations N]
 */
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/assets/ict_facekit.h"
#include "pipeline/assets/obj_io.h"
#include "pipeline/avatar/blendshape_generator.h"
#include "pipeline/render/renderer.h"

using namespace facekiosk::pipeline;

namespace {

struct Error {
	double rmsMm = 0, maxMm = 0;
};

Error compare(const std::vector<std::array<float, 3>> &generated, const std::vector<std::array<float, 3>> &artist, uint32_t first,
	      uint32_t count)
{
	double sum = 0, mx = 0;
	for (uint32_t v = first; v < first + count; ++v) {
		double e = std::hypot(generated[v][0] - artist[v][0], generated[v][1] - artist[v][1], generated[v][2] - artist[v][2]);
		sum += e * e;
		mx = std::max(mx, e);
	}
	return {1000.0 * std::sqrt(sum / count), 1000.0 * mx};
}

cv::Mat renderPanel(Renderer &r, int id, const Mesh &neutral, const std::vector<std::array<float, 3>> &delta, const char *label)
{
	std::vector<std::array<float, 3>> pos = neutral.positions, normals;
	for (size_t v = 0; v < pos.size(); ++v)
		for (int k = 0; k < 3; ++k)
			pos[v][k] += delta[v][k];
	computeVertexNormals(pos, neutral.triangles, normals);
	if (r.updateVertices(id, pos, normals) < 0)
		return {};
	RenderParams p;
	p.keyLightDir = kPortraitKeyLightDir; /* as the avatars are lit */
	p.lightWeights = kPortraitLightWeights;
	const int w = 190 * 2, h = 230 * 2;
	p.camera = {w, h, 1070.0f, 1070.0f, w / 2.0f, h / 2.0f, 0.1f, 10.0f};
	p.backgroundRgb = {0.16f, 0.18f, 0.22f};
	DrawItem it;
	it.meshId = id;
	it.modelToCamera[13] = -0.005f;
	it.modelToCamera[14] = -0.62f;
	std::vector<uint8_t> rgba(w * h * 4);
	if (r.render(p, std::span(&it, 1), {rgba, {}}) < 0)
		return {};
	cv::Mat img(h, w, CV_8UC4, rgba.data()), bgr, small;
	cv::cvtColor(img, bgr, cv::COLOR_RGBA2BGR);
	cv::resize(bgr, small, {w / 2, h / 2}, 0, 0, cv::INTER_AREA);
	cv::putText(small, label, {6, 16}, cv::FONT_HERSHEY_SIMPLEX, 0.42, {230, 230, 230}, 1, cv::LINE_AA);
	return small;
}

} /* namespace */

int main(int argc, char **argv)
{
	std::string shared = std::getenv("FACEKIOSK_SHARED_DIR") ? std::getenv("FACEKIOSK_SHARED_DIR") : "../shared";
	std::string markdown, csv, images;
	GeneratorOptions aoi;
	for (int i = 1; i < argc; ++i) {
		auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
		if (!std::strcmp(argv[i], "--shared"))
			shared = next();
		else if (!std::strcmp(argv[i], "--markdown"))
			markdown = next();
		else if (!std::strcmp(argv[i], "--csv"))
			csv = next();
		else if (!std::strcmp(argv[i], "--images"))
			images = next();
		else if (!std::strcmp(argv[i], "--iterations"))
			aoi.iterations = std::atoi(next().c_str());
		else {
			std::fprintf(stderr, "usage: facekiosk-ict-eval [--shared DIR] [--markdown FILE] [--csv FILE] [--images DIR] [--iterations N]\n");
			return 2;
		}
	}
	auto archive = ictArchivePath(shared);
	if (!std::filesystem::exists(archive)) {
		std::fprintf(stderr, "SKIP: missing ICT-FaceKit archive %s\n", archive.c_str());
		return 77;
	}
	auto ict = loadIctFaceKit(archive);
	if (!ict)
		return 1;
	const Mesh &neutral = ict->neutral;
	const IctSubMesh &face = kIctSubMeshes[0];

	GeneratorOptions lsq;
	lsq.method = DeformMethod::Laplacian;
	lsq.softConstraints = true;
	GeneratorOptions hard;
	hard.method = DeformMethod::Laplacian;
	hard.softConstraints = false;
	std::string error;
	auto t0 = std::chrono::steady_clock::now();
	auto gAoi = BlendshapeGenerator::create(neutral, ict->landmarkVertices, aoi, &error);
	auto gLsq = gAoi ? BlendshapeGenerator::create(neutral, ict->landmarkVertices, lsq, &error) : nullptr;
	auto gHard = gLsq ? BlendshapeGenerator::create(neutral, ict->landmarkVertices, hard, &error) : nullptr;
	if (!gHard) {
		std::fprintf(stderr, "facekiosk-ict-eval: the ICT neutral mesh: %s\n", error.c_str());
		return 1;
	}
	auto t1 = std::chrono::steady_clock::now();

	std::unique_ptr<Renderer> renderer;
	int meshId = -1;
	if (!images.empty()) {
		renderer = createRenderer(480, 600);
		if (!renderer || (meshId = renderer->addMesh(neutral)) < 0)
			return 1;
	}
	const char *pictured[] = {"jawOpen", "mouthSmile_L", "eyeBlink_L", "browInnerUp_L", "mouthPucker", "browDown_L"};

	std::string table = "| shape | artist motion RMS / max (mm) | AOI RMS / max (mm) | Laplacian LSQ RMS / max (mm) | Laplacian exact RMS / max (mm) |\n"
			    "| --- | --- | --- | --- | --- |\n";
	std::string rows = "shape,artist_rms_mm,artist_max_mm,aoi_rms_mm,aoi_max_mm,lsq_rms_mm,lsq_max_mm,exact_rms_mm,exact_max_mm\n";
	double sum[4] = {0, 0, 0, 0}, sumMax[4] = {0, 0, 0, 0};
	int aoiBetter = 0;
	std::vector<std::array<float, 3>> zero(neutral.positions.size(), {0, 0, 0}), dAoi, dLsq, dHard;
	for (size_t s = 0; s < kBlendshapeCount; ++s) {
		const std::vector<std::array<float, 3>> artist = ict->denseDelta(s);
		std::array<std::array<float, 3>, 68> control;
		for (size_t i = 0; i < 68; ++i)
			control[i] = artist[ict->landmarkVertices[i]];
		if (gAoi->generate(control, dAoi) < 0 || gLsq->generate(control, dLsq) < 0 || gHard->generate(control, dHard) < 0)
			return 1;
		Error e[4] = {compare(zero, artist, face.firstVertex, face.vertexCount),
			      compare(dAoi, artist, face.firstVertex, face.vertexCount),
			      compare(dLsq, artist, face.firstVertex, face.vertexCount),
			      compare(dHard, artist, face.firstVertex, face.vertexCount)};
		char line[512];
		std::snprintf(line, sizeof(line), "| %s | %.2f / %.2f | %.2f / %.2f | %.2f / %.2f | %.2f / %.2f |\n",
			      std::string(kBlendshapeNames[s]).c_str(), e[0].rmsMm, e[0].maxMm, e[1].rmsMm, e[1].maxMm, e[2].rmsMm,
			      e[2].maxMm, e[3].rmsMm, e[3].maxMm);
		table += line;
		std::snprintf(line, sizeof(line), "%s,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f\n", std::string(kBlendshapeNames[s]).c_str(),
			      e[0].rmsMm, e[0].maxMm, e[1].rmsMm, e[1].maxMm, e[2].rmsMm, e[2].maxMm, e[3].rmsMm, e[3].maxMm);
		rows += line;
		for (int k = 0; k < 4; ++k) {
			sum[k] += e[k].rmsMm;
			sumMax[k] += e[k].maxMm;
		}
		aoiBetter += e[1].rmsMm < e[2].rmsMm;
		std::fprintf(stderr, "%s", line);
		if (renderer) {
			for (const char *p : pictured) {
				if (kBlendshapeNames[s] != p)
					continue;
				std::vector<cv::Mat> panels = {renderPanel(*renderer, meshId, neutral, zero, "neutral"),
							       renderPanel(*renderer, meshId, neutral, artist, "ICT artist"),
							       renderPanel(*renderer, meshId, neutral, dAoi, "AOI Laplacian"),
							       renderPanel(*renderer, meshId, neutral, dLsq, "Laplacian LSQ")};
				cv::Mat sheet;
				cv::hconcat(panels, sheet);
				cv::imwrite(images + "/ict-" + p + ".png", sheet, {cv::IMWRITE_PNG_COMPRESSION, 9});
			}
		}
	}
	auto t2 = std::chrono::steady_clock::now();
	const double n = kBlendshapeCount;
	char summary[1024];
	std::snprintf(summary, sizeof(summary),
		      "| **mean over %zu shapes** | %.2f / %.2f | %.2f / %.2f | %.2f / %.2f | %.2f / %.2f |\n\n"
		      "AOI has the lower RMS error than the least-squares Laplacian on %d of %zu shapes. "
		      "Set-up (three factorisations) %.1f s, 53 x 3 shapes %.1f s.\n",
		      kBlendshapeCount, sum[0] / n, sumMax[0] / n, sum[1] / n, sumMax[1] / n, sum[2] / n, sumMax[2] / n,
		      sum[3] / n, sumMax[3] / n, aoiBetter, kBlendshapeCount,
		      std::chrono::duration<double>(t1 - t0).count(), std::chrono::duration<double>(t2 - t1).count());
	table += summary;
	std::fputs(table.c_str(), stdout);
	if (!markdown.empty())
		std::ofstream(markdown) << table;
	if (!csv.empty())
		std::ofstream(csv) << rows;
	return 0;
}
