#include "appliance/frame.h"

#include <algorithm>
#include <chrono>
#include <cmath>

namespace facekiosk::appliance {

int64_t nowNs()
{
	return std::chrono::duration_cast<std::chrono::nanoseconds>(
		       std::chrono::steady_clock::now().time_since_epoch())
		.count();
}

std::array<float, 3> avatarRotationRad(const Track &track)
{
	const std::array<float, 3> limit{kAvatarMaxYawRad, kAvatarMaxPitchRad, kAvatarMaxRollRad};
	std::array<float, 3> r{};
	for (size_t i = 0; i < r.size(); ++i) {
		/* A NaN from a degenerate fit shows as facing the visitor, not as a broken transform. */
		const float v = std::isfinite(track.headRotationRad[i]) ? track.headRotationRad[i] : 0.0f;
		r[i] = std::clamp(v, -limit[i], limit[i]);
	}
	return r;
}

} /* namespace facekiosk::appliance */
