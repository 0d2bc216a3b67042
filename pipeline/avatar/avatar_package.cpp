/*
 * The avatar package: one little-endian binary file.
 *
 *   header (32 bytes): "FKAVATAR" | u32 version | u32 reserved (0) | u64 payload bytes | u32 CRC-32 of the
 *                      payload | u32 reserved (0)
 *   payload: str name | str metadata JSON | u32 V | u32 T | u32 S |
 *            f32[3V] positions | f32[3V] normals | f32[3V] colours | u32[3T] triangles | u8[T] materials |
 *            u32[68] landmarks | S x (str name | u32 K | u32[K] vertices | f32[3K] deltas)
 *   str = u32 length | bytes
 */
#include "pipeline/avatar/avatar_package.h"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <system_error>

#include "pipeline/log.h"

namespace facekiosk::pipeline {

namespace {

constexpr char kMagic[8] = {'F', 'K', 'A', 'V', 'A', 'T', 'A', 'R'};
constexpr size_t kHeaderBytes = 32;

uint32_t crc32(const uint8_t *data, size_t size)
{
	static const auto kTable = [] {
		std::array<uint32_t, 256> t{};
		for (uint32_t i = 0; i < 256; ++i) {
			uint32_t c = i;
			for (int k = 0; k < 8; ++k)
				c = (c & 1) ? 0xedb88320u ^ (c >> 1) : c >> 1;
			t[i] = c;
		}
		return t;
	}();
	uint32_t c = 0xffffffffu;
	for (size_t i = 0; i < size; ++i)
		c = kTable[(c ^ data[i]) & 0xff] ^ (c >> 8);
	return c ^ 0xffffffffu;
}

class Writer
{
public:
	template<typename T> void put(const T &v)
	{
		const auto *p = reinterpret_cast<const uint8_t *>(&v);
		buf_.insert(buf_.end(), p, p + sizeof(T));
	}
	template<typename T> void putArray(const std::vector<T> &v)
	{
		const auto *p = reinterpret_cast<const uint8_t *>(v.data());
		buf_.insert(buf_.end(), p, p + v.size() * sizeof(T));
	}
	void putString(const std::string &s)
	{
		put(static_cast<uint32_t>(s.size()));
		buf_.insert(buf_.end(), s.begin(), s.end());
	}
	std::vector<uint8_t> &bytes() { return buf_; }

private:
	std::vector<uint8_t> buf_;
};

class Reader
{
public:
	Reader(const uint8_t *data, size_t size) : p_(data), end_(data + size) {}
	template<typename T> bool get(T &v)
	{
		if (static_cast<size_t>(end_ - p_) < sizeof(T))
			return false;
		std::memcpy(&v, p_, sizeof(T));
		p_ += sizeof(T);
		return true;
	}
	template<typename T> bool getArray(std::vector<T> &v, size_t count)
	{
		if (count > static_cast<size_t>(end_ - p_) / sizeof(T))
			return false;
		v.resize(count);
		std::memcpy(v.data(), p_, count * sizeof(T));
		p_ += count * sizeof(T);
		return true;
	}
	bool getString(std::string &s)
	{
		uint32_t n = 0;
		if (!get(n) || n > static_cast<size_t>(end_ - p_))
			return false;
		s.assign(reinterpret_cast<const char *>(p_), n);
		p_ += n;
		return true;
	}
	bool atEnd() const { return p_ == end_; }

private:
	const uint8_t *p_;
	const uint8_t *end_;
};

} /* namespace */

int writeAvatarPackage(const std::filesystem::path &path, const Avatar &a)
{
	const Mesh &m = a.mesh;
	const size_t n = m.positions.size();
	if (m.normals.size() != n || m.colors.size() != n || m.materials.size() != m.triangles.size()) {
		log().error("{}: cannot write an avatar without one normal and colour per vertex and one material per triangle",
			    path.string());
		return -EINVAL;
	}
	Writer w;
	w.putString(a.name);
	w.putString(a.metadataJson);
	w.put(static_cast<uint32_t>(n));
	w.put(static_cast<uint32_t>(m.triangles.size()));
	w.put(static_cast<uint32_t>(a.shapes.size()));
	w.putArray(m.positions);
	w.putArray(m.normals);
	w.putArray(m.colors);
	w.putArray(m.triangles);
	w.putArray(m.materials);
	for (uint32_t l : a.landmarks)
		w.put(l);
	for (const AvatarShape &s : a.shapes) {
		w.putString(s.name);
		w.put(static_cast<uint32_t>(s.vertices.size()));
		w.putArray(s.vertices);
		w.putArray(s.deltasM);
	}
	std::vector<uint8_t> &payload = w.bytes();
	uint8_t header[kHeaderBytes] = {};
	std::memcpy(header, kMagic, 8);
	const uint32_t version = kAvatarPackageVersion, crc = crc32(payload.data(), payload.size());
	const uint64_t size = payload.size();
	std::memcpy(header + 8, &version, 4);
	std::memcpy(header + 16, &size, 8);
	std::memcpy(header + 24, &crc, 4);

	std::filesystem::path tmp = path;
	tmp += ".tmp";
	{
		std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
		out.write(reinterpret_cast<const char *>(header), kHeaderBytes);
		out.write(reinterpret_cast<const char *>(payload.data()), static_cast<std::streamsize>(payload.size()));
		if (!out) {
			log().error("{}: cannot write the avatar package", tmp.string());
			return -EIO;
		}
	}
	std::error_code ec;
	std::filesystem::rename(tmp, path, ec);
	if (ec) {
		log().error("{}: cannot rename into place: {}", path.string(), ec.message());
		return -ec.value();
	}
	return 0;
}

std::optional<Avatar> readAvatarPackage(const std::filesystem::path &path, std::string *error)
{
	auto fail = [&](const std::string &problem) -> std::optional<Avatar> {
		std::string msg = path.string() + ": " + problem;
		log().error("{}", msg);
		if (error)
			*error = msg;
		return std::nullopt;
	};
	std::ifstream in(path, std::ios::binary);
	if (!in)
		return fail("cannot open the avatar package");
	std::vector<uint8_t> file((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
	if (file.size() < kHeaderBytes)
		return fail("not an avatar package (" + std::to_string(file.size()) + " bytes, shorter than the header)");
	if (std::memcmp(file.data(), kMagic, 8) != 0)
		return fail("not an avatar package (no FKAVATAR magic)");
	uint32_t version = 0, crc = 0;
	uint64_t size = 0;
	std::memcpy(&version, file.data() + 8, 4);
	std::memcpy(&size, file.data() + 16, 8);
	std::memcpy(&crc, file.data() + 24, 4);
	if (version != kAvatarPackageVersion)
		return fail("avatar package version " + std::to_string(version) + ", this build reads version " +
			    std::to_string(kAvatarPackageVersion) + " (rebuild it with facekiosk avatar-build)");
	if (file.size() - kHeaderBytes != size)
		return fail("truncated or padded avatar package: the header announces " + std::to_string(size) +
			    " payload bytes, the file holds " + std::to_string(file.size() - kHeaderBytes));
	const uint8_t *payload = file.data() + kHeaderBytes;
	if (crc32(payload, size) != crc)
		return fail("avatar package checksum mismatch (the file is corrupt)");

	Avatar a;
	Reader r(payload, size);
	uint32_t n = 0, t = 0, s = 0;
	if (!r.getString(a.name) || !r.getString(a.metadataJson) || !r.get(n) || !r.get(t) || !r.get(s))
		return fail("malformed avatar package header fields");
	Mesh &m = a.mesh;
	if (!r.getArray(m.positions, n) || !r.getArray(m.normals, n) || !r.getArray(m.colors, n) ||
	    !r.getArray(m.triangles, t) || !r.getArray(m.materials, t))
		return fail("malformed avatar package: mesh arrays shorter than their counts");
	for (const auto &tr : m.triangles)
		for (uint32_t v : tr)
			if (v >= n)
				return fail("malformed avatar package: a triangle uses vertex " + std::to_string(v) + " of " + std::to_string(n));
	for (uint32_t &l : a.landmarks)
		if (!r.get(l) || l >= n)
			return fail("malformed avatar package: landmark vertex out of range");
	a.shapes.resize(s);
	for (AvatarShape &sh : a.shapes) {
		uint32_t k = 0;
		if (!r.getString(sh.name) || !r.get(k) || !r.getArray(sh.vertices, k) || !r.getArray(sh.deltasM, k))
			return fail("malformed avatar package: blendshape records shorter than their counts");
		for (size_t j = 0; j < sh.vertices.size(); ++j) {
			const uint32_t v = sh.vertices[j];
			if (v >= n)
				return fail("malformed avatar package: blendshape " + sh.name + " moves vertex " + std::to_string(v) +
					    " of " + std::to_string(n));
			if (j > 0 && v <= sh.vertices[j - 1])
				return fail("malformed avatar package: blendshape " + sh.name + " lists its vertices out of order");
		}
	}
	if (!r.atEnd())
		return fail("malformed avatar package: trailing bytes after the last blendshape");
	return a;
}

} /* namespace facekiosk::pipeline */
