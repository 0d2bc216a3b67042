#pragma once

/*
 * A USB/IP server for the emulated Kinect: the transport that puts emu::DeviceModel behind the
 * kernel's vhci-hcd, so that `usbip attach -r 127.0.0.1 -b 1-1` makes it a real kernel USB device
 * (usbfs, udev, lsusb, libusb all unmodified). Exports the camera as bus id 1-1 and the motor as
 * 1-2. Control transfers are answered at once; ISO IN URBs complete in real time (125 us per packet
 * per endpoint) when paced, else as soon as possible; CMD_UNLINK drops a queued URB. A model unplug
 * closes the imported connections (vhci reports a disconnect); once the model replugs, the devices
 * can be imported again.
 */

#include <cstdint>
#include <memory>
#include <string>

#include "driver/emulator/device_model.h"

namespace facekiosk::driver::usbip {

struct ServerOptions {
	std::string address = "127.0.0.1"; /* loopback only by default */
	uint16_t port = 3240;               /* 0: any free port (see UsbipServer::port()) */
	bool pace = true;
};

struct ServerStats {
	uint64_t connections = 0;
	uint64_t devlists = 0;
	uint64_t imports = 0;       /* successful OP_REQ_IMPORT */
	uint64_t controlUrbs = 0;
	uint64_t isoUrbs = 0;       /* completed ISO IN URBs */
	uint64_t isoPackets = 0;    /* their packets */
	uint64_t isoBytes = 0;
	uint64_t unlinks = 0;
	uint64_t unlinkedPending = 0; /* unlinks that dropped a queued URB */
	uint64_t disconnects = 0;   /* imported connections that ended (detach, unplug, error) */
	uint64_t activeImports = 0; /* imported connections open now */
};

/**
 * \context one thread: every call, and the model's use, on the thread that calls poll()
 */
class UsbipServer
{
public:
	/** \return nullptr when the socket cannot be bound (logged) */
	static std::unique_ptr<UsbipServer> create(emu::DeviceModel &model, ServerOptions options);
	~UsbipServer();

	/** \brief The bound TCP port. */
	uint16_t port() const;
	/**
	 * \brief Serve for at most `timeoutMs`: accept, read and answer PDUs, complete the ISO URBs that
	 * are due, and handle the model's unplug/replug. \return 0, or -errno on a listening-socket error
	 */
	[[nodiscard]] int poll(int timeoutMs);
	const ServerStats &stats() const;

private:
	UsbipServer() = default;
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

} /* namespace facekiosk::driver::usbip */
