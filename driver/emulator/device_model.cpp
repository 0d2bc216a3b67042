#include "driver/emulator/device_model.h"

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <random>

#include "driver/log.h"

namespace facekiosk::driver::emu {

namespace {

/* Descriptors of a real 1414 (docs/protocol.md §1.2). */
constexpr uint8_t kCameraDevice[18] = {0x12, 0x01, 0x00, 0x02, 0x00, 0x00, 0x00, 0x40, 0x5e,
				       0x04, 0xae, 0x02, 0x0b, 0x01, 0x02, 0x01, 0x03, 0x01};
constexpr uint8_t kCameraConfig[32] = {0x09, 0x02, 0x20, 0x00, 0x01, 0x01, 0x00, 0xc0, 0x08, 0x09, 0x04,
				       0x00, 0x00, 0x02, 0xff, 0xff, 0xff, 0x00, 0x07, 0x05, 0x81, 0x01,
				       0xc0, 0x0b, 0x01, 0x07, 0x05, 0x82, 0x01, 0xc0, 0x0b, 0x01};
constexpr uint8_t kCameraQualifier[10] = {0x0a, 0x06, 0x00, 0x02, 0x00, 0x00, 0x00, 0x40, 0x01, 0x00};
constexpr uint8_t kMotorDevice[18] = {0x12, 0x01, 0x00, 0x02, 0x00, 0x00, 0x00, 0x40, 0x5e,
				      0x04, 0xb0, 0x02, 0x05, 0x01, 0x01, 0x02, 0x00, 0x01};
constexpr uint8_t kMotorConfig[18] = {0x09, 0x02, 0x12, 0x00, 0x01, 0x01, 0x00, 0xc0, 0x32,
				      0x09, 0x04, 0x00, 0x00, 0x00, 0xff, 0x00, 0x00, 0x00};

const DeviceIdentity kCameraIdentity{kVendorMicrosoft, kPidNuiCamera, kBcdDevice1414, kCameraDevice,
				     kCameraConfig, "Microsoft", "Xbox NUI Camera", "A00366A08793039A"};
const DeviceIdentity kMotorIdentity{kVendorMicrosoft, kPidNuiMotor, 0x0105, kMotorDevice, kMotorConfig,
				    "Microsoft", "Xbox NUI Motor", nullptr};

/* String indices as in the descriptors above. */
const char *stringFor(Function f, uint8_t index)
{
	const DeviceIdentity &id = DeviceModel::identity(f);
	if (f == Function::Camera)
		return index == 1 ? id.product : index == 2 ? id.manufacturer : index == 3 ? id.serial : nullptr;
	return index == 1 ? id.manufacturer : index == 2 ? id.product : nullptr;
}

int copyOut(std::span<const uint8_t> src, std::span<uint8_t> data, uint16_t wLength)
{
	size_t n = std::min({src.size(), data.size(), size_t(wLength)});
	std::memcpy(data.data(), src.data(), n);
	return int(n);
}

constexpr uint8_t kUsbReqGetStatus = 0x00;
constexpr uint8_t kUsbReqGetDescriptor = 0x06;
constexpr uint8_t kUsbReqGetConfiguration = 0x08;
constexpr uint8_t kUsbReqSetConfiguration = 0x09;
constexpr uint8_t kUsbReqGetInterface = 0x0a;
constexpr uint8_t kUsbReqSetInterface = 0x0b;
constexpr uint8_t kUsbReqClearFeature = 0x01;
constexpr uint8_t kDtDevice = 1, kDtConfig = 2, kDtString = 3, kDtQualifier = 6;

constexpr size_t kMaxReplyBytes = 400; /* biggest reply: 8 + 322 */

struct Stream {
	StreamType type;
	bool running = false;
	FrameGeometry geometry{};
	std::vector<uint8_t> wire;     /* the current frame as sent: packed depth or Bayer */
	size_t packet = 0;             /* next packet of the current frame; >= packetsPerFrame: between frames */
	uint64_t microframe = 0;       /* slots filled since the stream started */
	uint64_t nextFrameAt = 0;      /* microframe at which the next frame starts */
	uint64_t framesStarted = 0;    /* frames begun since the stream started, for the 30 fps schedule */
	uint32_t timestamp = 0;
	uint8_t seq = 0;
	bool exhausted = false;
	Clock::time_point dataFrom{}; /* no data before this (sensor start-up) */
	uint64_t sourceFrames = 0;     /* frames taken from the source (sent or skipped), over the model's life */
	uint64_t firstSourceFrame = 0; /* the source frame of the first frame since the stream started */
};

} /* namespace */

/* ------------------------------------------------------------------------------- faults */

std::optional<FaultSpec> parseFaultSpec(std::string_view spec)
{
	FaultSpec f;
	const std::string whole(spec);
	auto fail = [&](std::string_view item) {
		log().error("emulator: bad fault '{}' in '{}' (loss=P,corrupt=P,gap=P,stall=N:MS,unplug=N,replug=MS)",
			    std::string(item), whole);
		return std::nullopt;
	};
	auto toInt = [](std::string_view s, int *out) {
		auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
		return ec == std::errc() && p == s.data() + s.size() && *out >= 0;
	};
	auto toProb = [](std::string_view s, double *out) {
		auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
		return ec == std::errc() && p == s.data() + s.size() && *out >= 0 && *out <= 1;
	};
	while (!spec.empty()) {
		size_t comma = spec.find(',');
		std::string_view item = spec.substr(0, comma);
		spec = comma == std::string_view::npos ? std::string_view() : spec.substr(comma + 1);
		if (item.empty())
			continue;
		size_t eq = item.find('=');
		if (eq == std::string_view::npos)
			return fail(item);
		std::string_view key = item.substr(0, eq), value = item.substr(eq + 1);
		bool ok;
		if (key == "loss")
			ok = toProb(value, &f.lossProbability);
		else if (key == "corrupt")
			ok = toProb(value, &f.corruptProbability);
		else if (key == "gap")
			ok = toProb(value, &f.gapProbability);
		else if (key == "stall") {
			size_t colon = value.find(':');
			ok = colon != std::string_view::npos && toInt(value.substr(0, colon), &f.stallAfterFrames) &&
			     toInt(value.substr(colon + 1), &f.stallMs);
		} else if (key == "unplug")
			ok = toInt(value, &f.unplugAfterFrames);
		else if (key == "replug")
			ok = toInt(value, &f.replugMs);
		else
			ok = false;
		if (!ok)
			return fail(item);
	}
	return f;
}

/* ------------------------------------------------------------------------------- device */

struct DeviceModel::Impl {
	std::unique_ptr<FrameSource> source;
	DeviceOptions options;
	Calibration calibration;
	std::mt19937_64 rng;
	DeviceStats stats;

	/* camera */
	std::array<uint16_t, 0x400> regs{};
	std::array<uint16_t, 0x200> cmosRegs{};
	std::array<uint8_t, kMaxReplyBytes> reply{};
	size_t replyBytes = 0;
	int busyPolls = 0;

	/* motor */
	int8_t tiltTarget = 0, tilt = 0;
	Led led = Led::Green;

	Stream streams[kNumStreams] = {{StreamType::Depth}, {StreamType::Video}};
	std::vector<uint16_t> depthValues = std::vector<uint16_t>(kFramePixels);
	std::vector<uint8_t> rgb = std::vector<uint8_t>(kFramePixels * 3);

	bool idleGate = false;
	bool idleSinceReply = true;
	bool alignStarts = false;

	bool connected = true;
	bool unplugDone = false, stallDone = false;
	Clock::time_point unpluggedAt{};
	Clock::time_point stallUntil{};
	bool stalled = false;

	double uniform() { return std::uniform_real_distribution<double>(0.0, 1.0)(rng); }

	void powerOn()
	{
		regs.fill(0);
		cmosRegs.fill(0);
		replyBytes = 0;
		busyPolls = 0;
		tiltTarget = tilt = 0;
		led = Led::Green;
		for (Stream &s : streams)
			s.running = false;
	}

	/* ----------------------------------------------------------------- camera commands */

	/* A stream still waiting for its first frame waits until the host's configuration settles. */
	void settle()
	{
		for (Stream &st : streams) {
			if (st.running && st.framesStarted == 0)
				st.dataFrom = options.now() + std::chrono::milliseconds(options.streamStartDelayMs);
		}
	}

	void queueReply(const CamCommand &cmd, std::span<const uint8_t> payload)
	{
		int n = buildReply(cmd.header.cmd, cmd.header.tag, payload, reply);
		replyBytes = n > 0 ? size_t(n) : 0;
		busyPolls = options.busyPollsPerReply;
	}

	void queueStatus(const CamCommand &cmd, uint16_t status)
	{
		uint8_t p[2];
		writeLe16(p, status);
		queueReply(cmd, p);
	}

	void camCommand(const CamCommand &cmd)
	{
		stats.camCommands++;
		settle();
		uint8_t p[kMaxReplyBytes] = {};
		int n = -EINVAL;
		switch (Opcode(cmd.header.cmd)) {
		case Opcode::GetParam: {
			writeLe16(p, kStatusOk);
			writeLe16(p + 2, regs[cmd.word(0) % regs.size()]);
			n = int(kReplyBytesGetParam);
			break;
		}
		case Opcode::SetParam:
			writeRegister(cmd.word(0), cmd.word(1));
			writeLe16(p, kStatusOk);
			n = int(kReplyBytesSetParam);
			break;
		case Opcode::GetFixedParams:
			n = encodeZeroPlane(calibration.zeroPlane, kReplyBytesFixedParams1414, p);
			break;
		case Opcode::AlgorithmParams:
			/* Resolution and fps words are ignored: the 0x41 request carries stack garbage there. */
			switch (AlgorithmParam(cmd.word(0))) {
			case AlgorithmParam::PaddingInfo:
				n = encodePadInfo(calibration.padInfo, p);
				break;
			case AlgorithmParam::RegistrationInfo:
				n = encodeRegInfo(calibration.regInfo, p);
				break;
			case AlgorithmParam::ConstShift:
				n = encodeConstShift(calibration.constShift, p);
				break;
			default:
				queueStatus(cmd, kStatusBadParams);
				return;
			}
			break;
		case Opcode::CmosRegister: {
			uint16_t reg = cmd.word(1);
			if (reg & kCmosWriteFlag)
				cmosRegs[(reg & ~kCmosWriteFlag) % cmosRegs.size()] = cmd.word(2);
			writeLe16(p, kStatusOk);
			writeLe16(p + 2, 0);
			writeLe16(p + 4, cmosRegs[(reg & ~kCmosWriteFlag) % cmosRegs.size()]);
			n = int(kReplyBytesCmos);
			break;
		}
		default:
			queueStatus(cmd, kStatusInvalidCommand);
			return;
		}
		if (n < 0) {
			log().error("emulator: cannot encode reply to cmd {:#x}", cmd.header.cmd);
			queueStatus(cmd, kStatusBadParams);
			return;
		}
		queueReply(cmd, std::span<const uint8_t>(p, size_t(n)));
	}

	void writeRegister(uint16_t reg, uint16_t value)
	{
		if (reg >= regs.size())
			return;
		regs[reg] = value;
		if (reg == kRegDepthStream)
			setStream(streams[0], value == kDepthStreamStart);
		else if (reg == kRegVideoStream)
			setStream(streams[1], value == kVideoStreamColor);
	}

	void setStream(Stream &s, bool on)
	{
		if (on == s.running)
			return;
		s.running = on;
		if (!on)
			return;
		if (s.type == StreamType::Depth)
			s.geometry = regs[kRegDepthFormat] == kDepthFormat10Bit ? kDepth10Geometry : kDepth11Geometry;
		else
			s.geometry = kBayerGeometry;
		if (s.type == StreamType::Video &&
		    (regs[kRegColorFormat] != kColorFormatBayer || regs[kRegColorResolution] != kResolutionMedium))
			log().warn("emulator: only Bayer 640x480 colour is emulated; streaming that");
		s.wire.resize(s.geometry.frameBytes);
		s.packet = s.geometry.packetsPerFrame; /* between frames */
		s.microframe = 0;
		s.nextFrameAt = 0;
		s.framesStarted = 0;
		s.dataFrom = options.now() + std::chrono::milliseconds(options.streamStartDelayMs);
	}

	/* ----------------------------------------------------------------- iso */

	/* Loads the source's next frame into s.wire. False when the source has no more. */
	bool loadFrame(Stream &s)
	{
		std::optional<uint32_t> ts;
		if (s.type == StreamType::Depth) {
			ts = source->nextDepth(depthValues);
			if (ts) {
				if (s.geometry.frameBytes == kDepth10FrameBytes)
					packDepth10(depthValues, s.wire);
				else
					packDepth11(depthValues, s.wire);
			}
		} else {
			ts = source->nextRgb(rgb);
			if (ts)
				mosaicGrbg(rgb, s.wire);
		}
		if (!ts)
			return false;
		if (s.framesStarted == 0)
			s.firstSourceFrame = s.sourceFrames;
		s.sourceFrames++;
		s.timestamp = *ts;
		return true;
	}

	/*
	 * Skips the source frames of `s` that the other (running) stream's schedule has already passed:
	 * the nearest of the other's frame starts, on the 8000/s microframe grid both endpoints share when
	 * paced. False when the source ran out.
	 */
	bool joinOtherStream(Stream &s)
	{
		const Stream &o = streams[1 - size_t(s.type)];
		if (!o.running || o.framesStarted == 0)
			return true;
		/* Frame k of a stream starts at microframe floor(k * 800 / 3) after its first frame. */
		const uint64_t sinceFirst = o.microframe - (o.nextFrameAt - o.framesStarted * 800 / 3);
		const uint64_t target = o.firstSourceFrame + (sinceFirst * 3 + 400) / 800;
		while (s.sourceFrames < target) {
			const bool ok = s.type == StreamType::Depth ? source->nextDepth(depthValues).has_value()
								   : source->nextRgb(rgb).has_value();
			if (!ok)
				return false;
			s.sourceFrames++;
			stats.alignSkips[size_t(s.type)]++;
		}
		return true;
	}

	void checkStall()
	{
		if (stalled && options.now() >= stallUntil)
			stalled = false;
	}

	int isoPacket(Stream &s, std::span<uint8_t> out)
	{
		const size_t idx = size_t(s.type);
		stats.isoPackets[idx]++;
		checkStall();
		if (!s.running || stalled) {
			if (s.running)
				s.microframe++;
			return 0;
		}
		const uint64_t mf = s.microframe++;
		if (s.packet >= s.geometry.packetsPerFrame) {
			if (mf < s.nextFrameAt || s.exhausted)
				return 0;
			if (s.framesStarted == 0 &&
			    (replyBytes > 0 || (idleGate && !idleSinceReply) || options.now() < s.dataFrom)) {
				s.nextFrameAt = mf + 1; /* the 30 fps grid starts with the first frame */
				return 0;
			}
			if (s.framesStarted == 0 && alignStarts && !joinOtherStream(s)) {
				s.exhausted = true;
				return 0;
			}
			if (!loadFrame(s)) {
				s.exhausted = true;
				return 0;
			}
			s.packet = 0;
			s.framesStarted++;
			/* 30 fps on the 8000/s microframe grid: frame k starts at floor(k * 800 / 3). */
			s.nextFrameAt = mf + (s.framesStarted * 800 / 3 - (s.framesStarted - 1) * 800 / 3);
		}
		const size_t i = s.packet++;
		const size_t n = s.geometry.packetsPerFrame;
		const size_t payload = i + 1 == n ? s.geometry.lastPayloadBytes : s.geometry.payloadPerPacket;
		const PacketKind kind = i == 0 ? PacketKind::Start : i + 1 == n ? PacketKind::End : PacketKind::Middle;
		stats.dataPackets[idx]++;
		const FaultSpec &f = options.faults;

		if (f.gapProbability > 0 && uniform() < f.gapProbability) {
			s.seq = uint8_t(s.seq + 1 + std::uniform_int_distribution<int>(0, 2)(rng));
			stats.seqGaps[idx]++;
		}
		const uint8_t seq = s.seq++;
		int len = 0;
		if (f.lossProbability > 0 && uniform() < f.lossProbability) {
			stats.lostPackets[idx]++;
		} else if (kPacketHeaderBytes + payload <= out.size()) {
			writePacketHeader(s.type, kind, seq, uint16_t(kPacketHeaderBytes + payload), s.timestamp,
					  out.first<kPacketHeaderBytes>());
			std::memcpy(out.data() + kPacketHeaderBytes, s.wire.data() + i * s.geometry.payloadPerPacket,
				    payload);
			len = int(kPacketHeaderBytes + payload);
			if (f.corruptProbability > 0 && uniform() < f.corruptProbability) {
				static constexpr int kGarbled[] = {0, 1, 3, 5}; /* magic, flag, seq */
				int at = kGarbled[std::uniform_int_distribution<int>(0, 3)(rng)];
				out[size_t(at)] ^= uint8_t(std::uniform_int_distribution<int>(1, 255)(rng));
				stats.corruptPackets[idx]++;
			}
		}
		if (kind == PacketKind::End)
			frameDone(s);
		return len;
	}

	void frameDone(Stream &s)
	{
		const size_t idx = size_t(s.type);
		stats.framesSent[idx]++;
		if (s.type != StreamType::Depth)
			return;
		const FaultSpec &f = options.faults;
		const uint64_t frames = stats.framesSent[idx];
		if (!stallDone && f.stallAfterFrames >= 0 && frames == uint64_t(f.stallAfterFrames)) {
			stallDone = true;
			stalled = true;
			stallUntil = options.now() + std::chrono::milliseconds(f.stallMs);
			stats.stallEvents++;
		}
		if (!unplugDone && f.unplugAfterFrames >= 0 && frames == uint64_t(f.unplugAfterFrames)) {
			unplugDone = true;
			unplug();
		}
	}

	void unplug()
	{
		if (!connected)
			return;
		connected = false;
		unpluggedAt = options.now();
		stats.unplugs++;
	}
};

std::unique_ptr<DeviceModel> DeviceModel::create(std::unique_ptr<FrameSource> source, DeviceOptions options)
{
	if (!source)
		return nullptr;
	std::unique_ptr<DeviceModel> model(new DeviceModel());
	model->impl_ = std::make_unique<Impl>();
	Impl &d = *model->impl_;
	d.calibration = source->calibration();
	d.source = std::move(source);
	d.options = std::move(options);
	d.rng.seed(d.options.seed);
	d.powerOn();
	return model;
}

DeviceModel::~DeviceModel() = default;

const DeviceIdentity &DeviceModel::identity(Function function)
{
	return function == Function::Camera ? kCameraIdentity : kMotorIdentity;
}

int DeviceModel::stringDescriptor(Function function, uint8_t index, std::span<uint8_t> out)
{
	uint8_t d[256];
	size_t len;
	if (index == 0) {
		const uint8_t langs[] = {4, kDtString, 0x09, 0x04}; /* en-US */
		std::memcpy(d, langs, sizeof(langs));
		len = sizeof(langs);
	} else {
		const char *s = stringFor(function, index);
		if (!s)
			return -EPIPE;
		len = 2 + 2 * std::strlen(s);
		d[0] = uint8_t(len);
		d[1] = kDtString;
		for (size_t i = 0; s[i]; i++) {
			d[2 + 2 * i] = uint8_t(s[i]);
			d[3 + 2 * i] = 0;
		}
	}
	size_t n = std::min(len, out.size());
	std::memcpy(out.data(), d, n);
	return int(n);
}

int DeviceModel::control(Function function, const SetupPacket &setup, std::span<uint8_t> data)
{
	Impl &d = *impl_;
	if (!d.connected)
		return -ENODEV;
	d.stats.controlRequests++;
	const bool in = setup.bmRequestType & 0x80;
	const uint8_t type = setup.bmRequestType & 0x60;
	const std::span<uint8_t> stage = data.first(std::min(data.size(), size_t(setup.wLength)));
	int ret = -EPIPE;

	if (type == 0x00) { /* standard */
		switch (setup.bRequest) {
		case kUsbReqGetDescriptor: {
			const DeviceIdentity &id = identity(function);
			const uint8_t dt = uint8_t(setup.wValue >> 8);
			if (dt == kDtDevice)
				ret = copyOut(id.deviceDescriptor, stage, setup.wLength);
			else if (dt == kDtConfig)
				ret = copyOut(id.configDescriptor, stage, setup.wLength);
			else if (dt == kDtString)
				ret = stringDescriptor(function, uint8_t(setup.wValue), stage);
			else if (dt == kDtQualifier && function == Function::Camera)
				ret = copyOut(kCameraQualifier, stage, setup.wLength);
			break;
		}
		case kUsbReqGetStatus: {
			/* The camera reports self powered (lsusb -v of a real 1414). */
			const uint8_t status[2] = {uint8_t(function == Function::Camera && (setup.bmRequestType & 0x1f) == 0), 0};
			ret = copyOut(status, stage, setup.wLength);
			break;
		}
		case kUsbReqGetConfiguration: {
			const uint8_t config = 1;
			ret = copyOut({&config, 1}, stage, setup.wLength);
			break;
		}
		case kUsbReqGetInterface: {
			const uint8_t alt = 0;
			ret = copyOut({&alt, 1}, stage, setup.wLength);
			break;
		}
		case kUsbReqSetConfiguration:
			ret = setup.wValue <= 1 ? 0 : -EPIPE;
			break;
		case kUsbReqSetInterface:
			ret = setup.wValue == 0 && setup.wIndex == 0 ? 0 : -EPIPE;
			break;
		case kUsbReqClearFeature:
			ret = 0;
			break;
		default:
			break;
		}
	} else if (type == 0x40 && function == Function::Camera && setup.bRequest == kCamRequest) {
		if (!in) {
			CamCommand cmd;
			if (parseCommand(stage, &cmd) == 0) {
				d.camCommand(cmd);
				ret = int(stage.size());
			}
		} else if (d.replyBytes && d.busyPolls > 0) {
			d.busyPolls--;
			ret = 0; /* busy: the host polls again */
		} else {
			/* No reply queued: a zero-length data stage, never a STALL (libfreenect would fail). */
			size_t n = std::min(d.replyBytes, stage.size());
			std::memcpy(stage.data(), d.reply.data(), n);
			if (d.replyBytes) {
				d.settle();
				d.idleSinceReply = false;
			}
			d.replyBytes = 0;
			ret = int(n);
		}
	} else if (type == 0x40 && function == Function::Motor) {
		if (!in && setup.bRequest == kMotorSetTilt) {
			int half = int(int16_t(setup.wValue));
			d.tiltTarget = int8_t(std::clamp(half, -2 * kMotorTiltLimitDeg, 2 * kMotorTiltLimitDeg));
			ret = 0;
		} else if (!in && setup.bRequest == kMotorSetLed) {
			d.led = Led(setup.wValue);
			ret = 0;
		} else if (in && setup.bRequest == kMotorReadState) {
			std::array<uint8_t, kMotorStateBytes> state;
			MotorState ms = motorState();
			encodeMotorState(ms, state);
			/* The tilt servo moves 2 degrees per state read until it reaches the target. */
			int step = std::clamp(d.tiltTarget - d.tilt, -4, 4);
			d.tilt = int8_t(d.tilt + step);
			ret = copyOut(state, stage, setup.wLength);
		} else if (in && setup.bRequest == kMotorReadiness) {
			const uint8_t ready = 0x22;
			ret = copyOut({&ready, 1}, stage, setup.wLength);
		}
	}
	if (ret == -EPIPE)
		d.stats.stalls++;
	return ret;
}

int DeviceModel::isoPacket(uint8_t endpoint, std::span<uint8_t> out)
{
	Impl &d = *impl_;
	if (!d.connected)
		return -ENODEV;
	if (endpoint == kDepthEndpoint)
		return d.isoPacket(d.streams[0], out);
	if (endpoint == kVideoEndpoint)
		return d.isoPacket(d.streams[1], out);
	return -EINVAL;
}

void DeviceModel::setHostIdleGate(bool enabled)
{
	impl_->idleGate = enabled;
}

void DeviceModel::hostIdle()
{
	impl_->idleSinceReply = true;
}

void DeviceModel::setAlignStreamStarts(bool enabled)
{
	impl_->alignStarts = enabled;
}

bool DeviceModel::connected() const
{
	return impl_->connected;
}

std::optional<Clock::time_point> DeviceModel::replugDue() const
{
	if (impl_->connected || impl_->options.faults.replugMs < 0)
		return std::nullopt;
	return impl_->unpluggedAt + std::chrono::milliseconds(impl_->options.faults.replugMs);
}

void DeviceModel::replug()
{
	Impl &d = *impl_;
	if (d.connected)
		return;
	d.powerOn();
	d.connected = true;
	d.stalled = false;
	d.stats.replugs++;
}

void DeviceModel::unplug()
{
	impl_->unplug();
}

bool DeviceModel::streaming(StreamType stream) const
{
	return impl_->streams[size_t(stream)].running;
}

uint16_t DeviceModel::cameraRegister(uint16_t reg) const
{
	return reg < impl_->regs.size() ? impl_->regs[reg] : 0;
}

MotorState DeviceModel::motorState() const
{
	const Impl &d = *impl_;
	MotorState s;
	/* Gravity on the tilting sensor: -819 counts on Y when level, Z grows with the tilt. */
	const double rad = d.tilt * 0.5 * M_PI / 180.0;
	s.accelX = 0;
	s.accelY = int16_t(std::lround(-kAccelCountsPerG * std::cos(rad)));
	s.accelZ = int16_t(std::lround(kAccelCountsPerG * std::sin(rad)));
	const bool moving = d.tilt != d.tiltTarget;
	s.tiltHalfDegrees = d.tilt;
	s.tiltStatus = uint8_t(moving ? TiltStatus::Moving
				      : std::abs(d.tilt) >= 2 * kMotorTiltLimitDeg ? TiltStatus::Limit
										 : TiltStatus::Stopped);
	return s;
}

Led DeviceModel::led() const
{
	return impl_->led;
}

const DeviceStats &DeviceModel::stats() const
{
	return impl_->stats;
}

const Calibration &DeviceModel::calibration() const
{
	return impl_->calibration;
}

} /* namespace facekiosk::driver::emu */
