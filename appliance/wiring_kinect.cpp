/*
 * The Kinect (driver/KinectDevice over libusb) behind FrameSource. The driver's event thread is the USB
 * thread: commit() converts the finished wire frame (11-bit unpack + raw-to-mm, Bayer to RGB) into
 * per-stream staging buffers, pairs depth and colour by device timestamp, and publishes the pair into the
 * latest-wins mailbox. Every buffer is allocated in the constructor.
 */
#include <atomic>
#include <cerrno>
#include <cstring>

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
constexpr size_t kMaxWireBytes = 422400; /* 11-bit depth, the largest wire frame */

class KinectFrameSource : public FrameSource, private driver::FrameSink
{
public:
	KinectFrameSource()
	{
		for (auto &s : wire_)
			for (auto &b : s)
				b.assign(kMaxWireBytes, 0);
		raw_.assign(size_t(kWidth) * kHeight, 0);
		depthMm_.assign(size_t(kWidth) * kHeight, 0);
		rgb_.assign(size_t(kWidth) * kHeight * 3, 0);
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
		registration_ = driver::Registration::create(device_->calibration());
		if (!registration_)
			return -EINVAL;
		pairer_.reset();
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
	/* FrameSink, on the driver's event thread. */
	std::span<uint8_t> acquire(driver::StreamType stream, size_t bytes) override
	{
		auto &slots = wire_[size_t(stream)];
		int &next = nextWire_[size_t(stream)];
		if (bytes > kMaxWireBytes)
			return {};
		std::span<uint8_t> buf(slots[next].data(), bytes);
		next ^= 1;
		return buf;
	}

	void commit(std::span<uint8_t> buffer, const driver::FrameInfo &info) override
	{
		if (info.status != driver::FrameStatus::Ok || !streaming_.load() || !out_)
			return;
		if (info.stream == driver::StreamType::Depth) {
			if (driver::unpackDepth11(buffer.first(info.bytes), raw_) < 0 ||
			    registration_->registerDepth(raw_, depthMm_) < 0)
				return;
		} else if (driver::bayerGrbgToRgb(buffer.first(info.bytes), rgb_, kWidth, kHeight) < 0) {
			return;
		}
		auto pair = pairer_.push(info.stream, info.sequence, info.timestamp60MHz);
		if (!pair)
			return;
		SensorFrame &f = out_->back();
		std::memcpy(f.depthMm.data(), depthMm_.data(), depthMm_.size() * sizeof(uint16_t));
		std::memcpy(f.rgb.data(), rgb_.data(), rgb_.size());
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

	std::unique_ptr<driver::KinectDevice> device_;
	std::unique_ptr<driver::Registration> registration_;
	Mailbox<SensorFrame> *out_ = nullptr;
	SourceEvents *events_ = nullptr;
	std::atomic<bool> streaming_{false};
	driver::FramePairer pairer_;
	std::vector<uint8_t> wire_[driver::kNumStreams][2];
	int nextWire_[driver::kNumStreams] = {0, 0};
	std::vector<uint16_t> raw_, depthMm_;
	std::vector<uint8_t> rgb_;
	uint64_t sequence_ = 0;
};

} /* namespace */

std::unique_ptr<FrameSource> createKinectFrameSource(const Config &)
{
	return std::make_unique<KinectFrameSource>();
}

} /* namespace facekiosk::appliance */
