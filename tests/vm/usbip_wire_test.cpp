/*
 * The USB/IP server on the host, without a kernel: a client on loopback speaks the wire protocol as
 * `usbip` and vhci-hcd do (device list, import, control and ISO SUBMITs, UNLINK) and checks the
 * bytes that come back against the emulated Kinect's model.
 */
#include <array>
#include <atomic>
#include <cstring>
#include <thread>
#include <vector>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "driver/emulator/device_model.h"
#include "driver/emulator/usbip/usbip_protocol.h"
#include "driver/emulator/usbip/usbip_server.h"
#include "driver/kinect_protocol.h"

namespace facekiosk::driver::usbip {
namespace {

using emu::DeviceModel;
using emu::Function;

class Client
{
public:
	explicit Client(uint16_t port)
	{
		fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
		timeval tv{5, 0}; /* a missing reply fails the test instead of hanging it */
		::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
		sockaddr_in sa{};
		sa.sin_family = AF_INET;
		sa.sin_port = htons(port);
		sa.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
		connected_ = ::connect(fd_, reinterpret_cast<sockaddr *>(&sa), sizeof(sa)) == 0;
	}
	~Client() { ::close(fd_); }
	bool connected() const { return connected_; }

	void send(std::span<const uint8_t> b) { ASSERT_EQ(::send(fd_, b.data(), b.size(), 0), ssize_t(b.size())); }
	/* Exactly n bytes, or fewer when the peer closes or times out. */
	std::vector<uint8_t> recv(size_t n)
	{
		std::vector<uint8_t> b(n);
		size_t got = 0;
		while (got < n) {
			ssize_t r = ::recv(fd_, b.data() + got, n - got, 0);
			if (r <= 0)
				break;
			got += size_t(r);
		}
		b.resize(got);
		return b;
	}
	bool closedByPeer()
	{
		uint8_t c;
		return ::recv(fd_, &c, 1, 0) == 0;
	}

	void import(const char *busId, uint32_t expectStatus)
	{
		std::array<uint8_t, kOpHeaderBytes + kBusIdBytes> req{};
		encodeOpHeader({kVersion, kOpReqImport, 0}, std::span<uint8_t, kOpHeaderBytes>(req.data(), kOpHeaderBytes));
		std::strcpy(reinterpret_cast<char *>(&req[kOpHeaderBytes]), busId);
		send(req);
		auto head = recv(kOpHeaderBytes);
		ASSERT_EQ(head.size(), kOpHeaderBytes);
		OpHeader h = decodeOpHeader(std::span<const uint8_t, kOpHeaderBytes>(head.data(), kOpHeaderBytes));
		EXPECT_EQ(h.version, kVersion);
		EXPECT_EQ(h.code, kOpRepImport);
		ASSERT_EQ(h.status, expectStatus);
		if (expectStatus == 0) {
			auto rec = recv(kDeviceRecordBytes);
			auto d = decodeDeviceRecord(rec);
			ASSERT_TRUE(d);
			EXPECT_EQ(d->busId, busId);
		}
	}

	/* One CMD_SUBMIT, its RET_SUBMIT header and payload back. */
	UrbHeader submit(const UrbHeader &cmd, std::span<const uint8_t> out, std::span<const IsoDescriptor> iso,
			 std::vector<uint8_t> *in, std::vector<IsoDescriptor> *isoBack)
	{
		std::vector<uint8_t> pdu(kUrbHeaderBytes);
		encodeUrbHeader(cmd, std::span<uint8_t, kUrbHeaderBytes>(pdu.data(), kUrbHeaderBytes));
		pdu.insert(pdu.end(), out.begin(), out.end());
		for (const IsoDescriptor &d : iso) {
			std::array<uint8_t, kIsoDescriptorBytes> b;
			encodeIsoDescriptor(d, b);
			pdu.insert(pdu.end(), b.begin(), b.end());
		}
		send(pdu);
		return readRet(in, isoBack);
	}

	UrbHeader readRet(std::vector<uint8_t> *in, std::vector<IsoDescriptor> *isoBack)
	{
		auto head = recv(kUrbHeaderBytes);
		if (head.size() != kUrbHeaderBytes)
			return {};
		UrbHeader r = decodeUrbHeader(std::span<const uint8_t, kUrbHeaderBytes>(head.data(), kUrbHeaderBytes));
		if (r.command != kRetSubmit)
			return r;
		if (in)
			*in = recv(r.payloadBytes());
		if (isoBack) {
			isoBack->clear();
			for (uint32_t i = 0; i < r.isoCount(); i++) {
				auto b = recv(kIsoDescriptorBytes);
				if (b.size() != kIsoDescriptorBytes)
					break;
				isoBack->push_back(decodeIsoDescriptor(
					std::span<const uint8_t, kIsoDescriptorBytes>(b.data(), kIsoDescriptorBytes)));
			}
		}
		return r;
	}

	UrbHeader control(uint32_t seq, uint8_t type, uint8_t req, uint16_t value, uint16_t index, uint16_t length,
			  std::span<const uint8_t> out, std::vector<uint8_t> *in)
	{
		UrbHeader c;
		c.command = kCmdSubmit;
		c.seqNum = seq;
		c.devId = (1 << 16) | 2;
		c.direction = (type & 0x80) ? kDirIn : kDirOut;
		c.transferBufferLength = length;
		const uint8_t setup[8] = {type, req, uint8_t(value), uint8_t(value >> 8), uint8_t(index),
					  uint8_t(index >> 8), uint8_t(length), uint8_t(length >> 8)};
		std::memcpy(c.setup, setup, 8);
		return submit(c, out, {}, in, nullptr);
	}

private:
	int fd_ = -1;
	bool connected_ = false;
};

class UsbipWire : public testing::Test
{
protected:
	void SetUp() override
	{
		/* Unpaced URBs complete in microseconds: the model's sensor start-up delay would outlast them. */
		emu::DeviceOptions options;
		options.streamStartDelayMs = 0;
		model_ = DeviceModel::create(emu::makeSyntheticSource(), options);
		ASSERT_TRUE(model_);
		server_ = UsbipServer::create(*model_, {"127.0.0.1", 0, false});
		ASSERT_TRUE(server_);
		thread_ = std::thread([this] {
			while (!stop_)
				if (server_->poll(10) < 0)
					break;
		});
	}
	void TearDown() override { stopServer(); }

	/* The server's counters belong to its thread: stop it before reading them. */
	void stopServer()
	{
		stop_ = true;
		if (thread_.joinable())
			thread_.join();
	}

	/* The camera's GM/RB command exchange, through USB/IP control transfers. */
	void writeRegister(Client &c, uint32_t *seq, uint16_t reg, uint16_t value)
	{
		uint8_t cmd[64];
		int n = buildWriteRegister(tag_++, reg, value, cmd);
		ASSERT_GT(n, 0);
		UrbHeader r = c.control((*seq)++, 0x40, 0, 0, 0, uint16_t(n), {cmd, size_t(n)}, nullptr);
		ASSERT_EQ(r.status, 0);
		ASSERT_EQ(r.actualLength, n); /* OUT: bytes accepted, data not echoed */
		std::vector<uint8_t> reply;
		for (int polls = 0; polls < 10 && reply.empty(); polls++) {
			r = c.control((*seq)++, 0xc0, 0, 0, 0, uint16_t(kCamReplyBufferBytes), {}, &reply);
			ASSERT_EQ(r.status, 0);
		}
		ASSERT_GE(reply.size(), 2u);
		EXPECT_EQ(reply[0], 'R');
		EXPECT_EQ(reply[1], 'B');
	}

	std::unique_ptr<DeviceModel> model_;
	std::unique_ptr<UsbipServer> server_;
	std::thread thread_;
	std::atomic<bool> stop_{false};
	uint16_t tag_ = 1;
};

TEST_F(UsbipWire, DeviceListNamesCameraAndMotorThenCloses)
{
	Client c(server_->port());
	ASSERT_TRUE(c.connected());
	std::array<uint8_t, kOpHeaderBytes> req;
	encodeOpHeader({kVersion, kOpReqDevlist, 0}, req);
	c.send(req);
	auto head = c.recv(kOpHeaderBytes + 4);
	ASSERT_EQ(head.size(), kOpHeaderBytes + 4);
	EXPECT_EQ(getBe16(&head[0]), kVersion);
	EXPECT_EQ(getBe16(&head[2]), kOpRepDevlist);
	EXPECT_EQ(getBe32(&head[4]), 0u);
	ASSERT_EQ(getBe32(&head[8]), 2u);

	auto cam = c.recv(kDeviceRecordBytes);
	ASSERT_EQ(cam.size(), kDeviceRecordBytes);
	/* Raw offsets of struct usbip_usb_device: busid at 256, ids big-endian at 300/302, speed at 296. */
	EXPECT_STREQ(reinterpret_cast<const char *>(&cam[256]), "1-1");
	EXPECT_EQ(getBe16(&cam[300]), 0x045e);
	EXPECT_EQ(getBe16(&cam[302]), 0x02ae);
	EXPECT_EQ(getBe32(&cam[296]), kSpeedHigh);
	const uint8_t camIfaces = cam[311];
	EXPECT_GE(camIfaces, 1);
	auto camIf = c.recv(4u * camIfaces);
	ASSERT_EQ(camIf.size(), 4u * camIfaces);
	EXPECT_EQ(camIf[0], 0xff); /* vendor-specific interface */

	auto motor = c.recv(kDeviceRecordBytes);
	auto m = decodeDeviceRecord(motor);
	ASSERT_TRUE(m);
	EXPECT_EQ(m->busId, "1-2");
	EXPECT_EQ(m->idProduct, 0x02b0);
	c.recv(4u * m->interfaces.size());
	EXPECT_TRUE(c.closedByPeer());
	stopServer();
	EXPECT_EQ(server_->stats().devlists, 1u);
}

TEST_F(UsbipWire, ImportRefusesUnknownBusId)
{
	Client c(server_->port());
	ASSERT_TRUE(c.connected());
	c.import("7-7", 1);
	EXPECT_TRUE(c.closedByPeer());
}

TEST_F(UsbipWire, ControlTransfersReachTheModel)
{
	Client c(server_->port());
	ASSERT_TRUE(c.connected());
	c.import("1-1", 0);
	std::vector<uint8_t> in;
	UrbHeader r = c.control(1, 0x80, 6, 0x0100, 0, 18, {}, &in);
	EXPECT_EQ(r.command, kRetSubmit);
	EXPECT_EQ(r.seqNum, 1u);
	EXPECT_EQ(r.status, 0);
	ASSERT_EQ(r.actualLength, 18);
	const auto &desc = DeviceModel::identity(Function::Camera).deviceDescriptor;
	EXPECT_TRUE(std::equal(in.begin(), in.end(), desc.begin()));

	/* A request the camera does not know STALLs. */
	r = c.control(2, 0xc0, 0x33, 0, 0, 4, {}, &in);
	EXPECT_EQ(r.seqNum, 2u);
	EXPECT_EQ(r.status, -EPIPE);
	EXPECT_EQ(r.actualLength, 0);

	/* A second import of an attached device is refused. */
	Client other(server_->port());
	other.import("1-1", 1);
	stopServer();
	EXPECT_EQ(server_->stats().imports, 1u);
}

TEST_F(UsbipWire, IsoInCarriesDepthPacketsPackedWithDescriptors)
{
	Client c(server_->port());
	ASSERT_TRUE(c.connected());
	c.import("1-1", 0);
	uint32_t seq = 1;
	for (const RegisterWrite &w : depthStartSequence(DepthFormat::Packed11))
		ASSERT_NO_FATAL_FAILURE(writeRegister(c, &seq, w.reg, w.value));

	constexpr int kPackets = 32;
	std::vector<IsoDescriptor> iso;
	for (int i = 0; i < kPackets; i++)
		iso.push_back({uint32_t(i * kIsoPacketSlotBytes), uint32_t(kIsoPacketSlotBytes), 0, 0});
	UrbHeader cmd;
	cmd.command = kCmdSubmit;
	cmd.seqNum = seq;
	cmd.direction = kDirIn;
	cmd.endpoint = 2;
	cmd.transferBufferLength = kPackets * int(kIsoPacketSlotBytes);
	cmd.numberOfPackets = kPackets;
	std::vector<uint8_t> data;
	std::vector<IsoDescriptor> back;
	uint64_t withData = 0;
	/* The model emits empty microframes between frames: a few URBs reach data packets. */
	for (int urb = 0; urb < 20 && withData == 0; urb++) {
		cmd.seqNum = seq++;
		UrbHeader r = c.submit(cmd, {}, iso, &data, &back);
		ASSERT_EQ(r.command, kRetSubmit);
		ASSERT_EQ(r.status, 0);
		ASSERT_EQ(r.numberOfPackets, kPackets);
		ASSERT_EQ(back.size(), size_t(kPackets));
		/* vhci's rule: RET.actual_length is the sum of the packets' actual lengths, data packed. */
		uint32_t sum = 0, at = 0;
		for (int i = 0; i < kPackets; i++) {
			EXPECT_EQ(back[i].offset, iso[i].offset);
			EXPECT_EQ(back[i].length, iso[i].length);
			EXPECT_LE(back[i].actualLength, kDepthPacketBytes);
			if (back[i].actualLength > 0) {
				ASSERT_GE(back[i].actualLength, kPacketHeaderBytes);
				EXPECT_EQ(data[at], 'R');
				EXPECT_EQ(data[at + 1], 'B');
				EXPECT_EQ(data[at + 3] & 0xf0, 0x70); /* depth stream flags */
				withData++;
			}
			at += back[i].actualLength;
			sum += back[i].actualLength;
		}
		EXPECT_EQ(uint32_t(r.actualLength), sum);
		ASSERT_EQ(data.size(), sum);
	}
	EXPECT_GT(withData, 0u);
	stopServer();
	EXPECT_GE(server_->stats().isoUrbs, 1u);
	EXPECT_EQ(server_->stats().isoPackets, server_->stats().isoUrbs * kPackets);
}

TEST_F(UsbipWire, UnlinkOfACompletedUrbAnswersZero)
{
	Client c(server_->port());
	ASSERT_TRUE(c.connected());
	c.import("1-1", 0);
	std::vector<uint8_t> in;
	ASSERT_EQ(c.control(5, 0x80, 6, 0x0100, 0, 18, {}, &in).status, 0);
	UrbHeader u;
	u.command = kCmdUnlink;
	u.seqNum = 6;
	u.unlinkSeqNum = 5;
	std::array<uint8_t, kUrbHeaderBytes> pdu;
	encodeUrbHeader(u, pdu);
	c.send(pdu);
	UrbHeader r = c.readRet(nullptr, nullptr);
	EXPECT_EQ(r.command, kRetUnlink);
	EXPECT_EQ(r.seqNum, 6u);
	EXPECT_EQ(r.status, 0);
}

TEST_F(UsbipWire, UnplugDisconnectsTheImport)
{
	Client c(server_->port());
	ASSERT_TRUE(c.connected());
	c.import("1-1", 0);
	std::vector<uint8_t> in;
	ASSERT_EQ(c.control(1, 0x80, 6, 0x0100, 0, 18, {}, &in).status, 0);
	/* The model belongs to the server thread: stop it, unplug, and serve again. */
	stopServer();
	model_->unplug();
	stop_ = false;
	thread_ = std::thread([this] {
		while (!stop_)
			if (server_->poll(10) < 0)
				break;
	});
	EXPECT_TRUE(c.closedByPeer());
	Client again(server_->port());
	again.import("1-1", 1); /* nothing to import while unplugged */
}

TEST(UsbipProtocol, HeaderRoundTripAndIsoCount)
{
	UrbHeader h;
	h.command = kCmdSubmit;
	h.seqNum = 0x01020304;
	h.direction = kDirIn;
	h.endpoint = 1;
	h.transferBufferLength = 1920 * 8;
	h.numberOfPackets = 8;
	h.setup[0] = 0x80;
	std::array<uint8_t, kUrbHeaderBytes> b;
	encodeUrbHeader(h, b);
	EXPECT_EQ(b[4], 0x01);
	EXPECT_EQ(b[7], 0x04);
	UrbHeader d = decodeUrbHeader(b);
	EXPECT_EQ(d.seqNum, h.seqNum);
	EXPECT_EQ(d.isoCount(), 8u);
	EXPECT_EQ(d.payloadBytes(), 0u); /* IN: no data follows the command */
	d.numberOfPackets = -1;          /* the spec's "not ISO" */
	EXPECT_EQ(d.isoCount(), 0u);
}

} /* namespace */
} /* namespace facekiosk::driver::usbip */
