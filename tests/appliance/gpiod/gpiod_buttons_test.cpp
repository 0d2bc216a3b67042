/*
 * The real libgpiod button source against a gpio-sim chip (configfs). Skips with 77 where gpio-sim is
 * absent (this host; the packaging VM test loads the module). Lines are pulled up (released, active low)
 * and down (pressed) through sim_gpioN/pull, as tests/vm does.
 */
#include <chrono>
#include <fstream>
#include <gtest/gtest.h>
#include <poll.h>
#include <thread>

#include "appliance/buttons.h"
#include "appliance/frame.h"
#include "tests/support/test_support.h"

using namespace facekiosk::appliance;
namespace fs = std::filesystem;

namespace {

const fs::path kConfigfs = "/sys/kernel/config/gpio-sim";
const facekiosk::test::Requirement kGpioSim{"a gpio-sim chip (configfs /sys/kernel/config/gpio-sim; modprobe gpio-sim)",
					    [] { return fs::is_directory(kConfigfs); }};

bool put(const fs::path &p, const std::string &v)
{
	std::ofstream f(p);
	f << v;
	return static_cast<bool>(f.flush());
}

std::string get(const fs::path &p)
{
	std::ifstream f(p);
	std::string s;
	f >> s;
	return s;
}

struct SimChip {
	fs::path dir = kConfigfs / ("facekiosk-test-" + std::to_string(getpid()));
	std::string chipName, devName;
	const ButtonLineNames names{"FK_NEXT_PERSON", "FK_PREVIOUS_PERSON", "FK_NEXT_AVATAR", "FK_RESTART"};

	bool create()
	{
		fs::create_directories(dir / "gpio-bank0");
		if (!put(dir / "gpio-bank0/num_lines", "4"))
			return false;
		for (int i = 0; i < 4; ++i) {
			fs::create_directories(dir / "gpio-bank0" / ("line" + std::to_string(i)));
			put(dir / "gpio-bank0" / ("line" + std::to_string(i)) / "name", names[i]);
		}
		if (!put(dir / "live", "1"))
			return false;
		chipName = get(dir / "gpio-bank0/chip_name");
		devName = get(dir / "dev_name");
		return !chipName.empty();
	}
	void pull(int line, bool up)
	{
		put(fs::path("/sys/devices/platform") / devName / chipName / ("sim_gpio" + std::to_string(line)) / "pull",
		    up ? "pull-up" : "pull-down");
	}
	~SimChip()
	{
		put(dir / "live", "0");
		for (int i = 0; i < 4; ++i)
			fs::remove(dir / "gpio-bank0" / ("line" + std::to_string(i)));
		fs::remove(dir / "gpio-bank0");
		fs::remove(dir);
	}
};

} /* namespace */

TEST(GpiodButtons, PressOnSimulatedChip)
{
	SimChip sim;
	ASSERT_TRUE(sim.create());
	for (int i = 0; i < 4; ++i)
		sim.pull(i, true); /* released */
	auto src = createGpiodLineSource(sim.chipName, sim.names, true);
	ASSERT_TRUE(src);
	ButtonDecoder decoder(30, 3000, true);
	std::vector<ButtonEvent> got;
	auto pump = [&](int ms) {
		int64_t end = nowNs() + int64_t(ms) * 1000000;
		while (nowNs() < end) {
			for (int fd : src->fds()) {
				pollfd p{fd, POLLIN, 0};
				if (poll(&p, 1, 1) > 0) {
					LineEvent ev[16];
					int n = src->readEvents(fd, ev);
					for (int k = 0; k < n; ++k)
						decoder.onLineEvent(ev[k]);
				}
			}
			while (auto e = decoder.poll(nowNs()))
				got.push_back(*e);
		}
	};
	sim.pull(2, false); /* press next avatar */
	pump(100);
	sim.pull(2, true);
	pump(100);
	ASSERT_EQ(got.size(), 1u);
	EXPECT_EQ(got[0].button, Button::NextAvatar);
	EXPECT_FALSE(got[0].longPress);
}

TEST(GpiodButtons, MissingLineIsAnError)
{
	SimChip sim;
	ASSERT_TRUE(sim.create());
	ButtonLineNames wrong = sim.names;
	wrong[3] = "NO_SUCH_LINE";
	EXPECT_FALSE(createGpiodLineSource(sim.chipName, wrong, true));
}
