/* libFuzzer target: the configuration parser and the --set parser never crash, hang or leak, and on
 * failure always produce exactly one error line. */
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "appliance/config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	using namespace facekiosk::appliance;
	std::string_view text(reinterpret_cast<const char *>(data), size);
	Config config;
	std::string error;
	if (parseConfig(text, "fuzz.toml", &config, &error) < 0 &&
	    (error.empty() || error.find('\n') != std::string::npos))
		std::abort();
	/* Anything accepted prints back as valid values. */
	for (const KeyInfo &k : configKeys()) {
		if (!configValueText(config, k.name))
			std::abort();
	}
	std::string assignment(text.substr(0, 200));
	if (applyOverride(assignment, &config, &error) < 0 && error.empty())
		std::abort();
	return 0;
}
