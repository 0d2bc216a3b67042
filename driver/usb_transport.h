#pragma once

/*
 * The USB layer under KinectDevice: synchronous control transfers, the isochronous receive ring per
 * stream, event pumping and device presence. libusb_transport.cpp is the only implementation that
 * touches libusb; tests substitute an in-process one (tests/driver/core/model_transport.h).
 */

#include <cerrno>
#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "driver/kinect_protocol.h"

namespace facekiosk::driver {

/** \brief The Kinect's USB functions (separate USB devices behind its internal hub). */
enum class UsbFunction { Camera, Motor };

struct TransportDeviceInfo {
	KinectModel model = KinectModel::Model1414;
	uint16_t cameraPid = kPidNuiCamera;
	uint16_t bcdDevice = kBcdDevice1414;
	bool hasMotor = false; /* 045e:02b0 opened (1414 only) */
	int busNumber = 0, cameraAddress = 0;
	std::string serial;    /* camera iSerial; may be empty */
};

/**
 * \brief Receives iso packets and presence changes.
 * \context onIsoPacket/onTransferDone: the event thread (inside handleEvents()); copy only, never block.
 * onDeviceLost may also come from a thread doing a control transfer that saw the device vanish.
 */
class TransportListener
{
public:
	virtual ~TransportListener() = default;
	/** \brief One iso packet slot's received bytes (may be empty). */
	virtual void onIsoPacket(StreamType stream, std::span<const uint8_t> packet) = 0;
	/** \brief After all packets of one transfer were handed over (a cheap point to publish counters). */
	virtual void onTransferDone(StreamType stream) = 0;
	/** \brief The device is gone (NO_DEVICE on a transfer, hotplug "left"). Called once per loss. */
	virtual void onDeviceLost() = 0;
	/**
	 * \brief Hotplug saw a Kinect camera or motor arrive: a hint to retry open(), or openMotor() when
	 * the camera came back before its motor (they are separate USB devices, enumerated one by one).
	 */
	virtual void onDeviceArrived() {}
};

/** \brief Per-stream counters of the transfer ring. */
struct IsoStats {
	uint64_t transfers = 0;      /* completed transfers */
	uint64_t transferErrors = 0; /* completed with an error status other than NO_DEVICE/CANCELLED; resubmitted */
	uint64_t packetErrors = 0;   /* iso packet descriptors with a non-zero status */
	uint64_t resubmitFailures = 0;
};

class UsbTransport
{
public:
	virtual ~UsbTransport() = default;

	/** \brief Set before open(); not owned. */
	virtual void setListener(TransportListener *listener) = 0;

	/**
	 * \brief Find the first Kinect camera (and its motor), open, detach the kernel driver, claim.
	 * \param logErrors false while retrying after an unplug (failures are expected then)
	 * \return 0, -ENODEV when none is present, -EACCES/-EBUSY/-EIO on failure (logged if logErrors)
	 */
	[[nodiscard]] virtual int open(bool logErrors) = 0;
	/** \brief Stop the iso rings, release interfaces, re-attach kernel drivers, close. Idempotent. */
	virtual void close() = 0;
	virtual const TransportDeviceInfo &info() const = 0;

	/**
	 * \brief Find and open the 1414's motor if open() did not (it enumerated after the camera, as
	 * after a replug). Sets info().hasMotor. \return 0 (open, or already), -ENODEV (no camera open,
	 * no motor present, or a model whose motor we do not drive), -errno (logged if logErrors)
	 */
	[[nodiscard]] virtual int openMotor([[maybe_unused]] bool logErrors) { return info().hasMotor ? 0 : -ENODEV; }
	/**
	 * \brief The slow half of openMotor(): find, open and claim the motor into a pending handle that the
	 * next openMotor() takes without touching the bus. Enumerating and opening a device can block for as
	 * long as its hub takes; this lets the caller do it without the lock under which it drives the camera.
	 * Not concurrently with open(), close() or openMotor() (KinectDevice: its supervisor thread, which alone
	 * reopens). \return 0 (pending, open, or nothing to prepare), -ENODEV, -errno (logged if logErrors)
	 */
	[[nodiscard]] virtual int prepareMotor([[maybe_unused]] bool logErrors) { return 0; }

	/**
	 * \brief A synchronous control transfer on `function`'s EP0. IN when bit 7 of requestType is set.
	 * \return bytes transferred, or -ENODEV, -ETIMEDOUT, -EPIPE (stall), -EIO
	 */
	[[nodiscard]] virtual int control(UsbFunction function, uint8_t requestType, uint8_t request, uint16_t value,
					  uint16_t index, std::span<uint8_t> data, unsigned timeoutMs) = 0;

	/**
	 * \brief Submit kNumTransfers x kPacketsPerTransfer iso transfers on the stream's endpoint. Buffers
	 * are allocated once per transport, not per start. \return 0 or -errno
	 */
	[[nodiscard]] virtual int startIso(StreamType stream) = 0;
	/** \brief Cancel the ring and wait (bounded) until every transfer came back. */
	virtual void stopIso(StreamType stream) = 0;
	virtual IsoStats isoStats(StreamType stream) const = 0;

	/**
	 * \brief Pump USB events for at most timeoutMs; iso callbacks run inside. \context the event thread
	 * \return 0 or -errno (-EINTR when interrupted)
	 */
	virtual int handleEvents(int timeoutMs) = 0;
	/** \brief Make a blocked handleEvents() return soon. Thread-safe. */
	virtual void interrupt() = 0;
};

/** \brief The libusb-1.0 implementation. \return nullptr when libusb cannot be initialised (logged) */
std::unique_ptr<UsbTransport> createLibusbTransport();

/** \brief A -errno for a libusb error code (exposed for tests). */
int errnoFromLibusb(int libusbError);

} /* namespace facekiosk::driver */
