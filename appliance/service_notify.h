#pragma once

#include <cstdint>
#include <string>

namespace facekiosk::appliance {

/**
 * \brief The systemd service notifier (Type=notify). service_notify.cpp is the only file that includes
 * systemd/sd-daemon.h. Without $NOTIFY_SOCKET every call is a no-op, so the daemon runs the same from a
 * shell. Built without libsystemd (FACEKIOSK_WITH_SYSTEMD=OFF) it is a no-op throughout.
 *
 * The watchdog rule (docs/threading.md, STYLE E5): the main loop calls watchdog() only when frames have
 * completed since the last ping, or while the no-camera retry loop runs; a stalled pipeline therefore
 * stops the pings and systemd restarts the service after WatchdogSec=.
 *
 * \context main thread
 */
class ServiceNotifier
{
public:
	ServiceNotifier();

	/** \brief The watchdog period systemd asked for ($WATCHDOG_USEC, checked against $WATCHDOG_PID), 0 when off. */
	uint64_t watchdogUsec() const { return watchdogUsec_; }

	/** \brief READY=1 with a STATUS= text; sent once. */
	void ready(const std::string &status);
	void watchdog();
	void status(const std::string &status);
	void stopping(const std::string &status);
	/**
	 * \brief A start-up phase began: STATUS= and EXTEND_TIMEOUT_USEC=, so that systemd's start timeout
	 * counts from the start of each phase. A slow machine that makes progress is not killed; a phase that
	 * hangs still is, after `phaseTimeoutUsec`. No-op once READY=1 was sent.
	 */
	void startPhase(const std::string &status, uint64_t phaseTimeoutUsec);

	bool readySent() const { return readySent_; }

private:
	void send(const std::string &text);
	uint64_t watchdogUsec_ = 0;
	bool readySent_ = false;
	std::string lastStatus_;
};

} /* namespace facekiosk::appliance */
