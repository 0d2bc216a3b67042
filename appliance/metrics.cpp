#include "appliance/metrics.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <fstream>
#include <unistd.h>
#include <utility>

#include "appliance/log.h"

namespace facekiosk::appliance {

void LatencyHistogram::add(int64_t latencyNs)
{
	int64_t b = latencyNs / (kBucketUs * 1000);
	if (b < 0)
		b = 0;
	if (b > kBuckets)
		b = kBuckets;
	buckets_[b].fetch_add(1, std::memory_order_relaxed);
}

uint64_t LatencyHistogram::count() const
{
	uint64_t n = 0;
	for (const auto &b : buckets_)
		n += b.load(std::memory_order_relaxed);
	return n;
}

double LatencyHistogram::quantileMs(double q) const
{
	uint64_t n = count();
	if (!n)
		return 0;
	/* The smallest bucket whose cumulative count reaches q*n; report its centre. */
	uint64_t target = static_cast<uint64_t>(q * static_cast<double>(n) + 0.5);
	if (target < 1)
		target = 1;
	uint64_t cum = 0;
	for (int i = 0; i <= kBuckets; ++i) {
		cum += buckets_[i].load(std::memory_order_relaxed);
		if (cum >= target)
			return (i + 0.5) * kBucketUs / 1000.0;
	}
	return kBuckets * kBucketUs / 1000.0;
}

void LatencyHistogram::reset()
{
	for (auto &b : buckets_)
		b.store(0, std::memory_order_relaxed);
}

std::string formatPrometheus(const Metrics &m, const MetricsSnapshot &s)
{
	std::string out;
	char line[256];
	auto metric = [&](const char *name, const char *type, const char *help) {
		std::snprintf(line, sizeof(line), "# HELP %s %s\n# TYPE %s %s\n", name, help, name, type);
		out += line;
	};
	auto value = [&](const char *name, const char *labels, double v) {
		std::snprintf(line, sizeof(line), "%s%s %.17g\n", name, labels, v);
		out += line;
	};
	auto counter = [&](const char *name, const char *help, uint64_t v) {
		metric(name, "counter", help);
		value(name, "", static_cast<double>(v));
	};

	metric("facekiosk_fps", "gauge", "Avatar frames presented per second over the last interval.");
	value("facekiosk_fps", "", s.fps);
	metric("facekiosk_latency_seconds", "summary",
	       "Sensor-to-present latency of presented frames over the last interval.");
	value("facekiosk_latency_seconds", "{quantile=\"0.5\"}", s.latencyP50Ms / 1000.0);
	value("facekiosk_latency_seconds", "{quantile=\"0.9\"}", s.latencyP90Ms / 1000.0);
	value("facekiosk_latency_seconds", "{quantile=\"0.99\"}", s.latencyP99Ms / 1000.0);
	counter("facekiosk_frames_presented_total", "Avatar frames presented since start.", m.framesPresented.load());
	metric("facekiosk_frames_dropped_total", "counter", "Sensor frames dropped, by where.");
	value("facekiosk_frames_dropped_total", "{where=\"driver\"}", static_cast<double>(m.framesDroppedDriver.load()));
	value("facekiosk_frames_dropped_total", "{where=\"mailbox\"}",
	      static_cast<double>(m.framesDroppedMailbox.load()));
	counter("facekiosk_pipeline_failures_total", "Sensor frames the vision pipeline could not process.",
		m.pipelineFailures.load());
	counter("facekiosk_people_seen_total", "Distinct visitors tracked since start.", m.peopleSeen.load());
	metric("facekiosk_button_presses_total", "counter", "Button presses, by button and kind.");
	for (int i = 0; i < kButtonCount; ++i) {
		char labels[96];
		std::snprintf(labels, sizeof(labels), "{button=\"%s\"}", buttonName(static_cast<Button>(i)));
		value("facekiosk_button_presses_total", labels, static_cast<double>(m.buttonPresses[i].load()));
	}
	counter("facekiosk_long_presses_total", "Long presses (status overlay).", m.longPresses.load());
	counter("facekiosk_usb_errors_total", "USB transfer errors counted by the driver.", m.usbErrors.load());
	counter("facekiosk_camera_reconnects_total", "Camera re-opened after an unplug, without a restart.",
		m.cameraReconnects.load());
	counter("facekiosk_process_starts_total", "Daemon starts (restarts + 1), kept across restarts in this file.",
		s.processStarts);
	metric("facekiosk_start_time_seconds", "gauge", "Unix time the daemon started.");
	value("facekiosk_start_time_seconds", "", s.startTimeS);
	metric("facekiosk_state", "gauge", "1 for the state the kiosk shows.");
	for (const char *st : {"starting", "no_camera", "attract", "tracking", "switching"}) {
		char labels[64];
		std::snprintf(labels, sizeof(labels), "{state=\"%s\"}", st);
		value("facekiosk_state", labels, std::strcmp(st, s.state) == 0 ? 1.0 : 0.0);
	}
	return out;
}

int writeFileAtomically(const std::string &path, const std::string &text)
{
	std::string tmp = path + ".tmp";
	int fd = open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
	if (fd < 0) {
		int err = errno;
		log().warn("Failed to write {}: {}, ignoring", tmp, std::strerror(err));
		return -err;
	}
	ssize_t n = write(fd, text.data(), text.size());
	int err = n == static_cast<ssize_t>(text.size()) ? 0 : (n < 0 ? errno : EIO);
	if (!err && fsync(fd) < 0)
		err = errno;
	close(fd);
	if (!err && rename(tmp.c_str(), path.c_str()) < 0)
		err = errno;
	if (err) {
		(void)unlink(tmp.c_str()); /* best effort: never leave a half file for the collector */
		log().warn("Failed to write {}: {}, ignoring", path, std::strerror(err));
		return -err;
	}
	return 0;
}

TextfileWriter::TextfileWriter(std::string path) : path_(std::move(path))
{
	thread_ = std::thread([this] { run(); });
}

TextfileWriter::~TextfileWriter()
{
	flush();
	{
		std::lock_guard lock(mutex_);
		stop_ = true;
	}
	wake_.notify_one();
	thread_.join();
}

void TextfileWriter::submit(std::string text)
{
	{
		std::lock_guard lock(mutex_);
		superseded_ += hasPending_;
		pending_ = std::move(text);
		hasPending_ = true;
	}
	wake_.notify_one();
}

void TextfileWriter::flush()
{
	std::unique_lock lock(mutex_);
	idle_.wait(lock, [this] { return !hasPending_ && !writing_; });
}

uint64_t TextfileWriter::written() const
{
	std::lock_guard lock(mutex_);
	return written_;
}

uint64_t TextfileWriter::superseded() const
{
	std::lock_guard lock(mutex_);
	return superseded_;
}

void TextfileWriter::run()
{
	std::unique_lock lock(mutex_);
	for (;;) {
		wake_.wait(lock, [this] { return hasPending_ || stop_; });
		if (!hasPending_)
			return;
		std::string text = std::move(pending_);
		hasPending_ = false;
		writing_ = true;
		lock.unlock();
		(void)writeFileAtomically(path_, text); /* logged there */
		lock.lock();
		writing_ = false;
		written_++;
		if (!hasPending_)
			idle_.notify_all();
	}
}

uint64_t previousProcessStarts(const std::string &path)
{
	std::ifstream in(path);
	std::string line;
	while (std::getline(in, line)) {
		unsigned long long v = 0;
		if (std::sscanf(line.c_str(), "facekiosk_process_starts_total %llu", &v) == 1)
			return v;
	}
	return 0;
}

} /* namespace facekiosk::appliance */
