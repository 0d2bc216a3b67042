#include "driver/recording/fakenect.h"

#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/support/test_support.h"

namespace facekiosk::driver {
namespace {

constexpr size_t kPixels = 640 * 480;

std::string slurp(const std::filesystem::path &path)
{
	std::ifstream in(path, std::ios::binary);
	return std::string(std::istreambuf_iterator<char>(in), {});
}

void spit(const std::filesystem::path &path, const std::string &data)
{
	std::ofstream out(path, std::ios::binary);
	out << data;
}

TEST(Fakenect, WritesLibfreenectLayoutByteForByte)
{
	auto dir = test::makeTempDir("fakenect") / "rec";
	auto writer = FakenectWriter::create(dir);
	ASSERT_TRUE(writer);
	std::vector<uint16_t> depth(kPixels);
	for (size_t i = 0; i < kPixels; i++)
		depth[i] = uint16_t((i * 7) % 2048);
	std::vector<uint8_t> rgb(kPixels * 3);
	for (size_t i = 0; i < rgb.size(); i++)
		rgb[i] = uint8_t(i * 13);
	ASSERT_EQ(writer->writeDepth(depth, 3372349858u, 1294877876.123456), 0);
	ASSERT_EQ(writer->writeRgb(rgb, 3372349859u, 1294877876.2), 0);
	ASSERT_EQ(writer->writeAccel({-12, 819, 30, -20, 4}, 3372349859u, 1294877876.25), 0);
	writer.reset();

	EXPECT_EQ(slurp(dir / "INDEX.txt"), "d-1294877876.123456-3372349858.pgm\n"
					      "r-1294877876.200000-3372349859.ppm\n"
					      "a-1294877876.250000-3372349859.dump\n");
	std::string pgm = slurp(dir / "d-1294877876.123456-3372349858.pgm");
	const std::string pgmHeader = "P5 640 480 65535\n";
	ASSERT_EQ(pgm.size(), pgmHeader.size() + kPixels * 2);
	EXPECT_EQ(pgm.substr(0, pgmHeader.size()), pgmHeader);
	/* Little-endian payload, not the PGM-standard big-endian. */
	size_t p = 1000;
	EXPECT_EQ(uint8_t(pgm[pgmHeader.size() + 2 * p]), depth[p] & 0xff);
	EXPECT_EQ(uint8_t(pgm[pgmHeader.size() + 2 * p + 1]), depth[p] >> 8);
	std::string ppm = slurp(dir / "r-1294877876.200000-3372349859.ppm");
	EXPECT_EQ(ppm.substr(0, 15), "P6 640 480 255\n");
	EXPECT_EQ(ppm.size(), 15 + kPixels * 3);
	std::string accel = slurp(dir / "a-1294877876.250000-3372349859.dump");
	ASSERT_EQ(accel.size(), 12u);
	EXPECT_EQ(accel, std::string("\xf4\xff\x33\x03\x1e\x00\xec\x00\x04\x00\x00\x00", 12));
}

TEST(Fakenect, RefusesExistingIndex)
{
	auto dir = test::makeTempDir("fakenect");
	spit(dir / "INDEX.txt", "");
	EXPECT_FALSE(FakenectWriter::create(dir));
}

TEST(Fakenect, RoundTrip)
{
	auto dir = test::makeTempDir("fakenect");
	auto writer = FakenectWriter::create(dir);
	ASSERT_TRUE(writer);
	std::vector<uint16_t> depth(kPixels);
	std::vector<uint8_t> rgb(kPixels * 3);
	for (int f = 0; f < 3; f++) {
		for (size_t i = 0; i < kPixels; i++)
			depth[i] = uint16_t((i + size_t(f) * 31) % 2048);
		for (size_t i = 0; i < rgb.size(); i++)
			rgb[i] = uint8_t(i + size_t(f));
		uint32_t ts = 4294000000u + uint32_t(f) * 2000000u; /* wraps past 2^32 */
		ASSERT_EQ(writer->writeDepth(depth, ts, 100.0 + f / 30.0), 0);
		ASSERT_EQ(writer->writeRgb(rgb, ts + 1, 100.01 + f / 30.0), 0);
	}
	ASSERT_EQ(writer->writeAccel({1, 2, 3, 4, 0}, 7, 101.0), 0);
	writer.reset();

	auto reader = FakenectReader::open(dir);
	ASSERT_TRUE(reader);
	ASSERT_EQ(reader->entries().size(), 7u);
	std::vector<uint16_t> depthIn(kPixels);
	std::vector<uint8_t> rgbIn(kPixels * 3);
	const RecordingEntry &lastDepth = reader->entries()[4];
	ASSERT_EQ(lastDepth.type, SampleType::Depth);
	EXPECT_EQ(lastDepth.timestamp60MHz, 4294000000u + 4000000u);
	EXPECT_NEAR(lastDepth.wallclockS, 100.0 + 2 / 30.0, 1e-6);
	ASSERT_EQ(reader->readDepth(lastDepth, depthIn), 0);
	EXPECT_EQ(depthIn, depth);
	ASSERT_EQ(reader->readRgb(reader->entries()[5], rgbIn), 0);
	EXPECT_EQ(rgbIn, rgb);
	AccelSample accel;
	ASSERT_EQ(reader->readAccel(reader->entries()[6], &accel), 0);
	EXPECT_EQ(accel.ax, 1);
	EXPECT_EQ(accel.az, 3);
	EXPECT_EQ(accel.tiltHalfDegrees, 4);
	/* Wrong type for the call. */
	EXPECT_EQ(reader->readRgb(lastDepth, rgbIn), -EINVAL);
	EXPECT_FALSE(reader->deviceJson());
}

TEST(Fakenect, Reads2010NamesAndRejectsMalformedFiles)
{
	auto dir = test::makeTempDir("fakenect");
	std::string depth(kPixels * 2, '\0');
	depth[0] = '\x34';
	depth[1] = '\x02';
	spit(dir / "d-1290000000.5-123-614400.pgm", "P5 640 480 65535\n" + depth);
	spit(dir / "a-1290000000.6-123-30.dump", std::string("\x10\x00\x20\x00\x30\x00", 6) + std::string(24, 'x'));
	spit(dir / "d-1.0-5.pgm", "P5 640 480 255\n" + depth);     /* wrong maxval */
	spit(dir / "d-2.0-6.pgm", "P5 640 480 65535\n" + depth.substr(10)); /* truncated */
	spit(dir / "INDEX.txt", "d-1290000000.5-123-614400.pgm\n"
				"garbage line\n"
				"a-1290000000.6-123-30.dump\n"
				"d-1.0-5.pgm\r\n"
				"d-2.0-6.pgm\n");
	auto reader = FakenectReader::open(dir);
	ASSERT_TRUE(reader);
	ASSERT_EQ(reader->entries().size(), 4u);
	EXPECT_EQ(reader->entries()[0].timestamp60MHz, 123u);
	EXPECT_EQ(reader->entries()[0].fileName, "d-1290000000.5-123-614400.pgm");
	std::vector<uint16_t> out(kPixels);
	ASSERT_EQ(reader->readDepth(reader->entries()[0], out), 0);
	EXPECT_EQ(out[0], 0x234);
	AccelSample accel;
	ASSERT_EQ(reader->readAccel(reader->entries()[1], &accel), 0);
	EXPECT_EQ(accel.ay, 0x20);
	EXPECT_EQ(reader->readDepth(reader->entries()[2], out), -EPROTO);
	EXPECT_EQ(reader->entries()[2].fileName, "d-1.0-5.pgm");
	EXPECT_EQ(reader->readDepth(reader->entries()[3], out), -EPROTO);
}

TEST(Fakenect, DeviceJsonAsParsonWritesIt)
{
	Calibration cal{};
	cal.regInfo.dxCenter = 99;
	cal.regInfo.ax = -2;
	cal.regInfo.bx = -1;
	cal.regInfo.dydydyStart = 134214659;
	cal.padInfo.croppingLines = 2;
	std::string json = formatDeviceJson(cal);
	EXPECT_EQ(json.rfind("{\n    \"reg_info\": {\n        \"ax\": -2,\n        \"bx\": -1,\n", 0), 0u) << json;
	EXPECT_NE(json.find("        \"pad_info\": {\n            \"start_lines\": 0,\n"), std::string::npos);
	EXPECT_NE(json.find("\"dcmos_rcmos_distance\": 2.4000000953674316,"), std::string::npos);
	EXPECT_NE(json.find("\"dydydy_start\": 134214659,\n"), std::string::npos);
	EXPECT_NE(json.find("\n    },\n    \"const_shift\": 200\n}"), std::string::npos);
	EXPECT_EQ(json.find("dx_center"), std::string::npos); /* not saved by fakenect-record */

	auto parsed = parseDeviceJson(json);
	ASSERT_TRUE(parsed);
	EXPECT_EQ(parsed->regInfo.ax, -2);
	EXPECT_EQ(parsed->regInfo.dydydyStart, 134214659);
	EXPECT_EQ(parsed->regInfo.dxCenter, defaultCalibration().regInfo.dxCenter); /* absent: default */
	EXPECT_EQ(parsed->padInfo.croppingLines, 2);
	EXPECT_FLOAT_EQ(parsed->zeroPlane.referencePixelSizeMm, cal.zeroPlane.referencePixelSizeMm);
	EXPECT_FALSE(parseDeviceJson("{ not json"));

	auto dir = test::makeTempDir("fakenect");
	auto writer = FakenectWriter::create(dir);
	ASSERT_TRUE(writer);
	ASSERT_EQ(writer->writeDeviceJson(json), 0);
	auto reader = FakenectReader::open(dir);
	ASSERT_TRUE(reader);
	EXPECT_EQ(reader->deviceJson(), json);
}

} /* namespace */
} /* namespace facekiosk::driver */
