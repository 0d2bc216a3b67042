/* Avatar packages: round trip, and one clear error for truncated, corrupt or foreign files. */
#include <cstring>
#include <fstream>

#include <gtest/gtest.h>

#include "pipeline/avatar/avatar_package.h"
#include "tests/support/test_support.h"

namespace facekiosk::pipeline {
namespace {

Avatar sample()
{
	Avatar a;
	a.name = "tri";
	a.mesh.positions = {{0, 0, 0}, {0.1f, 0, 0}, {0, 0.1f, 0}};
	a.mesh.normals.assign(3, {0, 0, 1});
	a.mesh.colors.assign(3, {0.5f, 0.4f, 0.3f});
	a.mesh.triangles = {{0, 1, 2}};
	a.mesh.materials = {1};
	for (size_t i = 0; i < 68; ++i)
		a.landmarks[i] = static_cast<uint32_t>(i % 3);
	a.shapes = {{"jawOpen", {1, 2}, {{0, -0.01f, 0}, {0, 0.02f, 0.001f}}}, {"eyeBlink_L", {}, {}}};
	a.metadataJson = R"({"method": "aoi"})";
	return a;
}

std::vector<char> slurp(const std::filesystem::path &p)
{
	std::ifstream in(p, std::ios::binary);
	return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void spit(const std::filesystem::path &p, const std::vector<char> &b)
{
	std::ofstream(p, std::ios::binary).write(b.data(), static_cast<std::streamsize>(b.size()));
}

TEST(AvatarPackage, RoundTrip)
{
	auto dir = test::makeTempDir("package");
	Avatar a = sample();
	ASSERT_EQ(writeAvatarPackage(dir / "a.fkavatar", a), 0);
	auto b = readAvatarPackage(dir / "a.fkavatar");
	ASSERT_TRUE(b);
	EXPECT_EQ(b->name, "tri");
	EXPECT_EQ(b->mesh.positions, a.mesh.positions);
	EXPECT_EQ(b->mesh.triangles, a.mesh.triangles);
	EXPECT_EQ(b->mesh.materials, a.mesh.materials);
	EXPECT_EQ(b->landmarks, a.landmarks);
	ASSERT_EQ(b->shapes.size(), 2u);
	EXPECT_EQ(b->shapes[0].name, "jawOpen");
	EXPECT_EQ(b->shapes[0].deltasM, a.shapes[0].deltasM);
	EXPECT_EQ(b->metadataJson, a.metadataJson);
}

TEST(AvatarPackage, BadFilesGiveOneClearError)
{
	auto dir = test::makeTempDir("package-bad");
	const auto good = dir / "good.fkavatar";
	ASSERT_EQ(writeAvatarPackage(good, sample()), 0);
	const std::vector<char> bytes = slurp(good);
	std::string error;

	EXPECT_FALSE(readAvatarPackage(dir / "missing.fkavatar", &error));
	EXPECT_NE(error.find("missing.fkavatar: cannot open"), std::string::npos) << error;

	for (size_t cut : {size_t(10), size_t(40), bytes.size() - 1}) {
		spit(dir / "cut.fkavatar", {bytes.begin(), bytes.begin() + static_cast<long>(cut)});
		EXPECT_FALSE(readAvatarPackage(dir / "cut.fkavatar", &error));
		EXPECT_NE(error.find("cut.fkavatar: "), std::string::npos) << error;
		EXPECT_TRUE(error.find("truncated") != std::string::npos || error.find("shorter than the header") != std::string::npos)
			<< error;
	}

	std::vector<char> v = bytes;
	v[8] = 2; /* version 2 */
	spit(dir / "v2.fkavatar", v);
	EXPECT_FALSE(readAvatarPackage(dir / "v2.fkavatar", &error));
	EXPECT_NE(error.find("v2.fkavatar: avatar package version 2, this build reads version 1"), std::string::npos) << error;

	v = bytes;
	v[v.size() - 3] ^= 0x40;
	spit(dir / "flip.fkavatar", v);
	EXPECT_FALSE(readAvatarPackage(dir / "flip.fkavatar", &error));
	EXPECT_NE(error.find("checksum mismatch"), std::string::npos) << error;

	spit(dir / "obj.fkavatar", {'v', ' ', '0', ' ', '0', ' ', '0', '\n', 'v', ' ', '1', ' ', '0', ' ', '0', '\n', 'x', 'x', 'x', 'x',
				     'x', 'x', 'x', 'x', 'x', 'x', 'x', 'x', 'x', 'x', 'x', 'x', 'x', 'x'});
	EXPECT_FALSE(readAvatarPackage(dir / "obj.fkavatar", &error));
	EXPECT_NE(error.find("no FKAVATAR magic"), std::string::npos) << error;

	/* Every prefix of a valid package is rejected without a crash. */
	for (size_t cut = 0; cut < bytes.size(); cut += 7) {
		spit(dir / "p.fkavatar", {bytes.begin(), bytes.begin() + static_cast<long>(cut)});
		ASSERT_FALSE(readAvatarPackage(dir / "p.fkavatar"));
	}
}

} /* namespace */
} /* namespace facekiosk::pipeline */
