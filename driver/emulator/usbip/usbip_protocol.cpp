#include "driver/emulator/usbip/usbip_protocol.h"

#include <algorithm>
#include <cstring>

namespace facekiosk::driver::usbip {

void putBe16(uint8_t *p, uint16_t v)
{
	p[0] = uint8_t(v >> 8);
	p[1] = uint8_t(v);
}

void putBe32(uint8_t *p, uint32_t v)
{
	p[0] = uint8_t(v >> 24);
	p[1] = uint8_t(v >> 16);
	p[2] = uint8_t(v >> 8);
	p[3] = uint8_t(v);
}

uint16_t getBe16(const uint8_t *p)
{
	return uint16_t((p[0] << 8) | p[1]);
}

uint32_t getBe32(const uint8_t *p)
{
	return (uint32_t(p[0]) << 24) | (uint32_t(p[1]) << 16) | (uint32_t(p[2]) << 8) | p[3];
}

uint32_t UrbHeader::isoCount() const
{
	return numberOfPackets > 0 ? uint32_t(numberOfPackets) : 0;
}

uint32_t UrbHeader::payloadBytes() const
{
	if (command == kCmdSubmit)
		return direction == kDirOut && transferBufferLength > 0 ? uint32_t(transferBufferLength) : 0;
	if (command == kRetSubmit)
		return direction == kDirIn && actualLength > 0 ? uint32_t(actualLength) : 0;
	return 0;
}

void encodeOpHeader(const OpHeader &h, std::span<uint8_t, kOpHeaderBytes> out)
{
	putBe16(&out[0], h.version);
	putBe16(&out[2], h.code);
	putBe32(&out[4], h.status);
}

OpHeader decodeOpHeader(std::span<const uint8_t, kOpHeaderBytes> in)
{
	return {getBe16(&in[0]), getBe16(&in[2]), getBe32(&in[4])};
}

namespace {

void putString(uint8_t *p, size_t room, const std::string &s)
{
	std::memset(p, 0, room);
	std::memcpy(p, s.data(), std::min(s.size(), room - 1));
}

std::string getString(const uint8_t *p, size_t room)
{
	return std::string(reinterpret_cast<const char *>(p), strnlen(reinterpret_cast<const char *>(p), room));
}

} /* namespace */

void encodeDeviceRecord(const DeviceRecord &d, std::span<uint8_t, kDeviceRecordBytes> out)
{
	uint8_t *p = out.data();
	putString(p, 256, d.path);
	putString(p + 256, kBusIdBytes, d.busId);
	putBe32(p + 288, d.busNum);
	putBe32(p + 292, d.devNum);
	putBe32(p + 296, d.speed);
	putBe16(p + 300, d.idVendor);
	putBe16(p + 302, d.idProduct);
	putBe16(p + 304, d.bcdDevice);
	p[306] = d.bDeviceClass;
	p[307] = d.bDeviceSubClass;
	p[308] = d.bDeviceProtocol;
	p[309] = d.bConfigurationValue;
	p[310] = d.bNumConfigurations;
	p[311] = uint8_t(d.interfaces.size());
}

std::optional<DeviceRecord> decodeDeviceRecord(std::span<const uint8_t> in)
{
	if (in.size() < kDeviceRecordBytes)
		return std::nullopt;
	const uint8_t *p = in.data();
	DeviceRecord d;
	d.path = getString(p, 256);
	d.busId = getString(p + 256, kBusIdBytes);
	d.busNum = getBe32(p + 288);
	d.devNum = getBe32(p + 292);
	d.speed = getBe32(p + 296);
	d.idVendor = getBe16(p + 300);
	d.idProduct = getBe16(p + 302);
	d.bcdDevice = getBe16(p + 304);
	d.bDeviceClass = p[306];
	d.bDeviceSubClass = p[307];
	d.bDeviceProtocol = p[308];
	d.bConfigurationValue = p[309];
	d.bNumConfigurations = p[310];
	d.interfaces.resize(p[311]);
	return d;
}

std::vector<uint8_t> encodeDevlistReply(std::span<const DeviceRecord> devices)
{
	std::vector<uint8_t> out(kOpHeaderBytes + 4);
	encodeOpHeader({kVersion, kOpRepDevlist, 0}, std::span<uint8_t, kOpHeaderBytes>(out.data(), kOpHeaderBytes));
	putBe32(&out[kOpHeaderBytes], uint32_t(devices.size()));
	for (const DeviceRecord &d : devices) {
		const size_t at = out.size();
		out.resize(at + kDeviceRecordBytes + 4 * d.interfaces.size());
		encodeDeviceRecord(d, std::span<uint8_t, kDeviceRecordBytes>(&out[at], kDeviceRecordBytes));
		uint8_t *q = &out[at + kDeviceRecordBytes];
		for (const InterfaceClass &c : d.interfaces) {
			q[0] = c.bInterfaceClass;
			q[1] = c.bInterfaceSubClass;
			q[2] = c.bInterfaceProtocol;
			q[3] = 0;
			q += 4;
		}
	}
	return out;
}

std::vector<uint8_t> encodeImportReply(const DeviceRecord *device)
{
	std::vector<uint8_t> out(kOpHeaderBytes + (device ? kDeviceRecordBytes : 0));
	encodeOpHeader({kVersion, kOpRepImport, device ? 0u : 1u},
		       std::span<uint8_t, kOpHeaderBytes>(out.data(), kOpHeaderBytes));
	if (device)
		encodeDeviceRecord(*device, std::span<uint8_t, kDeviceRecordBytes>(&out[kOpHeaderBytes], kDeviceRecordBytes));
	return out;
}

void encodeUrbHeader(const UrbHeader &h, std::span<uint8_t, kUrbHeaderBytes> out)
{
	uint8_t *p = out.data();
	std::memset(p, 0, kUrbHeaderBytes);
	putBe32(p, h.command);
	putBe32(p + 4, h.seqNum);
	putBe32(p + 8, h.devId);
	putBe32(p + 12, h.direction);
	putBe32(p + 16, h.endpoint);
	switch (h.command) {
	case kCmdSubmit:
		putBe32(p + 20, h.transferFlags);
		putBe32(p + 24, uint32_t(h.transferBufferLength));
		putBe32(p + 28, uint32_t(h.startFrame));
		putBe32(p + 32, uint32_t(h.numberOfPackets));
		putBe32(p + 36, uint32_t(h.interval));
		std::memcpy(p + 40, h.setup, 8);
		break;
	case kCmdUnlink:
		putBe32(p + 20, h.unlinkSeqNum);
		break;
	case kRetSubmit:
		putBe32(p + 20, uint32_t(h.status));
		putBe32(p + 24, uint32_t(h.actualLength));
		putBe32(p + 28, uint32_t(h.startFrame));
		putBe32(p + 32, uint32_t(h.numberOfPackets));
		putBe32(p + 36, uint32_t(h.errorCount));
		break;
	case kRetUnlink:
		putBe32(p + 20, uint32_t(h.status));
		break;
	default:
		break;
	}
}

UrbHeader decodeUrbHeader(std::span<const uint8_t, kUrbHeaderBytes> in)
{
	const uint8_t *p = in.data();
	UrbHeader h;
	h.command = getBe32(p);
	h.seqNum = getBe32(p + 4);
	h.devId = getBe32(p + 8);
	h.direction = getBe32(p + 12);
	h.endpoint = getBe32(p + 16);
	switch (h.command) {
	case kCmdSubmit:
		h.transferFlags = getBe32(p + 20);
		h.transferBufferLength = int32_t(getBe32(p + 24));
		h.startFrame = int32_t(getBe32(p + 28));
		h.numberOfPackets = int32_t(getBe32(p + 32));
		h.interval = int32_t(getBe32(p + 36));
		std::memcpy(h.setup, p + 40, 8);
		break;
	case kCmdUnlink:
		h.unlinkSeqNum = getBe32(p + 20);
		break;
	case kRetSubmit:
		h.status = int32_t(getBe32(p + 20));
		h.actualLength = int32_t(getBe32(p + 24));
		h.startFrame = int32_t(getBe32(p + 28));
		h.numberOfPackets = int32_t(getBe32(p + 32));
		h.errorCount = int32_t(getBe32(p + 36));
		break;
	case kRetUnlink:
		h.status = int32_t(getBe32(p + 20));
		break;
	default:
		break;
	}
	return h;
}

void encodeIsoDescriptor(const IsoDescriptor &d, std::span<uint8_t, kIsoDescriptorBytes> out)
{
	putBe32(&out[0], d.offset);
	putBe32(&out[4], d.length);
	putBe32(&out[8], d.actualLength);
	putBe32(&out[12], uint32_t(d.status));
}

IsoDescriptor decodeIsoDescriptor(std::span<const uint8_t, kIsoDescriptorBytes> in)
{
	return {getBe32(&in[0]), getBe32(&in[4]), getBe32(&in[8]), int32_t(getBe32(&in[12]))};
}

std::vector<InterfaceClass> interfaceClasses(std::span<const uint8_t> config)
{
	std::vector<InterfaceClass> out;
	for (size_t i = 0; i + 1 < config.size() && config[i] >= 2; i += config[i]) {
		/* One entry per interface number (alternate settings repeat it). */
		if (config[i + 1] == 4 && i + 7 < config.size() && config[i + 3] == 0)
			out.push_back({config[i + 5], config[i + 6], config[i + 7]});
	}
	return out;
}

} /* namespace facekiosk::driver::usbip */
