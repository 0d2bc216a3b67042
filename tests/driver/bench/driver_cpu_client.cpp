/*
 * Our side of bench_cpu: KinectDevice + the libusb transport stream 11-bit depth and Bayer colour,
 * and a consumer thread unpacks depth and demosaics colour (the same work libfreenect does for
 * FREENECT_DEPTH_11BIT + FREENECT_VIDEO_RGB) until NFRAMES of each arrived; prints the line
 *   cpu_s=<user+sys> wall_s=<from first frame> frames_depth=<n> frames_rgb=<n> threads=<name:ms,...>
 */
#include <sys/resource.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <vector>

#include "driver/conversions.h"
#include "driver/kinect_device.h"
#include "tests/driver/bench/thread_ticks.h"

using namespace facekiosk::driver;

namespace {

double cpuNow()
{
	rusage ru;
	getrusage(RUSAGE_SELF, &ru);
	return double(ru.ru_utime.tv_sec) + ru.ru_utime.tv_usec / 1e6 + double(ru.ru_stime.tv_sec) +
	       ru.ru_stime.tv_usec / 1e6;
}

/* One buffer pair per stream: latest-wins, like the appliance's mailbox. */
class Sink : public FrameSink
{
public:
	Sink()
	{
		for (auto &s : bufs_)
			for (auto &b : s)
				b.assign(kDepth11FrameBytes, 0);
	}
	std::span<uint8_t> acquire(StreamType stream, size_t bytes) override
	{
		std::lock_guard lock(m_);
		const size_t s = size_t(stream);
		return std::span<uint8_t>(bufs_[s][writeIdx_[s]].data(), bytes);
	}
	void commit(std::span<uint8_t>, const FrameInfo &info) override
	{
		if (info.status != FrameStatus::Ok)
			return;
		std::lock_guard lock(m_);
		const size_t s = size_t(info.stream);
		ready_[s] = writeIdx_[s];
		writeIdx_[s] ^= 1;
		fresh_[s] = true;
		cv_.notify_one();
	}
	/* \return stream index with a fresh frame, or -1 on timeout */
	int take(const uint8_t **data, std::chrono::milliseconds timeout)
	{
		std::unique_lock lock(m_);
		if (!cv_.wait_for(lock, timeout, [this] { return fresh_[0] || fresh_[1]; }))
			return -1;
		const int s = fresh_[0] ? 0 : 1;
		fresh_[s] = false;
		*data = bufs_[s][ready_[s]].data();
		return s;
	}

private:
	std::mutex m_;
	std::condition_variable cv_;
	std::vector<uint8_t> bufs_[kNumStreams][2];
	size_t writeIdx_[kNumStreams] = {0, 0}, ready_[kNumStreams] = {1, 1};
	bool fresh_[kNumStreams] = {false, false};
};

} /* namespace */

int main(int argc, char **argv)
{
	const int want = argc > 1 ? std::atoi(argv[1]) : 150;
	Sink sink;
	auto device = KinectDevice::create(createLibusbTransport(), &sink);
	if (!device || device->open() < 0 || device->start() < 0) {
		std::fprintf(stderr, "driver-cpu-client: no device\n");
		return 1;
	}
	std::vector<uint16_t> depth(kFramePixels);
	std::vector<uint8_t> rgb(kFramePixels * 3);
	int frames[2] = {0, 0};
	double cpu0 = 0;
	auto wall0 = std::chrono::steady_clock::now();
	const auto deadline = wall0 + std::chrono::seconds(60);
	while ((frames[0] < want || frames[1] < want) && std::chrono::steady_clock::now() < deadline) {
		const uint8_t *data = nullptr;
		const int s = sink.take(&data, std::chrono::milliseconds(100));
		if (s < 0)
			continue;
		/* The copy out of the USB buffer happens under the same rule as the appliance: convert here. */
		if (s == 0)
			(void)unpackDepth11(std::span<const uint8_t>(data, kDepth11FrameBytes), depth);
		else
			(void)bayerGrbgToRgb(std::span<const uint8_t>(data, kBayerFrameBytes), rgb, kFrameWidth,
					     kFrameHeight);
		if (frames[0] + frames[1] == 0) {
			cpu0 = cpuNow();
			wall0 = std::chrono::steady_clock::now();
		}
		frames[s]++;
	}
	const double cpu = cpuNow() - cpu0;
	const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
	std::printf("cpu_s=%.4f wall_s=%.4f frames_depth=%d frames_rgb=%d", cpu, wall, frames[0], frames[1]);
	printThreadTicks(stdout); /* before stop(): the driver's threads still exist */
	std::printf("\n");
	device->stop();
	device.reset();
	return frames[0] >= want && frames[1] >= want ? 0 : 1;
}
