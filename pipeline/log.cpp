#include "pipeline/log.h"

#include <spdlog/sinks/stdout_color_sinks.h>

namespace facekiosk::pipeline {

spdlog::logger &log()
{
	/* Created on first use; stderr so that stdout stays free for machine-readable output. */
	static std::shared_ptr<spdlog::logger> logger = [] {
		auto existing = spdlog::get("pipeline");
		return existing ? existing : spdlog::stderr_color_mt("pipeline");
	}();
	return *logger;
}

} /* namespace facekiosk::pipeline */
