#include "driver/recording/fakenect.h"

#include <bit>
#include <cctype>
#include <cerrno>
#include <cinttypes>
#include <climits>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "driver/log.h"

namespace facekiosk::driver {

namespace {

constexpr int kWidth = 640;
constexpr int kHeight = 480;
constexpr size_t kDepthBytes = size_t(kWidth) * kHeight * 2;
constexpr size_t kRgbBytes = size_t(kWidth) * kHeight * 3;
constexpr size_t kAccelBytes = 12;
/* 2010 recordings: 3 x int16 raw + 3 x double m/s^2, unaligned. */
constexpr size_t kAccelBytes2010 = 30;
constexpr char kDepthHeader[] = "P5 640 480 65535\n";
constexpr char kRgbHeader[] = "P6 640 480 255\n";

/* Names longer than this cannot come from fakenect-record (type, %f, %u, extension). */
constexpr size_t kMaxName = 96;

int writeAll(int fd, const void *data, size_t size)
{
	const auto *p = static_cast<const uint8_t *>(data);
	while (size > 0) {
		ssize_t n = ::write(fd, p, size);
		if (n < 0) {
			if (errno == EINTR)
				continue;
			return -errno;
		}
		p += n;
		size -= size_t(n);
	}
	return 0;
}

int readAll(int fd, void *data, size_t size, off_t offset)
{
	auto *p = static_cast<uint8_t *>(data);
	while (size > 0) {
		ssize_t n = ::pread(fd, p, size, offset);
		if (n < 0) {
			if (errno == EINTR)
				continue;
			return -errno;
		}
		if (n == 0)
			return -EPROTO; /* truncated file */
		p += n;
		size -= size_t(n);
		offset += n;
	}
	return 0;
}

/* A file descriptor that closes itself. */
class Fd
{
public:
	explicit Fd(int fd) : fd_(fd) {}
	~Fd()
	{
		if (fd_ >= 0)
			::close(fd_);
	}
	Fd(const Fd &) = delete;
	Fd &operator=(const Fd &) = delete;
	int get() const { return fd_; }
	int release()
	{
		int fd = fd_;
		fd_ = -1;
		return fd;
	}

private:
	int fd_;
};

/* Creates (truncates) `path` holding header + data. */
int createFile(const char *path, const void *header, size_t headerSize, const void *data, size_t size)
{
	Fd fd(::open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644));
	if (fd.get() < 0)
		return -errno;
	int ret = headerSize ? writeAll(fd.get(), header, headerSize) : 0;
	if (!ret)
		ret = writeAll(fd.get(), data, size);
	if (!ret && ::close(fd.release()) < 0)
		ret = -errno;
	return ret;
}

/*
 * Parses a binary PNM header ("P5 640 480 65535\n", comments allowed) and returns the payload offset,
 * or -EPROTO when the magic or geometry is not the expected one.
 */
int parsePnmHeader(const char *buf, size_t len, char magic, int maxval)
{
	if (len < 2 || buf[0] != 'P' || buf[1] != magic)
		return -EPROTO;
	size_t pos = 2;
	long values[3];
	for (long &value : values) {
		for (;;) {
			while (pos < len && std::isspace(static_cast<unsigned char>(buf[pos])))
				pos++;
			if (pos < len && buf[pos] == '#') {
				while (pos < len && buf[pos] != '\n')
					pos++;
				continue;
			}
			break;
		}
		if (pos >= len || !std::isdigit(static_cast<unsigned char>(buf[pos])))
			return -EPROTO;
		value = 0;
		while (pos < len && std::isdigit(static_cast<unsigned char>(buf[pos])) && value < 1000000)
			value = value * 10 + (buf[pos++] - '0');
	}
	/* Exactly one whitespace byte separates maxval from the raster. */
	if (pos >= len || !std::isspace(static_cast<unsigned char>(buf[pos])))
		return -EPROTO;
	if (values[0] != kWidth || values[1] != kHeight || values[2] != maxval)
		return -EPROTO;
	return int(pos + 1);
}

/* Reads `size` payload bytes of a PNM file after its header into `out`. */
int readPnm(const char *path, char magic, int maxval, void *out, size_t size)
{
	Fd fd(::open(path, O_RDONLY | O_CLOEXEC));
	if (fd.get() < 0) {
		int err = -errno;
		log().error("fakenect: cannot open {}: {}", path, std::strerror(-err));
		return err;
	}
	char header[128];
	ssize_t n = ::pread(fd.get(), header, sizeof(header), 0);
	if (n < 0)
		return -errno;
	int offset = parsePnmHeader(header, size_t(n), magic, maxval);
	if (offset < 0) {
		log().error("fakenect: {} is not a 640x480 P{} (maxval {}) file", path, magic, maxval);
		return offset;
	}
	int ret = readAll(fd.get(), out, size, offset);
	if (ret < 0)
		log().error("fakenect: {} is truncated", path);
	return ret;
}

int16_t le16(const uint8_t *p)
{
	return int16_t(uint16_t(p[0]) | uint16_t(p[1]) << 8);
}

/* parson's pretty printer: 4 spaces per level, "key": value, numbers as %1.17g. */
class ParsonWriter
{
public:
	void open() { out_ += "{\n"; level_++; first_ = true; }
	void close()
	{
		out_ += '\n';
		level_--;
		indent();
		out_ += '}';
		first_ = false;
	}
	void key(const char *name)
	{
		if (!first_)
			out_ += ",\n";
		first_ = false;
		indent();
		out_ += '"';
		out_ += name;
		out_ += "\": ";
	}
	void number(const char *name, double value)
	{
		key(name);
		char buf[64];
		std::snprintf(buf, sizeof(buf), "%1.17g", value);
		out_ += buf;
	}
	std::string take() { return std::move(out_); }

private:
	void indent() { out_.append(size_t(level_) * 4, ' '); }
	std::string out_;
	int level_ = 0;
	bool first_ = true;
};

/* The reg_info fields fakenect-record stores, in its order; the rest are not saved. */
struct RegField {
	const char *name;
	int32_t RegInfo::*field;
};
constexpr RegField kStoredRegFields[] = {
	{"ax", &RegInfo::ax}, {"bx", &RegInfo::bx}, {"cx", &RegInfo::cx}, {"dx", &RegInfo::dx},
	{"ay", &RegInfo::ay}, {"by", &RegInfo::by}, {"cy", &RegInfo::cy}, {"dy", &RegInfo::dy},
	{"dx_start", &RegInfo::dxStart}, {"dy_start", &RegInfo::dyStart},
	{"dx_beta_start", &RegInfo::dxBetaStart}, {"dy_beta_start", &RegInfo::dyBetaStart},
	{"dx_beta_inc", &RegInfo::dxBetaInc}, {"dy_beta_inc", &RegInfo::dyBetaInc},
	{"dxdx_start", &RegInfo::dxdxStart}, {"dxdy_start", &RegInfo::dxdyStart},
	{"dydx_start", &RegInfo::dydxStart}, {"dydy_start", &RegInfo::dydyStart},
	{"dxdxdx_start", &RegInfo::dxdxdxStart}, {"dydxdx_start", &RegInfo::dydxdxStart},
	{"dxdxdy_start", &RegInfo::dxdxdyStart}, {"dydxdy_start", &RegInfo::dydxdyStart},
	{"dydydx_start", &RegInfo::dydydxStart}, {"dydydy_start", &RegInfo::dydydyStart},
};

} /* namespace */

std::string formatDeviceJson(const Calibration &calibration)
{
	ParsonWriter w;
	w.open();
	w.key("reg_info");
	w.open();
	for (const RegField &f : kStoredRegFields)
		w.number(f.name, calibration.regInfo.*f.field);
	w.key("pad_info");
	w.open();
	w.number("start_lines", calibration.padInfo.startLines);
	w.number("end_lines", calibration.padInfo.endLines);
	w.number("cropping_lines", calibration.padInfo.croppingLines);
	w.close();
	w.key("zero_plane_info");
	w.open();
	w.number("dcmos_emitter_distance", calibration.zeroPlane.dcmosEmitterDistCm);
	w.number("dcmos_rcmos_distance", calibration.zeroPlane.dcmosRcmosDistCm);
	w.number("reference_distance", calibration.zeroPlane.referenceDistanceMm);
	w.number("reference_pixel_size", calibration.zeroPlane.referencePixelSizeMm);
	w.close();
	w.close();
	w.number("const_shift", calibration.constShift);
	w.close();
	return w.take();
}

std::optional<Calibration> parseDeviceJson(const std::string &json)
{
	nlohmann::json doc = nlohmann::json::parse(json, nullptr, false);
	if (doc.is_discarded() || !doc.is_object()) {
		log().error("fakenect: device.json is not a JSON object");
		return std::nullopt;
	}
	Calibration calibration = defaultCalibration();
	auto number = [](const nlohmann::json &obj, const char *name, auto &field) {
		auto it = obj.find(name);
		if (it != obj.end() && it->is_number())
			field = static_cast<std::remove_reference_t<decltype(field)>>(it->get<double>());
	};
	auto reg = doc.find("reg_info");
	if (reg != doc.end() && reg->is_object()) {
		for (const RegField &f : kStoredRegFields)
			number(*reg, f.name, calibration.regInfo.*f.field);
		auto pad = reg->find("pad_info");
		if (pad != reg->end() && pad->is_object()) {
			number(*pad, "start_lines", calibration.padInfo.startLines);
			number(*pad, "end_lines", calibration.padInfo.endLines);
			number(*pad, "cropping_lines", calibration.padInfo.croppingLines);
		}
		auto zp = reg->find("zero_plane_info");
		if (zp != reg->end() && zp->is_object()) {
			number(*zp, "dcmos_emitter_distance", calibration.zeroPlane.dcmosEmitterDistCm);
			number(*zp, "dcmos_rcmos_distance", calibration.zeroPlane.dcmosRcmosDistCm);
			number(*zp, "reference_distance", calibration.zeroPlane.referenceDistanceMm);
			number(*zp, "reference_pixel_size", calibration.zeroPlane.referencePixelSizeMm);
		}
	}
	number(doc, "const_shift", calibration.constShift);
	return calibration;
}

/* ------------------------------------------------------------------------------------------------ */

struct FakenectWriter::Impl {
	std::string dir;
	int indexFd = -1;

	~Impl()
	{
		if (indexFd >= 0)
			::close(indexFd);
	}

	/* One sample file plus its INDEX.txt line; the index line goes last so a reader never sees a
	 * name whose file is incomplete. */
	int write(char type, double wallclockS, uint32_t timestamp, const char *ext, const void *header,
		  size_t headerSize, const void *data, size_t size)
	{
		char name[kMaxName + 2];
		int len = std::snprintf(name, kMaxName, "%c-%f-%u.%s", type, wallclockS, timestamp, ext);
		if (len <= 0 || size_t(len) >= kMaxName)
			return -EINVAL;
		char path[PATH_MAX];
		if (std::snprintf(path, sizeof(path), "%s/%s", dir.c_str(), name) >= int(sizeof(path)))
			return -ENAMETOOLONG;
		int ret = createFile(path, header, headerSize, data, size);
		if (!ret) {
			name[len] = '\n';
			ret = writeAll(indexFd, name, size_t(len) + 1);
		}
		if (ret)
			log().error("fakenect: writing {} failed: {}", path, std::strerror(-ret));
		return ret;
	}
};

std::unique_ptr<FakenectWriter> FakenectWriter::create(const std::filesystem::path &dir)
{
	std::error_code ec;
	std::filesystem::create_directories(dir, ec);
	if (ec) {
		log().error("fakenect: cannot create {}: {}", dir.string(), ec.message());
		return nullptr;
	}
	std::filesystem::path index = dir / "INDEX.txt";
	int fd = ::open(index.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
	if (fd < 0) {
		const int err = errno;
		if (err == EEXIST)
			log().error("fakenect: {} exists; refusing to overwrite a recording", index.string());
		else
			log().error("fakenect: cannot create {}: {}", index.string(), std::strerror(err));
		return nullptr;
	}
	std::unique_ptr<FakenectWriter> writer(new FakenectWriter());
	writer->impl_ = std::make_unique<Impl>();
	writer->impl_->dir = dir.string();
	writer->impl_->indexFd = fd;
	return writer;
}

FakenectWriter::~FakenectWriter() = default;

int FakenectWriter::writeDepth(std::span<const uint16_t> depth11, uint32_t timestamp60MHz, double wallclockS)
{
	if (depth11.size() != size_t(kWidth) * kHeight)
		return -EINVAL;
	static_assert(std::endian::native == std::endian::little, "fakenect payloads are host (LE) order");
	return impl_->write('d', wallclockS, timestamp60MHz, "pgm", kDepthHeader, sizeof(kDepthHeader) - 1,
			    depth11.data(), kDepthBytes);
}

int FakenectWriter::writeRgb(std::span<const uint8_t> rgb, uint32_t timestamp60MHz, double wallclockS)
{
	if (rgb.size() != kRgbBytes)
		return -EINVAL;
	return impl_->write('r', wallclockS, timestamp60MHz, "ppm", kRgbHeader, sizeof(kRgbHeader) - 1,
			    rgb.data(), kRgbBytes);
}

int FakenectWriter::writeAccel(const AccelSample &accel, uint32_t timestamp60MHz, double wallclockS)
{
	/* freenect_raw_tilt_state: int16 x, y, z; int8 angle; 1 pad byte; int32 status enum. */
	uint8_t raw[kAccelBytes] = {};
	auto put16 = [&](size_t at, int16_t v) {
		raw[at] = uint8_t(uint16_t(v) & 0xff);
		raw[at + 1] = uint8_t(uint16_t(v) >> 8);
	};
	put16(0, accel.ax);
	put16(2, accel.ay);
	put16(4, accel.az);
	raw[6] = uint8_t(accel.tiltHalfDegrees);
	uint32_t status = uint32_t(accel.tiltStatus);
	for (int i = 0; i < 4; i++)
		raw[8 + i] = uint8_t(status >> (8 * i));
	return impl_->write('a', wallclockS, timestamp60MHz, "dump", nullptr, 0, raw, sizeof(raw));
}

int FakenectWriter::writeDeviceJson(const std::string &json)
{
	char path[PATH_MAX];
	if (std::snprintf(path, sizeof(path), "%s/device.json", impl_->dir.c_str()) >= int(sizeof(path)))
		return -ENAMETOOLONG;
	int ret = createFile(path, nullptr, 0, json.data(), json.size());
	if (ret)
		log().error("fakenect: writing {} failed: {}", path, std::strerror(-ret));
	return ret;
}

/* ------------------------------------------------------------------------------------------------ */

struct FakenectReader::Impl {
	std::string dir;
	std::vector<RecordingEntry> entries;

	int path(const RecordingEntry &entry, char (&out)[PATH_MAX]) const
	{
		if (std::snprintf(out, sizeof(out), "%s/%s", dir.c_str(), entry.fileName.c_str()) >= PATH_MAX)
			return -ENAMETOOLONG;
		return 0;
	}
};

std::unique_ptr<FakenectReader> FakenectReader::open(const std::filesystem::path &dir)
{
	std::filesystem::path index = dir / "INDEX.txt";
	std::FILE *fp = std::fopen(index.c_str(), "re");
	if (!fp) {
		const int err = errno;
		log().error("fakenect: cannot open {}: {}", index.string(), std::strerror(err));
		return nullptr;
	}
	std::unique_ptr<FakenectReader> reader(new FakenectReader());
	reader->impl_ = std::make_unique<Impl>();
	reader->impl_->dir = dir.string();
	char line[512];
	unsigned lineNo = 0;
	while (std::fgets(line, sizeof(line), fp)) {
		lineNo++;
		size_t len = std::strcspn(line, "\r\n");
		line[len] = '\0';
		if (len == 0)
			continue;
		/* Both "t-%f-%u.ext" and the 2010 "t-%f-%u-size.ext" match this, as in fakenect's sscanf. */
		char type = 0;
		double wallclock = 0;
		unsigned timestamp = 0;
		int consumed = 0;
		if (std::sscanf(line, "%c-%lf-%u%n", &type, &wallclock, &timestamp, &consumed) != 3 ||
		    (line[consumed] != '.' && line[consumed] != '-') ||
		    (type != 'd' && type != 'r' && type != 'a') || std::strchr(line, '/')) {
			log().warn("fakenect: {}:{}: ignoring malformed entry '{}'", index.string(), lineNo, line);
			continue;
		}
		reader->impl_->entries.push_back(
			{static_cast<SampleType>(type), wallclock, uint32_t(timestamp), std::string(line, len)});
	}
	std::fclose(fp);
	return reader;
}

FakenectReader::~FakenectReader() = default;

const std::vector<RecordingEntry> &FakenectReader::entries() const
{
	return impl_->entries;
}

int FakenectReader::readDepth(const RecordingEntry &entry, std::span<uint16_t> depth11) const
{
	if (entry.type != SampleType::Depth || depth11.size() != size_t(kWidth) * kHeight)
		return -EINVAL;
	char path[PATH_MAX];
	if (int ret = impl_->path(entry, path); ret)
		return ret;
	static_assert(std::endian::native == std::endian::little, "fakenect payloads are host (LE) order");
	return readPnm(path, '5', 65535, depth11.data(), kDepthBytes);
}

int FakenectReader::readRgb(const RecordingEntry &entry, std::span<uint8_t> rgb) const
{
	if (entry.type != SampleType::Rgb || rgb.size() != kRgbBytes)
		return -EINVAL;
	char path[PATH_MAX];
	if (int ret = impl_->path(entry, path); ret)
		return ret;
	return readPnm(path, '6', 255, rgb.data(), kRgbBytes);
}

int FakenectReader::readAccel(const RecordingEntry &entry, AccelSample *accel) const
{
	if (entry.type != SampleType::Accel || !accel)
		return -EINVAL;
	char path[PATH_MAX];
	if (int ret = impl_->path(entry, path); ret)
		return ret;
	Fd fd(::open(path, O_RDONLY | O_CLOEXEC));
	if (fd.get() < 0)
		return -errno;
	uint8_t raw[kAccelBytes2010 + 1];
	ssize_t n = ::pread(fd.get(), raw, sizeof(raw), 0);
	if (n < 0)
		return -errno;
	if (size_t(n) != kAccelBytes && size_t(n) != kAccelBytes2010) {
		log().error("fakenect: {} has {} bytes, expected 12 (or 30 for 2010 recordings)", path, n);
		return -EPROTO;
	}
	*accel = {};
	accel->ax = le16(raw);
	accel->ay = le16(raw + 2);
	accel->az = le16(raw + 4);
	if (size_t(n) == kAccelBytes) {
		accel->tiltHalfDegrees = int8_t(raw[6]);
		accel->tiltStatus = int32_t(uint32_t(raw[8]) | uint32_t(raw[9]) << 8 | uint32_t(raw[10]) << 16 |
					    uint32_t(raw[11]) << 24);
	}
	return 0;
}

std::optional<std::string> FakenectReader::deviceJson() const
{
	std::filesystem::path file = std::filesystem::path(impl_->dir) / "device.json";
	std::FILE *fp = std::fopen(file.c_str(), "re");
	if (!fp)
		return std::nullopt;
	std::string text;
	char buf[4096];
	size_t n;
	while ((n = std::fread(buf, 1, sizeof(buf), fp)) > 0)
		text.append(buf, n);
	std::fclose(fp);
	return text;
}

} /* namespace facekiosk::driver */
