#include "appliance/log.h"

#include <spdlog/sinks/stdout_color_sinks.h>

namespace facekiosk::appliance {

spdlog::logger &log()
{
	/* Created on first use; stderr so that stdout stays free for machine-readable output. */
	static std::shared_ptr<spdlog::logger> logger = [] {
		auto existing = spdlog::get("appliance");
		return existing ? existing : spdlog::stderr_color_mt("appliance");
	}();
	return *logger;
}

} /* namespace facekiosk::appliance */
