#pragma once

#include <atomic>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace facekiosk::test {

/**
 * \brief A test NOTIFY_SOCKET (AF_UNIX datagram, SO_PASSCRED, as systemd binds it): records every
 * assignment with its arrival time and the sender's pid.
 */
class NotifyListener
{
public:
	struct Message {
		std::string text;  /* one assignment, e.g. "WATCHDOG=1" */
		int64_t atNs;      /* steady clock */
		int pid;
	};

	explicit NotifyListener(const std::string &path);
	~NotifyListener();
	const std::string &path() const { return path_; }
	bool ok() const { return fd_ >= 0; }

	std::vector<Message> messages() const;
	/** \brief Arrival times of `text` (e.g. "WATCHDOG=1"). */
	std::vector<int64_t> times(const std::string &text) const;

private:
	void run();
	std::string path_;
	int fd_ = -1;
	std::atomic<bool> running_{true};
	std::thread thread_;
	mutable std::mutex mutex_;
	std::vector<Message> messages_;
};

} /* namespace facekiosk::test */
