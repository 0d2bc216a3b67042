#include "driver/emulator/usbip/usbip_server.h"

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <vector>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include "driver/emulator/usbip/usbip_protocol.h"
#include "driver/log.h"

namespace facekiosk::driver::usbip {

namespace {

using emu::Clock;
using emu::Function;

constexpr size_t kMaxIsoPackets = 1024;      /* USBIP_MAX_ISO_PACKETS of the 6.1 kernel */
constexpr size_t kMaxControlBytes = 4096;
constexpr size_t kRxChunkBytes = 256 * 1024;
constexpr size_t kMaxConnections = 8;

/* One exported device: bus id 1-1 the camera, 1-2 the motor. */
struct Export {
	Function function;
	DeviceRecord record;
};

DeviceRecord recordFor(Function function, const char *busId, uint32_t devNum)
{
	const emu::DeviceIdentity &id = emu::DeviceModel::identity(function);
	DeviceRecord r;
	r.busId = busId;
	r.path = std::string("/sys/devices/platform/facekiosk-emulator/usb1/") + busId;
	r.busNum = 1;
	r.devNum = devNum;
	r.speed = function == Function::Camera ? kSpeedHigh : kSpeedFull;
	r.idVendor = id.idVendor;
	r.idProduct = id.idProduct;
	r.bcdDevice = id.bcdDevice;
	r.bDeviceClass = id.deviceDescriptor[4];
	r.bDeviceSubClass = id.deviceDescriptor[5];
	r.bDeviceProtocol = id.deviceDescriptor[6];
	r.bNumConfigurations = id.deviceDescriptor[17];
	r.bConfigurationValue = id.configDescriptor[5];
	r.interfaces = interfaceClasses(id.configDescriptor);
	return r;
}

/* A queued ISO IN URB, completed when due. */
struct IsoUrb {
	UrbHeader header;
	Clock::time_point due;
	std::vector<uint32_t> lengths; /* per packet, capacity kept across reuse */
};

struct Connection {
	int fd = -1;
	bool imported = false;
	const Export *device = nullptr;
	std::vector<uint8_t> rx; /* unparsed bytes */
	std::vector<IsoUrb> queue; /* in submission order */
	size_t queued = 0;         /* live entries at the front of queue */
	std::array<Clock::time_point, 16> nextDue{};
};

} /* namespace */

struct UsbipServer::Impl {
	emu::DeviceModel *model = nullptr;
	ServerOptions options;
	int listenFd = -1;
	uint16_t port = 0;
	ServerStats stats;
	std::array<Export, 2> exports;
	std::vector<Connection> conns;
	std::vector<uint8_t> tx;      /* reply being built */
	std::vector<uint8_t> scratch; /* control data stage */
	std::vector<uint8_t> rxChunk; /* one recv() */
	std::vector<pollfd> fds;

	void accept();
	void close(Connection &c);
	/* false: drop the connection */
	bool onReadable(Connection &c);
	bool parse(Connection &c);
	bool parseOp(Connection &c, size_t *used);
	bool parseUrb(Connection &c, size_t *used);
	bool control(Connection &c, const UrbHeader &h, const uint8_t *out);
	bool send(Connection &c, const uint8_t *data, size_t len);
	bool completeDue(Connection &c, Clock::time_point now);
	void superviseModel();
	Clock::time_point earliestDue() const;
};

std::unique_ptr<UsbipServer> UsbipServer::create(emu::DeviceModel &model, ServerOptions options)
{
	int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
	if (fd < 0) {
		log().error("usbip: socket: {}", std::strerror(errno));
		return nullptr;
	}
	int one = 1;
	::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
	sockaddr_in sa{};
	sa.sin_family = AF_INET;
	sa.sin_port = htons(options.port);
	if (::inet_pton(AF_INET, options.address.c_str(), &sa.sin_addr) != 1) {
		log().error("usbip: bad address {}", options.address);
		::close(fd);
		return nullptr;
	}
	socklen_t len = sizeof(sa);
	if (::bind(fd, reinterpret_cast<sockaddr *>(&sa), sizeof(sa)) < 0 || ::listen(fd, 4) < 0 ||
	    ::getsockname(fd, reinterpret_cast<sockaddr *>(&sa), &len) < 0) {
		log().error("usbip: bind/listen {}:{}: {}", options.address, options.port, std::strerror(errno));
		::close(fd);
		return nullptr;
	}
	std::unique_ptr<UsbipServer> s(new UsbipServer());
	s->impl_ = std::make_unique<Impl>();
	Impl &d = *s->impl_;
	d.model = &model;
	d.options = std::move(options);
	d.listenFd = fd;
	d.port = ntohs(sa.sin_port);
	d.exports = {Export{Function::Camera, recordFor(Function::Camera, "1-1", 2)},
		     Export{Function::Motor, recordFor(Function::Motor, "1-2", 3)}};
	d.conns.reserve(kMaxConnections);
	d.tx.reserve(kUrbHeaderBytes + kMaxIsoPackets * (kIsoPacketSlotBytes + kIsoDescriptorBytes));
	d.scratch.resize(kMaxControlBytes);
	d.rxChunk.resize(kRxChunkBytes);
	d.fds.reserve(kMaxConnections + 1);
	log().info("usbip: serving the emulated Kinect on {}:{} (camera 1-1, motor 1-2, {})", d.options.address,
		   d.port, d.options.pace ? "paced" : "unpaced");
	return s;
}

UsbipServer::~UsbipServer()
{
	for (Connection &c : impl_->conns)
		if (c.fd >= 0)
			::close(c.fd);
	::close(impl_->listenFd);
}

uint16_t UsbipServer::port() const
{
	return impl_->port;
}

const ServerStats &UsbipServer::stats() const
{
	return impl_->stats;
}

void UsbipServer::Impl::accept()
{
	int fd = ::accept4(listenFd, nullptr, nullptr, SOCK_CLOEXEC);
	if (fd < 0)
		return;
	if (conns.size() >= kMaxConnections) {
		log().warn("usbip: too many connections, refusing one");
		::close(fd);
		return;
	}
	int one = 1;
	::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
	Connection &c = conns.emplace_back();
	c.fd = fd;
	c.rx.reserve(2 * kRxChunkBytes);
	stats.connections++;
}

void UsbipServer::Impl::close(Connection &c)
{
	if (c.imported) {
		stats.disconnects++;
		stats.activeImports--;
		log().info("usbip: {} disconnected", c.device->record.busId);
	}
	::close(c.fd);
	c.fd = -1;
}

bool UsbipServer::Impl::send(Connection &c, const uint8_t *data, size_t len)
{
	while (len > 0) {
		ssize_t n = ::send(c.fd, data, len, MSG_NOSIGNAL);
		if (n < 0 && errno == EINTR)
			continue;
		if (n <= 0)
			return false;
		data += n;
		len -= size_t(n);
	}
	return true;
}

bool UsbipServer::Impl::onReadable(Connection &c)
{
	ssize_t n = ::recv(c.fd, rxChunk.data(), rxChunk.size(), 0);
	if (n <= 0)
		return n < 0 && (errno == EINTR || errno == EAGAIN);
	c.rx.insert(c.rx.end(), rxChunk.begin(), rxChunk.begin() + n);
	return parse(c);
}

bool UsbipServer::Impl::parse(Connection &c)
{
	for (;;) {
		size_t used = 0;
		const bool ok = c.imported ? parseUrb(c, &used) : parseOp(c, &used);
		if (!ok)
			return false;
		if (used == 0)
			break;
		/* parse* look at rx from its start: drop what was consumed */
		c.rx.erase(c.rx.begin(), c.rx.begin() + long(used));
	}
	return true;
}

bool UsbipServer::Impl::parseOp(Connection &c, size_t *used)
{
	if (c.rx.size() < kOpHeaderBytes)
		return true;
	const OpHeader h = decodeOpHeader(std::span<const uint8_t, kOpHeaderBytes>(c.rx.data(), kOpHeaderBytes));
	if (h.code == kOpReqDevlist) {
		stats.devlists++;
		std::array<DeviceRecord, 2> records{exports[0].record, exports[1].record};
		const std::vector<uint8_t> reply = encodeDevlistReply(model->connected() ?
			std::span<const DeviceRecord>(records) : std::span<const DeviceRecord>());
		send(c, reply.data(), reply.size());
		return false; /* the server closes after a device list */
	}
	if (h.code == kOpReqImport) {
		if (c.rx.size() < kOpHeaderBytes + kBusIdBytes)
			return true;
		const std::string busId(reinterpret_cast<const char *>(&c.rx[kOpHeaderBytes]),
					strnlen(reinterpret_cast<const char *>(&c.rx[kOpHeaderBytes]), kBusIdBytes));
		const Export *e = nullptr;
		for (const Export &x : exports)
			if (x.record.busId == busId)
				e = &x;
		for (const Connection &o : conns)
			if (o.fd >= 0 && o.imported && o.device == e)
				e = nullptr; /* already attached */
		if (!model->connected())
			e = nullptr;
		const std::vector<uint8_t> reply = encodeImportReply(e ? &e->record : nullptr);
		if (!send(c, reply.data(), reply.size()) || !e) {
			log().info("usbip: import of {} refused", busId);
			return false;
		}
		log().info("usbip: {} imported", busId);
		c.imported = true;
		c.device = e;
		c.queue.resize(64);
		stats.imports++;
		stats.activeImports++;
		*used = kOpHeaderBytes + kBusIdBytes;
		return true;
	}
	log().warn("usbip: unknown operation {:#06x}", h.code);
	return false;
}

bool UsbipServer::Impl::parseUrb(Connection &c, size_t *used)
{
	if (c.rx.size() < kUrbHeaderBytes)
		return true;
	const UrbHeader h = decodeUrbHeader(std::span<const uint8_t, kUrbHeaderBytes>(c.rx.data(), kUrbHeaderBytes));
	if (h.command == kCmdUnlink) {
		stats.unlinks++;
		int32_t status = 0;
		for (size_t i = 0; i < c.queued; i++) {
			if (c.queue[i].header.seqNum != h.unlinkSeqNum)
				continue;
			/* Dropped while queued: its RET_SUBMIT is never sent. */
			std::rotate(c.queue.begin() + long(i), c.queue.begin() + long(i) + 1,
				    c.queue.begin() + long(c.queued));
			c.queued--;
			stats.unlinkedPending++;
			status = -ECONNRESET;
			break;
		}
		UrbHeader r;
		r.command = kRetUnlink;
		r.seqNum = h.seqNum;
		r.status = status;
		std::array<uint8_t, kUrbHeaderBytes> out;
		encodeUrbHeader(r, out);
		*used = kUrbHeaderBytes;
		return send(c, out.data(), out.size());
	}
	if (h.command != kCmdSubmit) {
		log().warn("usbip: unknown command {}", h.command);
		return false;
	}
	if (h.isoCount() > kMaxIsoPackets || h.transferBufferLength < 0)
		return false;
	const size_t total = kUrbHeaderBytes + h.payloadBytes() + kIsoDescriptorBytes * h.isoCount();
	if (c.rx.size() < total)
		return true;
	*used = total;
	const uint8_t *payload = &c.rx[kUrbHeaderBytes];

	if (h.endpoint == 0) {
		stats.controlUrbs++;
		return control(c, h, payload);
	}
	if (h.direction == kDirIn && h.isoCount() > 0) {
		if (c.queued == c.queue.size())
			c.queue.resize(c.queue.size() * 2);
		IsoUrb &u = c.queue[c.queued++];
		u.header = h;
		u.lengths.resize(h.isoCount());
		const uint8_t *desc = payload + h.payloadBytes();
		for (uint32_t i = 0; i < h.isoCount(); i++)
			u.lengths[i] = decodeIsoDescriptor(std::span<const uint8_t, kIsoDescriptorBytes>(
				desc + i * kIsoDescriptorBytes, kIsoDescriptorBytes)).length;
		const Clock::time_point now = Clock::now();
		Clock::time_point &next = c.nextDue[h.endpoint & 0xf];
		if (options.pace) {
			next = std::max(next, now) + std::chrono::microseconds(emu::kMicroframeUs * h.isoCount());
			u.due = next;
		} else {
			u.due = now;
		}
		return true;
	}
	/* The Kinect has no bulk or interrupt endpoints. */
	UrbHeader r;
	r.command = kRetSubmit;
	r.seqNum = h.seqNum;
	r.direction = h.direction;
	r.endpoint = h.endpoint;
	r.status = -EPIPE;
	std::array<uint8_t, kUrbHeaderBytes> out;
	encodeUrbHeader(r, out);
	return send(c, out.data(), out.size());
}

bool UsbipServer::Impl::control(Connection &c, const UrbHeader &h, const uint8_t *out)
{
	const uint8_t *s = h.setup; /* USB setup packet: little endian */
	const emu::SetupPacket setup{s[0], s[1], uint16_t(s[2] | (s[3] << 8)), uint16_t(s[4] | (s[5] << 8)),
				     uint16_t(s[6] | (s[7] << 8))};
	const size_t stage = std::min<size_t>(setup.wLength, kMaxControlBytes);
	const bool in = setup.bmRequestType & 0x80;
	if (!in)
		std::memcpy(scratch.data(), out, std::min<size_t>(stage, h.payloadBytes()));
	const int r = model->control(c.device->function, setup, {scratch.data(), stage});

	UrbHeader ret;
	ret.command = kRetSubmit;
	ret.seqNum = h.seqNum;
	ret.direction = h.direction;
	ret.status = r < 0 ? (r == -ENODEV ? -ESHUTDOWN : r) : 0;
	ret.actualLength = r < 0 ? 0 : r;
	const size_t data = in && r > 0 ? size_t(r) : 0;
	tx.resize(kUrbHeaderBytes + data);
	encodeUrbHeader(ret, std::span<uint8_t, kUrbHeaderBytes>(tx.data(), kUrbHeaderBytes));
	std::memcpy(tx.data() + kUrbHeaderBytes, scratch.data(), data);
	return send(c, tx.data(), tx.size());
}

bool UsbipServer::Impl::completeDue(Connection &c, Clock::time_point now)
{
	while (c.queued > 0 && c.queue[0].due <= now) {
		IsoUrb &u = c.queue[0];
		const uint32_t n = uint32_t(u.lengths.size());
		/* Packets first (packed: only their actual bytes), then the descriptors. */
		size_t room = 0;
		for (uint32_t len : u.lengths)
			room += std::min<size_t>(len, kIsoPacketSlotBytes);
		tx.resize(kUrbHeaderBytes + room + n * kIsoDescriptorBytes);
		uint8_t *data = tx.data() + kUrbHeaderBytes;
		uint8_t *desc = data + room;
		uint32_t offset = 0, actual = 0;
		for (uint32_t i = 0; i < n; i++) {
			const uint32_t len = u.lengths[i];
			int got = model->isoPacket(uint8_t(0x80 | u.header.endpoint),
						   {data + actual, std::min<size_t>(len, kIsoPacketSlotBytes)});
			if (got == -ENODEV)
				return false; /* unplugged: vhci sees the device go */
			const uint32_t k = got > 0 ? uint32_t(got) : 0;
			encodeIsoDescriptor({offset, len, k, 0},
					    std::span<uint8_t, kIsoDescriptorBytes>(desc + i * kIsoDescriptorBytes,
										    kIsoDescriptorBytes));
			offset += len;
			actual += k;
		}
		/* The descriptors follow the packed data directly. */
		if (actual < room)
			std::memmove(data + actual, desc, n * kIsoDescriptorBytes);
		tx.resize(kUrbHeaderBytes + actual + n * kIsoDescriptorBytes);
		UrbHeader r;
		r.command = kRetSubmit;
		r.seqNum = u.header.seqNum;
		r.direction = kDirIn;
		r.endpoint = u.header.endpoint;
		r.actualLength = int32_t(actual);
		r.numberOfPackets = int32_t(n);
		encodeUrbHeader(r, std::span<uint8_t, kUrbHeaderBytes>(tx.data(), kUrbHeaderBytes));
		stats.isoUrbs++;
		stats.isoPackets += n;
		stats.isoBytes += actual;
		if (!send(c, tx.data(), tx.size()))
			return false;
		std::rotate(c.queue.begin(), c.queue.begin() + 1, c.queue.begin() + long(c.queued));
		c.queued--;
	}
	return true;
}

void UsbipServer::Impl::superviseModel()
{
	if (!model->connected()) {
		for (Connection &c : conns)
			if (c.fd >= 0 && c.imported)
				close(c);
		auto due = model->replugDue();
		if (due && Clock::now() >= *due) {
			model->replug();
			log().info("usbip: the emulated Kinect is back: attach 1-1 again");
		}
	}
	std::erase_if(conns, [](const Connection &c) { return c.fd < 0; });
}

Clock::time_point UsbipServer::Impl::earliestDue() const
{
	Clock::time_point t = Clock::time_point::max();
	for (const Connection &c : conns)
		if (c.fd >= 0 && c.queued > 0)
			t = std::min(t, c.queue[0].due);
	return t;
}

int UsbipServer::poll(int timeoutMs)
{
	Impl &d = *impl_;
	const Clock::time_point deadline = Clock::now() + std::chrono::milliseconds(timeoutMs);
	do {
		d.superviseModel();
		const Clock::time_point now = Clock::now();
		const Clock::time_point wake = std::min(deadline, d.earliestDue());
		int waitMs = wake <= now ? 0 :
			int(std::chrono::ceil<std::chrono::milliseconds>(wake - now).count());
		d.fds.clear();
		d.fds.push_back({d.listenFd, POLLIN, 0});
		for (const Connection &c : d.conns)
			d.fds.push_back({c.fd, POLLIN, 0});
		int n = ::poll(d.fds.data(), d.fds.size(), waitMs);
		if (n < 0 && errno != EINTR) {
			log().error("usbip: poll: {}", std::strerror(errno));
			return -errno;
		}
		const size_t count = d.conns.size();
		for (size_t i = 0; n > 0 && i < count; i++) {
			if (d.fds[i + 1].revents && !d.onReadable(d.conns[i]))
				d.close(d.conns[i]);
		}
		if (n > 0 && (d.fds[0].revents & POLLIN))
			d.accept();
		const Clock::time_point after = Clock::now();
		for (Connection &c : d.conns)
			if (c.fd >= 0 && !d.completeDue(c, after))
				d.close(c);
	} while (Clock::now() < deadline);
	return 0;
}

} /* namespace facekiosk::driver::usbip */
