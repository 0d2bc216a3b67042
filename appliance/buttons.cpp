#include "appliance/buttons.h"

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "appliance/frame.h"
#include "appliance/log.h"

namespace facekiosk::appliance {

const char *buttonName(Button b)
{
	switch (b) {
	case Button::NextPerson:
		return "next_person";
	case Button::PreviousPerson:
		return "previous_person";
	case Button::NextAvatar:
		return "next_avatar";
	case Button::RestartLearning:
		return "restart_learning";
	}
	return "?";
}

std::unique_ptr<FakeLineSource> FakeLineSource::create(const ButtonLineNames &names)
{
	int fds[2];
	if (pipe2(fds, O_CLOEXEC | O_NONBLOCK) < 0) {
		int err = errno;
		log().error("Failed to create the fake button pipe: {}", std::strerror(err));
		return nullptr;
	}
	std::unique_ptr<FakeLineSource> s(new FakeLineSource(names));
	s->readFd_ = fds[0];
	s->writeFd_ = fds[1];
	s->pending_.reserve(256);
	return s;
}

std::unique_ptr<FakeLineSource> FakeLineSource::createFifo(const std::string &path, const ButtonLineNames &names)
{
	if (mkfifo(path.c_str(), 0660) < 0 && errno != EEXIST) {
		int err = errno;
		log().error("Failed to create the fake button FIFO {}: {}", path, std::strerror(err));
		return nullptr;
	}
	/* O_RDWR keeps a writer open ourselves, so the FIFO never reports EOF between test writes. */
	int fd = open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
	if (fd < 0) {
		int err = errno;
		log().error("Failed to open the fake button FIFO {}: {}", path, std::strerror(err));
		return nullptr;
	}
	std::unique_ptr<FakeLineSource> s(new FakeLineSource(names));
	s->readFd_ = fd;
	s->writeFd_ = dup(fd);
	s->pending_.reserve(256);
	return s;
}

FakeLineSource::~FakeLineSource()
{
	if (readFd_ >= 0)
		close(readFd_);
	if (writeFd_ >= 0)
		close(writeFd_);
}

int FakeLineSource::inject(Button b, bool high)
{
	char rec[128];
	int n = std::snprintf(rec, sizeof(rec), "%s %d\n", names_[static_cast<int>(b)].c_str(), high ? 1 : 0);
	if (n <= 0 || n >= static_cast<int>(sizeof(rec)))
		return -EINVAL;
	if (write(writeFd_, rec, n) != n)
		return -errno;
	return 0;
}

int FakeLineSource::readEvents(int fd, std::span<LineEvent> out)
{
	if (fd != readFd_)
		return -EINVAL;
	char buf[256];
	ssize_t n = read(fd, buf, sizeof(buf));
	if (n < 0)
		return errno == EAGAIN ? 0 : -errno;
	int count = 0;
	int64_t ts = nowNs();
	for (ssize_t i = 0; i < n; ++i) {
		if (buf[i] != '\n') {
			if (pending_.size() < 200)
				pending_ += buf[i];
			continue;
		}
		std::size_t sp = pending_.rfind(' ');
		if (sp != std::string::npos && count < static_cast<int>(out.size())) {
			std::string_view name(pending_.data(), sp);
			char level = pending_[sp + 1];
			for (int l = 0; l < kButtonCount; ++l) {
				if (names_[l] == name && (level == '0' || level == '1'))
					out[count++] = LineEvent{l, level == '1', ts};
			}
		}
		pending_.clear();
	}
	return count;
}

ButtonDecoder::ButtonDecoder(int debounceMs, int longPressMs, bool activeLow)
	: debounceNs_(int64_t(debounceMs) * 1000000), longPressNs_(int64_t(longPressMs) * 1000000),
	  activeLow_(activeLow)
{
}

void ButtonDecoder::onLineEvent(const LineEvent &event)
{
	if (event.line < 0 || event.line >= kButtonCount)
		return;
	Line &l = lines_[event.line];
	bool active = event.high != activeLow_;
	if (active != l.rawActive) {
		l.rawActive = active;
		l.rawSinceNs = event.timestampNs;
	}
}

std::optional<ButtonEvent> ButtonDecoder::poll(int64_t nowNs)
{
	for (int i = 0; i < kButtonCount; ++i) {
		Line &l = lines_[i];
		if (l.rawActive != l.stableActive && nowNs - l.rawSinceNs >= debounceNs_) {
			l.stableActive = l.rawActive;
			if (l.stableActive) {
				l.pressedAtNs = l.rawSinceNs;
				l.longSent = false;
			} else if (!l.longSent) {
				l.pendingShort = true;
			}
		}
		if (l.stableActive && !l.longSent && nowNs - l.pressedAtNs >= longPressNs_) {
			l.longSent = true;
			l.pendingLong = true;
		}
		if (l.pendingLong) {
			l.pendingLong = false;
			return ButtonEvent{static_cast<Button>(i), true};
		}
		if (l.pendingShort) {
			l.pendingShort = false;
			return ButtonEvent{static_cast<Button>(i), false};
		}
	}
	return std::nullopt;
}

} /* namespace facekiosk::appliance */
