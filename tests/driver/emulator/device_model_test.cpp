#include "driver/emulator/device_model.h"

#include <array>
#include <cmath>
#include <cstring>
#include <vector>

#include <gtest/gtest.h>

#include "driver/recording/fakenect.h"
#include "tests/support/test_support.h"

namespace facekiosk::driver::emu {
namespace {

/* libfreenect's unpacker (docs/protocol.md §4.1), written independently of the emulator's packer. */
std::vector<uint16_t> unpack11(const std::vector<uint8_t> &raw)
{
	std::vector<uint16_t> out;
	uint32_t buf = 0;
	int bits = 0;
	for (uint8_t b : raw) {
		buf = (buf << 8) | b;
		bits += 8;
		if (bits >= 11) {
			bits -= 11;
			out.push_back(uint16_t((buf >> bits) & 0x7ff));
		}
	}
	return out;
}

class FakeClock
{
public:
	Clock::time_point now() const { return now_; }
	void advance(std::chrono::milliseconds ms) { now_ += ms; }

private:
	Clock::time_point now_{std::chrono::seconds(1000)};
};

struct Packet {
	int len;
	std::vector<uint8_t> bytes;
};

class ModelTest : public ::testing::Test
{
protected:
	void make(const std::string &faults = "", std::unique_ptr<FrameSource> source = makeSyntheticSource())
	{
		DeviceOptions options;
		auto spec = parseFaultSpec(faults);
		ASSERT_TRUE(spec);
		options.faults = *spec;
		options.seed = 42;
		options.streamStartDelayMs = startDelayMs_;
		options.now = [this] { return clock_.now(); };
		model_ = DeviceModel::create(std::move(source), options);
		ASSERT_TRUE(model_);
	}

	int control(Function f, uint8_t type, uint8_t req, uint16_t value, uint16_t index,
		    std::span<uint8_t> data)
	{
		return model_->control(f, {type, req, value, index, uint16_t(data.size())}, data);
	}

	/* send_cmd() as libfreenect does it: OUT, then poll IN until not 0 and not 512 bytes. */
	std::vector<uint8_t> command(Opcode op, std::span<const uint16_t> words)
	{
		uint8_t out[64];
		int n = buildCommand(op, tag_, words, out);
		EXPECT_GT(n, 0);
		EXPECT_EQ(control(Function::Camera, 0x40, 0, 0, 0, {out, size_t(n)}), n);
		std::vector<uint8_t> in(kCamReplyBufferBytes);
		int r = 0, polls = 0;
		do {
			r = control(Function::Camera, 0xc0, 0, 0, 0, in);
			polls++;
		} while (r == 0 && polls < 10);
		EXPECT_EQ(polls, 2); /* one busy poll, as configured by default */
		in.resize(size_t(std::max(r, 0)));
		CamReply reply;
		EXPECT_EQ(parseReply(in, op, tag_, &reply), 0);
		tag_++;
		return std::vector<uint8_t>(reply.payload.begin(), reply.payload.end());
	}

	std::vector<uint8_t> writeReg(uint16_t reg, uint16_t value)
	{
		const uint16_t words[] = {reg, value};
		return command(Opcode::SetParam, words);
	}

	Packet packet(uint8_t ep)
	{
		Packet p{0, std::vector<uint8_t>(kIsoPacketSlotBytes)};
		p.len = model_->isoPacket(ep, p.bytes);
		p.bytes.resize(size_t(std::max(p.len, 0)));
		return p;
	}

	void startDepth()
	{
		for (const RegisterWrite &w : depthStartSequence(DepthFormat::Packed11))
			writeReg(w.reg, w.value);
	}
	void startVideo()
	{
		for (const RegisterWrite &w : colorStartSequence())
			writeReg(w.reg, w.value);
	}

	/* Collects one frame's data packets (skipping empty microframes before it). */
	std::vector<Packet> framePackets(uint8_t ep, size_t maxSlots = 2000)
	{
		std::vector<Packet> pkts;
		for (size_t i = 0; i < maxSlots; i++) {
			Packet p = packet(ep);
			if (p.len <= 0) {
				if (!pkts.empty())
					break;
				continue;
			}
			pkts.push_back(p);
			if ((p.bytes[3] & 0x0f) == kFlagEnd)
				break;
		}
		return pkts;
	}

	FakeClock clock_;
	int startDelayMs_ = 0;
	std::unique_ptr<DeviceModel> model_;
	uint16_t tag_ = 0;
};

TEST_F(ModelTest, DescriptorsOfA1414)
{
	make();
	const DeviceIdentity &cam = DeviceModel::identity(Function::Camera);
	EXPECT_EQ(cam.idProduct, 0x02ae);
	EXPECT_EQ(cam.bcdDevice, 0x010b);
	ASSERT_EQ(cam.deviceDescriptor.size(), 18u);
	EXPECT_EQ(cam.deviceDescriptor[12], 0x0b);
	EXPECT_EQ(cam.configDescriptor.size(), 32u);
	EXPECT_EQ(cam.configDescriptor[22], 0xc0); /* EP 0x81 wMaxPacketSize 0x0bc0 */
	EXPECT_EQ(cam.configDescriptor[23], 0x0b);
	std::array<uint8_t, 255> buf{};
	int n = control(Function::Camera, 0x80, 6, 0x0301, 0x0409, buf);
	ASSERT_EQ(n, 2 + 2 * 15);
	EXPECT_EQ(buf[2], 'X');
	EXPECT_EQ(buf[30], 'a');
	EXPECT_EQ(control(Function::Motor, 0x80, 6, 0x0303, 0x0409, buf), -EPIPE); /* no motor serial */
	n = control(Function::Motor, 0x80, 6, 0x0100, 0, std::span(buf).first(18));
	ASSERT_EQ(n, 18);
	EXPECT_EQ(buf[10], 0xb0);
	EXPECT_EQ(buf[16], 0); /* iSerial 0 */
	EXPECT_EQ(control(Function::Camera, 0x80, 6, 0x0600, 0, std::span(buf).first(10)), 10); /* qualifier */
	EXPECT_EQ(control(Function::Camera, 0x80, 0, 0, 0, std::span(buf).first(2)), 2);
	EXPECT_EQ(buf[0], 1); /* self powered */
	EXPECT_EQ(control(Function::Camera, 0x40, 0x99, 0, 0, {}), -EPIPE);
}

TEST_F(ModelTest, InitSequenceRepliesHaveLibfreenectSizes)
{
	make();
	const Calibration &cal = model_->calibration();
	const uint16_t pad[] = {0x41, 0, 0xbeef, 0xdead, 0}; /* stack garbage in res/fps, ignored */
	auto p = command(Opcode::AlgorithmParams, pad);
	EXPECT_EQ(p.size(), kReplyBytesPadInfo);
	const uint16_t fixed[5] = {};
	p = command(Opcode::GetFixedParams, fixed);
	ASSERT_EQ(p.size(), kReplyBytesFixedParams1414);
	ZeroPlaneInfo zp;
	ASSERT_EQ(parseZeroPlane(p, &zp), 0);
	EXPECT_FLOAT_EQ(zp.referenceDistanceMm, cal.zeroPlane.referenceDistanceMm);
	EXPECT_FLOAT_EQ(zp.referencePixelSizeMm, cal.zeroPlane.referencePixelSizeMm);
	const uint16_t reg[] = {0x40, 0, 1, 30, 0};
	p = command(Opcode::AlgorithmParams, reg);
	ASSERT_EQ(p.size(), kReplyBytesRegInfo);
	RegInfo ri;
	ASSERT_EQ(parseRegInfo(p, &ri), 0);
	EXPECT_EQ(ri.dxStart, cal.regInfo.dxStart);
	const uint16_t shift[] = {0, 0, 1, 30, 0};
	p = command(Opcode::AlgorithmParams, shift);
	uint16_t cs = 0;
	ASSERT_EQ(parseConstShift(p, &cs), 0);
	EXPECT_EQ(cs, cal.constShift);
	/* Registers read back; unknown opcodes NACK with status 2. */
	EXPECT_EQ(writeReg(0x15, 33).size(), kReplyBytesSetParam);
	const uint16_t rd[] = {0x15};
	p = command(Opcode::GetParam, rd);
	ASSERT_EQ(p.size(), kReplyBytesGetParam);
	EXPECT_EQ(readLe16(p.data() + 2), 33);
	const uint16_t cmos[] = {1, 0x0106 | kCmosWriteFlag, 0x1234};
	EXPECT_EQ(command(Opcode::CmosRegister, cmos).size(), kReplyBytesCmos);
	const uint16_t cmosRd[] = {1, 0x0106, 0};
	p = command(Opcode::CmosRegister, cmosRd);
	EXPECT_EQ(readLe16(p.data() + 4), 0x1234);
	const uint16_t none[] = {0};
	p = command(Opcode(0x77), none);
	ASSERT_EQ(p.size(), 2u);
	EXPECT_EQ(readLe16(p.data()), kStatusInvalidCommand);
	/* A command without GM magic stalls. */
	uint8_t bad[12] = {'X', 'Y', 2, 0, 3, 0, 0, 0, 6, 0, 2, 0};
	EXPECT_EQ(control(Function::Camera, 0x40, 0, 0, 0, bad), -EPIPE);
	/* Polling with nothing queued: zero-length, never a STALL and never 512 bytes. */
	std::vector<uint8_t> in(512);
	EXPECT_EQ(control(Function::Camera, 0xc0, 0, 0, 0, in), 0);
}

TEST_F(ModelTest, DepthStreamIsLibfreenectExact)
{
	make();
	/* Nothing before the start register, then 242 packets per frame, seq continuous. */
	EXPECT_EQ(packet(kDepthEndpoint).len, 0);
	startDepth();
	EXPECT_TRUE(model_->streaming(StreamType::Depth));
	auto reference = makeSyntheticSource();
	std::vector<uint16_t> expected(kFramePixels);
	int lastSeq = -1;
	for (int frame = 0; frame < 3; frame++) {
		auto pkts = framePackets(kDepthEndpoint);
		ASSERT_EQ(pkts.size(), 242u);
		std::vector<uint8_t> wire;
		uint32_t ts = readLe32(pkts[0].bytes.data() + 8);
		for (size_t i = 0; i < pkts.size(); i++) {
			const auto &b = pkts[i].bytes;
			ASSERT_EQ(b[0], 'R');
			ASSERT_EQ(b[1], 'B');
			EXPECT_EQ(b[3], i == 0 ? 0x71 : i == 241 ? 0x75 : 0x72);
			if (lastSeq >= 0) {
				EXPECT_EQ(b[5], uint8_t(lastSeq + 1));
			}
			lastSeq = b[5];
			EXPECT_EQ(pkts[i].len, i == 241 ? 1144 : 1760);
			EXPECT_EQ((b[6] << 8) | b[7], pkts[i].len); /* total size, big-endian */
			EXPECT_EQ(readLe32(b.data() + 8), ts);
			wire.insert(wire.end(), b.begin() + 12, b.end());
		}
		ASSERT_EQ(wire.size(), kDepth11FrameBytes);
		auto tsExpected = reference->nextDepth(expected);
		ASSERT_TRUE(tsExpected);
		EXPECT_EQ(ts, *tsExpected);
		EXPECT_EQ(unpack11(wire), expected);
	}
	/* 30 fps on the microframe grid: frame k starts at slot floor(k * 800 / 3) (+1 empty slot before start). */
	EXPECT_EQ(model_->stats().isoPackets[0], 1u + 533 + 242);
	writeReg(kRegDepthStream, 0);
	EXPECT_FALSE(model_->streaming(StreamType::Depth));
	EXPECT_EQ(packet(kDepthEndpoint).len, 0);
}

TEST_F(ModelTest, DataStartsAfterTheSensorStartDelay)
{
	startDelayMs_ = 50;
	make();
	startDepth();
	for (int i = 0; i < 1000; i++)
		ASSERT_EQ(packet(kDepthEndpoint).len, 0);
	clock_.advance(std::chrono::milliseconds(50));
	Packet p = packet(kDepthEndpoint);
	ASSERT_EQ(p.len, 1760);
	EXPECT_EQ(p.bytes[3], 0x71);
}

/* Depth streams alone for 10 frames, then colour starts: with aligned starts (paced transports) its
 * first frame is the source's frame of that moment, so both streams' timestamps agree. */
TEST_F(ModelTest, StreamStartedLaterJoinsTheOtherStreamsClock)
{
	for (bool align : {false, true}) {
		make();
		model_->setAlignStreamStarts(align);
		startDepth();
		uint32_t depthTs = 0;
		for (int slot = 0; slot < 10 * 800 / 3 + 5; slot++) {
			/* Both endpoints tick once per microframe, as a paced transport fills them. */
			Packet d = packet(kDepthEndpoint);
			ASSERT_EQ(packet(kVideoEndpoint).len, 0);
			if (d.len > 0)
				depthTs = parsePacketHeader(d.bytes)->timestamp60MHz;
		}
		startVideo();
		std::vector<Packet> v = framePackets(kVideoEndpoint);
		ASSERT_EQ(v.size(), 162u);
		const uint32_t videoTs = parsePacketHeader(v[0].bytes)->timestamp60MHz;
		const int64_t skew = int64_t(videoTs) - int64_t(depthTs);
		if (align) {
			EXPECT_LT(std::abs(skew), int64_t(kTicksPerFrame30 / 2)) << skew;
			EXPECT_EQ(model_->stats().alignSkips[size_t(StreamType::Video)], 10u);
		} else {
			EXPECT_NEAR(double(skew), -10.0 * kTicksPerFrame30, kTicksPerFrame30 / 2.0);
			EXPECT_EQ(model_->stats().alignSkips[size_t(StreamType::Video)], 0u);
		}
		EXPECT_EQ(model_->stats().alignSkips[size_t(StreamType::Depth)], 0u);
	}
}

TEST_F(ModelTest, ColourIsTheGrbgMosaicOfTheSource)
{
	make();
	startVideo();
	auto pkts = framePackets(kVideoEndpoint);
	ASSERT_EQ(pkts.size(), 162u);
	EXPECT_EQ(pkts[0].bytes[3], 0x81);
	EXPECT_EQ(pkts[161].bytes[3], 0x85);
	EXPECT_EQ(pkts[161].len, 24);
	EXPECT_EQ(pkts[5].len, 1920);
	std::vector<uint8_t> bayer;
	for (const auto &p : pkts)
		bayer.insert(bayer.end(), p.bytes.begin() + 12, p.bytes.end());
	auto reference = makeSyntheticSource();
	std::vector<uint8_t> rgb(kFramePixels * 3);
	ASSERT_TRUE(reference->nextRgb(rgb));
	for (int y : {0, 1, 200, 479}) {
		for (int x : {0, 1, 320, 639}) {
			size_t i = size_t(y) * 640 + size_t(x);
			int channel = (y % 2 == 0) ? (x % 2 == 0 ? 1 : 0) : (x % 2 == 0 ? 2 : 1);
			EXPECT_EQ(bayer[i], rgb[i * 3 + size_t(channel)]) << x << "," << y;
		}
	}
}

TEST_F(ModelTest, ReplaysARecordingWithItsTimestamps)
{
	auto dir = test::makeTempDir("emu-rec");
	{
		auto w = FakenectWriter::create(dir);
		ASSERT_TRUE(w);
		std::vector<uint16_t> d(kFramePixels);
		std::vector<uint8_t> rgb(kFramePixels * 3);
		for (uint32_t f = 0; f < 2; f++) {
			for (size_t i = 0; i < d.size(); i++)
				d[i] = uint16_t((i * 3 + f) % 2048);
			for (size_t i = 0; i < rgb.size(); i++)
				rgb[i] = uint8_t(i * 5 + f);
			ASSERT_EQ(w->writeDepth(d, 1000 + f * 2000000, 1.0 + f), 0);
			ASSERT_EQ(w->writeRgb(rgb, 1500 + f * 2000000, 1.1 + f), 0);
		}
		Calibration cal = defaultCalibration();
		cal.constShift = 211;
		ASSERT_EQ(w->writeDeviceJson(formatDeviceJson(cal)), 0);
	}
	make("", makeRecordingSource(dir, false));
	EXPECT_EQ(model_->calibration().constShift, 211);
	startDepth();
	for (uint32_t f = 0; f < 2; f++) {
		auto pkts = framePackets(kDepthEndpoint);
		ASSERT_EQ(pkts.size(), 242u);
		EXPECT_EQ(readLe32(pkts[0].bytes.data() + 8), 1000 + f * 2000000);
		std::vector<uint8_t> wire;
		for (const auto &p : pkts)
			wire.insert(wire.end(), p.bytes.begin() + 12, p.bytes.end());
		auto values = unpack11(wire);
		EXPECT_EQ(values[7], (7 * 3 + f) % 2048);
		EXPECT_EQ(values[300000], (300000 * 3 + f) % 2048);
	}
	/* Without --loop the stream goes quiet at the end. */
	EXPECT_TRUE(framePackets(kDepthEndpoint, 1000).empty());
}

TEST_F(ModelTest, LoopingRecordingRestarts)
{
	auto dir = test::makeTempDir("emu-rec");
	{
		auto w = FakenectWriter::create(dir);
		std::vector<uint16_t> d(kFramePixels, 600);
		ASSERT_EQ(w->writeDepth(d, 77, 1.0), 0);
	}
	make("", makeRecordingSource(dir, true));
	startDepth();
	for (int f = 0; f < 3; f++) {
		auto pkts = framePackets(kDepthEndpoint);
		ASSERT_EQ(pkts.size(), 242u);
		EXPECT_EQ(readLe32(pkts[0].bytes.data() + 8), 77u);
	}
	EXPECT_FALSE(makeRecordingSource(test::makeTempDir("empty"), true));
}

TEST(FaultSpecTest, Grammar)
{
	auto f = parseFaultSpec("loss=0.05,corrupt=0.01,gap=0.5,stall=10:250,unplug=30,replug=500");
	ASSERT_TRUE(f);
	EXPECT_DOUBLE_EQ(f->lossProbability, 0.05);
	EXPECT_DOUBLE_EQ(f->corruptProbability, 0.01);
	EXPECT_DOUBLE_EQ(f->gapProbability, 0.5);
	EXPECT_EQ(f->stallAfterFrames, 10);
	EXPECT_EQ(f->stallMs, 250);
	EXPECT_EQ(f->unplugAfterFrames, 30);
	EXPECT_EQ(f->replugMs, 500);
	EXPECT_TRUE(parseFaultSpec(""));
	EXPECT_EQ(parseFaultSpec("")->unplugAfterFrames, -1);
	for (const char *bad : {"loss", "loss=2", "loss=-0.1", "stall=5", "stall=a:3", "unplug=x", "bogus=1",
				"loss=0.1x"})
		EXPECT_FALSE(parseFaultSpec(bad)) << bad;
}

TEST_F(ModelTest, LossLeavesEmptySlotsAndConsumesSeq)
{
	make("loss=0.2");
	startDepth();
	int seen = 0, prevSeq = -1, missing = 0;
	for (int i = 0; i < 267 * 10; i++) {
		Packet p = packet(kDepthEndpoint);
		if (p.len <= 0)
			continue;
		seen++;
		if (prevSeq >= 0)
			missing += uint8_t(p.bytes[5] - prevSeq - 1);
		prevSeq = p.bytes[5];
	}
	const DeviceStats &s = model_->stats();
	EXPECT_EQ(uint64_t(seen) + s.lostPackets[0], s.dataPackets[0]);
	EXPECT_GT(s.lostPackets[0], 300u);
	EXPECT_LT(s.lostPackets[0], 700u);
	/* Every lost packet shows as a seq hole (except losses before the first and after the last seen). */
	EXPECT_LE(uint64_t(missing), s.lostPackets[0]);
	EXPECT_GE(uint64_t(missing) + 20, s.lostPackets[0]);
}

TEST_F(ModelTest, CorruptGarblesExactlyOneHeaderByte)
{
	/* The same stream with and without corrupt=1: every data packet differs in one of the magic, flag or
	 * seq bytes, and nowhere else. */
	make();
	startDepth();
	std::vector<Packet> clean;
	for (int i = 0; i < 300; i++)
		clean.push_back(packet(kDepthEndpoint));
	tag_ = 0;
	make("corrupt=1");
	startDepth();
	int compared = 0;
	for (int i = 0; i < 300; i++) {
		Packet p = packet(kDepthEndpoint);
		ASSERT_EQ(p.len, clean[size_t(i)].len);
		if (p.len <= 0)
			continue;
		std::vector<size_t> diffs;
		for (size_t b = 0; b < p.bytes.size(); b++) {
			if (p.bytes[b] != clean[size_t(i)].bytes[b])
				diffs.push_back(b);
		}
		ASSERT_EQ(diffs.size(), 1u) << "packet " << i;
		EXPECT_TRUE(diffs[0] == 0 || diffs[0] == 1 || diffs[0] == 3 || diffs[0] == 5) << diffs[0];
		compared++;
	}
	EXPECT_EQ(compared, 242 + (300 - 266)); /* frame 1 starts at slot 266 */
	EXPECT_EQ(model_->stats().corruptPackets[0], uint64_t(compared));
}

TEST_F(ModelTest, GapSkipsSequenceNumbers)
{
	make("gap=0.1");
	startDepth();
	int prevSeq = -1, jumps = 0;
	for (int i = 0; i < 267 * 4; i++) {
		Packet p = packet(kDepthEndpoint);
		if (p.len <= 0)
			continue;
		EXPECT_EQ(p.len == 1760 || p.len == 1144, true); /* data intact */
		if (prevSeq >= 0 && p.bytes[5] != uint8_t(prevSeq + 1))
			jumps++;
		prevSeq = p.bytes[5];
	}
	EXPECT_GT(jumps, 40);
	EXPECT_GE(model_->stats().seqGaps[0], uint64_t(jumps));
}

TEST_F(ModelTest, StallSilencesBothStreamsThenResumes)
{
	make("stall=1:300");
	startDepth();
	startVideo();
	ASSERT_EQ(framePackets(kDepthEndpoint).size(), 242u);
	EXPECT_EQ(model_->stats().stallEvents, 1u);
	for (int i = 0; i < 5000; i++) {
		ASSERT_EQ(packet(kDepthEndpoint).len, 0);
		ASSERT_EQ(packet(kVideoEndpoint).len, 0);
	}
	clock_.advance(std::chrono::milliseconds(301));
	auto next = framePackets(kDepthEndpoint);
	ASSERT_EQ(next.size(), 242u);
	EXPECT_EQ(next[0].bytes[3], 0x71);
}

TEST_F(ModelTest, UnplugAndReplug)
{
	make("unplug=2,replug=500");
	startDepth();
	ASSERT_EQ(framePackets(kDepthEndpoint).size(), 242u);
	EXPECT_TRUE(model_->connected());
	ASSERT_EQ(framePackets(kDepthEndpoint).size(), 242u);
	EXPECT_FALSE(model_->connected());
	EXPECT_EQ(packet(kDepthEndpoint).len, -ENODEV);
	uint8_t buf[18];
	EXPECT_EQ(control(Function::Camera, 0x80, 6, 0x0100, 0, buf), -ENODEV);
	ASSERT_TRUE(model_->replugDue());
	EXPECT_EQ(*model_->replugDue(), clock_.now() + std::chrono::milliseconds(500));
	model_->replug();
	EXPECT_TRUE(model_->connected());
	EXPECT_FALSE(model_->streaming(StreamType::Depth)); /* power-on state */
	EXPECT_EQ(model_->stats().unplugs, 1u);
	EXPECT_EQ(model_->stats().replugs, 1u);
	tag_ = 0;
	startDepth();
	ASSERT_EQ(framePackets(kDepthEndpoint).size(), 242u);
	ASSERT_EQ(framePackets(kDepthEndpoint).size(), 242u);
	EXPECT_TRUE(model_->connected()); /* the unplug fault fires once */
}

TEST_F(ModelTest, MotorTiltLedAccel)
{
	make();
	EXPECT_EQ(control(Function::Motor, 0x40, kMotorSetTilt, tiltWValue(-10), 0, {}), 0);
	EXPECT_EQ(control(Function::Motor, 0x40, kMotorSetLed, uint16_t(Led::Red), 0, {}), 0);
	EXPECT_EQ(model_->led(), Led::Red);
	std::array<uint8_t, 10> st{};
	ASSERT_EQ(control(Function::Motor, 0xc0, kMotorReadState, 0, 0, st), 10);
	auto s = parseMotorState(st);
	ASSERT_TRUE(s);
	EXPECT_EQ(s->tiltStatus, uint8_t(TiltStatus::Moving));
	for (int i = 0; i < 10; i++)
		ASSERT_EQ(control(Function::Motor, 0xc0, kMotorReadState, 0, 0, st), 10);
	s = parseMotorState(st);
	EXPECT_EQ(s->tiltHalfDegrees, -20);
	EXPECT_EQ(s->tiltStatus, uint8_t(TiltStatus::Stopped));
	EXPECT_NEAR(s->accelY, -819 * std::cos(10 * M_PI / 180), 1);
	EXPECT_LT(s->accelZ, -100);
}

TEST(Conversions, RawFromMmInvertsLibfreenect)
{
	Calibration cal = defaultCalibration();
	/* docs/protocol.md §4.6: raw 700 -> 887 mm, 800 -> 1194 mm with the typical calibration. */
	EXPECT_NEAR(rawFromMm(887, cal), 700, 1);
	EXPECT_NEAR(rawFromMm(1194, cal), 800, 1);
	EXPECT_EQ(rawFromMm(0, cal), kDepthRawNoValue);
	std::vector<uint16_t> v(kFramePixels);
	for (size_t i = 0; i < v.size(); i++)
		v[i] = uint16_t((i * 2654435761u) % 2048);
	std::vector<uint8_t> packed(kDepth11FrameBytes);
	packDepth11(v, packed);
	EXPECT_EQ(unpack11(packed), v);
}

} /* namespace */
} /* namespace facekiosk::driver::emu */
