#pragma once

/*
 * The USB/IP wire format (Linux Documentation/usb/usbip_protocol.rst, version 0x0111), as the stock
 * `usbip` tool and the kernel's vhci-hcd speak it: big-endian integers, an operation phase
 * (OP_REQ_DEVLIST, OP_REQ_IMPORT) and, after a successful import, the URB phase whose PDUs have a
 * fixed 48-byte header. Encoding and decoding only; no sockets.
 */

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace facekiosk::driver::usbip {

constexpr uint16_t kVersion = 0x0111;
constexpr uint16_t kOpReqDevlist = 0x8005;
constexpr uint16_t kOpRepDevlist = 0x0005;
constexpr uint16_t kOpReqImport = 0x8003;
constexpr uint16_t kOpRepImport = 0x0003;
constexpr size_t kOpHeaderBytes = 8;
constexpr size_t kBusIdBytes = 32;
constexpr size_t kDeviceRecordBytes = 312;

constexpr uint32_t kCmdSubmit = 1;
constexpr uint32_t kCmdUnlink = 2;
constexpr uint32_t kRetSubmit = 3;
constexpr uint32_t kRetUnlink = 4;
constexpr size_t kUrbHeaderBytes = 48;
constexpr size_t kIsoDescriptorBytes = 16;
constexpr uint32_t kDirOut = 0;
constexpr uint32_t kDirIn = 1;

/* usbip_usb_device.speed (enum usb_device_speed) */
constexpr uint32_t kSpeedFull = 2;
constexpr uint32_t kSpeedHigh = 3;

/** \brief The 8-byte header of every operation message. */
struct OpHeader {
	uint16_t version;
	uint16_t code;
	uint32_t status;
};

struct InterfaceClass {
	uint8_t bInterfaceClass, bInterfaceSubClass, bInterfaceProtocol;
};

/** \brief struct usbip_usb_device, plus the interface list that OP_REP_DEVLIST appends. */
struct DeviceRecord {
	std::string path;
	std::string busId;
	uint32_t busNum = 0, devNum = 0, speed = kSpeedHigh;
	uint16_t idVendor = 0, idProduct = 0, bcdDevice = 0;
	uint8_t bDeviceClass = 0, bDeviceSubClass = 0, bDeviceProtocol = 0;
	uint8_t bConfigurationValue = 1, bNumConfigurations = 1;
	std::vector<InterfaceClass> interfaces;
};

/** \brief One ISO packet descriptor (usbip_iso_packet_descriptor). */
struct IsoDescriptor {
	uint32_t offset, length, actualLength;
	int32_t status;
};

/** \brief A decoded 48-byte URB-phase header (CMD_SUBMIT, CMD_UNLINK, RET_SUBMIT or RET_UNLINK). */
struct UrbHeader {
	uint32_t command = 0, seqNum = 0, devId = 0, direction = 0, endpoint = 0;
	/* CMD_SUBMIT */
	uint32_t transferFlags = 0;
	int32_t transferBufferLength = 0, startFrame = 0, numberOfPackets = 0, interval = 0;
	uint8_t setup[8] = {};
	/* CMD_UNLINK */
	uint32_t unlinkSeqNum = 0;
	/* RET_SUBMIT / RET_UNLINK */
	int32_t status = 0, actualLength = 0, errorCount = 0;

	/** \brief ISO descriptors that follow the payload: 0 for non-ISO (vhci sends 0, the spec -1). */
	uint32_t isoCount() const;
	/** \brief Bytes of OUT data after the header (CMD_SUBMIT OUT) or IN data (RET_SUBMIT IN). */
	uint32_t payloadBytes() const;
};

void putBe16(uint8_t *p, uint16_t v);
void putBe32(uint8_t *p, uint32_t v);
uint16_t getBe16(const uint8_t *p);
uint32_t getBe32(const uint8_t *p);

void encodeOpHeader(const OpHeader &h, std::span<uint8_t, kOpHeaderBytes> out);
OpHeader decodeOpHeader(std::span<const uint8_t, kOpHeaderBytes> in);

/** \brief The 312-byte usbip_usb_device record (no interface list). */
void encodeDeviceRecord(const DeviceRecord &d, std::span<uint8_t, kDeviceRecordBytes> out);
std::optional<DeviceRecord> decodeDeviceRecord(std::span<const uint8_t> in);

/** \brief OP_REP_DEVLIST for `devices`: header, count, each record and its interfaces. */
std::vector<uint8_t> encodeDevlistReply(std::span<const DeviceRecord> devices);
/** \brief OP_REP_IMPORT: status 0 with the record, or status 1 (no such device) alone. */
std::vector<uint8_t> encodeImportReply(const DeviceRecord *device);

void encodeUrbHeader(const UrbHeader &h, std::span<uint8_t, kUrbHeaderBytes> out);
UrbHeader decodeUrbHeader(std::span<const uint8_t, kUrbHeaderBytes> in);

void encodeIsoDescriptor(const IsoDescriptor &d, std::span<uint8_t, kIsoDescriptorBytes> out);
IsoDescriptor decodeIsoDescriptor(std::span<const uint8_t, kIsoDescriptorBytes> in);

/** \brief The interface classes listed in a full configuration descriptor. */
std::vector<InterfaceClass> interfaceClasses(std::span<const uint8_t> configDescriptor);

} /* namespace facekiosk::driver::usbip */
