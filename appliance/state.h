#pragma once

#include <cstdint>
#include <optional>

namespace facekiosk::appliance {

/** \brief What the kiosk shows (docs/operator.md, "What the screen shows"). */
enum class AppState { Starting = 0, NoCamera, Attract, Tracking, Switching };
const char *stateName(AppState s); /* "starting", "no_camera", ... (metric labels, STATUS=) */

/** \brief The camera as the main loop sees it. */
enum class CameraState { Starting = 0, Absent, Streaming };

/**
 * \brief The display state from what the render thread knows. Pure logic, unit-tested.
 * A visitor who leaves is held for `attractAfterMs` (brief occlusions do not flip to attract).
 */
class StateMachine
{
public:
	StateMachine(int attractAfterMs) : attractAfterNs_(int64_t(attractAfterMs) * 1000000) {}

	/** \brief One step: `people` visitors in the newest result (or -1 when no new result), `switchUntilNs` from the buttons. */
	AppState update(CameraState camera, int people, int64_t nowNs, int64_t switchUntilNs);
	AppState state() const { return state_; }

private:
	int64_t attractAfterNs_;
	int64_t lastPersonNs_ = INT64_MIN / 2;
	AppState state_ = AppState::Starting;
};

/**
 * \brief Motor tilt that keeps the selected head vertically centred: a new angle when the head is more
 * than `deadbandDegrees` off the optical axis, else nullopt. Positive angles look up.
 */
std::optional<double> tiltCorrection(double currentDegrees, double headYM, double headZM, double maxDegrees,
				     double deadbandDegrees = 3.0);

} /* namespace facekiosk::appliance */
