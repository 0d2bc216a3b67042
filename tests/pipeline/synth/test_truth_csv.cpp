#include <sstream>

#include <gtest/gtest.h>

#include "pipeline/synth/scene.h"

using namespace facekiosk::pipeline;

namespace {

std::vector<std::string> split(const std::string &line)
{
	std::vector<std::string> out;
	std::stringstream ss(line);
	std::string cell;
	while (std::getline(ss, cell, ','))
		out.push_back(cell);
	return out;
}

} /* namespace */

TEST(TruthCsv, ColumnsAreExact)
{
	std::string header = truthCsvHeader();
	ASSERT_EQ(header.back(), '\n');
	header.pop_back();
	const auto cols = split(header);
	ASSERT_EQ(cols.size(), 9 + kBlendshapeCount);
	const char *fixed[] = {"frame", "timestamp_us", "person", "tx", "ty", "tz", "yaw", "pitch", "roll"};
	for (int i = 0; i < 9; ++i)
		EXPECT_EQ(cols[i], fixed[i]);
	for (std::size_t i = 0; i < kBlendshapeCount; ++i)
		EXPECT_EQ(cols[9 + i], kBlendshapeNames[i]);
	EXPECT_EQ(header.substr(0, 60), "frame,timestamp_us,person,tx,ty,tz,yaw,pitch,roll,browDown_L");
}

TEST(TruthCsv, RowsCarryTheValues)
{
	TruthRow row;
	row.frame = 12;
	row.timestampUs = 400000;
	row.person = 3;
	row.pose = {0.01, -0.02, 0.9, 25, -15, 2.5};
	row.weights[*blendshapeIndex("jawOpen")] = 0.75f;
	std::string line = truthCsvRow(row);
	ASSERT_EQ(line.back(), '\n');
	line.pop_back();
	const auto cells = split(line);
	ASSERT_EQ(cells.size(), 9 + kBlendshapeCount);
	EXPECT_EQ(cells[0], "12");
	EXPECT_EQ(cells[1], "400000");
	EXPECT_EQ(cells[2], "3");
	EXPECT_DOUBLE_EQ(std::stod(cells[3]), 0.01);
	EXPECT_DOUBLE_EQ(std::stod(cells[4]), -0.02);
	EXPECT_DOUBLE_EQ(std::stod(cells[5]), 0.9);
	EXPECT_DOUBLE_EQ(std::stod(cells[6]), 25);
	EXPECT_DOUBLE_EQ(std::stod(cells[7]), -15);
	EXPECT_DOUBLE_EQ(std::stod(cells[8]), 2.5);
	EXPECT_DOUBLE_EQ(std::stod(cells[9 + *blendshapeIndex("jawOpen")]), 0.75);
	EXPECT_DOUBLE_EQ(std::stod(cells[9]), 0.0);
}
