#include <cerrno>
#include <chrono>
#include <cmath>
#include <limits>
#include <cstring>
#include <filesystem>
#include <fcntl.h>
#include <fstream>
#include <future>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <sys/stat.h>
#include <thread>
#include <unistd.h>
#include <vector>

#include "appliance/display.h"
#include "appliance/frame.h"
#include "appliance/mailbox.h"
#include "appliance/metrics.h"
#include "appliance/scanout.h"
#include "appliance/state.h"
#include "tests/support/alloc_counter.h"
#include "tests/support/test_support.h"

using namespace facekiosk::appliance;

TEST(Mailbox, LatestWinsAndCountsDrops)
{
	Mailbox<int> m;
	EXPECT_FALSE(m.take());
	m.back() = 1;
	EXPECT_FALSE(m.publish());
	m.back() = 2;
	EXPECT_TRUE(m.publish()) << "1 was never read: dropped";
	ASSERT_TRUE(m.take());
	EXPECT_EQ(m.front(), 2);
	EXPECT_FALSE(m.take());
	EXPECT_EQ(m.front(), 2);
	EXPECT_EQ(m.dropped(), 1u);
}

TEST(Mailbox, ReaderNeverSeesOlderThanWhatItSaw)
{
	Mailbox<std::array<uint64_t, 64>> m;
	constexpr uint64_t kN = 200000;
	std::thread writer([&] {
		for (uint64_t i = 1; i <= kN; ++i) {
			m.back().fill(i); /* a torn slot would mix values */
			(void)m.publish();
		}
	});
	uint64_t last = 0;
	bool torn = false, backwards = false;
	while (last < kN) {
		if (!m.waitFor(std::chrono::milliseconds(100)))
			continue;
		const auto &v = m.front();
		for (uint64_t x : v)
			torn |= x != v[0];
		backwards |= v[0] <= last;
		last = v[0];
	}
	writer.join();
	EXPECT_FALSE(torn);
	EXPECT_FALSE(backwards);
}

TEST(Mailbox, PublishAndTakeDoNotAllocate)
{
	Mailbox<std::array<float, 128>> m;
	facekiosk::test::AllocCounter counter;
	for (int i = 0; i < 1000; ++i) {
		m.back()[0] = float(i);
		(void)m.publish();
		(void)m.take();
	}
	EXPECT_EQ(counter.count(), 0u);
}

TEST(LatencyHistogram, Quantiles)
{
	LatencyHistogram h;
	EXPECT_EQ(h.quantileMs(0.5), 0.0);
	for (int i = 1; i <= 100; ++i)
		h.add(int64_t(i) * 1000000); /* 1..100 ms */
	EXPECT_NEAR(h.quantileMs(0.5), 50.0, 0.2);
	EXPECT_NEAR(h.quantileMs(0.99), 99.0, 0.2);
	h.add(int64_t(10) * 1000 * 1000000); /* 10 s lands in the overflow bucket */
	EXPECT_EQ(h.count(), 101u);
	h.reset();
	EXPECT_EQ(h.count(), 0u);
}

TEST(Metrics, PrometheusTextAndAtomicWrite)
{
	Metrics m;
	m.framesPresented = 42;
	m.buttonPresses[static_cast<int>(Button::NextAvatar)] = 3;
	m.usbErrors = 7;
	MetricsSnapshot s;
	s.fps = 29.5;
	s.latencyP50Ms = 12;
	s.processStarts = 4;
	s.state = "tracking";
	std::string text = formatPrometheus(m, s);
	EXPECT_NE(text.find("# TYPE facekiosk_fps gauge\nfacekiosk_fps 29.5\n"), std::string::npos) << text;
	EXPECT_NE(text.find("facekiosk_latency_seconds{quantile=\"0.5\"} 0.012\n"), std::string::npos);
	EXPECT_NE(text.find("facekiosk_frames_presented_total 42\n"), std::string::npos);
	EXPECT_NE(text.find("facekiosk_button_presses_total{button=\"next_avatar\"} 3\n"), std::string::npos);
	EXPECT_NE(text.find("facekiosk_usb_errors_total 7\n"), std::string::npos);
	EXPECT_NE(text.find("facekiosk_state{state=\"tracking\"} 1\n"), std::string::npos);
	EXPECT_NE(text.find("facekiosk_state{state=\"attract\"} 0\n"), std::string::npos);

	auto dir = facekiosk::test::makeTempDir("metrics");
	std::string path = (dir / "facekiosk.prom").string();
	ASSERT_EQ(writeFileAtomically(path, text), 0);
	EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
	EXPECT_EQ(previousProcessStarts(path), 4u);
	EXPECT_EQ(previousProcessStarts((dir / "absent.prom").string()), 0u);
	EXPECT_LT(writeFileAtomically((dir / "no/such/dir.prom").string(), text), 0);
}

namespace {

std::string readAll(const std::string &path)
{
	std::ifstream in(path);
	return std::string((std::istreambuf_iterator<char>(in)), {});
}

} /* namespace */

TEST(TextfileWriter, WritesTheNewestTextOnItsOwnThread)
{
	auto dir = facekiosk::test::makeTempDir("textfile");
	const std::string path = (dir / "facekiosk.prom").string();
	{
		TextfileWriter writer(path);
		writer.submit("one\n");
		writer.flush();
		EXPECT_EQ(readAll(path), "one\n");
		writer.submit("two\n");
		writer.submit("three\n");
		writer.flush();
		EXPECT_EQ(readAll(path), "three\n");
		EXPECT_EQ(writer.written() + writer.superseded(), 3u);
		writer.submit("last\n");
	} /* the destructor writes what is still pending */
	EXPECT_EQ(readAll(path), "last\n");
	EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
}

/* A disk that does not answer (here: the temporary file is a FIFO nobody reads, so open() blocks) must not
 * hold the thread that submits: that thread sends the watchdog pings. */
TEST(TextfileWriter, SubmitDoesNotWaitForABlockedDisk)
{
	auto dir = facekiosk::test::makeTempDir("textfile-blocked");
	const std::string path = (dir / "facekiosk.prom").string();
	ASSERT_EQ(mkfifo((path + ".tmp").c_str(), 0600), 0) << std::strerror(errno);
	TextfileWriter writer(path);
	auto submits = std::async(std::launch::async, [&] {
		for (const char *text : {"first\n", "second\n", "third\n"})
			writer.submit(text);
	});
	const bool returned = submits.wait_for(std::chrono::seconds(30)) == std::future_status::ready;
	EXPECT_TRUE(returned) << "submit() waited for the blocked write";
	EXPECT_EQ(writer.written(), 0u);

	/* Unblock: read what the thread wrote into the FIFO, then the newest text lands in the file. */
	int fd = open((path + ".tmp").c_str(), O_RDONLY | O_CLOEXEC);
	ASSERT_GE(fd, 0);
	std::string got;
	char buf[64];
	for (ssize_t n; (n = read(fd, buf, sizeof(buf))) > 0;)
		got.append(buf, static_cast<std::size_t>(n));
	close(fd);
	EXPECT_TRUE(got == "first\n" || got == "second\n" || got == "third\n") << got;
	/* fsync() refuses a FIFO: that write fails (logged), the next one makes a regular file. */
	submits.wait();
	writer.submit("after\n");
	writer.flush();
	EXPECT_EQ(readAll(path), "after\n");
	EXPECT_EQ(writer.written() + writer.superseded(), 4u);
}

TEST(StateMachine, Transitions)
{
	constexpr int64_t kMs = 1000000;
	StateMachine sm(2000);
	EXPECT_EQ(sm.update(CameraState::Starting, -1, 0, 0), AppState::Starting);
	EXPECT_EQ(sm.update(CameraState::Absent, -1, 10 * kMs, 0), AppState::NoCamera);
	EXPECT_EQ(sm.update(CameraState::Streaming, 0, 20 * kMs, 0), AppState::Attract);
	EXPECT_EQ(sm.update(CameraState::Streaming, 1, 30 * kMs, 0), AppState::Tracking);
	EXPECT_EQ(sm.update(CameraState::Streaming, 0, 1000 * kMs, 0), AppState::Tracking) << "held through a short gap";
	EXPECT_EQ(sm.update(CameraState::Streaming, 0, 2100 * kMs, 0), AppState::Attract);
	EXPECT_EQ(sm.update(CameraState::Streaming, 2, 2200 * kMs, 2500 * kMs), AppState::Switching);
	EXPECT_EQ(sm.update(CameraState::Streaming, 2, 2600 * kMs, 2500 * kMs), AppState::Tracking);
	EXPECT_EQ(sm.update(CameraState::Absent, -1, 2700 * kMs, 0), AppState::NoCamera);
	EXPECT_EQ(sm.update(CameraState::Streaming, -1, 2800 * kMs, 0), AppState::Attract) << "replugged: nobody yet";
}

TEST(Tilt, KeepsHeadCentred)
{
	EXPECT_FALSE(tiltCorrection(0, 0.02, 1.2, 15)) << "inside the dead band";
	auto up = tiltCorrection(0, 0.3, 1.2, 15);
	ASSERT_TRUE(up);
	EXPECT_NEAR(*up, 14.04, 0.1);
	auto clamped = tiltCorrection(10, 0.6, 1.0, 15);
	ASSERT_TRUE(clamped);
	EXPECT_EQ(*clamped, 15);
	EXPECT_FALSE(tiltCorrection(15, 0.6, 1.0, 15)) << "already at the limit";
	EXPECT_FALSE(tiltCorrection(0, 0.3, 0.0, 15)) << "no depth";
}

TEST(AvatarTurn, ClampsWildPosesAndPassesTheRest)
{
	Track t;
	t.headRotationRad = {0.3f, -0.2f, 0.1f};
	EXPECT_EQ(avatarRotationRad(t), t.headRotationRad) << "a visitor's ordinary turn is shown as it is";
	t.headRotationRad = {2.0f, -1.5f, 3.0f};
	const std::array<float, 3> clamped{kAvatarMaxYawRad, -kAvatarMaxPitchRad, kAvatarMaxRollRad};
	EXPECT_EQ(avatarRotationRad(t), clamped);
	t.headRotationRad = {-2.0f, std::nanf(""), -std::numeric_limits<float>::infinity()};
	const std::array<float, 3> guarded{-kAvatarMaxYawRad, 0.0f, 0.0f};
	EXPECT_EQ(avatarRotationRad(t), guarded) << "a non-finite angle shows as facing the visitor";
}

TEST(Scanout, LetterboxesAndConverts)
{
	std::vector<uint8_t> src(4 * 2 * 4, 0);
	for (int i = 0; i < 8; ++i) {
		src[i * 4 + 0] = 255; /* red */
	}
	Scanout s;
	s.configure(4, 2, 8, 8, Scanout::Format{});
	std::vector<uint8_t> dst(8 * 8 * 4, 0xAA);
	s.blit(RgbaView{src, 4, 2}, dst.data(), 8 * 4);
	uint32_t top, mid;
	std::memcpy(&top, &dst[0], 4);
	std::memcpy(&mid, &dst[(4 * 8 + 3) * 4], 4);
	EXPECT_EQ(top, 0u) << "bar above the picture";
	EXPECT_EQ(mid, 0x00FF0000u) << "XRGB8888 red";
}

/* The file sink hands frames to its writer thread: every presented frame reaches the files, in order, and
 * present() itself neither encodes nor allocates. */
TEST(FileDisplay, WritesEveryPresentedFrameInOrder)
{
	auto dir = facekiosk::test::makeTempDir("file-display") / "frames";
	constexpr int kW = 64, kH = 48, kFrames = 40;
	std::vector<uint8_t> rgba(kW * kH * 4);
	{
		auto display = createFileDisplay(dir.string(), 30);
		ASSERT_EQ(display->configure(kW, kH), 0);
		facekiosk::test::AllocCounter counter;
		for (int i = 0; i < kFrames; ++i) {
			for (int p = 0; p < kW * kH; ++p) {
				rgba[p * 4 + 0] = uint8_t(i * 5); /* red says which frame this is */
				rgba[p * 4 + 1] = 0;
				rgba[p * 4 + 2] = 200;
				rgba[p * 4 + 3] = 255;
			}
			ASSERT_EQ(display->present(RgbaView{rgba, kW, kH}), 0);
			/* A writer behind by every slot drops frames; pace like a display so that none is dropped. */
			std::this_thread::sleep_for(std::chrono::milliseconds(10));
		}
		EXPECT_EQ(counter.count(), 0u);
	} /* destruction drains the queue */
	for (int i = 0; i < kFrames; ++i) {
		char name[32];
		std::snprintf(name, sizeof(name), "frame-%06d.png", i);
		cv::Mat bgr = cv::imread((dir / name).string());
		ASSERT_FALSE(bgr.empty()) << name;
		EXPECT_EQ(bgr.at<cv::Vec3b>(kH / 2, kW / 2), cv::Vec3b(200, 0, uint8_t(i * 5))) << name;
	}
	EXPECT_FALSE(std::filesystem::exists(dir / "frame-000040.png"));
}

TEST(FileDisplay, AFailedWriteIsReturnedByPresent)
{
	auto dir = facekiosk::test::makeTempDir("file-display-fail") / "frames";
	constexpr int kW = 16, kH = 16;
	std::vector<uint8_t> rgba(kW * kH * 4, 128);
	auto display = createFileDisplay(dir.string(), 30);
	ASSERT_EQ(display->configure(kW, kH), 0);
	/* The directory goes away under the sink: a plain file stands in its place. */
	std::filesystem::remove_all(dir);
	std::ofstream(dir.string()) << "not a directory";
	int ret = 0;
	for (int i = 0; i < 200 && ret == 0; ++i) {
		ret = display->present(RgbaView{rgba, kW, kH});
		std::this_thread::sleep_for(std::chrono::milliseconds(5));
	}
	EXPECT_EQ(ret, -EIO);
	EXPECT_EQ(display->present(RgbaView{rgba, 8, 8}), -EINVAL);
}
