#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <span>
#include <thread>

#include "driver/frame_sink.h"
#include "driver/kinect_protocol.h"
#include "driver/motor.h"
#include "driver/packet_assembler.h"
#include "driver/usb_transport.h"

namespace facekiosk::driver {

struct KinectOptions {
	bool depth = true;
	bool color = true;
	DepthFormat depthFormat = DepthFormat::Packed11;
	int reopenIntervalMs = 100;     /* retry period while unplugged */
	/* Generous: libfreenect waits forever; loss is detected by NO_DEVICE, not by these. */
	unsigned commandTimeoutMs = 5000; /* one camera command, reply polling included */
	unsigned controlTimeoutMs = 2000; /* one control transfer (the kernel driver uses 500 ms) */
	/*
	 * SCHED_FIFO priority (1-99) of the USB event thread, so that other load cannot delay reaping
	 * (a late reap loses iso packets); 0 keeps the creating thread's policy. Needs CAP_SYS_NICE or
	 * RLIMIT_RTPRIO; when refused, a warning is logged once and the thread runs at normal priority.
	 */
	int eventThreadPriority = 0;
};

/** \brief A snapshot of one stream's counters (assembly + transfer ring). */
struct StreamStats {
	uint64_t frames = 0;
	uint64_t lostPackets = 0;
	uint64_t badPackets = 0;
	uint64_t droppedFrames = 0;
	uint64_t resyncs = 0;
	uint64_t underruns = 0;
	uint64_t transferErrors = 0;
};

/**
 * \brief One Kinect camera (+ motor): the init sequence, start/stop of depth and colour, frame
 * assembly into the FrameSink's buffers, and recovery from unplug.
 *
 * Threads (docs/driver.md): an event thread pumps the transport (iso callbacks copy packets into the
 * sink's buffers and nothing else); a supervisor thread turns a loss into DeviceEvent::Lost at once,
 * then retries opening every reopenIntervalMs and, once the camera is back, re-initialises it,
 * restarts the streams that ran and reports DeviceEvent::Back. Public methods are for one caller thread.
 */
class KinectDevice : private TransportListener, private AssemblerClient
{
public:
	/** \return nullptr on a null transport/sink */
	static std::unique_ptr<KinectDevice> create(std::unique_ptr<UsbTransport> transport, FrameSink *sink,
						    KinectOptions options = {});
	~KinectDevice() override;

	/** \brief Find, open and initialise the camera (calibration replies). \return 0, -ENODEV (no Kinect), -errno */
	[[nodiscard]] int open();
	/** \brief Start the configured streams. \return 0 or -errno (the streams are stopped again on failure) */
	[[nodiscard]] int start();
	/** \brief Stop streaming (idempotent); also what SIGTERM handling should call before exit. */
	void stop();

	bool connected() const { return connected_; }
	uint64_t unplugEvents() const { return unplugs_; }
	uint64_t replugEvents() const { return replugs_; }
	StreamStats stats(StreamType stream) const;
	/** \brief The calibration read at the last (re)open. */
	Calibration calibration() const;
	TransportDeviceInfo info() const;
	Motor &motor() { return motor_; }

	/* Camera protocol, for tools and tests. \return 0 or -errno; -EPROTO for a bad reply */
	[[nodiscard]] int writeRegister(uint16_t reg, uint16_t value);
	[[nodiscard]] int readRegister(uint16_t reg, uint16_t *value);
	/** \brief One GM command, reply validated; `reply` gets the payload (status first), `*replyBytes` its size. */
	[[nodiscard]] int sendCommand(Opcode cmd, std::span<const uint16_t> words, std::span<uint8_t> reply,
				      size_t *replyBytes);

private:
	KinectDevice(std::unique_ptr<UsbTransport> transport, FrameSink *sink, KinectOptions options);

	/* TransportListener (event thread) */
	void onIsoPacket(StreamType stream, std::span<const uint8_t> packet) override;
	void onTransferDone(StreamType stream) override;
	void onDeviceLost() override;
	void onDeviceArrived() override;
	/* AssemblerClient (event thread) */
	std::span<uint8_t> beginFrame(StreamType stream) override;
	void endFrame(StreamType stream, std::span<uint8_t> buffer, bool complete, uint64_t timestamp60MHz,
		      uint64_t frameIndex) override;

	int writeRegisterLocked(uint16_t reg, uint16_t value, bool logErrors);
	int sendCommandLocked(Opcode cmd, std::span<const uint16_t> words, std::span<uint8_t> reply,
			      size_t *replyBytes, bool logErrors);
	int initCameraLocked(bool logErrors);
	int startStreamsLocked(bool logErrors);
	void stopStreamsLocked();
	void publishStats(StreamType stream);
	void eventLoop();
	void supervisorLoop();
	bool tryReopen();
	/* A 1414 whose motor was not found with the camera: the supervisor retries it (retryMotor()). */
	void noteMotorLocked(bool warned);
	void retryMotor();

	struct AtomicStats {
		std::atomic<uint64_t> frames{0}, lostPackets{0}, badPackets{0}, droppedFrames{0}, resyncs{0},
			underruns{0};
	};
	/* The assembler lives as long as the device, so its counters run across replugs. */
	struct StreamState {
		std::unique_ptr<PacketAssembler> assembler;
		AtomicStats published;
		std::chrono::steady_clock::time_point startTime;
		bool running = false;
	};

	std::unique_ptr<UsbTransport> transport_;
	FrameSink *sink_;
	KinectOptions options_;
	Motor motor_;

	mutable std::mutex controlMutex_; /* camera commands, transport open/close, calibration */
	uint16_t tag_ = 0;
	Calibration calibration_;
	StreamState streams_[kNumStreams];
	bool wantStreaming_ = false;
	std::atomic<bool> opened_{false};

	std::atomic<bool> connected_{false};
	std::atomic<uint64_t> unplugs_{0}, replugs_{0};
	std::atomic<bool> quit_{false};

	std::mutex supervisorMutex_;
	std::condition_variable supervisorCv_;
	bool lostPending_ = false;
	bool arrivedHint_ = false;
	/* Under controlMutex_; motorMissing_ is also read by the supervisor as a cheap hint. */
	std::atomic<bool> motorMissing_{false};
	bool motorWarned_ = false;
	std::chrono::steady_clock::time_point motorMissingSince_;
	std::thread eventThread_;
	std::thread supervisorThread_;
};

} /* namespace facekiosk::driver */
