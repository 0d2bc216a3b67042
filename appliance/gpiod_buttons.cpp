/*
 * Buttons through libgpiod v1 (Debian 12: libgpiod-dev 1.6.3). The only file that includes gpiod.h.
 * Debian 13 ships the incompatible v2 API (gpiod_chip_open(path) + line requests); porting means
 * replacing this file alone, behind LineSource (docs/operator.md, "GPIO").
 */
#include <cerrno>
#include <cstring>
#include <gpiod.h>

#include "appliance/buttons.h"
#include "appliance/frame.h"
#include "appliance/log.h"

namespace facekiosk::appliance {

namespace {

class GpiodLineSource : public LineSource
{
public:
	~GpiodLineSource() override
	{
		for (gpiod_line *l : lines_) {
			if (l)
				gpiod_line_release(l);
		}
		if (chip_)
			gpiod_chip_close(chip_);
	}

	std::span<const int> fds() const override { return fds_; }

	int readEvents(int fd, std::span<LineEvent> out) override
	{
		for (int i = 0; i < kButtonCount; ++i) {
			if (fds_[i] != fd)
				continue;
			gpiod_line_event events[16];
			int n = gpiod_line_event_read_multiple(lines_[i], events, 16);
			if (n < 0) {
				int err = errno;
				return err == EAGAIN ? 0 : -err;
			}
			int count = 0;
			/* The kernel's timestamps are CLOCK_REALTIME on older kernels: use our steady clock. */
			int64_t ts = nowNs();
			for (int e = 0; e < n && count < static_cast<int>(out.size()); ++e)
				out[count++] = LineEvent{i, events[e].event_type == GPIOD_LINE_EVENT_RISING_EDGE, ts};
			return count;
		}
		return -EINVAL;
	}

	gpiod_chip *chip_ = nullptr;
	std::array<gpiod_line *, kButtonCount> lines_{};
	std::array<int, kButtonCount> fds_{-1, -1, -1, -1};
};

} /* namespace */

std::unique_ptr<LineSource> createGpiodLineSource(const std::string &chip, const ButtonLineNames &names,
						  bool activeLow)
{
	auto src = std::make_unique<GpiodLineSource>();
	src->chip_ = gpiod_chip_open_lookup(chip.c_str());
	if (!src->chip_) {
		int err = errno;
		log().error("buttons.chip: cannot open GPIO chip '{}': {}", chip, std::strerror(err));
		return nullptr;
	}
	for (int i = 0; i < kButtonCount; ++i) {
		gpiod_line *line = gpiod_chip_find_line(src->chip_, names[i].c_str());
		if (!line) {
			log().error("buttons.{}: no line named '{}' on GPIO chip '{}'", buttonName(static_cast<Button>(i)),
				    names[i], chip);
			return nullptr;
		}
		gpiod_line_request_config cfg{};
		cfg.consumer = "facekioskd";
		cfg.request_type = GPIOD_LINE_REQUEST_EVENT_BOTH_EDGES;
		cfg.flags = activeLow ? GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_UP : GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_DOWN;
		if (gpiod_line_request(line, &cfg, 0) < 0) {
			/* Some chips refuse bias settings: retry without them rather than give up. */
			cfg.flags = 0;
			if (gpiod_line_request(line, &cfg, 0) < 0) {
				int err = errno;
				log().error("buttons.{}: cannot request line '{}' for edge events: {}",
					    buttonName(static_cast<Button>(i)), names[i], std::strerror(err));
				return nullptr;
			}
		}
		src->lines_[i] = line;
		src->fds_[i] = gpiod_line_event_get_fd(line);
	}
	return src;
}

} /* namespace facekiosk::appliance */
