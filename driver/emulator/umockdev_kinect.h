#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "driver/emulator/device_model.h"

typedef struct _GMainContext GMainContext;

namespace facekiosk::driver::emu {

struct UmockdevOptions {
	/* Complete iso URBs in real time (125 us per packet per endpoint) instead of as fast as reaped. */
	bool pace = false;
	/*
	 * On replug the motor is added this long after the camera (two devices behind the Kinect's hub
	 * enumerate one by one), so tests can check that a host finds a motor that comes back late.
	 */
	int motorReplugLagMs = 0;
};

struct UmockdevStats {
	uint64_t controlUrbs = 0;
	uint64_t isoUrbs = 0;
	uint64_t discardedUrbs = 0;
	uint64_t unplugs = 0;
	uint64_t replugs = 0;
};

/**
 * \brief The umockdev transport: a testbed with a root hub, the camera (045e:02ae) and the motor
 * (045e:02b0) in sysfs and /dev/bus/usb, and a usbdevfs ioctl handler per device node that serves
 * `model` to unmodified libusb in any process running under libumockdev-preload with this
 * testbed's UMOCKDEV_DIR. Unplug removes both devices (uevent "remove", ENODEV on their nodes, queued
 * URBs reaped with -ESHUTDOWN); replug adds them back with new device numbers (uevent "add").
 * \context create() and destruction on the thread iterating `context` (the hotplug timer runs there);
 * umockdev 0.17 runs the ioctl handlers on its own worker thread, serialised with the timer and with
 * withLock() by an internal lock
 */
class UmockdevKinect
{
public:
	/** \return nullptr when the testbed cannot be built (logged). Sets UMOCKDEV_DIR in this process. */
	static std::unique_ptr<UmockdevKinect> create(DeviceModel &model, UmockdevOptions options,
						      GMainContext *context);
	~UmockdevKinect();

	/** \brief The testbed root (the value of UMOCKDEV_DIR for clients). */
	std::string rootDir() const;
	/** \brief The camera's current device node, e.g. /dev/bus/usb/001/002 (changes on replug). */
	std::string cameraNode() const;
	const UmockdevStats &stats() const;
	/** \brief Run `fn` with the ioctl handlers held off (they run on umockdev's worker thread). */
	void withLock(const std::function<void()> &fn) const;

private:
	UmockdevKinect() = default;
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

/** \brief The path of libumockdev-preload.so.0, or empty when umockdev is not installed. */
std::string umockdevPreloadPath();

/**
 * \brief An emulated Kinect for in-process tests: the model and the umockdev testbed live on their own
 * thread with its own GMainContext, so libusb can be used from the test's thread (the test executable
 * must run under libumockdev-preload, e.g. via umockdev-wrapper). The testbed exists once create()
 * returns, so libusb_init() afterwards sees the devices.
 */
class EmulatorThread
{
public:
	static std::unique_ptr<EmulatorThread> create(std::unique_ptr<FrameSource> source, DeviceOptions device,
						      UmockdevOptions transport);
	~EmulatorThread();

	/** \brief Run `fn` on the emulator thread and wait for it (the model is not thread-safe). */
	void invoke(const std::function<void(DeviceModel &, const UmockdevKinect &)> &fn);

private:
	EmulatorThread() = default;
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

} /* namespace facekiosk::driver::emu */
