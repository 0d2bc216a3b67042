/*
 * The Kinect (driver/KinectDevice over libusb) behind FrameSource. The driver's event thread is the USB
 * thread, and there it only copies (STYLE E3): the driver assembles each wire frame into one of two
 * per-stream buffers; commit() pairs depth and colour by device timestamp and copies the newest complete
 * wire frame of each stream into the mailbox slot. The conversions (11-bit unpack, raw to mm or
 * registration, Bayer to RGB) run in prepare(), on the pipeline thread, only for the frames it takes.
 * Every buffer is allocated in the constructor.
 */
#include <atomic>
#include <cerrno>
#include <cstring>
#include <mutex>
#include <pthread.h>
#include <sched.h>

#include "appliance/app.h"
#include "appliance/log.h"
#include "appliance/wiring.h"
#include "driver/conversions.h"
#include "driver/frame_pairing.h"
#include "driver/frame_sink.h"
#include "driver/kinect_device.h"
#include "driver/registration.h"
#include "driver/usb_transport.h"

namespace facekiosk::appliance {

namespace {

constexpr int kWidth = 640, kHeight = 480;
constexpr size_t kDepthWireBytes = 422400; /* 11-bit packed depth */
constexpr size_t kColourWireBytes = size_t(kWidth) * kHeight; /* 8-bit Bayer */
static_assert(kDepthWireBytes <= kMaxWireFrameBytes);

class KinectFrameSource : public FrameSource, private driver::FrameSink
{
public:
	KinectFrameSource(bool depthRegistered, int usbPriority)
		: depthRegistered_(depthRegistered), usbPriority_(usbPriority)
	{
		for (auto &s : wire_)
			for (auto &b : s)
				b.assign(kMaxWireFrameBytes, 0);
		raw_.assign(size_t(kWidth) * kHeight, 0);
	}
	~KinectFrameSource() override { stop(); }

	std::string_view name() const override { return "kinect"; }

	int start(Mailbox<SensorFrame> *out, SourceEvents *events) override
	{
		out_ = out;
		events_ = events;
		if (!device_) {
			device_ = driver::KinectDevice::create(driver::createLibusbTransport(), this);
			if (!device_)
				return -ENOMEM;
		}
		int ret = device_->open();
		if (ret < 0)
			return ret;
		auto registration = driver::Registration::create(device_->calibration());
		if (!registration)
			return -EINVAL;
		{
			/* prepare() may be converting a frame of the previous device on the pipeline thread. */
			std::lock_guard lock(registrationMutex_);
			registration_ = std::move(registration);
		}
		pairer_.reset();
		latest_[0] = latest_[1] = -1;
		streaming_.store(true);
		ret = device_->start();
		if (ret < 0)
			streaming_.store(false);
		return ret;
	}

	void stop() override
	{
		streaming_.store(false);
		if (device_)
			device_->stop();
	}

	bool prepare(SensorFrame &f) noexcept override
	{
		if (!f.wire)
			return true;
		f.wire = false;
		std::lock_guard lock(registrationMutex_);
		if (!registration_ || driver::unpackDepth11({f.depthWire.data(), f.depthWireBytes}, raw_) < 0)
			return false;
		/* A synthetic recording's depth is already aligned to colour: registering it again would shift it. */
		int ret = depthRegistered_ ? registration_->depthToMm(raw_, f.depthMm)
					   : registration_->registerDepth(raw_, f.depthMm);
		if (ret < 0)
			return false;
		return driver::bayerGrbgToRgb({f.colourWire.data(), f.colourWireBytes}, f.rgb, kWidth, kHeight) == 0;
	}

	int setLed(LedState s) override
	{
		static constexpr driver::Led kMap[] = {driver::Led::Off, driver::Led::Green, driver::Led::Red,
						       driver::Led::Yellow, driver::Led::BlinkGreen,
						       driver::Led::BlinkRedYellow};
		return device_ ? device_->motor().setLed(kMap[static_cast<int>(s)]) : -ENODEV;
	}
	int setTiltDegrees(double d) override { return device_ ? device_->motor().setTilt(d) : -ENODEV; }

	SourceStats stats() const override
	{
		SourceStats s;
		if (!device_)
			return s;
		for (driver::StreamType t : {driver::StreamType::Depth, driver::StreamType::Video}) {
			driver::StreamStats st = device_->stats(t);
			s.usbErrors += st.transferErrors + st.badPackets;
			s.droppedFrames += st.droppedFrames + st.underruns;
		}
		return s;
	}

private:
	/*
	 * The USB thread must win over the pipeline and the renderer, or iso packets are lost. The driver's
	 * event thread is the one calling acquire(): it raises itself the first time (no driver API needed).
	 */
	void raiseUsbThread()
	{
		pthread_t self = pthread_self();
		if (usbPriority_ <= 0 || (usbThreadKnown_ && pthread_equal(self, usbThread_)))
			return;
		usbThread_ = self;
		usbThreadKnown_ = true;
		sched_param sp{};
		sp.sched_priority = usbPriority_;
		int ret = pthread_setschedparam(self, SCHED_FIFO, &sp);
		if (ret)
			log().warn("runtime.realtime_priority: cannot make the USB thread SCHED_FIFO {}: {}, ignoring",
				   usbPriority_, std::strerror(ret));
	}

	/* FrameSink, on the driver's event thread. */
	std::span<uint8_t> acquire(driver::StreamType stream, size_t bytes) override
	{
		raiseUsbThread();
		const size_t s = size_t(stream);
		if (bytes > kMaxWireFrameBytes)
			return {};
		/* Two buffers per stream: the one being filled, and the newest complete one (latest_). */
		int slot = latest_[s] == 0 ? 1 : 0;
		return {wire_[s][slot].data(), bytes};
	}

	void commit(std::span<uint8_t> buffer, const driver::FrameInfo &info) override
	{
		const size_t s = size_t(info.stream);
		if (info.status != driver::FrameStatus::Ok || !streaming_.load() || !out_)
			return;
		if (info.stream == driver::StreamType::Depth ? info.bytes != kDepthWireBytes
							      : info.bytes != kColourWireBytes)
			return; /* only the formats started here: 11-bit depth, Bayer colour */
		latest_[s] = buffer.data() == wire_[s][1].data() ? 1 : 0;
		auto pair = pairer_.push(info.stream, info.sequence, info.timestamp60MHz);
		if (!pair || latest_[0] < 0 || latest_[1] < 0)
			return;
		/* Copy only: the pipeline thread converts what it takes (prepare()). */
		SensorFrame &f = out_->back();
		const size_t d = size_t(driver::StreamType::Depth), c = size_t(driver::StreamType::Video);
		std::memcpy(f.depthWire.data(), wire_[d][latest_[d]].data(), kDepthWireBytes);
		std::memcpy(f.colourWire.data(), wire_[c][latest_[c]].data(), kColourWireBytes);
		f.depthWireBytes = kDepthWireBytes;
		f.colourWireBytes = kColourWireBytes;
		f.wire = true;
		f.sequence = ++sequence_;
		f.deviceTimestamp = static_cast<uint32_t>(info.timestamp60MHz);
		f.capturedNs = nowNs();
		(void)out_->publish();
	}

	void deviceEvent(driver::DeviceEvent event) override
	{
		if (event == driver::DeviceEvent::Lost && events_ && streaming_.exchange(false))
			events_->deviceLost();
	}

	const bool depthRegistered_;
	const int usbPriority_;
	std::unique_ptr<driver::KinectDevice> device_;
	std::mutex registrationMutex_; /* registration_ and raw_: start() (main) against prepare() (pipeline) */
	std::unique_ptr<driver::Registration> registration_;
	std::vector<uint16_t> raw_;
	Mailbox<SensorFrame> *out_ = nullptr;
	SourceEvents *events_ = nullptr;
	std::atomic<bool> streaming_{false};
	/* USB thread only */
	driver::FramePairer pairer_;
	std::vector<uint8_t> wire_[driver::kNumStreams][2];
	int latest_[driver::kNumStreams] = {-1, -1};
	uint64_t sequence_ = 0;
	pthread_t usbThread_{};
	bool usbThreadKnown_ = false;
};

} /* namespace */

std::unique_ptr<FrameSource> createKinectFrameSource(const Config &config)
{
	return std::make_unique<KinectFrameSource>(config.camera.depthRegistered,
						   threadPriority(config, ThreadRole::Usb));
}

} /* namespace facekiosk::appliance */
