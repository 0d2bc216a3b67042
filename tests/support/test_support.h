#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>

namespace facekiosk::test {

/**
 * \brief A precondition of a whole test executable (shared data, a tool, a kernel feature).
 *
 * Declare one at namespace scope in a test file:
 *   static const facekiosk::test::Requirement kIct{"ICT-FaceKit archive in ../shared/data", [] { ... }};
 * When any requirement of the executable is not met, main() prints what is missing and exits 77,
 * which ctest reports as "skipped" (SKIP_RETURN_CODE 77 is set by facekiosk_add_test()).
 */
class Requirement
{
public:
	Requirement(std::string what, std::function<bool()> met);
};

/** \brief Checks every declared requirement. \return a message naming the first missing one, or nullopt */
std::optional<std::string> missingRequirement();

/** \brief ../shared (or $FACEKIOSK_SHARED_DIR): read-only reference data. */
std::filesystem::path sharedDir();
/** \brief The build tree ($FACEKIOSK_BUILD_DIR), e.g. to find build/bin/facekiosk-emulator. */
std::filesystem::path buildDir();
/** \brief The source tree ($FACEKIOSK_SOURCE_DIR). */
std::filesystem::path sourceDir();
/** \brief A fresh, empty temporary directory, removed at process exit unless FACEKIOSK_KEEP_TMP is set. */
std::filesystem::path makeTempDir(const std::string &tag);
/** \brief True when `name` is an executable found on $PATH. */
bool haveProgram(const std::string &name);

} /* namespace facekiosk::test */
