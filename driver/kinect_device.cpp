#include "driver/kinect_device.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <pthread.h>
#include <sched.h>

#include "driver/log.h"

namespace facekiosk::driver {

namespace {

using Clock = std::chrono::steady_clock;

constexpr int kEventTimeoutMs = 50;
/* After a replug the motor may enumerate after the camera: how long to look for it before warning. */
constexpr auto kMotorGrace = std::chrono::seconds(2);
constexpr auto kReplyPollInterval = std::chrono::microseconds(100);

FrameGeometry depthGeometry(DepthFormat format)
{
	return format == DepthFormat::Packed11 ? kDepth11Geometry : kDepth10Geometry;
}

std::string errorName(int err)
{
	return std::strerror(-err);
}

} /* namespace */

std::unique_ptr<KinectDevice> KinectDevice::create(std::unique_ptr<UsbTransport> transport, FrameSink *sink,
						   KinectOptions options)
{
	if (!transport || !sink)
		return nullptr;
	return std::unique_ptr<KinectDevice>(new KinectDevice(std::move(transport), sink, options));
}

KinectDevice::KinectDevice(std::unique_ptr<UsbTransport> transport, FrameSink *sink, KinectOptions options)
	: transport_(std::move(transport)), sink_(sink), options_(options), motor_(transport_.get(), &controlMutex_),
	  calibration_(defaultCalibration())
{
	AssemblerClient *client = this; /* a private base: convert here, where it is accessible */
	streams_[size_t(StreamType::Depth)].assembler =
		std::make_unique<PacketAssembler>(StreamType::Depth, depthGeometry(options_.depthFormat), client);
	streams_[size_t(StreamType::Video)].assembler =
		std::make_unique<PacketAssembler>(StreamType::Video, kBayerGeometry, client);
	transport_->setListener(this);
}

KinectDevice::~KinectDevice()
{
	stop();
	quit_ = true;
	{
		std::lock_guard lock(supervisorMutex_);
		supervisorCv_.notify_all();
	}
	if (supervisorThread_.joinable())
		supervisorThread_.join();
	transport_->interrupt();
	if (eventThread_.joinable())
		eventThread_.join();
	std::lock_guard lock(controlMutex_);
	transport_->close();
	opened_ = false;
}

/* ------------------------------------------------------------------------ open/start/stop */

int KinectDevice::open()
{
	std::lock_guard lock(controlMutex_);
	if (opened_)
		return 0;
	int ret = transport_->open(true);
	if (ret < 0)
		return ret;
	ret = initCameraLocked(true);
	if (ret < 0) {
		transport_->close();
		return ret;
	}
	const TransportDeviceInfo &info = transport_->info();
	log().info("Kinect camera {:04x}:{:04x} (bcdDevice {:#06x}) on bus {} address {}, serial '{}', motor {}",
		   kVendorMicrosoft, info.cameraPid, info.bcdDevice, info.busNumber, info.cameraAddress, info.serial,
		   info.hasMotor ? "yes" : "no");
	opened_ = true;
	connected_ = true;
	noteMotorLocked(true);
	if (!eventThread_.joinable())
		eventThread_ = std::thread([this] { eventLoop(); });
	if (!supervisorThread_.joinable())
		supervisorThread_ = std::thread([this] { supervisorLoop(); });
	return 0;
}

int KinectDevice::start()
{
	std::lock_guard lock(controlMutex_);
	if (!opened_)
		return -EINVAL;
	wantStreaming_ = true;
	if (!connected_)
		return -ENODEV; /* the supervisor starts the streams when the camera is back */
	return startStreamsLocked(true);
}

void KinectDevice::stop()
{
	std::lock_guard lock(controlMutex_);
	wantStreaming_ = false;
	stopStreamsLocked();
}

int KinectDevice::startStreamsLocked(bool logErrors)
{
	const bool want[kNumStreams] = {options_.depth, options_.color};
	for (size_t s = 0; s < kNumStreams; s++) {
		if (!want[s] || streams_[s].running)
			continue;
		const StreamType stream = StreamType(s);
		streams_[s].assembler->reset(false);
		/* As libfreenect: transfers first, so that no packet of the first frame is missed. */
		int ret = transport_->startIso(stream);
		streams_[s].running = ret == 0;
		const auto sequence = stream == StreamType::Depth ? depthStartSequence(options_.depthFormat)
								  : colorStartSequence();
		for (size_t i = 0; ret == 0 && i < sequence.size(); i++)
			ret = writeRegisterLocked(sequence[i].reg, sequence[i].value, logErrors);
		if (ret < 0) {
			if (logErrors && ret != -ENODEV)
				log().error("starting the {} stream failed: {}", s == 0 ? "depth" : "colour", errorName(ret));
			stopStreamsLocked();
			return ret;
		}
	}
	return 0;
}

void KinectDevice::stopStreamsLocked()
{
	for (size_t s = 0; s < kNumStreams; s++) {
		StreamState &st = streams_[s];
		if (!st.running)
			continue;
		const StreamType stream = StreamType(s);
		if (connected_) {
			const RegisterWrite w = stream == StreamType::Depth ? kDepthStop : kVideoStop;
			(void)writeRegisterLocked(w.reg, w.value, false); /* best effort: it may be gone */
		}
		transport_->stopIso(stream);
		st.assembler->reset(false);
		publishStats(stream);
		st.running = false;
	}
}

/* ------------------------------------------------------------------------- camera protocol */

int KinectDevice::sendCommand(Opcode cmd, std::span<const uint16_t> words, std::span<uint8_t> reply,
			      size_t *replyBytes)
{
	std::lock_guard lock(controlMutex_);
	return sendCommandLocked(cmd, words, reply, replyBytes, true);
}

int KinectDevice::sendCommandLocked(Opcode cmd, std::span<const uint16_t> words, std::span<uint8_t> reply,
				    size_t *replyBytes, bool logErrors)
{
	uint8_t out[kCamMaxCommandBytes];
	const int n = buildCommand(cmd, tag_, words, out);
	if (n < 0)
		return n;
	int ret = transport_->control(UsbFunction::Camera, kCamRequestTypeOut, kCamRequest, 0, 0,
				      std::span<uint8_t>(out, size_t(n)), options_.controlTimeoutMs);
	if (ret >= 0 && ret != n)
		ret = -EIO;
	if (ret < 0) {
		if (logErrors && ret != -ENODEV)
			log().error("camera command {:#06x} tag {}: OUT failed: {}", uint16_t(cmd), tag_, errorName(ret));
		return ret;
	}

	/* Poll: 0 bytes = busy; exactly 512 = garbage some USB 3 controllers return (libfreenect d1d19df). */
	uint8_t in[kCamReplyBufferBytes];
	const auto deadline = Clock::now() + std::chrono::milliseconds(options_.commandTimeoutMs);
	for (;;) {
		ret = transport_->control(UsbFunction::Camera, kCamRequestTypeIn, kCamRequest, 0, 0, in,
					  options_.controlTimeoutMs);
		if (ret < 0) {
			if (logErrors && ret != -ENODEV)
				log().error("camera command {:#06x} tag {}: reply poll failed: {}", uint16_t(cmd), tag_,
					    errorName(ret));
			return ret;
		}
		CamReply r;
		const int pr = parseReply(std::span<const uint8_t>(in, size_t(ret)), cmd, tag_, &r);
		if (pr == kReplyNotReady) {
			if (Clock::now() > deadline) {
				if (logErrors)
					log().error("camera command {:#06x} tag {}: no reply within {} ms", uint16_t(cmd),
						    tag_, options_.commandTimeoutMs);
				return -ETIMEDOUT;
			}
			std::this_thread::sleep_for(kReplyPollInterval);
			continue;
		}
		if (pr < 0) {
			if (logErrors)
				log().error("camera command {:#06x} tag {}: invalid reply of {} bytes", uint16_t(cmd), tag_,
					    ret);
			return -EPROTO;
		}
		const size_t copy = std::min(r.payload.size(), reply.size());
		std::copy_n(r.payload.begin(), copy, reply.begin());
		*replyBytes = r.payload.size();
		tag_++; /* only after a validated reply, as libfreenect */
		return 0;
	}
}

int KinectDevice::writeRegister(uint16_t reg, uint16_t value)
{
	std::lock_guard lock(controlMutex_);
	return writeRegisterLocked(reg, value, true);
}

int KinectDevice::writeRegisterLocked(uint16_t reg, uint16_t value, bool logErrors)
{
	const uint16_t words[] = {reg, value};
	uint8_t reply[16];
	size_t n = 0;
	int ret = sendCommandLocked(Opcode::SetParam, words, reply, &n, logErrors);
	if (ret < 0)
		return ret;
	const uint16_t status = n >= 2 ? readLe16(reply) : 0xffff;
	if (status != kStatusOk) {
		if (logErrors)
			log().error("camera register {:#06x} <- {:#06x}: status {} ({} bytes)", reg, value, status, n);
		return -EIO;
	}
	return 0;
}

int KinectDevice::readRegister(uint16_t reg, uint16_t *value)
{
	std::lock_guard lock(controlMutex_);
	const uint16_t words[] = {reg};
	uint8_t reply[16];
	size_t n = 0;
	int ret = sendCommandLocked(Opcode::GetParam, words, reply, &n, true);
	if (ret < 0)
		return ret;
	if (n != kReplyBytesGetParam || readLe16(reply) != kStatusOk) {
		log().error("camera register {:#06x} read: {} byte reply, status {}", reg, n, readLe16(reply));
		return -EPROTO;
	}
	*value = readLe16(reply + 2);
	return 0;
}

int KinectDevice::initCameraLocked(bool logErrors)
{
	/* libfreenect freenect_camera_init(): pad info, zero plane, registration, const shift. */
	uint8_t reply[kCamReplyBufferBytes];
	size_t n = 0;
	Calibration cal = defaultCalibration();
	auto algorithm = [&](AlgorithmParam id) {
		const uint16_t words[] = {uint16_t(id), 0, kResolutionMedium, kFps30, 0};
		return sendCommandLocked(Opcode::AlgorithmParams, words, reply, &n, logErrors);
	};
	auto bad = [&](const char *what) {
		if (logErrors)
			log().error("camera init: {} reply of {} bytes is malformed", what, n);
		return -EPROTO;
	};

	int ret = algorithm(AlgorithmParam::PaddingInfo);
	if (ret < 0)
		return ret;
	if (parsePadInfo(std::span<const uint8_t>(reply, std::min(n, sizeof reply)), &cal.padInfo) < 0)
		return bad("padding info");

	const uint16_t zeros[5] = {};
	ret = sendCommandLocked(Opcode::GetFixedParams, zeros, reply, &n, logErrors);
	if (ret < 0)
		return ret;
	if (parseZeroPlane(std::span<const uint8_t>(reply, std::min(n, sizeof reply)), &cal.zeroPlane) < 0)
		return bad("fixed parameters (zero plane)");

	ret = algorithm(AlgorithmParam::RegistrationInfo);
	if (ret < 0)
		return ret;
	if (parseRegInfo(std::span<const uint8_t>(reply, std::min(n, sizeof reply)), &cal.regInfo) < 0 && logErrors)
		log().warn("camera init: registration info reply of {} bytes, using default tables", n);

	ret = algorithm(AlgorithmParam::ConstShift);
	if (ret < 0)
		return ret;
	if (parseConstShift(std::span<const uint8_t>(reply, std::min(n, sizeof reply)), &cal.constShift) < 0)
		return bad("const shift");

	calibration_ = cal;
	return 0;
}

/* ------------------------------------------------------------------------------- state */

StreamStats KinectDevice::stats(StreamType stream) const
{
	const AtomicStats &a = streams_[size_t(stream)].published;
	StreamStats s;
	s.frames = a.frames;
	s.lostPackets = a.lostPackets;
	s.badPackets = a.badPackets;
	s.droppedFrames = a.droppedFrames;
	s.resyncs = a.resyncs;
	s.underruns = a.underruns;
	const IsoStats iso = transport_->isoStats(stream);
	s.transferErrors = iso.transferErrors + iso.packetErrors + iso.resubmitFailures;
	return s;
}

Calibration KinectDevice::calibration() const
{
	std::lock_guard lock(controlMutex_);
	return calibration_;
}

TransportDeviceInfo KinectDevice::info() const
{
	std::lock_guard lock(controlMutex_);
	return transport_->info();
}

void KinectDevice::publishStats(StreamType stream)
{
	StreamState &st = streams_[size_t(stream)];
	const AssemblerStats &s = st.assembler->stats();
	st.published.frames.store(s.frames, std::memory_order_relaxed);
	st.published.lostPackets.store(s.lostPackets, std::memory_order_relaxed);
	st.published.badPackets.store(s.badPackets, std::memory_order_relaxed);
	st.published.droppedFrames.store(s.droppedFrames, std::memory_order_relaxed);
	st.published.resyncs.store(s.resyncs, std::memory_order_relaxed);
	st.published.underruns.store(s.underruns, std::memory_order_relaxed);
}

/* -------------------------------------------------------------------------- event thread */

void KinectDevice::onIsoPacket(StreamType stream, std::span<const uint8_t> packet)
{
	streams_[size_t(stream)].assembler->push(packet);
}

void KinectDevice::onTransferDone(StreamType stream)
{
	publishStats(stream);
}

std::span<uint8_t> KinectDevice::beginFrame(StreamType stream)
{
	StreamState &st = streams_[size_t(stream)];
	st.startTime = Clock::now();
	return sink_->acquire(stream, st.assembler->geometry().frameBytes);
}

void KinectDevice::endFrame(StreamType stream, std::span<uint8_t> buffer, bool complete, uint64_t timestamp60MHz,
			    uint64_t frameIndex)
{
	StreamState &st = streams_[size_t(stream)];
	const FrameInfo info{stream,
			     frameIndex,
			     timestamp60MHz,
			     Clock::now(),
			     st.startTime,
			     complete ? FrameStatus::Ok : FrameStatus::Dropped,
			     st.assembler->geometry().frameBytes};
	sink_->commit(buffer, info);
}

void KinectDevice::onDeviceLost()
{
	/* Only a device that was up counts: a failed re-open attempt is not another unplug. */
	if (!connected_.exchange(false))
		return;
	unplugs_++;
	std::lock_guard lock(supervisorMutex_);
	lostPending_ = true;
	supervisorCv_.notify_all();
}

void KinectDevice::onDeviceArrived()
{
	std::lock_guard lock(supervisorMutex_);
	arrivedHint_ = true;
	supervisorCv_.notify_all();
}

void KinectDevice::eventLoop()
{
	pthread_setname_np(pthread_self(), "fk-usb-events"); /* per-thread CPU in top and /proc */
	if (options_.eventThreadPriority > 0) {
		sched_param sp{};
		sp.sched_priority = std::min(options_.eventThreadPriority, 99);
		const int ret = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
		if (ret)
			log().warn("cannot make the USB event thread SCHED_FIFO {}: {}, running at normal priority",
				   sp.sched_priority, std::strerror(ret));
	}
	while (!quit_) {
		const int ret = transport_->handleEvents(kEventTimeoutMs);
		if (ret < 0 && ret != -EINTR && ret != -ETIMEDOUT)
			std::this_thread::sleep_for(std::chrono::milliseconds(10)); /* do not spin on a broken context */
	}
}

/* ------------------------------------------------------------------------ supervisor thread */

void KinectDevice::supervisorLoop()
{
	pthread_setname_np(pthread_self(), "fk-usb-super");
	std::unique_lock lock(supervisorMutex_);
	while (!quit_) {
		supervisorCv_.wait_for(lock, std::chrono::milliseconds(options_.reopenIntervalMs),
				       [this] { return quit_ || lostPending_ || arrivedHint_; });
		if (quit_)
			break;
		if (lostPending_) {
			lostPending_ = false;
			lock.unlock();
			log().warn("Kinect lost; waiting for it to come back");
			sink_->deviceEvent(DeviceEvent::Lost);
			lock.lock();
			continue;
		}
		arrivedHint_ = false;
		if (connected_ && opened_ && motorMissing_) {
			lock.unlock();
			retryMotor();
			lock.lock();
		}
		if (connected_ || !opened_)
			continue;
		lock.unlock();
		const bool back = tryReopen();
		if (back) {
			log().info("Kinect back after unplug");
			sink_->deviceEvent(DeviceEvent::Back);
		}
		lock.lock();
	}
}

bool KinectDevice::tryReopen()
{
	std::lock_guard lock(controlMutex_);
	if (!opened_ || quit_)
		return false;
	/* open() stops the old rings and releases the stale handles first. */
	for (size_t s = 0; s < kNumStreams; s++)
		streams_[s].running = false;
	if (transport_->open(false) < 0)
		return false;
	for (size_t s = 0; s < kNumStreams; s++) {
		streams_[s].assembler->reset(true); /* a frame cut by the unplug is a dropped frame */
		publishStats(StreamType(s));
	}
	if (initCameraLocked(false) < 0) {
		transport_->close();
		return false;
	}
	connected_ = true;
	if (wantStreaming_ && startStreamsLocked(false) < 0) {
		connected_ = false;
		transport_->close();
		return false;
	}
	replugs_++;
	noteMotorLocked(false);
	return true;
}

void KinectDevice::noteMotorLocked(bool warned)
{
	const TransportDeviceInfo &info = transport_->info();
	motorMissing_ = info.model == KinectModel::Model1414 && !info.hasMotor;
	motorMissingSince_ = Clock::now();
	motorWarned_ = warned; /* open() has logged a missing motor already */
}

void KinectDevice::retryMotor()
{
	/* Finding, opening and claiming the motor can block for as long as the device takes to answer, and
	 * the main thread takes controlMutex_ to start the camera: that part runs without it. This thread
	 * alone reopens, so the camera cannot change meanwhile. */
	const int prepared = transport_->prepareMotor(false);
	std::lock_guard lock(controlMutex_);
	if (!connected_ || quit_ || !motorMissing_)
		return;
	if (prepared == 0 && transport_->openMotor(false) == 0) {
		motorMissing_ = false;
		log().info("Kinect motor 045e:02b0 found {} ms after the camera",
			   std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - motorMissingSince_).count());
		return;
	}
	if (!motorWarned_ && Clock::now() - motorMissingSince_ > kMotorGrace) {
		motorWarned_ = true;
		log().warn("Kinect motor 045e:02b0 not found; tilt, LED and accelerometer unavailable until it appears");
	}
}

} /* namespace facekiosk::driver */
