#include "driver/log.h"

#include <spdlog/sinks/stdout_color_sinks.h>

namespace facekiosk::driver {

spdlog::logger &log()
{
	/* Created on first use; stderr so that stdout stays free for machine-readable output. */
	static std::shared_ptr<spdlog::logger> logger = [] {
		auto existing = spdlog::get("driver");
		return existing ? existing : spdlog::stderr_color_mt("driver");
	}();
	return *logger;
}

} /* namespace facekiosk::driver */
