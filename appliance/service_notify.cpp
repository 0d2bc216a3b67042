#include "appliance/service_notify.h"

#include <cstring>

#include "appliance/log.h"

#if FACEKIOSK_HAVE_SYSTEMD
#include <systemd/sd-daemon.h>
#endif

namespace facekiosk::appliance {

ServiceNotifier::ServiceNotifier()
{
#if FACEKIOSK_HAVE_SYSTEMD
	uint64_t usec = 0;
	/* > 0 only when WATCHDOG_USEC is set and WATCHDOG_PID (if set) is ours. */
	if (sd_watchdog_enabled(0, &usec) > 0)
		watchdogUsec_ = usec;
#endif
}

void ServiceNotifier::send(const std::string &text)
{
#if FACEKIOSK_HAVE_SYSTEMD
	int ret = sd_notify(0, text.c_str());
	if (ret < 0)
		log().warn("sd_notify failed: {}, ignoring", std::strerror(-ret));
#else
	(void)text;
#endif
}

void ServiceNotifier::ready(const std::string &status)
{
	if (readySent_)
		return;
	readySent_ = true;
	lastStatus_ = status;
	send("READY=1\nSTATUS=" + status);
}

void ServiceNotifier::watchdog()
{
	if (watchdogUsec_)
		send("WATCHDOG=1");
}

void ServiceNotifier::status(const std::string &status)
{
	if (status == lastStatus_)
		return;
	lastStatus_ = status;
	send("STATUS=" + status);
}

void ServiceNotifier::startPhase(const std::string &status, uint64_t phaseTimeoutUsec)
{
	if (readySent_)
		return;
	lastStatus_ = status;
	send("EXTEND_TIMEOUT_USEC=" + std::to_string(phaseTimeoutUsec) + "\nSTATUS=" + status);
}

void ServiceNotifier::stopping(const std::string &status)
{
	send("STOPPING=1\nSTATUS=" + status);
}

} /* namespace facekiosk::appliance */
