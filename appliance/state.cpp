#include "appliance/state.h"

#include <algorithm>
#include <cmath>

namespace facekiosk::appliance {

const char *stateName(AppState s)
{
	switch (s) {
	case AppState::Starting:
		return "starting";
	case AppState::NoCamera:
		return "no_camera";
	case AppState::Attract:
		return "attract";
	case AppState::Tracking:
		return "tracking";
	case AppState::Switching:
		return "switching";
	}
	return "?";
}

AppState StateMachine::update(CameraState camera, int people, int64_t nowNs, int64_t switchUntilNs)
{
	if (camera == CameraState::Starting) {
		state_ = AppState::Starting;
		return state_;
	}
	if (camera == CameraState::Absent) {
		state_ = AppState::NoCamera;
		lastPersonNs_ = INT64_MIN / 2;
		return state_;
	}
	if (people > 0)
		lastPersonNs_ = nowNs;
	bool someone = nowNs - lastPersonNs_ < attractAfterNs_ || people > 0;
	if (!someone) {
		/* Streaming, nobody there (or no result yet after (re)connecting). */
		state_ = AppState::Attract;
		return state_;
	}
	state_ = nowNs < switchUntilNs ? AppState::Switching : AppState::Tracking;
	return state_;
}

std::optional<double> tiltCorrection(double currentDegrees, double headYM, double headZM, double maxDegrees,
				     double deadbandDegrees)
{
	if (headZM <= 0.05)
		return std::nullopt;
	double offDegrees = std::atan2(headYM, headZM) * 180.0 / M_PI;
	if (std::fabs(offDegrees) <= deadbandDegrees)
		return std::nullopt;
	double target = std::clamp(currentDegrees + offDegrees, -maxDegrees, maxDegrees);
	if (std::fabs(target - currentDegrees) < 0.5)
		return std::nullopt; /* already at the limit */
	return target;
}

} /* namespace facekiosk::appliance */
