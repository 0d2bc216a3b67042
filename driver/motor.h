#pragma once

#include <mutex>

#include "driver/kinect_protocol.h"
#include "driver/usb_transport.h"

namespace facekiosk::driver {

/**
 * \brief Tilt, LED and accelerometer on the 1414's motor device 045e:02b0 (docs/protocol.md §5.1).
 * The 1473 / Kinect for Windows route these through the audio device after a firmware upload, which
 * we do not do: there every call returns -ENODEV.
 * \context any thread; calls are serialised with the camera's control traffic
 */
class Motor
{
public:
	Motor(UsbTransport *transport, std::mutex *controlMutex) : transport_(transport), mutex_(controlMutex) {}

	bool available() const;
	/** \brief Tilt relative to gravity, clamped to +-31 degrees. \return 0 or -errno */
	[[nodiscard]] int setTilt(double degrees);
	[[nodiscard]] int setLed(Led led);
	/** \brief Accelerometer and tilt state. \return 0, -EPROTO (not 10 bytes) or -errno */
	[[nodiscard]] int readState(MotorState *state);

	static double tiltDegrees(const MotorState &state) { return state.tiltHalfDegrees / 2.0; }
	/** \brief Accelerometer in m/s^2 (819 counts per g). */
	static void accelMps2(const MotorState &state, double *x, double *y, double *z);

private:
	UsbTransport *transport_;
	std::mutex *mutex_;
};

} /* namespace facekiosk::driver */
