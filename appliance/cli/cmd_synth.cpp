/* facekiosk synth: render a scenario (JSON) into a fakenect recording plus truth.csv (docs/synth.md). */
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <CLI/CLI.hpp>

#include "appliance/cli/commands.h"
#include "driver/recording/fakenect.h"
#include "pipeline/assets/ict_facekit.h"
#include "pipeline/synth/scene.h"

namespace facekiosk::appliance::cli {

namespace {

namespace pl = facekiosk::pipeline;

/* Wall clock of frame 0 in the index: fixed, so that two runs of a scenario give identical recordings. */
constexpr double kWallclockBaseS = 1700000000.0;

std::unique_ptr<pl::IctFaceKit> loadHead(pl::HeadSource source, const std::filesystem::path &sharedDir)
{
	const std::filesystem::path archive = pl::ictArchivePath(sharedDir);
	const bool haveIct = std::filesystem::exists(archive);
	if (source == pl::HeadSource::Ict || (source == pl::HeadSource::Auto && haveIct)) {
		if (!haveIct) {
			std::fprintf(stderr, "facekiosk synth: the scenario asks for \"head\": \"ict\" but %s is absent "
					     "(pass --shared-dir)\n", archive.c_str());
			return nullptr;
		}
		return pl::loadIctFaceKit(archive);
	}
	/* Said even with --quiet: a render of the wrong head scores as a pipeline fault (a scenario meant for
	 * ICT-FaceKit, run from another directory, read a 31 mm pose error and closed eyes). */
	if (source == pl::HeadSource::Auto)
		std::fprintf(stderr, "facekiosk synth: no ICT-FaceKit at %s: rendering the procedural head "
				     "(--shared-dir or $FACEKIOSK_SHARED_DIR picks the data, --head procedural silences this)\n",
			     archive.c_str());
	return pl::proceduralSynthHead();
}

} /* namespace */

int synth(int argc, char **argv)
{
	CLI::App app{"Render a scenario into a fakenect-format recording (d-/r- files, INDEX.txt) plus truth.csv"};
	app.name("facekiosk synth");
	std::string scenarioPath, outDir, head;
	const char *envShared = std::getenv("FACEKIOSK_SHARED_DIR");
	std::string sharedDir = envShared && *envShared ? envShared : "../shared";
	int maxFrames = -1;
	bool quiet = false;
	app.add_option("--scenario", scenarioPath, "scenario JSON file (docs/synth.md)")->required();
	app.add_option("--out", outDir, "output recording directory (must not hold a recording already)")->required();
	app.add_option("--shared-dir", sharedDir, "reference data with data/ict-facekit (default $FACEKIOSK_SHARED_DIR or ../shared)");
	app.add_option("--head", head, "override the scenario's head: ict, procedural or auto")
		->check(CLI::IsMember({"ict", "procedural", "auto"}));
	app.add_option("--max-frames", maxFrames, "render at most this many frames (quick checks)");
	app.add_flag("--quiet", quiet, "no progress on stderr");
	try {
		app.parse(argc, argv);
	} catch (const CLI::ParseError &e) {
		return app.exit(e) == 0 ? 0 : 2;
	}

	std::string error;
	auto scenario = pl::loadScenario(scenarioPath, error);
	if (!scenario) {
		std::fprintf(stderr, "facekiosk synth: %s\n", error.c_str());
		return 2;
	}
	if (head == "ict")
		scenario->head = pl::HeadSource::Ict;
	else if (head == "procedural")
		scenario->head = pl::HeadSource::Procedural;
	else if (head == "auto")
		scenario->head = pl::HeadSource::Auto;

	auto headModel = loadHead(scenario->head, sharedDir);
	if (!headModel)
		return 1;
	auto scene = pl::SceneRenderer::create(*scenario, *headModel);
	if (!scene)
		return 1;
	auto writer = driver::FakenectWriter::create(outDir);
	if (!writer)
		return 1;
	std::ofstream truth(std::filesystem::path(outDir) / "truth.csv", std::ios::binary);
	truth << pl::truthCsvHeader();

	int frames = scenario->frameCount();
	if (maxFrames >= 0 && maxFrames < frames)
		frames = maxFrames;
	pl::SynthFrame frame;
	std::vector<pl::TruthRow> rows;
	const auto start = std::chrono::steady_clock::now();
	auto lastReport = start;
	for (int f = 0; f < frames; ++f) {
		if (scene->render(f, frame) < 0)
			return 1;
		const uint32_t ts = pl::synthTimestamp60MHz(*scenario, f);
		const double wallS = kWallclockBaseS + f / scenario->fps;
		/* fakenect order: the depth frame, then the colour frame of the same instant. */
		if (writer->writeDepth(frame.depth11, ts, wallS) < 0 || writer->writeRgb(frame.rgb, ts, wallS + 1e-3) < 0)
			return 1;
		scene->truth(f, rows);
		for (const pl::TruthRow &row : rows)
			truth << pl::truthCsvRow(row);
		const auto now = std::chrono::steady_clock::now();
		if (!quiet && (now - lastReport > std::chrono::seconds(2) || f + 1 == frames)) {
			const double elapsed = std::chrono::duration<double>(now - start).count();
			std::fprintf(stderr, "facekiosk synth: frame %d/%d (%.1f frames/s)\n", f + 1, frames,
				     (f + 1) / elapsed);
			lastReport = now;
		}
	}
	truth.flush();
	if (!truth) {
		std::fprintf(stderr, "facekiosk synth: cannot write %s/truth.csv\n", outDir.c_str());
		return 1;
	}
	return 0;
}

} /* namespace facekiosk::appliance::cli */
