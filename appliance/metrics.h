#pragma once

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>

#include "appliance/buttons.h"

namespace facekiosk::appliance {

/**
 * \brief A fixed-bucket latency histogram (0.1 ms buckets up to 250 ms, then one overflow bucket).
 * add() is lock-free and allocation-free. \context add(): one writer thread; the rest: any thread
 */
class LatencyHistogram
{
public:
	static constexpr int kBucketUs = 100;
	static constexpr int kBuckets = 2500;

	void add(int64_t latencyNs);
	/** \brief The q-quantile (0..1) in milliseconds over everything added since reset(); 0 when empty. */
	double quantileMs(double q) const;
	uint64_t count() const;
	void reset();

private:
	std::array<std::atomic<uint32_t>, kBuckets + 1> buckets_{};
};

/** \brief The appliance's counters; written by the threads that see the events, read by the main loop. */
struct Metrics {
	std::atomic<uint64_t> framesPresented{0};
	std::atomic<uint64_t> framesDroppedMailbox{0}; /* overwritten in a mailbox before being processed */
	std::atomic<uint64_t> framesDroppedDriver{0};
	std::atomic<uint64_t> pipelineFailures{0};
	std::atomic<uint64_t> peopleSeen{0};           /* distinct track ids */
	std::array<std::atomic<uint64_t>, kButtonCount> buttonPresses{};
	std::atomic<uint64_t> longPresses{0};
	std::atomic<uint64_t> usbErrors{0};
	std::atomic<uint64_t> cameraReconnects{0};
	std::atomic<int> state{0};
	LatencyHistogram latency;                      /* sensor-to-present, since the last textfile write */
	LatencyHistogram latencyTotal;                 /* since start */
};

/** \brief The numbers of one textfile write. */
struct MetricsSnapshot {
	double fps = 0;
	double latencyP50Ms = 0, latencyP90Ms = 0, latencyP99Ms = 0;
	uint64_t processStarts = 1;
	double startTimeS = 0;
	const char *state = "starting";
};

/**
 * \brief Render the Prometheus text exposition format (node_exporter textfile collector).
 */
std::string formatPrometheus(const Metrics &m, const MetricsSnapshot &s);

/**
 * \brief Write `text` to `path` atomically: a temporary file in the same directory, fsync, rename().
 * \return 0 or -errno
 */
[[nodiscard]] int writeFileAtomically(const std::string &path, const std::string &text);

/**
 * \brief Writes one textfile (writeFileAtomically()) on its own thread, so the caller never waits on the
 * disk: fsync() on a busy box can take hundreds of milliseconds, and the main loop that submits the metrics
 * also sends the watchdog pings. The newest submitted text wins; a text replaced before it was written is
 * counted in superseded(). \context submit(), flush(): one owner thread
 */
class TextfileWriter
{
public:
	/** \brief Starts the thread (which inherits the caller's signal mask and scheduling policy). */
	explicit TextfileWriter(std::string path);
	/** \brief flush(), then joins the thread. */
	~TextfileWriter();
	TextfileWriter(const TextfileWriter &) = delete;
	TextfileWriter &operator=(const TextfileWriter &) = delete;

	/** \brief Hands `text` to the thread and returns without touching the disk. */
	void submit(std::string text);
	/** \brief Waits until everything submitted so far was written (or its failure logged). */
	void flush();
	/** \brief The number of writes that completed (failed ones included) and of texts never written. */
	uint64_t written() const;
	uint64_t superseded() const;

private:
	void run();

	const std::string path_;
	mutable std::mutex mutex_;
	std::condition_variable wake_;   /* the thread: text pending or stop */
	std::condition_variable idle_;   /* flush(): nothing pending and no write in flight */
	std::string pending_;
	bool hasPending_ = false, writing_ = false, stop_ = false;
	uint64_t written_ = 0, superseded_ = 0;
	std::thread thread_;
};

/** \brief facekiosk_process_starts_total from a previous textfile at `path`, 0 when absent. */
uint64_t previousProcessStarts(const std::string &path);

} /* namespace facekiosk::appliance */
