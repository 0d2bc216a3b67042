#include "tests/appliance/support/notify_listener.h"

#include <chrono>
#include <cstring>
#include <poll.h>
#include <sstream>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

namespace facekiosk::test {

NotifyListener::NotifyListener(const std::string &path) : path_(path)
{
	fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
	sockaddr_un addr{};
	addr.sun_family = AF_UNIX;
	std::strncpy(addr.sun_path, path.c_str(), sizeof(addr.sun_path) - 1);
	unlink(path.c_str());
	int one = 1;
	if (fd_ < 0 || bind(fd_, reinterpret_cast<sockaddr *>(&addr), sizeof(addr)) < 0 ||
	    setsockopt(fd_, SOL_SOCKET, SO_PASSCRED, &one, sizeof(one)) < 0) {
		if (fd_ >= 0)
			close(fd_);
		fd_ = -1;
		return;
	}
	thread_ = std::thread([this] { run(); });
}

NotifyListener::~NotifyListener()
{
	running_ = false;
	if (thread_.joinable())
		thread_.join();
	if (fd_ >= 0)
		close(fd_);
	unlink(path_.c_str());
}

void NotifyListener::run()
{
	while (running_) {
		pollfd p{fd_, POLLIN, 0};
		if (poll(&p, 1, 50) <= 0)
			continue;
		char buf[4096];
		char control[CMSG_SPACE(sizeof(ucred))];
		iovec iov{buf, sizeof(buf) - 1};
		msghdr msg{};
		msg.msg_iov = &iov;
		msg.msg_iovlen = 1;
		msg.msg_control = control;
		msg.msg_controllen = sizeof(control);
		ssize_t n = recvmsg(fd_, &msg, 0);
		if (n <= 0)
			continue;
		int64_t at = std::chrono::duration_cast<std::chrono::nanoseconds>(
				     std::chrono::steady_clock::now().time_since_epoch())
				     .count();
		int pid = -1;
		for (cmsghdr *c = CMSG_FIRSTHDR(&msg); c; c = CMSG_NXTHDR(&msg, c)) {
			if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_CREDENTIALS) {
				ucred cred;
				std::memcpy(&cred, CMSG_DATA(c), sizeof(cred));
				pid = cred.pid;
			}
		}
		std::istringstream lines(std::string(buf, static_cast<size_t>(n)));
		std::string line;
		std::lock_guard<std::mutex> lock(mutex_);
		while (std::getline(lines, line))
			messages_.push_back({line, at, pid});
	}
}

std::vector<NotifyListener::Message> NotifyListener::messages() const
{
	std::lock_guard<std::mutex> lock(mutex_);
	return messages_;
}

std::vector<int64_t> NotifyListener::times(const std::string &text) const
{
	std::vector<int64_t> out;
	for (const Message &m : messages()) {
		if (m.text == text)
			out.push_back(m.atNs);
	}
	return out;
}

} /* namespace facekiosk::test */
