/* build/bin/facekiosk-emulator as a command: lsusb sees the devices, exit status and SPEC errors. */
#include <string>
#include <sys/wait.h>

#include <gtest/gtest.h>

#include "tests/support/test_support.h"

namespace facekiosk::driver::emu {
namespace {

const test::Requirement kLsusb{"lsusb (Debian package usbutils)", [] { return test::haveProgram("lsusb"); }};

/* Runs a shell command line. \return its exit status and stdout */
std::pair<int, std::string> run(const std::string &cmd)
{
	std::string out;
	FILE *p = ::popen(cmd.c_str(), "r");
	if (!p)
		return {-1, out};
	char buf[4096];
	size_t n;
	while ((n = std::fread(buf, 1, sizeof(buf), p)) > 0)
		out.append(buf, n);
	int status = ::pclose(p);
	return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

const std::string kEmulator = EMULATOR;

TEST(EmulatorCli, LsusbSeesCameraAndMotor)
{
	auto [status, out] = run(kEmulator + " -- lsusb 2>/dev/null");
	ASSERT_EQ(status, 0);
	EXPECT_NE(out.find("Bus 001 Device 002: ID 045e:02ae Microsoft Xbox NUI Camera"), std::string::npos) << out;
	EXPECT_NE(out.find("Bus 001 Device 003: ID 045e:02b0 Microsoft Xbox NUI Motor"), std::string::npos) << out;
}

TEST(EmulatorCli, LsusbVerboseReadsDescriptorsAndStringsOverControlTransfers)
{
	auto [status, out] = run(kEmulator + " -- lsusb -v -d 045e:02ae 2>/dev/null");
	ASSERT_EQ(status, 0);
	for (const char *want : {"bcdDevice            1.0b", "iSerial                 3 A00366A08793039A",
				 "Transfer Type            Isochronous", "wMaxPacketSize     0x0bc0  2x 960 bytes",
				 "bEndpointAddress     0x82  EP 2 IN", "Self Powered"})
		EXPECT_NE(out.find(want), std::string::npos) << want << "\n" << out;
}

TEST(EmulatorCli, ExitsWithTheCommandsStatus)
{
	EXPECT_EQ(run(kEmulator + " -- sh -c 'exit 7' 2>/dev/null").first, 7);
	EXPECT_EQ(run(kEmulator + " -- sh -c 'test -n \"$UMOCKDEV_DIR\"' 2>/dev/null").first, 0);
	EXPECT_EQ(run(kEmulator + " -- sh -c 'kill -TERM $$' 2>/dev/null").first, 128 + 15);
	EXPECT_EQ(run(kEmulator + " --faults loss=2 -- true 2>/dev/null").first, 2);
	EXPECT_EQ(run(kEmulator + " 2>/dev/null").first, 2);
	EXPECT_EQ(run(kEmulator + " --recording /nonexistent -- true 2>/dev/null").first, 1);
}

} /* namespace */
} /* namespace facekiosk::driver::emu */
