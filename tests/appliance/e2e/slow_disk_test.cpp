/*
 * The main loop sends the watchdog pings and submits the metrics textfile. A disk that does not answer must
 * not hold the pings (docs/threading.md: a 465 ms gap between pings in CI, when that write was the loop's only
 * call that could block): here the textfile's temporary file is a FIFO nobody reads, so the write blocks for
 * as long as the test wants.
 */
#include <cerrno>
#include <chrono>
#include <cstring>
#include <fcntl.h>
#include <fstream>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <thread>
#include <unistd.h>

#include "appliance/app.h"
#include "appliance/synthetic.h"
#include "tests/appliance/support/e2e_helpers.h"
#include "tests/support/test_support.h"

using namespace facekiosk::appliance;
using namespace std::chrono_literals;

TEST(ApplianceSlowDisk, WatchdogPingsGoOnWhileTheMetricsWriteIsBlocked)
{
	auto dir = facekiosk::test::makeTempDir("slow-disk");
	facekiosk::test::NotifyListener notify((dir / "notify.sock").string());
	ASSERT_TRUE(notify.ok());
	facekiosk::test::exportNotifyEnv(notify, 400000);

	Config config;
	config.camera.source = "synthetic";
	config.avatar.names = {"builtin"};
	facekiosk::test::useTestOutputs(config, dir); /* metrics every second */
	std::string error;
	ASSERT_EQ(validateConfig(config, &error), 0) << error;
	const std::string tmp = config.metrics.textfile + ".tmp";
	ASSERT_EQ(mkfifo(tmp.c_str(), 0600), 0) << std::strerror(errno);

	ButtonLineNames names{config.buttons.nextPerson, config.buttons.previousPerson, config.buttons.nextAvatar,
			      config.buttons.restartLearning};
	Components c;
	auto source = std::make_unique<SyntheticFrameSource>(30, threadPriority(config, ThreadRole::Usb));
	source->setPeople(1);
	c.source = std::move(source);
	c.expression = std::make_unique<SyntheticExpressionSource>();
	c.avatar = std::make_unique<BuiltinAvatarView>(config.avatar.names);
	c.display = createDisplay(config);
	c.buttons = FakeLineSource::create(names);
	ASSERT_TRUE(c.buttons);
	auto app = App::create(config, std::move(c));
	ASSERT_TRUE(app);
	int status = -1;
	std::thread runner([&] { status = app->run(); });

	for (int i = 0; i < 600 && notify.times("READY=1").empty(); ++i)
		std::this_thread::sleep_for(50ms);
	ASSERT_EQ(notify.times("READY=1").size(), 1u);
	/* The first metrics write (1 s in) blocks on the FIFO; watch the pings for 2 s after it. */
	std::this_thread::sleep_for(1500ms);
	const int64_t windowStart = nowNs();
	std::this_thread::sleep_for(2s);
	const int64_t windowEnd = nowNs();
	const bool stillBlocked = !std::filesystem::exists(config.metrics.textfile);

	/* Unblock (drain the FIFO until the writer closes it), stop, and look at what was sent and written. */
	int fd = open(tmp.c_str(), O_RDONLY | O_CLOEXEC);
	ASSERT_GE(fd, 0);
	char buf[4096];
	while (read(fd, buf, sizeof(buf)) > 0) {
	}
	close(fd);
	app->requestStop();
	runner.join();
	EXPECT_EQ(status, 0);

	EXPECT_TRUE(stillBlocked) << "the metrics write was not blocked during the window";
	int pingsInWindow = 0;
	for (int64_t t : notify.times("WATCHDOG=1"))
		pingsInWindow += t >= windowStart && t < windowEnd;
	/* Checked every 100 ms, pinged when frames completed: about 20 here, none if the loop were held. */
	EXPECT_GE(pingsInWindow, 5);
	std::ifstream in(config.metrics.textfile);
	std::string text((std::istreambuf_iterator<char>(in)), {});
	EXPECT_NE(text.find("facekiosk_frames_presented_total "), std::string::npos) << text;
}
