/*
 * The shipped real clips (../shared/data/video) through `facekiosk analyze --video`, whole: it must succeed,
 * write the documented header and a row for (nearly) every frame, flagged degraded (no depth), and each clip
 * (one person) must yield exactly one track, also through occlusions and the periodic re-detection.
 */
#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "pipeline/blendshapes.h"
#include "tests/support/test_support.h"

namespace {

std::filesystem::path facekioskTool() { return facekiosk::test::buildDir() / "bin/facekiosk"; }
std::filesystem::path videoDir() { return facekiosk::test::sharedDir() / "data/video"; }

const facekiosk::test::Requirement kClips{"clips in ../shared/data/video",
					  [] { return std::filesystem::exists(videoDir() / "pyfeat/single_face.mp4"); }};
const facekiosk::test::Requirement kTool{"build/bin/facekiosk", [] { return std::filesystem::exists(facekioskTool()); }};
const facekiosk::test::Requirement kModel{"dlib's 68-point model (libdlib-data)", [] {
	return std::filesystem::exists("/usr/share/dlib/shape_predictor_68_face_landmarks.dat") ||
	       std::filesystem::exists("/usr/share/dlib/shape_predictor_68_face_landmarks.dat.bz2");
}};

std::string expectedHeader()
{
	std::string h = "frame,timestamp_us,person,selected,tx,ty,tz,yaw,pitch,roll,degraded";
	for (auto n : facekiosk::pipeline::kBlendshapeNames)
		h += "," + std::string(n);
	return h;
}

class AnalyzeVideo : public ::testing::TestWithParam<const char *>
{
};

} /* namespace */

TEST_P(AnalyzeVideo, RunsAndWritesWeights)
{
	const auto tmp = facekiosk::test::makeTempDir("analyze-video");
	const auto csv = tmp / "weights.csv", stats = tmp / "stats.json";
	const std::string cmd = facekioskTool().string() + " analyze --video " + (videoDir() / GetParam()).string() +
				" --out " + csv.string() + " --stats " + stats.string();
	ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
	std::ifstream in(csv);
	std::string header;
	ASSERT_TRUE(std::getline(in, header));
	EXPECT_EQ(header, expectedHeader());
	int rows = 0, degraded = 0, selected = 0, lastFrame = -1;
	std::set<std::string> people;
	std::string line;
	while (std::getline(in, line)) {
		std::stringstream ss(line);
		std::string cell;
		std::vector<std::string> cells;
		while (std::getline(ss, cell, ','))
			cells.push_back(cell);
		ASSERT_EQ(cells.size(), 11 + facekiosk::pipeline::kBlendshapeCount);
		++rows;
		degraded += cells[10] == "1";
		people.insert(cells[2]);
		lastFrame = std::max(lastFrame, std::stoi(cells[0]));
		selected += cells[3] == "1";
		for (size_t i = 11; i < cells.size(); ++i) {
			const double w = std::stod(cells[i]);
			EXPECT_GE(w, 0.0);
			EXPECT_LE(w, 1.0);
		}
	}
	EXPECT_GE(rows, (lastFrame + 1) * 9 / 10) << "a face in most frames";
	EXPECT_GE(lastFrame, 60);
	EXPECT_EQ(people.size(), 1u) << "one person in the clip, so one track";
	EXPECT_EQ(degraded, rows);
	EXPECT_GE(selected, rows * 9 / 10);
	std::ifstream js(stats);
	std::stringstream all;
	all << js.rdbuf();
	EXPECT_NE(all.str().find("\"stages\""), std::string::npos);
	EXPECT_NE(all.str().find("\"landmarks\""), std::string::npos);
}

INSTANTIATE_TEST_SUITE_P(Clips, AnalyzeVideo,
			 ::testing::Values("pyfeat/single_face.mp4", "pyfeat/WolfgangLanger_Pexels.mp4", "liveportrait/d3.mp4"));
