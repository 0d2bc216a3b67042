#include "appliance/frame.h"

#include <chrono>

namespace facekiosk::appliance {

int64_t nowNs()
{
	return std::chrono::duration_cast<std::chrono::nanoseconds>(
		       std::chrono::steady_clock::now().time_since_epoch())
		.count();
}

} /* namespace facekiosk::appliance */
