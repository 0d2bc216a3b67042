/* facekiosk synth end to end: a short scenario into a fakenect recording that the driver's reader reads. */
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "driver/recording/fakenect.h"
#include "pipeline/assets/ict_facekit.h"
#include "pipeline/synth/kinect_model.h"
#include "tests/support/test_support.h"

namespace {

const std::filesystem::path kFacekiosk = facekiosk::test::buildDir() / "bin" / "facekiosk";

const facekiosk::test::Requirement kIct{"ICT-FaceKit archive in ../shared/data/ict-facekit", [] {
	return std::filesystem::exists(facekiosk::pipeline::ictArchivePath(facekiosk::test::sharedDir()));
}};
const facekiosk::test::Requirement kBinary{"build/bin/facekiosk (build the facekiosk target)",
	[] { return std::filesystem::exists(kFacekiosk); }};

struct SynthRun {
	int status;
	std::string stderrText;
};

SynthRun synth(const std::string &scenarioJson, const std::filesystem::path &out,
	       const std::filesystem::path &sharedDir = facekiosk::test::sharedDir())
{
	const auto dir = facekiosk::test::makeTempDir("synthcli");
	std::ofstream(dir / "s.json") << scenarioJson;
	const std::string cmd = "FACEKIOSK_CACHE_DIR=" + (dir / "cache").string() + " " + kFacekiosk.string() +
				" synth --scenario " + (dir / "s.json").string() + " --out " + out.string() +
				" --shared-dir " + sharedDir.string() + " 2> " + (dir / "err").string();
	const int status = std::system(cmd.c_str());
	std::ifstream err(dir / "err");
	std::stringstream ss;
	ss << err.rdbuf();
	return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, ss.str()};
}

} /* namespace */

/* "head": "auto" without the shared data renders the procedural head, and says so: a render of the wrong
 * head would otherwise score as a pipeline fault. */
TEST(SynthCli, SaysWhenItFallsBackToTheProceduralHead)
{
	const auto empty = facekiosk::test::makeTempDir("synthnoshared");
	const auto out = facekiosk::test::makeTempDir("synthout") / "rec";
	const char *json = R"({"seed": 5, "duration_s": 0.1, "fps": 30, "people": [{"id": 1, "keyframes": [{"t": 0, "pose": {"z": 0.9}}]}]})";
	const SynthRun run = synth(json, out, empty);
	ASSERT_EQ(run.status, 0) << run.stderrText;
	EXPECT_NE(run.stderrText.find("rendering the procedural head"), std::string::npos) << run.stderrText;
	EXPECT_TRUE(std::filesystem::exists(out / "truth.csv"));
	/* Asked for by name, it is no surprise. */
	const auto out2 = facekiosk::test::makeTempDir("synthout") / "rec";
	const SynthRun named = synth(R"({"head": "procedural", "seed": 5, "duration_s": 0.1, "fps": 30, "people": [{"id": 1, "keyframes": [{"t": 0, "pose": {"z": 0.9}}]}]})", out2, empty);
	ASSERT_EQ(named.status, 0) << named.stderrText;
	EXPECT_EQ(named.stderrText.find("procedural head"), std::string::npos) << named.stderrText;
}

TEST(SynthCli, WritesARecordingAndTruth)
{
	const auto out = facekiosk::test::makeTempDir("synthout") / "rec";
	const SynthRun run = synth(R"({"seed": 5, "duration_s": 0.2, "fps": 30, "people": [
		{"id": 1, "keyframes": [{"t": 0, "pose": {"z": 0.9}}, {"t": 0.2, "weights": {"jawOpen": 1}}]},
		{"id": 2, "enter_s": 0.1, "keyframes": [{"t": 0, "pose": {"x": 0.3, "z": 1.2}}]}]})", out);
	ASSERT_EQ(run.status, 0) << run.stderrText;

	auto reader = facekiosk::driver::FakenectReader::open(out);
	ASSERT_TRUE(reader);
	int depth = 0, rgb = 0;
	std::vector<uint16_t> d(640 * 480);
	for (const auto &e : reader->entries()) {
		if (e.type == facekiosk::driver::SampleType::Depth) {
			EXPECT_EQ(e.timestamp60MHz, static_cast<uint32_t>(depth) * 2000000u);
			ASSERT_EQ(reader->readDepth(e, d), 0);
			/* The head is there (valid raw values near the centre), the corner is empty. */
			EXPECT_NE(d[240 * 640 + 320], facekiosk::pipeline::kKinectRawNoValue);
			EXPECT_EQ(d[0], facekiosk::pipeline::kKinectRawNoValue);
			++depth;
		} else if (e.type == facekiosk::driver::SampleType::Rgb) {
			++rgb;
		}
	}
	EXPECT_EQ(depth, 6);
	EXPECT_EQ(rgb, 6);
	EXPECT_FALSE(std::filesystem::exists(out / "device.json"));

	std::ifstream truth(out / "truth.csv");
	std::string line;
	std::vector<std::string> lines;
	while (std::getline(truth, line))
		lines.push_back(line);
	/* Header, 6 rows for person 1, 3 for person 2 (from t = 0.1 s, frame 3). */
	ASSERT_EQ(lines.size(), 1u + 6u + 3u);
	EXPECT_EQ(lines[0].rfind("frame,timestamp_us,person,tx,ty,tz,yaw,pitch,roll,browDown_L,", 0), 0u);
	EXPECT_EQ(lines[1].rfind("0,0,1,", 0), 0u);
	EXPECT_EQ(lines.back().rfind("5,166666,2,0.300000,", 0), 0u) << lines.back();
}

TEST(SynthCli, BadScenarioNamesTheKey)
{
	const auto out = facekiosk::test::makeTempDir("synthbad") / "rec";
	const SynthRun run = synth(R"({"duration_s": 1, "people": [{"id": 1, "keyframes": [{"t": 0, "pose": {"yaw": "x"}}]}]})", out);
	EXPECT_EQ(run.status, 2);
	EXPECT_NE(run.stderrText.find("people[0].keyframes[0].pose.yaw: expected a number"), std::string::npos)
		<< run.stderrText;
	EXPECT_FALSE(std::filesystem::exists(out / "INDEX.txt"));
}
