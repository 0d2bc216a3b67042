/* facekiosk avatar-build on bad input: exit 1 and one line naming the file and the problem. */
#include <cstdio>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "tests/support/test_support.h"

namespace {

const facekiosk::test::Requirement kCli{"build/bin/facekiosk",
					[] { return std::filesystem::exists(facekiosk::test::buildDir() / "bin/facekiosk"); }};

int run(const std::string &args, std::string &output)
{
	std::string cmd = (facekiosk::test::buildDir() / "bin/facekiosk").string() + " avatar-build " + args + " 2>&1";
	FILE *p = popen(cmd.c_str(), "r");
	output.clear();
	char buf[512];
	while (p && fgets(buf, sizeof(buf), p))
		output += buf;
	int status = p ? pclose(p) : -1;
	return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(AvatarBuildCli, BadInputNamesFileAndProblem)
{
	auto dir = facekiosk::test::makeTempDir("avatar-cli");
	/* Two triangles and a third sharing edge 0-1: not a manifold. */
	std::ofstream(dir / "bad.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n";
	std::string idx = "[";
	for (int i = 0; i < 68; ++i)
		idx += std::to_string(i % 5) + (i < 67 ? "," : "]");
	std::ofstream(dir / "idx.json") << idx;
	std::string out;
	EXPECT_EQ(run("--mesh " + (dir / "bad.obj").string() + " --landmarks " + (dir / "idx.json").string() + " --out " +
			      (dir / "a.fkavatar").string(), out), 1);
	EXPECT_NE(out.find("bad.obj: not a manifold: edge 0-1"), std::string::npos) << out;

	std::ofstream(dir / "ok.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
	EXPECT_EQ(run("--mesh " + (dir / "ok.obj").string() + " --landmarks " + (dir / "idx.json").string() + " --out " +
			      (dir / "a.fkavatar").string(), out), 1);
	EXPECT_NE(out.find("idx.json: landmark 3 is vertex 3, out of range"), std::string::npos) << out;

	EXPECT_EQ(run("--mesh " + (dir / "ok.obj").string() + " --landmarks " + (dir / "none.json").string() + " --out x", out), 1);
	EXPECT_NE(out.find("none.json: cannot open"), std::string::npos) << out;
	EXPECT_EQ(run("--mesh " + (dir / "ok.obj").string(), out), 2);
}

} /* namespace */
