/*
 * UsbTransport over libusb-1.0: the only file of the project that includes libusb.h.
 *
 * Threads: handleEvents() runs on the device's event thread and runs the iso callbacks, which only hand
 * packets to the listener and resubmit. control(), open(), close() and stopIso() run on the caller's
 * (supervisor) thread; libusb serialises event handling between the two.
 */
#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <utility>
#include <vector>

#include <libusb.h>

#include "driver/log.h"
#include "driver/usb_transport.h"

namespace facekiosk::driver {

int errnoFromLibusb(int e)
{
	switch (e) {
	case LIBUSB_SUCCESS:
		return 0;
	case LIBUSB_ERROR_NO_DEVICE:
		return -ENODEV;
	case LIBUSB_ERROR_TIMEOUT:
		return -ETIMEDOUT;
	case LIBUSB_ERROR_PIPE:
		return -EPIPE;
	case LIBUSB_ERROR_BUSY:
		return -EBUSY;
	case LIBUSB_ERROR_ACCESS:
		return -EACCES;
	case LIBUSB_ERROR_NOT_FOUND:
		return -ENOENT;
	case LIBUSB_ERROR_NO_MEM:
		return -ENOMEM;
	case LIBUSB_ERROR_INTERRUPTED:
		return -EINTR;
	case LIBUSB_ERROR_OVERFLOW:
		return -EOVERFLOW;
	case LIBUSB_ERROR_INVALID_PARAM:
		return -EINVAL;
	case LIBUSB_ERROR_NOT_SUPPORTED:
		return -EOPNOTSUPP;
	default:
		return -EIO;
	}
}

namespace {

constexpr size_t kRingBytes = size_t(kNumTransfers) * kPacketsPerTransfer * kIsoPacketSlotBytes;
constexpr auto kStopTimeout = std::chrono::seconds(2);

/*
 * umockdev emulates usbfs ioctls but not its mmap: the mapping succeeds and the emulator then cannot
 * reach the buffers. UMOCKDEV_DIR is set in every process under umockdev. FACEKIOSK_USBFS_MMAP=0 turns
 * the mapping off on real hardware too (a host controller driver that mishandles it).
 */
bool usbfsMappingWanted()
{
	const char *mmapEnv = std::getenv("FACEKIOSK_USBFS_MMAP");
	return !std::getenv("UMOCKDEV_DIR") && !(mmapEnv && std::strcmp(mmapEnv, "0") == 0);
}

class LibusbTransport;

struct Ring;

struct Slot {
	Ring *ring = nullptr;
	libusb_transfer *transfer = nullptr;
	std::atomic<bool> submitted{false};
};

struct Ring {
	LibusbTransport *self = nullptr;
	StreamType stream = StreamType::Depth;
	uint8_t endpoint = 0;
	std::vector<uint8_t> buffer;
	/* usbfs memory mapped into this process (libusb_dev_mem_alloc), per open camera handle: the
	 * kernel then neither clears nor copies each transfer's buffer (it does both for heap buffers). */
	uint8_t *deviceMemory = nullptr;
	std::array<Slot, kNumTransfers> slots;
	std::atomic<int> inflight{0};
	std::atomic<bool> streaming{false};
	bool loggedResubmit = false;
	/* Written by the event thread, read by anyone. */
	struct {
		std::atomic<uint64_t> transfers{0}, transferErrors{0}, packetErrors{0}, resubmitFailures{0};
	} stats;
};

void LIBUSB_CALL isoCallback(libusb_transfer *transfer);
int LIBUSB_CALL hotplugCallback(libusb_context *ctx, libusb_device *dev, libusb_hotplug_event event, void *user);

class LibusbTransport : public UsbTransport
{
public:
	static std::unique_ptr<LibusbTransport> create()
	{
		std::unique_ptr<LibusbTransport> t(new LibusbTransport());
		int ret = libusb_init(&t->ctx_);
		if (ret != LIBUSB_SUCCESS) {
			log().error("libusb_init failed: {}", libusb_error_name(ret));
			t->ctx_ = nullptr;
			return nullptr;
		}
		for (size_t s = 0; s < kNumStreams; s++) {
			Ring &r = t->rings_[s];
			r.self = t.get();
			r.stream = StreamType(s);
			r.endpoint = r.stream == StreamType::Depth ? kDepthEndpoint : kVideoEndpoint;
			r.buffer.assign(kRingBytes, 0);
			for (Slot &slot : r.slots) {
				slot.ring = &r;
				slot.transfer = libusb_alloc_transfer(kPacketsPerTransfer);
				if (!slot.transfer) {
					log().error("libusb_alloc_transfer failed");
					return nullptr;
				}
			}
		}
		if (libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG)) {
			ret = libusb_hotplug_register_callback(
				t->ctx_, LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED | LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT,
				LIBUSB_HOTPLUG_NO_FLAGS, kVendorMicrosoft, LIBUSB_HOTPLUG_MATCH_ANY, LIBUSB_HOTPLUG_MATCH_ANY,
				hotplugCallback, t.get(), &t->hotplug_);
			if (ret == LIBUSB_SUCCESS)
				t->haveHotplug_ = true;
			else
				log().warn("libusb hotplug unavailable ({}); relying on NO_DEVICE and polling, ignoring",
					   libusb_error_name(ret));
		}
		return t;
	}

	~LibusbTransport() override
	{
		close();
		if (!ctx_)
			return;
		if (haveHotplug_)
			libusb_hotplug_deregister_callback(ctx_, hotplug_);
		for (Ring &r : rings_)
			for (Slot &slot : r.slots)
				if (slot.transfer)
					libusb_free_transfer(slot.transfer);
		libusb_exit(ctx_);
	}

	void setListener(TransportListener *listener) override { listener_ = listener; }

	int open(bool logErrors) override
	{
		close();
		logErrors_ = logErrors;
		lost_ = false;
		libusb_device **list = nullptr;
		const ssize_t n = libusb_get_device_list(ctx_, &list);
		if (n < 0) {
			log().error("libusb_get_device_list failed: {}", libusb_error_name(int(n)));
			return errnoFromLibusb(int(n));
		}
		int ret = -ENODEV;
		for (ssize_t i = 0; i < n; i++) {
			libusb_device_descriptor desc;
			if (libusb_get_device_descriptor(list[i], &desc) != LIBUSB_SUCCESS)
				continue;
			const auto model = modelFromCameraIds(desc.idVendor, desc.idProduct, desc.bcdDevice);
			if (!model)
				continue;
			ret = openCamera(list[i], desc, *model);
			if (ret == 0 && *model == KinectModel::Model1414) {
				int ignored = 0; /* optional: streaming goes on without it */
				motor_ = openMotorFrom(list, n, list[i], logErrors_, &ignored);
				info_.hasMotor = motor_ != nullptr;
			}
			break;
		}
		libusb_free_device_list(list, 1);
		return ret;
	}

	void close() override
	{
		for (Ring &r : rings_)
			stopRing(r);
		for (libusb_device_handle **h : {&motor_, &pendingMotor_}) {
			if (!*h)
				continue;
			(void)libusb_release_interface(*h, 0); /* fails harmlessly when unplugged */
			libusb_close(*h);
			*h = nullptr;
		}
		if (camera_) {
			for (Ring &r : rings_) {
				if (r.deviceMemory)
					(void)libusb_dev_mem_free(camera_, r.deviceMemory, kRingBytes);
				r.deviceMemory = nullptr;
			}
			/* Auto-detach re-attaches gspca_kinect on release. */
			(void)libusb_release_interface(camera_, kCameraInterface);
			libusb_close(camera_);
			camera_ = nullptr;
		}
		cameraDevice_.store(nullptr);
		info_.hasMotor = false;
	}

	const TransportDeviceInfo &info() const override { return info_; }

	int openMotor(bool logErrors) override
	{
		if (motor_)
			return 0;
		const int ret = prepareMotor(logErrors); /* 0 at once when a handle is pending */
		if (ret < 0)
			return ret;
		motor_ = std::exchange(pendingMotor_, nullptr);
		info_.hasMotor = true;
		return 0;
	}

	int prepareMotor(bool logErrors) override
	{
		libusb_device *camera = cameraDevice_.load();
		if (motor_ || pendingMotor_)
			return 0;
		if (!camera_ || !camera || lost_ || info_.model != KinectModel::Model1414)
			return -ENODEV;
		libusb_device **list = nullptr;
		const ssize_t n = libusb_get_device_list(ctx_, &list);
		if (n < 0)
			return errnoFromLibusb(int(n));
		int ret = 0;
		pendingMotor_ = openMotorFrom(list, n, camera, logErrors, &ret);
		libusb_free_device_list(list, 1);
		return ret;
	}

	int control(UsbFunction function, uint8_t requestType, uint8_t request, uint16_t value, uint16_t index,
		    std::span<uint8_t> data, unsigned timeoutMs) override
	{
		libusb_device_handle *h = function == UsbFunction::Camera ? camera_ : motor_;
		if (!h || lost_)
			return -ENODEV;
		const int ret = libusb_control_transfer(h, requestType, request, value, index, data.data(),
							uint16_t(data.size()), timeoutMs);
		if (ret >= 0)
			return ret;
		if (ret == LIBUSB_ERROR_NO_DEVICE)
			markLost();
		return errnoFromLibusb(ret);
	}

	int startIso(StreamType stream) override
	{
		Ring &r = rings_[size_t(stream)];
		if (!camera_ || lost_)
			return -ENODEV;
		if (r.streaming)
			return 0;
		r.streaming = true;
		r.loggedResubmit = false;
		for (int i = 0; i < kNumTransfers; i++) {
			Slot &slot = r.slots[size_t(i)];
			uint8_t *buf = (r.deviceMemory ? r.deviceMemory : r.buffer.data()) +
				       size_t(i) * kPacketsPerTransfer * kIsoPacketSlotBytes;
			libusb_fill_iso_transfer(slot.transfer, camera_, r.endpoint, buf,
						 int(kPacketsPerTransfer * kIsoPacketSlotBytes), kPacketsPerTransfer,
						 isoCallback, &slot, 0);
			libusb_set_iso_packet_lengths(slot.transfer, unsigned(kIsoPacketSlotBytes));
			r.inflight++;
			slot.submitted = true;
			const int ret = libusb_submit_transfer(slot.transfer);
			if (ret != LIBUSB_SUCCESS) {
				slot.submitted = false;
				r.inflight--;
				log().error("submitting iso transfer {} on EP {:#04x} failed: {}", i, r.endpoint,
					    libusb_error_name(ret));
				stopRing(r);
				if (ret == LIBUSB_ERROR_NO_DEVICE)
					markLost();
				return errnoFromLibusb(ret);
			}
		}
		return 0;
	}

	void stopIso(StreamType stream) override { stopRing(rings_[size_t(stream)]); }

	IsoStats isoStats(StreamType stream) const override
	{
		const Ring &r = rings_[size_t(stream)];
		return IsoStats{r.stats.transfers, r.stats.transferErrors, r.stats.packetErrors, r.stats.resubmitFailures};
	}

	int handleEvents(int timeoutMs) override
	{
		timeval tv{timeoutMs / 1000, (timeoutMs % 1000) * 1000};
		return errnoFromLibusb(libusb_handle_events_timeout_completed(ctx_, &tv, nullptr));
	}

	void interrupt() override { libusb_interrupt_event_handler(ctx_); }

	/* Called from the callbacks */
	void markLost()
	{
		if (!lost_.exchange(true) && listener_)
			listener_->onDeviceLost();
	}
	TransportListener *listener() const { return listener_; }
	bool lost() const { return lost_; }
	libusb_device *cameraDevice() const { return cameraDevice_.load(); }

private:
	LibusbTransport() = default;

	int openCamera(libusb_device *dev, const libusb_device_descriptor &desc, KinectModel model)
	{
		int ret = libusb_open(dev, &camera_);
		if (ret != LIBUSB_SUCCESS) {
			camera_ = nullptr;
			if (logErrors_)
				log().error("opening Kinect camera {:04x}:{:04x} failed: {}{}", desc.idVendor, desc.idProduct,
				    libusb_error_name(ret),
				    ret == LIBUSB_ERROR_ACCESS ? " (install the udev rule or run as root)" : "");
			return errnoFromLibusb(ret);
		}
		/* gspca_kinect binds the camera on real systems; libusb detaches it for the claim and
		 * re-attaches it on release. Not every platform supports that: fall back to a plain detach. */
		if (libusb_set_auto_detach_kernel_driver(camera_, 1) != LIBUSB_SUCCESS &&
		    libusb_kernel_driver_active(camera_, kCameraInterface) == 1)
			(void)libusb_detach_kernel_driver(camera_, kCameraInterface); /* claim reports the failure */
		ret = libusb_claim_interface(camera_, kCameraInterface);
		if (ret == LIBUSB_SUCCESS && model == KinectModel::KinectForWindows)
			ret = libusb_set_interface_alt_setting(camera_, kCameraInterface, kK4wCameraAltSetting);
		if (ret != LIBUSB_SUCCESS) {
			if (logErrors_)
				log().error("claiming the Kinect camera interface failed: {}", libusb_error_name(ret));
			libusb_close(camera_);
			camera_ = nullptr;
			return errnoFromLibusb(ret);
		}
		info_ = TransportDeviceInfo{};
		info_.model = model;
		info_.cameraPid = desc.idProduct;
		info_.bcdDevice = desc.bcdDevice;
		info_.busNumber = libusb_get_bus_number(dev);
		info_.cameraAddress = libusb_get_device_address(dev);
		if (desc.iSerialNumber) {
			unsigned char serial[64];
			const int n = libusb_get_string_descriptor_ascii(camera_, desc.iSerialNumber, serial, sizeof serial);
			if (n > 0)
				info_.serial.assign(reinterpret_cast<char *>(serial), size_t(n));
		}
		cameraDevice_.store(dev);
		allocateDeviceMemory();
		return 0;
	}

	/* Best effort: without it (no usbfs mmap, or usbfs_memory_mb exhausted) the rings use their heap
	 * buffers. */
	void allocateDeviceMemory()
	{
		if (!usbfsMappingWanted())
			return;
		int mapped = 0;
		for (Ring &r : rings_) {
			r.deviceMemory = libusb_dev_mem_alloc(camera_, kRingBytes);
			mapped += r.deviceMemory != nullptr;
		}
		if (mapped != int(kNumStreams) && !loggedNoDeviceMemory_) {
			loggedNoDeviceMemory_ = true; /* once per process: every replug would repeat it */
			log().info("usbfs memory mapping unavailable for {} of {} iso rings; using heap buffers "
				   "(the kernel copies each transfer)", int(kNumStreams) - mapped, int(kNumStreams));
		}
	}

	/*
	 * The camera and the motor are separate USB devices behind the Kinect's hub: after a replug the
	 * camera may be back before the motor is enumerated, so a missing motor is retried (openMotor()).
	 * Returns the motor's handle, claimed, or nullptr with *err set; touches no member.
	 */
	static libusb_device_handle *openMotorFrom(libusb_device **list, ssize_t n, libusb_device *camera, bool logErrors, int *err)
	{
		/* libfreenect's sibling rule: same parent hub first, else any motor on the same bus. */
		libusb_device *best = nullptr;
		for (ssize_t i = 0; i < n; i++) {
			libusb_device_descriptor desc;
			if (libusb_get_device_descriptor(list[i], &desc) != LIBUSB_SUCCESS ||
			    desc.idVendor != kVendorMicrosoft || desc.idProduct != kPidNuiMotor ||
			    libusb_get_bus_number(list[i]) != libusb_get_bus_number(camera))
				continue;
			if (!best || libusb_get_parent(list[i]) == libusb_get_parent(camera))
				best = list[i];
		}
		if (!best) {
			if (logErrors)
				log().warn("Kinect motor 045e:02b0 not found; tilt, LED and accelerometer unavailable");
			*err = -ENODEV;
			return nullptr;
		}
		libusb_device_handle *motor = nullptr;
		int ret = libusb_open(best, &motor);
		if (ret == LIBUSB_SUCCESS)
			ret = libusb_claim_interface(motor, 0);
		if (ret != LIBUSB_SUCCESS) {
			if (logErrors)
				log().warn("opening the Kinect motor failed: {}, ignoring", libusb_error_name(ret));
			if (motor)
				libusb_close(motor);
			*err = errnoFromLibusb(ret);
			return nullptr;
		}
		*err = 0;
		return motor;
	}

	void stopRing(Ring &r)
	{
		r.streaming = false;
		if (r.inflight == 0)
			return;
		for (Slot &slot : r.slots)
			if (slot.submitted)
				(void)libusb_cancel_transfer(slot.transfer); /* NOT_FOUND if it just completed */
		const auto deadline = std::chrono::steady_clock::now() + kStopTimeout;
		while (r.inflight > 0 && std::chrono::steady_clock::now() < deadline) {
			timeval tv{0, 20000};
			(void)libusb_handle_events_timeout_completed(ctx_, &tv, nullptr);
		}
		if (r.inflight > 0)
			log().error("{} iso transfers on EP {:#04x} did not come back after cancel", r.inflight.load(),
				    r.endpoint);
	}

	libusb_context *ctx_ = nullptr;
	libusb_device_handle *camera_ = nullptr;
	libusb_device_handle *motor_ = nullptr;
	/* prepareMotor()'s handle until openMotor() takes it: the opening thread's alone (no lock). */
	libusb_device_handle *pendingMotor_ = nullptr;
	std::atomic<libusb_device *> cameraDevice_{nullptr};
	libusb_hotplug_callback_handle hotplug_ = 0;
	bool haveHotplug_ = false;
	bool logErrors_ = true;
	bool loggedNoDeviceMemory_ = false;
	TransportListener *listener_ = nullptr;
	std::atomic<bool> lost_{false};
	TransportDeviceInfo info_;
	std::array<Ring, kNumStreams> rings_;
};

void LIBUSB_CALL isoCallback(libusb_transfer *transfer)
{
	Slot &slot = *static_cast<Slot *>(transfer->user_data);
	Ring &r = *slot.ring;
	LibusbTransport &self = *r.self;
	TransportListener *listener = self.listener();

	switch (transfer->status) {
	case LIBUSB_TRANSFER_COMPLETED:
		r.stats.transfers++;
		if (!listener || !r.streaming)
			break;
		for (int i = 0; i < transfer->num_iso_packets; i++) {
			const libusb_iso_packet_descriptor &d = transfer->iso_packet_desc[i];
			if (d.status != LIBUSB_TRANSFER_COMPLETED) {
				r.stats.packetErrors++;
				continue;
			}
			listener->onIsoPacket(r.stream, std::span<const uint8_t>(
								libusb_get_iso_packet_buffer_simple(transfer, unsigned(i)),
								d.actual_length));
		}
		listener->onTransferDone(r.stream);
		break;
	case LIBUSB_TRANSFER_NO_DEVICE:
		slot.submitted = false;
		r.inflight--;
		self.markLost();
		return;
	case LIBUSB_TRANSFER_CANCELLED:
		slot.submitted = false;
		r.inflight--;
		return;
	default:
		/* ERROR, TIMED_OUT, STALL, OVERFLOW: transient on iso endpoints, resubmit (libfreenect). */
		r.stats.transferErrors++;
		break;
	}

	if (!r.streaming || self.lost()) {
		slot.submitted = false;
		r.inflight--;
		return;
	}
	const int ret = libusb_submit_transfer(transfer);
	if (ret == LIBUSB_SUCCESS)
		return;
	slot.submitted = false;
	r.inflight--;
	r.stats.resubmitFailures++;
	if (ret == LIBUSB_ERROR_NO_DEVICE) {
		self.markLost();
	} else if (!r.loggedResubmit) {
		r.loggedResubmit = true; /* once per start: this runs per transfer */
		log().error("resubmitting iso transfer on EP {:#04x} failed: {}", r.endpoint, libusb_error_name(ret));
	}
}

int LIBUSB_CALL hotplugCallback(libusb_context *, libusb_device *dev, libusb_hotplug_event event, void *user)
{
	auto *self = static_cast<LibusbTransport *>(user);
	if (event == LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT) {
		if (dev == self->cameraDevice())
			self->markLost();
	} else if (event == LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED) {
		libusb_device_descriptor desc;
		if (libusb_get_device_descriptor(dev, &desc) != LIBUSB_SUCCESS || !self->listener())
			return 0;
		if (modelFromCameraIds(desc.idVendor, desc.idProduct, desc.bcdDevice) ||
		    (desc.idVendor == kVendorMicrosoft && desc.idProduct == kPidNuiMotor))
			self->listener()->onDeviceArrived();
	}
	return 0; /* stay registered */
}

} /* namespace */

std::unique_ptr<UsbTransport> createLibusbTransport()
{
	return LibusbTransport::create();
}

} /* namespace facekiosk::driver */
