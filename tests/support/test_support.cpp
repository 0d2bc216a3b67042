#include "tests/support/test_support.h"

#include <cstdlib>
#include <mutex>
#include <unistd.h>
#include <utility>
#include <vector>

namespace facekiosk::test {

namespace {

struct Registered {
	std::string what;
	std::function<bool()> met;
};

std::vector<Registered> &registry()
{
	static std::vector<Registered> requirements;
	return requirements;
}

std::filesystem::path envPath(const char *name, const std::filesystem::path &fallback)
{
	const char *value = std::getenv(name);
	return value && *value ? std::filesystem::path(value) : fallback;
}

std::vector<std::filesystem::path> &tempDirs()
{
	static std::vector<std::filesystem::path> dirs;
	return dirs;
}

void removeTempDirs()
{
	if (std::getenv("FACEKIOSK_KEEP_TMP"))
		return;
	std::error_code ec;
	for (const auto &dir : tempDirs())
		std::filesystem::remove_all(dir, ec); /* best effort at exit */
}

} /* namespace */

Requirement::Requirement(std::string what, std::function<bool()> met)
{
	registry().push_back({std::move(what), std::move(met)});
}

std::optional<std::string> missingRequirement()
{
	for (const auto &r : registry()) {
		if (!r.met())
			return r.what;
	}
	return std::nullopt;
}

std::filesystem::path sharedDir()
{
	return envPath("FACEKIOSK_SHARED_DIR", "../shared");
}

std::filesystem::path buildDir()
{
	return envPath("FACEKIOSK_BUILD_DIR", "build");
}

std::filesystem::path sourceDir()
{
	return envPath("FACEKIOSK_SOURCE_DIR", ".");
}

std::filesystem::path makeTempDir(const std::string &tag)
{
	static std::once_flag registered;
	/*
	 * The list first: a static constructed after the atexit() call is destroyed before the handler
	 * runs, which then read freed paths (a segfault in libumockdev-preload's openat(), elsewhere
	 * silently nothing removed).
	 */
	std::call_once(registered, [] {
		tempDirs();
		std::atexit(removeTempDirs);
	});
	std::string pattern = (std::filesystem::temp_directory_path() / ("facekiosk-" + tag + "-XXXXXX")).string();
	if (!mkdtemp(pattern.data()))
		return {};
	tempDirs().emplace_back(pattern);
	return pattern;
}

bool haveProgram(const std::string &name)
{
	const char *path = std::getenv("PATH");
	if (!path)
		return false;
	std::string all(path);
	size_t start = 0;
	while (start <= all.size()) {
		size_t end = all.find(':', start);
		if (end == std::string::npos)
			end = all.size();
		std::filesystem::path candidate = std::filesystem::path(all.substr(start, end - start)) / name;
		if (access(candidate.c_str(), X_OK) == 0)
			return true;
		start = end + 1;
	}
	return false;
}

} /* namespace facekiosk::test */
