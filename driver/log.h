#pragma once

#include <spdlog/spdlog.h>

namespace facekiosk::driver {

/**
 * \brief The "driver" logger (spdlog, thread-safe). Log once, where an error is detected; never above
 * debug level on a per-frame path.
 */
spdlog::logger &log();

} /* namespace facekiosk::driver */
