#include "pipeline/assets/obj_io.h"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string_view>

#include "pipeline/log.h"

namespace facekiosk::pipeline {

namespace {

bool readWholeFile(const std::filesystem::path &path, std::string &text)
{
	std::ifstream in(path, std::ios::binary);
	if (!in)
		return false;
	in.seekg(0, std::ios::end);
	const std::streamoff size = in.tellg();
	in.seekg(0, std::ios::beg);
	text.resize(static_cast<std::size_t>(size));
	in.read(text.data(), size);
	return static_cast<bool>(in);
}

void skipSpaces(const char *&p, const char *end)
{
	while (p < end && (*p == ' ' || *p == '\t'))
		++p;
}

bool parseFloat(const char *&p, const char *end, float &value)
{
	skipSpaces(p, end);
	auto [next, ec] = std::from_chars(p, end, value);
	if (ec != std::errc())
		return false;
	p = next;
	return true;
}

/* One "v/vt/vn" corner of an f record: the position index only, negative = relative to the end. */
bool parseCorner(const char *&p, const char *end, std::size_t vertexCount, uint32_t &index)
{
	skipSpaces(p, end);
	long value = 0;
	auto [next, ec] = std::from_chars(p, end, value);
	if (ec != std::errc())
		return false;
	p = next;
	while (p < end && *p != ' ' && *p != '\t' && *p != '\r' && *p != '\n')
		++p;
	const long resolved = value < 0 ? static_cast<long>(vertexCount) + value : value - 1;
	if (value == 0 || resolved < 0)
		return false;
	index = static_cast<uint32_t>(resolved);
	return true;
}

} /* namespace */

std::optional<ObjMesh> readObj(const std::filesystem::path &path, const ObjReadOptions &options)
{
	std::string text;
	if (!readWholeFile(path, text)) {
		log().error("readObj: cannot read {}", path.string());
		return std::nullopt;
	}

	ObjMesh obj;
	Mesh &mesh = obj.mesh;
	uint8_t material = 0;
	std::vector<uint32_t> corners;
	const char *p = text.data();
	const char *const end = p + text.size();
	std::size_t lineNo = 0;

	while (p < end) {
		const char *lineEnd = static_cast<const char *>(std::memchr(p, '\n', static_cast<std::size_t>(end - p)));
		if (!lineEnd)
			lineEnd = end;
		++lineNo;
		const char *q = p;
		skipSpaces(q, lineEnd);
		const std::size_t len = static_cast<std::size_t>(lineEnd - q);
		if (len >= 2 && q[0] == 'v' && (q[1] == ' ' || q[1] == '\t')) {
			q += 2;
			std::array<float, 3> v;
			if (!parseFloat(q, lineEnd, v[0]) || !parseFloat(q, lineEnd, v[1]) || !parseFloat(q, lineEnd, v[2])) {
				log().error("readObj: {}:{}: malformed vertex", path.string(), lineNo);
				return std::nullopt;
			}
			for (float &c : v)
				c *= options.scale;
			mesh.positions.push_back(v);
		} else if (!options.positionsOnly && len >= 2 && q[0] == 'f' && (q[1] == ' ' || q[1] == '\t')) {
			q += 2;
			corners.clear();
			skipSpaces(q, lineEnd);
			while (q < lineEnd && *q != '\r') {
				uint32_t index;
				if (!parseCorner(q, lineEnd, mesh.positions.size(), index)) {
					log().error("readObj: {}:{}: malformed face", path.string(), lineNo);
					return std::nullopt;
				}
				corners.push_back(index);
				skipSpaces(q, lineEnd);
			}
			if (corners.size() < 3) {
				log().error("readObj: {}:{}: face with {} corners", path.string(), lineNo, corners.size());
				return std::nullopt;
			}
			obj.polygonFirstTriangle.push_back(static_cast<uint32_t>(mesh.triangles.size()));
			for (std::size_t k = 1; k + 1 < corners.size(); ++k) {
				mesh.triangles.push_back({corners[0], corners[k], corners[k + 1]});
				mesh.materials.push_back(material);
			}
		} else if (!options.positionsOnly && len > 7 && std::string_view(q, 7) == "usemtl ") {
			std::string_view name(q + 7, len - 7);
			while (!name.empty() && (name.back() == '\r' || name.back() == ' ' || name.back() == '\t'))
				name.remove_suffix(1);
			if (obj.materialNames.empty())
				obj.materialNames.emplace_back();
			std::size_t found = 0;
			while (found < obj.materialNames.size() && obj.materialNames[found] != name)
				++found;
			if (found == obj.materialNames.size()) {
				if (found > 255) {
					log().error("readObj: {}: more than 255 materials", path.string());
					return std::nullopt;
				}
				obj.materialNames.emplace_back(name);
			}
			material = static_cast<uint8_t>(found);
		}
		p = lineEnd + 1;
	}

	for (const auto &t : mesh.triangles) {
		for (uint32_t v : t) {
			if (v >= mesh.positions.size()) {
				log().error("readObj: {}: face index {} beyond {} vertices", path.string(), v + 1,
					    mesh.positions.size());
				return std::nullopt;
			}
		}
	}
	obj.polygonFirstTriangle.push_back(static_cast<uint32_t>(mesh.triangles.size()));
	if (obj.materialNames.empty())
		obj.materialNames.emplace_back();
	return obj;
}

int writeObj(const std::filesystem::path &path, const Mesh &mesh, const std::vector<std::string> &materialNames)
{
	FILE *f = std::fopen(path.c_str(), "w");
	if (!f) {
		const int err = errno;
		log().error("writeObj: cannot create {}: {}", path.string(), std::strerror(err));
		return -err;
	}
	const bool colors = mesh.colors.size() == mesh.positions.size();
	for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
		const auto &v = mesh.positions[i];
		if (colors)
			std::fprintf(f, "v %.7g %.7g %.7g %.4g %.4g %.4g\n", v[0], v[1], v[2], mesh.colors[i][0],
				     mesh.colors[i][1], mesh.colors[i][2]);
		else
			std::fprintf(f, "v %.7g %.7g %.7g\n", v[0], v[1], v[2]);
	}
	const bool normals = mesh.normals.size() == mesh.positions.size();
	for (const auto &n : mesh.normals)
		std::fprintf(f, "vn %.5g %.5g %.5g\n", n[0], n[1], n[2]);
	const bool tagged = mesh.materials.size() == mesh.triangles.size() && !materialNames.empty();
	int current = -1;
	for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
		if (tagged && mesh.materials[t] != current) {
			current = mesh.materials[t];
			if (current < static_cast<int>(materialNames.size()) && !materialNames[current].empty())
				std::fprintf(f, "usemtl %s\n", materialNames[current].c_str());
		}
		const auto &tri = mesh.triangles[t];
		if (normals)
			std::fprintf(f, "f %u//%u %u//%u %u//%u\n", tri[0] + 1, tri[0] + 1, tri[1] + 1, tri[1] + 1,
				     tri[2] + 1, tri[2] + 1);
		else
			std::fprintf(f, "f %u %u %u\n", tri[0] + 1, tri[1] + 1, tri[2] + 1);
	}
	const bool failed = std::ferror(f) != 0;
	if (std::fclose(f) != 0 || failed) {
		log().error("writeObj: write error on {}", path.string());
		return -EIO;
	}
	return 0;
}

void computeVertexNormals(const std::vector<std::array<float, 3>> &positions,
			  const std::vector<std::array<uint32_t, 3>> &triangles,
			  std::vector<std::array<float, 3>> &normals)
{
	normals.assign(positions.size(), {0.0f, 0.0f, 0.0f});
	for (const auto &t : triangles) {
		const auto &a = positions[t[0]], &b = positions[t[1]], &c = positions[t[2]];
		const float ux = b[0] - a[0], uy = b[1] - a[1], uz = b[2] - a[2];
		const float vx = c[0] - a[0], vy = c[1] - a[1], vz = c[2] - a[2];
		/* The unnormalised cross product weighs each face by its area. */
		const std::array<float, 3> n{uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx};
		for (uint32_t v : t) {
			normals[v][0] += n[0];
			normals[v][1] += n[1];
			normals[v][2] += n[2];
		}
	}
	for (auto &n : normals) {
		const float len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
		if (len > 0.0f) {
			n[0] /= len;
			n[1] /= len;
			n[2] /= len;
		} else {
			n = {0.0f, 0.0f, 1.0f};
		}
	}
}

} /* namespace facekiosk::pipeline */
