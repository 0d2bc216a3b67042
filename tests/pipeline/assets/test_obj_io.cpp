#include <fstream>

#include <gtest/gtest.h>

#include "pipeline/assets/obj_io.h"
#include "tests/support/test_support.h"

using namespace facekiosk::pipeline;

namespace {

std::filesystem::path writeText(const std::string &name, const std::string &text)
{
	const auto path = facekiosk::test::makeTempDir("obj") / name;
	std::ofstream(path) << text;
	return path;
}

} /* namespace */

TEST(ObjIo, TriangulatesQuadsAndTagsMaterials)
{
	const auto path = writeText("quad.obj", "# comment\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\n"
						"vt 0 0\nusemtl A\nf 1/1 2/1 3/1 4/1\nusemtl B\nf 1//1 2//1 -1\n");
	auto obj = readObj(path, {.scale = 2.0f});
	ASSERT_TRUE(obj);
	ASSERT_EQ(obj->mesh.positions.size(), 5u);
	EXPECT_FLOAT_EQ(obj->mesh.positions[2][0], 2.0f);
	EXPECT_FLOAT_EQ(obj->mesh.positions[4][2], 2.0f);
	ASSERT_EQ(obj->mesh.triangles.size(), 3u);
	EXPECT_EQ(obj->mesh.triangles[0], (std::array<uint32_t, 3>{0, 1, 2}));
	EXPECT_EQ(obj->mesh.triangles[1], (std::array<uint32_t, 3>{0, 2, 3}));
	EXPECT_EQ(obj->mesh.triangles[2], (std::array<uint32_t, 3>{0, 1, 4}));
	ASSERT_EQ(obj->polygonFirstTriangle, (std::vector<uint32_t>{0, 2, 3}));
	ASSERT_EQ(obj->mesh.materials.size(), 3u);
	EXPECT_EQ(obj->materialNames[obj->mesh.materials[0]], "A");
	EXPECT_EQ(obj->materialNames[obj->mesh.materials[1]], "A");
	EXPECT_EQ(obj->materialNames[obj->mesh.materials[2]], "B");
}

TEST(ObjIo, PositionsOnlySkipsFaces)
{
	const auto path = writeText("p.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n");
	auto obj = readObj(path, {.positionsOnly = true});
	ASSERT_TRUE(obj);
	EXPECT_EQ(obj->mesh.positions.size(), 3u);
	EXPECT_TRUE(obj->mesh.triangles.empty());
}

TEST(ObjIo, RejectsMalformedFiles)
{
	EXPECT_FALSE(readObj(writeText("a.obj", "v 0 0\n")));
	EXPECT_FALSE(readObj(writeText("b.obj", "v 0 0 0\nv 1 0 0\nf 1 2\n")));
	EXPECT_FALSE(readObj(writeText("c.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")));
	EXPECT_FALSE(readObj(writeText("d.obj", "v 0 0 0\nf 0 1 1\n")));
	EXPECT_FALSE(readObj("/nonexistent/x.obj"));
}

TEST(ObjIo, WriteReadRoundTrip)
{
	Mesh mesh;
	mesh.positions = {{0, 0, 0}, {0.5f, 0, 0}, {0, 0.25f, 0}, {0, 0, -1}};
	mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
	mesh.materials = {0, 1};
	computeVertexNormals(mesh.positions, mesh.triangles, mesh.normals);
	EXPECT_NEAR(mesh.normals[1][2], 1.0f, 1e-6f);
	const auto path = facekiosk::test::makeTempDir("objw") / "m.obj";
	ASSERT_EQ(writeObj(path, mesh, {"skin", "teeth"}), 0);
	auto obj = readObj(path);
	ASSERT_TRUE(obj);
	EXPECT_EQ(obj->mesh.positions, mesh.positions);
	EXPECT_EQ(obj->mesh.triangles, mesh.triangles);
	EXPECT_EQ(obj->materialNames[obj->mesh.materials[0]], "skin");
	EXPECT_EQ(obj->materialNames[obj->mesh.materials[1]], "teeth");
}
