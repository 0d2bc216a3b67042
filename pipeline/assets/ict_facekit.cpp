#include "pipeline/assets/ict_facekit.h"

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "pipeline/assets/obj_io.h"
#include "pipeline/log.h"

extern char **environ;

namespace facekiosk::pipeline {

/* From the archive's README.md ("Face Model Topology"; the eyeballs split into sclera and iris by
 * "Eyeball Details"). The polygon ranges give the triangle materials, the vertex ranges the colours. */
const std::array<IctSubMesh, 16> kIctSubMeshes = {{
	{"Face", 0, 9409, 0, 9230, Material::Skin, false},
	{"Head and Neck", 9409, 1839, 9230, 1914, Material::Skin, false},
	{"Mouth socket", 11248, 2046, 11144, 2082, Material::MouthInterior, false},
	{"Eye socket left", 13294, 384, 13226, 404, Material::MouthInterior, false},
	{"Eye socket right", 13678, 384, 13630, 404, Material::MouthInterior, false},
	{"Gums and tongue", 14062, 2977, 14034, 2972, Material::Tongue, false},
	{"Teeth", 17039, 4412, 17006, 4490, Material::Teeth, false},
	{"Sclera left", 21451, 770, 21496, 800, Material::EyeWhite, false},
	{"Iris left", 22221, 800, 22296, 798, Material::Iris, false},
	{"Sclera right", 23021, 770, 23094, 800, Material::EyeWhite, false},
	{"Iris right", 23791, 800, 23894, 798, Material::Iris, false},
	{"Lacrimal fluid", 24591, 408, 24692, 326, Material::EyeWhite, true},
	{"Eye blend", 24999, 48, 25018, 30, Material::Skin, true},
	{"Eye occlusion", 25047, 304, 25048, 256, Material::Skin, true},
	{"Eyelashes left", 25351, 684, 25304, 540, Material::Eyelash, false},
	{"Eyelashes right", 26035, 684, 25844, 540, Material::Eyelash, false},
}};

namespace {

constexpr uint32_t kIctVertexCount = 26719;
constexpr uint32_t kIctPolygonCount = 26384;
constexpr const char *kExtractedDirName = "ict-facekit";

std::string envOr(const char *name)
{
	const char *v = std::getenv(name);
	return v && *v ? std::string(v) : std::string();
}

/* The stamp identifies the archive an extraction came from; a changed archive is extracted again. */
std::string archiveStamp(const std::filesystem::path &archive)
{
	std::error_code ec;
	const auto size = std::filesystem::file_size(archive, ec);
	if (ec)
		return {};
	const auto mtime = std::filesystem::last_write_time(archive, ec);
	if (ec)
		return {};
	return std::to_string(size) + " " + std::to_string(mtime.time_since_epoch().count()) + "\n";
}

std::string readText(const std::filesystem::path &path)
{
	std::ifstream in(path, std::ios::binary);
	return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

/* The files the loader reads, each non-empty: the extraction is complete. */
bool extractionComplete(const std::filesystem::path &modelDir)
{
	std::error_code ec;
	auto nonEmpty = [&](const std::filesystem::path &p) { return std::filesystem::file_size(p, ec) > 0 && !ec; };
	if (!nonEmpty(modelDir / "generic_neutral_mesh.obj") || !nonEmpty(modelDir / "vertex_indices.json"))
		return false;
	for (std::string_view name : kBlendshapeNames) {
		if (!nonEmpty(modelDir / (std::string(name) + ".obj")))
			return false;
	}
	return true;
}

int runTar(const std::filesystem::path &archive, const std::filesystem::path &into)
{
	const std::string a = archive.string(), d = into.string();
	const char *argv[] = {"tar", "-xJf", a.c_str(), "-C", d.c_str(), nullptr};
	pid_t pid;
	const int err = posix_spawnp(&pid, "tar", nullptr, nullptr, const_cast<char *const *>(argv), environ);
	if (err) {
		log().error("ICT-FaceKit: cannot run tar: {}", std::strerror(err));
		return -err;
	}
	int status = 0;
	while (waitpid(pid, &status, 0) < 0) {
		if (errno != EINTR)
			return -errno;
	}
	if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
		log().error("ICT-FaceKit: tar -xJf {} failed (status {})", a, status);
		return -EIO;
	}
	return 0;
}

/* Paint the face: lips inside the outer lip contour, brows as a band under the brow landmarks. */
void paintFace(IctFaceKit &kit)
{
	Mesh &mesh = kit.neutral;
	auto lm = [&](int i) { return mesh.positions[kit.landmarkVertices[i]]; };
	auto insidePolygon = [&](float x, float y, int first, int last) {
		bool in = false;
		for (int i = first, j = last; i <= last; j = i++) {
			const auto a = lm(i), b = lm(j);
			if ((a[1] > y) != (b[1] > y) && x < (b[0] - a[0]) * (y - a[1]) / (b[1] - a[1]) + a[0])
				in = !in;
		}
		return in;
	};
	const float lipFrontZ = lm(48)[2] - 0.012f;
	const auto &skin = kMaterialLooks[static_cast<std::size_t>(Material::Skin)].baseRgb;
	const auto &lips = kMaterialLooks[static_cast<std::size_t>(Material::Lips)].baseRgb;
	const auto &brow = kMaterialLooks[static_cast<std::size_t>(Material::Brow)].baseRgb;
	std::vector<Material> painted(mesh.positions.size(), Material::Count);

	for (uint32_t v = 0; v < kIctSubMeshes[0].vertexCount; ++v) {
		const auto &p = mesh.positions[v];
		if (p[2] > lipFrontZ && insidePolygon(p[0], p[1], 48, 59)) {
			painted[v] = Material::Lips;
			continue;
		}
		/* Brow: within 6 mm below to 1.5 mm above the brow polyline (iBUG marks its upper edge). */
		for (int side = 0; side < 2 && painted[v] == Material::Count; ++side) {
			const int first = side ? 22 : 17;
			for (int i = first; i < first + 4; ++i) {
				const auto a = lm(i), b = lm(i + 1);
				if (p[2] < a[2] - 0.02f || (p[0] - a[0]) * (p[0] - b[0]) > 0.0f)
					continue;
				const float s = (p[0] - a[0]) / (b[0] - a[0]);
				const float dy = p[1] - (a[1] + s * (b[1] - a[1]));
				if (dy < 0.0015f && dy > -0.006f) {
					painted[v] = Material::Brow;
					break;
				}
			}
		}
	}
	/*
	 * ICT's sclera mesh carries the cornea, which covers the iris mesh and is transparent in ICT's shaders
	 * but opaque here: paint the iris and pupil on its front.
	 */
	for (std::size_t s : {std::size_t{7}, std::size_t{9}}) {
		const IctSubMesh &sclera = kIctSubMeshes[s], &iris = kIctSubMeshes[s + 1];
		std::array<double, 3> c{};
		for (uint32_t v = iris.firstVertex; v < iris.firstVertex + iris.vertexCount; ++v)
			for (int k = 0; k < 3; ++k)
				c[k] += mesh.positions[v][k] / iris.vertexCount;
		for (uint32_t v = sclera.firstVertex; v < sclera.firstVertex + sclera.vertexCount; ++v) {
			const auto &p = mesh.positions[v];
			const double r = std::hypot(p[0] - c[0], p[1] - c[1]);
			if (p[2] < c[2] || r > 0.0058)
				continue;
			painted[v] = r < 0.0022 ? Material::Pupil : Material::Iris;
		}
	}
	/* The tongue and gums darker than ICT's pink: an open mouth must read as dark (FACE_DATA.md §4). */
	for (uint32_t v = kIctSubMeshes[5].firstVertex; v < kIctSubMeshes[5].firstVertex + kIctSubMeshes[5].vertexCount; ++v)
		mesh.colors[v] = {0.20f, 0.05f, 0.05f};
	for (uint32_t v = 0; v < mesh.positions.size(); ++v) {
		if (painted[v] == Material::Iris || painted[v] == Material::Pupil)
			mesh.colors[v] = kMaterialLooks[static_cast<std::size_t>(painted[v])].baseRgb;
		else if (painted[v] == Material::Lips)
			mesh.colors[v] = lips;
		else if (painted[v] == Material::Brow)
			mesh.colors[v] = brow;
		else if (v < kIctSubMeshes[0].vertexCount)
			mesh.colors[v] = skin;
	}
	for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
		const auto &tri = mesh.triangles[t];
		const Material m = painted[tri[0]];
		if (m != Material::Count && painted[tri[1]] == m && painted[tri[2]] == m)
			mesh.materials[t] = static_cast<uint8_t>(m);
	}
}

} /* namespace */

std::filesystem::path facekioskCacheDir()
{
	if (std::string d = envOr("FACEKIOSK_CACHE_DIR"); !d.empty())
		return d;
	if (std::string d = envOr("XDG_CACHE_HOME"); !d.empty())
		return std::filesystem::path(d) / "facekiosk";
	if (std::string d = envOr("HOME"); !d.empty())
		return std::filesystem::path(d) / ".cache" / "facekiosk";
	return "/tmp/facekiosk-cache";
}

std::filesystem::path ictArchivePath(const std::filesystem::path &sharedDir)
{
	return sharedDir / "data" / "ict-facekit" / "ICT-FaceKit_subset.tar.xz";
}

std::optional<std::filesystem::path> extractIctFaceKit(const std::filesystem::path &archive,
						       const std::filesystem::path &cacheDir)
{
	const std::string stamp = archiveStamp(archive);
	if (stamp.empty()) {
		log().error("ICT-FaceKit: archive {} not found", archive.string());
		return std::nullopt;
	}
	const std::filesystem::path target = cacheDir / kExtractedDirName;
	const std::filesystem::path modelDir = target / "ICT-FaceKit" / "FaceXModel";
	if (readText(target / "STAMP") == stamp && extractionComplete(modelDir))
		return modelDir;

	std::error_code ec;
	std::filesystem::create_directories(cacheDir, ec);
	/* Extract beside the target, then rename: a racing process sees either nothing or all of it. */
	const std::filesystem::path tmp = cacheDir / (std::string(kExtractedDirName) + ".tmp-" + std::to_string(getpid()));
	std::filesystem::remove_all(tmp, ec);
	if (!std::filesystem::create_directories(tmp, ec)) {
		log().error("ICT-FaceKit: cannot create {}: {}", tmp.string(), ec.message());
		return std::nullopt;
	}
	log().info("ICT-FaceKit: extracting {} into {}", archive.string(), target.string());
	if (runTar(archive, tmp) < 0 || !extractionComplete(tmp / "ICT-FaceKit" / "FaceXModel")) {
		log().error("ICT-FaceKit: extraction of {} incomplete", archive.string());
		std::filesystem::remove_all(tmp, ec);
		return std::nullopt;
	}
	std::ofstream(tmp / "STAMP") << stamp;
	const std::filesystem::path old = cacheDir / (std::string(kExtractedDirName) + ".old-" + std::to_string(getpid()));
	std::filesystem::rename(target, old, ec); /* a stale extraction, if any */
	std::filesystem::rename(tmp, target, ec);
	std::filesystem::remove_all(old, ec);
	if (ec) {
		/* Another process won the race: use its extraction if it is complete. */
		std::filesystem::remove_all(tmp, ec);
		if (!extractionComplete(modelDir)) {
			log().error("ICT-FaceKit: cannot install the extraction into {}", target.string());
			return std::nullopt;
		}
	}
	return modelDir;
}

std::vector<std::array<float, 3>> IctFaceKit::denseDelta(std::size_t shape) const
{
	std::vector<std::array<float, 3>> dense(neutral.positions.size(), {0.0f, 0.0f, 0.0f});
	const SparseDelta &d = shapes[shape];
	for (std::size_t k = 0; k < d.vertices.size(); ++k)
		dense[d.vertices[k]] = d.deltasM[k];
	return dense;
}

void IctFaceKit::mix(const BlendshapeWeights &weights, std::vector<std::array<float, 3>> &positions) const
{
	positions.resize(neutral.positions.size());
	std::copy(neutral.positions.begin(), neutral.positions.end(), positions.begin());
	for (std::size_t s = 0; s < kBlendshapeCount; ++s) {
		const float w = weights[s];
		if (w == 0.0f)
			continue;
		const SparseDelta &d = shapes[s];
		for (std::size_t k = 0; k < d.vertices.size(); ++k) {
			auto &p = positions[d.vertices[k]];
			p[0] += w * d.deltasM[k][0];
			p[1] += w * d.deltasM[k][1];
			p[2] += w * d.deltasM[k][2];
		}
	}
}

std::unique_ptr<IctFaceKit> loadIctFaceKit(const std::filesystem::path &path)
{
	std::filesystem::path modelDir = path;
	if (path.string().ends_with(".tar.xz")) {
		auto extracted = extractIctFaceKit(path);
		if (!extracted)
			return nullptr;
		modelDir = *extracted;
	}

	auto obj = readObj(modelDir / "generic_neutral_mesh.obj", {.scale = 0.01f});
	if (!obj)
		return nullptr;
	if (obj->mesh.positions.size() != kIctVertexCount || obj->polygonFirstTriangle.size() != kIctPolygonCount + 1) {
		log().error("ICT-FaceKit: {} has {} vertices and {} polygons, expected {} and {}", modelDir.string(),
			    obj->mesh.positions.size(), obj->polygonFirstTriangle.size() - 1, kIctVertexCount,
			    kIctPolygonCount);
		return nullptr;
	}

	auto kit = std::make_unique<IctFaceKit>();
	kit->modelDir = modelDir;
	Mesh &mesh = kit->neutral;
	mesh.positions = std::move(obj->mesh.positions);
	kit->vertexSubMesh.assign(mesh.positions.size(), 0);
	mesh.colors.assign(mesh.positions.size(), {0.0f, 0.0f, 0.0f});
	for (std::size_t s = 0; s < kIctSubMeshes.size(); ++s) {
		const IctSubMesh &sub = kIctSubMeshes[s];
		const auto &look = kMaterialLooks[static_cast<std::size_t>(sub.material)];
		for (uint32_t v = sub.firstVertex; v < sub.firstVertex + sub.vertexCount; ++v) {
			kit->vertexSubMesh[v] = static_cast<uint8_t>(s);
			mesh.colors[v] = look.baseRgb;
		}
		if (sub.overlay)
			continue;
		const uint32_t t0 = obj->polygonFirstTriangle[sub.firstPolygon];
		const uint32_t t1 = obj->polygonFirstTriangle[sub.firstPolygon + sub.polygonCount];
		for (uint32_t t = t0; t < t1; ++t) {
			mesh.triangles.push_back(obj->mesh.triangles[t]);
			mesh.materials.push_back(static_cast<uint8_t>(sub.material));
		}
	}

	/* Landmarks. */
	std::ifstream in(modelDir / "vertex_indices.json");
	const nlohmann::json indices = nlohmann::json::parse(in, nullptr, false);
	if (indices.is_discarded() || !indices.contains("idx_to_landmark_verts") ||
	    !indices["idx_to_landmark_verts"].is_array() || indices["idx_to_landmark_verts"].size() != 68) {
		log().error("ICT-FaceKit: {}/vertex_indices.json lacks 68 idx_to_landmark_verts", modelDir.string());
		return nullptr;
	}
	for (std::size_t i = 0; i < 68; ++i) {
		const auto &v = indices["idx_to_landmark_verts"][i];
		if (!v.is_number_unsigned() || v.get<uint32_t>() >= kIctVertexCount) {
			log().error("ICT-FaceKit: landmark {} has a bad vertex id", i);
			return nullptr;
		}
		kit->landmarkVertices[i] = v.get<uint32_t>();
	}
	paintFace(*kit);

	/* Expression shapes, stored as sparse deltas. */
	for (std::size_t s = 0; s < kBlendshapeCount; ++s) {
		const std::filesystem::path file = modelDir / (std::string(kBlendshapeNames[s]) + ".obj");
		auto shape = readObj(file, {.scale = 0.01f, .positionsOnly = true});
		if (!shape)
			return nullptr;
		if (shape->mesh.positions.size() != kIctVertexCount) {
			log().error("ICT-FaceKit: {} has {} vertices, expected {}", file.string(),
				    shape->mesh.positions.size(), kIctVertexCount);
			return nullptr;
		}
		SparseDelta &d = kit->shapes[s];
		for (uint32_t v = 0; v < kIctVertexCount; ++v) {
			const auto &a = shape->mesh.positions[v], &b = mesh.positions[v];
			const std::array<float, 3> delta{a[0] - b[0], a[1] - b[1], a[2] - b[2]};
			if (std::fabs(delta[0]) + std::fabs(delta[1]) + std::fabs(delta[2]) > 1e-7f) {
				d.vertices.push_back(v);
				d.deltasM.push_back(delta);
			}
		}
	}
	computeVertexNormals(mesh.positions, mesh.triangles, mesh.normals);
	return kit;
}

} /* namespace facekiosk::pipeline */
