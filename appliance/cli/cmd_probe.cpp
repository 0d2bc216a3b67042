/*
 * facekiosk probe --frames N [--json] [--save-png DIR] [--record DIR] [--timeout S]
 *
 * Opens the Kinect, streams depth (11-bit) and colour (Bayer -> RGB) until N frames of each arrived,
 * and prints per-stream statistics; with --json the last line of stdout is one JSON object. Across an
 * unplug it waits for the replug and goes on counting until N frames or the timeout.
 * Exit status: 0 all frames arrived, 1 runtime failure (no Kinect, timeout, I/O), 2 usage.
 */
#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "appliance/cli/commands.h"
#include "driver/conversions.h"
#include "driver/frame_pairing.h"
#include "driver/kinect_device.h"
#include "driver/recording/fakenect.h"

namespace facekiosk::appliance::cli {

namespace {

namespace drv = facekiosk::driver;
using Clock = std::chrono::steady_clock;

std::atomic<bool> gStop{false};

void onSignal(int)
{
	gStop = true;
}

constexpr size_t kBuffersPerStream = 6;

/*
 * The probe's frame pool: fixed buffers per stream and a ring of completed frames for the main
 * thread. acquire()/commit() run on the USB event thread and only move indices.
 */
class ProbeSink : public drv::FrameSink
{
public:
	struct Ready {
		size_t stream, index;
		drv::FrameInfo info;
	};

	ProbeSink()
	{
		for (size_t s = 0; s < drv::kNumStreams; s++)
			for (size_t i = 0; i < kBuffersPerStream; i++) {
				buffers_[s][i].assign(drv::kDepth11FrameBytes, 0);
				free_[s][i] = true;
			}
	}

	std::span<uint8_t> acquire(drv::StreamType stream, size_t bytes) override
	{
		std::lock_guard lock(mutex_);
		const size_t s = size_t(stream);
		for (size_t i = 0; i < kBuffersPerStream; i++)
			if (free_[s][i] && buffers_[s][i].size() >= bytes) {
				free_[s][i] = false;
				return std::span<uint8_t>(buffers_[s][i].data(), bytes);
			}
		/* Latest wins (as the appliance's mailbox): reuse this stream's oldest unconsumed frame. */
		for (size_t k = 0; k < count_; k++) {
			Ready &r = ready_[(head_ + k) % ready_.size()];
			if (r.stream != s)
				continue;
			const size_t index = r.index;
			for (size_t j = k; j + 1 < count_; j++)
				ready_[(head_ + j) % ready_.size()] = ready_[(head_ + j + 1) % ready_.size()];
			count_--;
			skipped_[s]++;
			return std::span<uint8_t>(buffers_[s][index].data(), bytes);
		}
		return {};
	}

	/** \brief Frames replaced by newer ones before the consumer got to them. */
	uint64_t skipped(size_t stream)
	{
		std::lock_guard lock(mutex_);
		return skipped_[stream];
	}

	void commit(std::span<uint8_t> buffer, const drv::FrameInfo &info) override
	{
		std::lock_guard lock(mutex_);
		const size_t s = size_t(info.stream);
		size_t index = 0;
		while (index < kBuffersPerStream && buffers_[s][index].data() != buffer.data())
			index++;
		if (index == kBuffersPerStream)
			return;
		if (info.status != drv::FrameStatus::Ok || count_ == ready_.size()) {
			free_[s][index] = true;
			return;
		}
		ready_[(head_ + count_) % ready_.size()] = Ready{s, index, info};
		count_++;
		cv_.notify_one();
	}

	void deviceEvent(drv::DeviceEvent event) override
	{
		std::lock_guard lock(mutex_);
		if (event == drv::DeviceEvent::Lost)
			lostEvents_++;
		else
			backEvents_++;
		cv_.notify_one();
	}

	/** \brief Wait up to `timeout` for a completed frame. */
	bool pop(Ready *out, std::chrono::milliseconds timeout)
	{
		std::unique_lock lock(mutex_);
		if (!cv_.wait_for(lock, timeout, [this] { return count_ > 0; }))
			return false;
		*out = ready_[head_];
		head_ = (head_ + 1) % ready_.size();
		count_--;
		return true;
	}

	std::span<const uint8_t> data(const Ready &r) const
	{
		return std::span<const uint8_t>(buffers_[r.stream][r.index].data(), r.info.bytes);
	}

	void release(const Ready &r)
	{
		std::lock_guard lock(mutex_);
		free_[r.stream][r.index] = true;
	}

	int lostEvents()
	{
		std::lock_guard lock(mutex_);
		return lostEvents_;
	}

private:
	std::mutex mutex_;
	std::condition_variable cv_;
	std::array<std::array<std::vector<uint8_t>, kBuffersPerStream>, drv::kNumStreams> buffers_;
	std::array<std::array<bool, kBuffersPerStream>, drv::kNumStreams> free_{};
	std::array<Ready, drv::kNumStreams * kBuffersPerStream> ready_{};
	size_t head_ = 0, count_ = 0;
	uint64_t skipped_[drv::kNumStreams] = {};
	int lostEvents_ = 0, backEvents_ = 0;
};

/* ------------------------------------------------------------------ minimal PNG writer */

/* Stored (uncompressed) deflate blocks: no zlib dependency for a debugging aid. */
uint32_t crc32(const uint8_t *p, size_t n, uint32_t crc = 0)
{
	static const std::array<uint32_t, 256> table = [] {
		std::array<uint32_t, 256> t{};
		for (uint32_t i = 0; i < 256; i++) {
			uint32_t c = i;
			for (int k = 0; k < 8; k++)
				c = c & 1 ? 0xedb88320u ^ (c >> 1) : c >> 1;
			t[i] = c;
		}
		return t;
	}();
	crc = ~crc;
	for (size_t i = 0; i < n; i++)
		crc = table[(crc ^ p[i]) & 0xff] ^ (crc >> 8);
	return ~crc;
}

void putBe32(std::vector<uint8_t> &v, uint32_t x)
{
	for (int i = 3; i >= 0; i--)
		v.push_back(uint8_t(x >> (8 * i)));
}

void pngChunk(std::vector<uint8_t> &out, const char *type, const std::vector<uint8_t> &data)
{
	putBe32(out, uint32_t(data.size()));
	const size_t start = out.size();
	out.insert(out.end(), type, type + 4);
	out.insert(out.end(), data.begin(), data.end());
	putBe32(out, crc32(out.data() + start, out.size() - start));
}

/** \brief Write a PNG: 8-bit RGB (channels 3) or 16-bit grey (channels 1, big-endian samples). */
int writePng(const std::filesystem::path &path, const uint8_t *pixels, int width, int height, int channels)
{
	const size_t rowBytes = size_t(width) * (channels == 3 ? 3 : 2);
	std::vector<uint8_t> raw;
	raw.reserve((rowBytes + 1) * size_t(height));
	for (int y = 0; y < height; y++) {
		raw.push_back(0); /* filter: none */
		const uint8_t *row = pixels + size_t(y) * rowBytes;
		if (channels == 3) {
			raw.insert(raw.end(), row, row + rowBytes);
		} else {
			for (size_t x = 0; x < rowBytes; x += 2) { /* host LE uint16 -> PNG BE */
				raw.push_back(row[x + 1]);
				raw.push_back(row[x]);
			}
		}
	}
	std::vector<uint8_t> z{0x78, 0x01};
	uint32_t a = 1, b = 0;
	for (uint8_t c : raw) {
		a = (a + c) % 65521;
		b = (b + a) % 65521;
	}
	for (size_t off = 0; off < raw.size() || off == 0; off += 65535) {
		const size_t n = std::min<size_t>(65535, raw.size() - off);
		z.push_back(off + n >= raw.size() ? 1 : 0);
		z.push_back(uint8_t(n));
		z.push_back(uint8_t(n >> 8));
		z.push_back(uint8_t(~n));
		z.push_back(uint8_t(~n >> 8));
		z.insert(z.end(), raw.begin() + long(off), raw.begin() + long(off + n));
		if (off + n >= raw.size())
			break;
	}
	putBe32(z, (b << 16) | a);

	std::vector<uint8_t> out{0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
	std::vector<uint8_t> ihdr;
	putBe32(ihdr, uint32_t(width));
	putBe32(ihdr, uint32_t(height));
	ihdr.push_back(channels == 3 ? 8 : 16);
	ihdr.push_back(channels == 3 ? 2 : 0);
	ihdr.insert(ihdr.end(), {0, 0, 0});
	pngChunk(out, "IHDR", ihdr);
	pngChunk(out, "IDAT", z);
	pngChunk(out, "IEND", {});
	std::ofstream f(path, std::ios::binary);
	f.write(reinterpret_cast<const char *>(out.data()), std::streamsize(out.size()));
	return f.good() ? 0 : -EIO;
}

/* ----------------------------------------------------------------------- statistics */

struct Latency {
	std::vector<double> ms;
	void add(double v)
	{
		if (ms.size() < ms.capacity())
			ms.push_back(v);
	}
	nlohmann::json json() const
	{
		if (ms.empty())
			return nullptr;
		std::vector<double> s = ms;
		std::sort(s.begin(), s.end());
		double sum = 0;
		for (double v : s)
			sum += v;
		return {{"mean_ms", sum / double(s.size())},
			{"p50_ms", s[s.size() / 2]},
			{"p95_ms", s[std::min(s.size() - 1, s.size() * 95 / 100)]},
			{"max_ms", s.back()}};
	}
};

struct StreamReport {
	uint64_t delivered = 0;
	Clock::time_point first, last;
	Latency sensorToDelivery; /* SOF packet at the host -> converted frame in the consumer */
	Latency eofToDelivery;    /* EOF packet at the host -> converted frame in the consumer */
};

double wallclockSeconds()
{
	return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

} /* namespace */

int probe(int argc, char **argv)
{
	CLI::App app{"Open the Kinect, stream depth and colour frames, report per-stream statistics"};
	app.name("facekiosk probe");
	uint64_t frames = 90;
	bool json = false;
	std::string pngDir, recordDir;
	double timeoutS = 60;
	app.add_option("--frames", frames, "frames of each stream to receive (default 90)")->check(CLI::PositiveNumber);
	app.add_flag("--json", json, "print one JSON object with the statistics as the last line of stdout");
	app.add_option("--save-png", pngDir, "save the first depth/colour pair as PNG (16-bit raw depth, RGB) in DIR");
	app.add_option("--record", recordDir, "record the frames in fakenect format (INDEX.txt, d-/r-/a- files) in DIR");
	app.add_option("--timeout", timeoutS, "give up after this many seconds (default 60), unplugs included")
		->check(CLI::PositiveNumber);
	try {
		app.parse(argc, argv);
	} catch (const CLI::ParseError &e) {
		return app.exit(e) == 0 ? 0 : 2;
	}

	std::signal(SIGINT, onSignal);
	std::signal(SIGTERM, onSignal);

	nlohmann::json out;
	auto fail = [&](const std::string &message) {
		std::fprintf(stderr, "facekiosk probe: %s\n", message.c_str());
		if (json) {
			out["error"] = message;
			std::printf("%s\n", out.dump().c_str());
		}
		return 1;
	};

	std::unique_ptr<drv::FakenectWriter> writer;
	if (!recordDir.empty()) {
		writer = drv::FakenectWriter::create(recordDir);
		if (!writer)
			return fail("cannot record into " + recordDir);
	}
	if (!pngDir.empty()) {
		std::error_code ec;
		std::filesystem::create_directories(pngDir, ec);
		if (ec)
			return fail("cannot create " + pngDir + ": " + ec.message());
	}

	auto transport = drv::createLibusbTransport();
	if (!transport)
		return fail("libusb could not be initialised");
	ProbeSink sink;
	auto device = drv::KinectDevice::create(std::move(transport), &sink);
	int ret = device->open();
	if (ret == -ENODEV)
		return fail("no Kinect found (looked for camera 045e:02ae / 045e:02bf on every USB bus)");
	if (ret < 0)
		return fail(std::string("opening the Kinect failed: ") + std::strerror(-ret));
	if (writer && writer->writeDeviceJson(drv::formatDeviceJson(device->calibration())) < 0)
		return fail("writing device.json failed");
	ret = device->start();
	if (ret < 0 && ret != -ENODEV)
		return fail(std::string("starting the streams failed: ") + std::strerror(-ret));

	std::vector<uint16_t> depth(drv::kFramePixels);
	std::vector<uint8_t> rgb(drv::kFramePixels * 3);
	StreamReport report[drv::kNumStreams];
	for (StreamReport &r : report) {
		r.sensorToDelivery.ms.reserve(size_t(frames) + 16);
		r.eofToDelivery.ms.reserve(size_t(frames) + 16);
	}
	drv::FramePairer pairer;
	bool pngSaved[drv::kNumStreams] = {pngDir.empty(), pngDir.empty()};
	uint64_t pairs = 0;
	const bool motor = device->motor().available();

	const auto start = Clock::now();
	const auto deadline = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(timeoutS));
	bool ioError = false;
	while (!gStop && Clock::now() < deadline &&
	       (report[0].delivered < frames || report[1].delivered < frames)) {
		ProbeSink::Ready r;
		if (!sink.pop(&r, std::chrono::milliseconds(50)))
			continue;
		const std::span<const uint8_t> data = sink.data(r);
		StreamReport &rep = report[r.stream];
		const bool isDepth = r.info.stream == drv::StreamType::Depth;
		if (rep.delivered >= frames) { /* the other stream is still catching up */
			sink.release(r);
			continue;
		}
		/* Conversion happens here, on the consumer thread, never in the USB callback. */
		const int conv = isDepth ? drv::unpackDepth11(data, depth)
					 : drv::bayerGrbgToRgb(data, rgb, drv::kFrameWidth, drv::kFrameHeight);
		sink.release(r);
		if (conv < 0)
			continue;
		const auto now = Clock::now();
		rep.sensorToDelivery.add(std::chrono::duration<double, std::milli>(now - r.info.hostStartTime).count());
		rep.eofToDelivery.add(std::chrono::duration<double, std::milli>(now - r.info.hostReceiveTime).count());
		if (rep.delivered++ == 0)
			rep.first = now;
		rep.last = now;
		if (pairer.push(r.info.stream, r.info.sequence, r.info.timestamp60MHz))
			pairs++;

		const uint32_t ts = uint32_t(r.info.timestamp60MHz);
		if (writer) {
			const double wall = wallclockSeconds();
			int w = isDepth ? writer->writeDepth(depth, ts, wall) : writer->writeRgb(rgb, ts, wall);
			drv::MotorState ms;
			/* fakenect-record snapshots the accelerometer per event batch; every 15th depth frame
			 * (0.5 s) is enough and keeps control transfers off the frame path. */
			if (w == 0 && isDepth && motor && r.info.sequence % 15 == 0 && device->motor().readState(&ms) == 0)
				w = writer->writeAccel(drv::AccelSample{ms.accelX, ms.accelY, ms.accelZ, ms.tiltHalfDegrees,
									ms.tiltStatus},
						       ts, wall);
			if (w < 0) {
				ioError = true;
				break;
			}
		}
		if (!pngSaved[r.stream]) {
			const auto file = std::filesystem::path(pngDir) /
					  ((isDepth ? "depth-" : "rgb-") + std::to_string(r.info.sequence) + ".png");
			const int w = isDepth ? writePng(file, reinterpret_cast<const uint8_t *>(depth.data()),
							 drv::kFrameWidth, drv::kFrameHeight, 1)
					      : writePng(file, rgb.data(), drv::kFrameWidth, drv::kFrameHeight, 3);
			if (w < 0) {
				ioError = true;
				break;
			}
			pngSaved[r.stream] = true;
		}
	}
	const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
	device->stop();

	const char *names[drv::kNumStreams] = {"depth", "rgb"};
	uint64_t lost = 0, dropped = 0, resyncs = 0;
	for (size_t s = 0; s < drv::kNumStreams; s++) {
		const drv::StreamStats st = device->stats(drv::StreamType(s));
		const StreamReport &rep = report[s];
		const double span = std::chrono::duration<double>(rep.last - rep.first).count();
		const double fps = rep.delivered > 1 && span > 0 ? double(rep.delivered - 1) / span : 0.0;
		lost += st.lostPackets;
		dropped += st.droppedFrames;
		resyncs += st.resyncs;
		const nlohmann::json lat = rep.sensorToDelivery.json();
		std::printf("%-5s frames %llu  fps %.2f  lost packets %llu  bad packets %llu  dropped frames %llu  "
			    "resyncs %llu  underruns %llu  skipped %llu  usb errors %llu  latency p50 %.2f ms max %.2f ms\n",
			    names[s], (unsigned long long)rep.delivered, fps, (unsigned long long)st.lostPackets,
			    (unsigned long long)st.badPackets, (unsigned long long)st.droppedFrames,
			    (unsigned long long)st.resyncs, (unsigned long long)st.underruns,
			    (unsigned long long)sink.skipped(s),
			    (unsigned long long)st.transferErrors, lat.is_null() ? 0.0 : lat["p50_ms"].get<double>(),
			    lat.is_null() ? 0.0 : lat["max_ms"].get<double>());
		out[names[s]] = {{"frames", rep.delivered},
				 {"fps", fps},
				 {"frames_total", st.frames},
				 {"lost_packets", st.lostPackets},
				 {"bad_packets", st.badPackets},
				 {"dropped_frames", st.droppedFrames},
				 {"resyncs", st.resyncs},
				 {"underruns", st.underruns},
				 {"consumer_skipped", sink.skipped(s)},
				 {"usb_errors", st.transferErrors},
				 {"sensor_to_delivery", lat},
				 {"eof_to_delivery", rep.eofToDelivery.json()}};
	}
	const bool complete = report[0].delivered >= frames && report[1].delivered >= frames;
	std::printf("pairs %llu  unplug events %llu  replug events %llu  elapsed %.2f s\n", (unsigned long long)pairs,
		    (unsigned long long)device->unplugEvents(), (unsigned long long)device->replugEvents(), elapsed);

	out["frames_depth"] = report[0].delivered;
	out["frames_rgb"] = report[1].delivered;
	out["lost_packets"] = lost;
	out["dropped_frames"] = dropped;
	out["resyncs"] = resyncs;
	out["unplug_events"] = device->unplugEvents();
	out["replug_events"] = device->replugEvents();
	out["pairs"] = pairs;
	out["elapsed_s"] = elapsed;
	out["complete"] = complete;
	device.reset(); /* cancel, release, re-attach the kernel driver */

	if (ioError)
		return fail("writing output failed");
	if (!complete)
		return fail(gStop ? "interrupted before all frames arrived"
				  : "timed out after " + std::to_string(timeoutS) + " s before all frames arrived");
	if (json)
		std::printf("%s\n", out.dump().c_str());
	return 0;
}

} /* namespace facekiosk::appliance::cli */
