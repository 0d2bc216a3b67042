#include <fstream>
#include <gtest/gtest.h>
#include <sstream>

#include "appliance/config.h"
#include "tests/support/test_support.h"

using namespace facekiosk::appliance;

namespace {

std::string parseError(const std::string &text)
{
	Config c;
	std::string error;
	EXPECT_EQ(parseConfig(text, "k.toml", &c, &error), -EINVAL) << text;
	EXPECT_EQ(error.find('\n'), std::string::npos) << "one line: " << error;
	return error;
}

std::string readFile(const std::filesystem::path &p)
{
	std::ifstream in(p);
	std::stringstream ss;
	ss << in.rdbuf();
	return ss.str();
}

} /* namespace */

TEST(Config, ParsesValuesOverDefaults)
{
	Config c;
	std::string error;
	ASSERT_EQ(parseConfig("[display]\nfps = 25\nbackend = \"file\"\n[avatar]\nnames = [\"builtin\", \"fox\"]\n",
			      "k.toml", &c, &error),
		  0)
		<< error;
	EXPECT_EQ(c.display.fps, 25);
	EXPECT_EQ(c.display.backend, "file");
	EXPECT_EQ(c.avatar.names.size(), 2u);
	EXPECT_EQ(c.display.width, 640); /* untouched keys keep their defaults */
	EXPECT_TRUE(c.camera.led);
}

TEST(Config, UnknownKeyNamesKeyAndLine)
{
	EXPECT_EQ(parseError("[display]\nfps = 30\nfsp = 30\n"), "k.toml:3: unknown key 'display.fsp'");
	EXPECT_EQ(parseError("\n[dispaly]\nfps = 30\n"), "k.toml:2: unknown section [dispaly]");
	/* Not implemented, so not accepted: nothing records camera images, and the first Kinect is used. */
	EXPECT_EQ(parseError("[privacy]\nrecord = true\n"), "k.toml:1: unknown section [privacy]");
	EXPECT_EQ(parseError("[camera]\ndevice_index = 1\n"), "k.toml:2: unknown key 'camera.device_index'");
}

TEST(Config, WrongTypeNamesKeyAndLine)
{
	EXPECT_EQ(parseError("[display]\n\nfps = \"thirty\"\n"), "k.toml:3: display.fps: expected an integer, got a string");
	EXPECT_EQ(parseError("[camera]\nled = 1\n"), "k.toml:2: camera.led: expected a boolean (true or false), got an integer");
	EXPECT_EQ(parseError("[avatar]\nnames = [\"a\", 3]\n"), "k.toml:2: avatar.names: expected an array of strings, got an array");
	EXPECT_EQ(parseError("display = 3\n"), "k.toml:1: display: expected a table [display], got an integer");
}

TEST(Config, OutOfRangeNamesKeyAndLine)
{
	EXPECT_EQ(parseError("[display]\nfps = 500\n"), "k.toml:2: display.fps: 500 is out of range [1, 120]");
	EXPECT_EQ(parseError("[buttons]\ndebounce_ms = 0\n"), "k.toml:2: buttons.debounce_ms: 0 is out of range [1, 1000]");
	EXPECT_EQ(parseError("[display]\nbackend = \"vga\"\n"),
		  "k.toml:2: display.backend: \"vga\" is not one of: auto, drm, fbdev, window, file, none");
	EXPECT_EQ(parseError("[avatar]\nnames = []\n"), "k.toml:2: avatar.names: needs 1 to 64 entries, got 0");
}

TEST(Config, SyntaxErrorHasLine)
{
	std::string e = parseError("[display]\nfps = = 3\n");
	EXPECT_EQ(e.rfind("k.toml:2: syntax error: ", 0), 0u) << e;
}

TEST(Config, SyntaxErrorQuotingNewlineStaysOneLine)
{
	/* Found by the fuzzer: toml++ quotes the input it saw, here "fal" and a newline. */
	std::string e = parseError("[display]\nmirror = fal\nse\n");
	EXPECT_EQ(e.rfind("k.toml:2: syntax error: ", 0), 0u) << e;
	EXPECT_EQ(e.find('\n'), std::string::npos) << e;
	EXPECT_NE(e.find("\\n"), std::string::npos) << e;
}

TEST(Config, NonAsciiOnlyInComments)
{
	/* Found by the fuzzer: toml++ 3.3.0 reaches TOML_UNREACHABLE on these, in a bare key and in a string. */
	EXPECT_EQ(parseError("[display]\ndispla\xd2\x92ps = 25\n"),
		  "k.toml:2: syntax error: a non-ASCII character outside a comment");
	EXPECT_EQ(parseError("\"\"=0\"\xef\xb9\xbf\"\n"), "k.toml:1: syntax error: a non-ASCII character outside a comment");
	EXPECT_EQ(parseError("[display]\nfile_path = \"/tmp/caf\xc3\xa9.avi\"\n"),
		  "k.toml:2: syntax error: a non-ASCII character outside a comment");
	Config c;
	std::string error;
	EXPECT_EQ(parseConfig("# caf\xc3\xa9\n[display]\nfile_path = \"/tmp/cafe.avi\" # \xc3\xa9 '\n", "k.toml", &c, &error), 0)
		<< error;
	EXPECT_EQ(c.display.filePath, "/tmp/cafe.avi");
}

TEST(Config, ControlCharactersRefused)
{
	EXPECT_EQ(parseError(std::string("[display]\nfps = 2\0\n", 18)),
		  "k.toml:2: syntax error: a control character (TOML allows only tab, CR and LF)");
}

TEST(Config, FailedParseLeavesConfigUntouched)
{
	Config c;
	std::string error;
	EXPECT_LT(parseConfig("[display]\nfps = 20\nwidth = 1\n", "k.toml", &c, &error), 0);
	EXPECT_EQ(c.display.fps, 30);
}

TEST(Config, Overrides)
{
	Config c;
	std::string error;
	ASSERT_EQ(applyOverride("display.backend=file", &c, &error), 0) << error;
	ASSERT_EQ(applyOverride("display.fps=15", &c, &error), 0) << error;
	ASSERT_EQ(applyOverride("camera.led=false", &c, &error), 0) << error;
	ASSERT_EQ(applyOverride("avatar.names=builtin,fox", &c, &error), 0) << error;
	ASSERT_EQ(applyOverride("display.file_path=\"/tmp/x y.avi\"", &c, &error), 0) << error;
	EXPECT_EQ(c.display.backend, "file");
	EXPECT_EQ(c.display.fps, 15);
	EXPECT_FALSE(c.camera.led);
	EXPECT_EQ(c.avatar.names, (std::vector<std::string>{"builtin", "fox"}));
	EXPECT_EQ(c.display.filePath, "/tmp/x y.avi");

	EXPECT_EQ(applyOverride("display.fps=fast", &c, &error), -EINVAL);
	EXPECT_EQ(error, "--set display.fps: expected an integer, got 'fast'");
	EXPECT_EQ(applyOverride("display.fps=0", &c, &error), -EINVAL);
	EXPECT_EQ(error, "--set display.fps: 0 is out of range [1, 120]");
	EXPECT_EQ(applyOverride("nope.key=1", &c, &error), -EINVAL);
	EXPECT_EQ(error, "--set: unknown key 'nope.key'");
	EXPECT_EQ(applyOverride("display.fps", &c, &error), -EINVAL);
	EXPECT_EQ(c.display.fps, 15);
}

TEST(Config, MissingFile)
{
	Config c;
	std::string error;
	auto dir = facekiosk::test::makeTempDir("cfg");
	std::string missing = (dir / "absent.toml").string();
	EXPECT_EQ(loadConfig(missing, true, {}, &c, &error), -ENOENT);
	EXPECT_EQ(error, missing + ": cannot read the configuration file: No such file or directory");
}

TEST(Config, MissingAvatarAndCrossChecks)
{
	auto dir = facekiosk::test::makeTempDir("cfg");
	std::filesystem::create_directories(dir / "fox");
	std::ofstream(dir / "k.toml") << "[avatar]\ndirectory = \"" << dir.string()
				      << "\"\nnames = [\"builtin\", \"fox\", \"owl\"]\n";
	Config c;
	std::string error;
	EXPECT_EQ(loadConfig((dir / "k.toml").string(), true, {}, &c, &error), -ENOENT);
	EXPECT_EQ(error, "avatar.names: avatar 'owl' not found (" + (dir / "owl").string() + ")");

	std::vector<std::string> ok{"avatar.names=builtin,fox"};
	EXPECT_EQ(loadConfig((dir / "k.toml").string(), true, ok, &c, &error), 0) << error;

	std::vector<std::string> badInitial{"avatar.names=fox", "avatar.initial=owl"};
	EXPECT_EQ(loadConfig((dir / "k.toml").string(), true, badInitial, &c, &error), -EINVAL);
	EXPECT_EQ(error, "avatar.initial: \"owl\" is not listed in avatar.names");

	std::vector<std::string> file{"avatar.names=builtin", "display.backend=file"};
	EXPECT_EQ(loadConfig((dir / "k.toml").string(), true, file, &c, &error), -EINVAL);
	EXPECT_EQ(error, "display.file_path: must be set when display.backend is \"file\"");
}

/* Packages are found by name, with or without the .fkavatar extension the default avatars are installed with. */
TEST(Config, AvatarPackagePath)
{
	auto dir = facekiosk::test::makeTempDir("cfg-avatars");
	std::ofstream(dir / "ada.fkavatar") << "x";
	std::ofstream(dir / "fox") << "x";
	EXPECT_EQ(avatarPackagePath(dir.string(), "ada"), dir / "ada.fkavatar");
	EXPECT_EQ(avatarPackagePath(dir.string(), "fox"), dir / "fox");
	EXPECT_EQ(avatarPackagePath(dir.string(), "ada.fkavatar"), dir / "ada.fkavatar");
	EXPECT_TRUE(avatarPackagePath(dir.string(), "owl").empty());

	Config c;
	c.avatar.directory = dir.string();
	c.avatar.names = {"ada", "fox"};
	std::string error;
	EXPECT_EQ(validateConfig(c, &error), 0) << error; /* ada found as a package, no embedded list needed */
	c.avatar.names = {"owl"};
	EXPECT_EQ(validateConfig(c, &error), -ENOENT);
}

/* avatar.initial "" starts with the first of avatar.names; a named one must be listed. */
TEST(Config, InitialAvatarDefaultsToTheFirstName)
{
	Config c;
	EXPECT_TRUE(c.avatar.initial.empty());
	c.avatar.names = {"ada", "pip", "builtin"};
	std::string error;
	const std::vector<std::string> embedded{"builtin", "ada", "pip"};
	EXPECT_EQ(validateConfig(c, &error, embedded), 0) << error;
	c.avatar.initial = "pip";
	EXPECT_EQ(validateConfig(c, &error, embedded), 0) << error;
	c.avatar.initial = "owl";
	EXPECT_EQ(validateConfig(c, &error, embedded), -EINVAL);
}

/* The shipped file documents every key with its default, and nothing else. */
TEST(Config, ShippedFileHasEveryKeyWithItsDefault)
{
	std::string text = readFile(facekiosk::test::sourceDir() / "config/facekiosk.toml");
	ASSERT_FALSE(text.empty());
	Config parsed;
	std::string error;
	ASSERT_EQ(parseConfig(text, "facekiosk.toml", &parsed, &error), 0) << error;
	Config defaults;
	for (const KeyInfo &k : configKeys()) {
		EXPECT_EQ(configValueText(parsed, k.name), configValueText(defaults, k.name)) << k.name;
		std::string key(k.name.substr(k.name.find('.') + 1));
		std::string line = key + " = " + *configValueText(defaults, k.name);
		EXPECT_NE(text.find("\n" + line + "\n"), std::string::npos) << "config/facekiosk.toml lacks: " << line;
	}
}

TEST(Config, DocsListEveryKey)
{
	std::string text = readFile(facekiosk::test::sourceDir() / "docs/configuration.md");
	ASSERT_FALSE(text.empty());
	Config defaults;
	for (const KeyInfo &k : configKeys()) {
		/* A table row: | `section.key` | default | ... */
		std::string row = "| `" + std::string(k.name) + "` | `" + *configValueText(defaults, k.name) + "` |";
		EXPECT_NE(text.find(row), std::string::npos) << "docs/configuration.md lacks: " << row;
	}
}

TEST(Config, DocsListOnlyKnownKeys)
{
	/* The other direction: a documented key that the code does not accept is a documentation bug. */
	std::string text = readFile(facekiosk::test::sourceDir() / "docs/configuration.md");
	size_t pos = 0, rows = 0;
	while ((pos = text.find("\n| `", pos)) != std::string::npos) {
		pos += 4;
		std::string name = text.substr(pos, text.find('`', pos) - pos);
		if (name.find('.') == std::string::npos || name.find(' ') != std::string::npos)
			continue;
		rows++;
		bool known = false;
		for (const KeyInfo &k : configKeys())
			known |= k.name == name;
		EXPECT_TRUE(known) << "docs/configuration.md documents an unknown key: " << name;
	}
	EXPECT_EQ(rows, configKeys().size());
}
