#include "driver/motor.h"

#include <cerrno>

#include "driver/log.h"

namespace facekiosk::driver {

namespace {

constexpr unsigned kMotorTimeoutMs = 500;
constexpr double kGravity = 9.80665;

} /* namespace */

bool Motor::available() const
{
	std::lock_guard lock(*mutex_); /* the supervisor opens a late motor (after a replug) under it */
	return transport_->info().hasMotor;
}

int Motor::setTilt(double degrees)
{
	std::lock_guard lock(*mutex_);
	const int ret = transport_->control(UsbFunction::Motor, kMotorRequestTypeOut, kMotorSetTilt,
					    tiltWValue(degrees), 0, {}, kMotorTimeoutMs);
	if (ret < 0 && ret != -ENODEV)
		log().error("motor: set tilt failed: {}", ret);
	return ret < 0 ? ret : 0;
}

int Motor::setLed(Led led)
{
	std::lock_guard lock(*mutex_);
	const int ret = transport_->control(UsbFunction::Motor, kMotorRequestTypeOut, kMotorSetLed, uint16_t(led), 0,
					    {}, kMotorTimeoutMs);
	if (ret < 0 && ret != -ENODEV)
		log().error("motor: set LED failed: {}", ret);
	return ret < 0 ? ret : 0;
}

int Motor::readState(MotorState *state)
{
	uint8_t buf[kMotorStateBytes];
	int ret;
	{
		std::lock_guard lock(*mutex_);
		ret = transport_->control(UsbFunction::Motor, kMotorRequestTypeIn, kMotorReadState, 0, 0, buf,
					  kMotorTimeoutMs);
	}
	if (ret < 0)
		return ret;
	const auto parsed = parseMotorState(std::span<const uint8_t>(buf, size_t(ret)));
	if (!parsed) {
		log().error("motor: state reply of {} bytes, expected {}", ret, kMotorStateBytes);
		return -EPROTO;
	}
	*state = *parsed;
	return 0;
}

void Motor::accelMps2(const MotorState &state, double *x, double *y, double *z)
{
	*x = state.accelX * kGravity / kAccelCountsPerG;
	*y = state.accelY * kGravity / kAccelCountsPerG;
	*z = state.accelZ * kGravity / kAccelCountsPerG;
}

} /* namespace facekiosk::driver */
