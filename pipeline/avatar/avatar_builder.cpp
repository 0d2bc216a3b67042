/* From a neutral mesh, its landmarks and the control templates to an avatar (docs/avatars.md). */
#include "pipeline/avatar/avatar_builder.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>

#include <nlohmann/json.hpp>

#include "pipeline/assets/obj_io.h"
#include "pipeline/log.h"
#include "pipeline/render/materials.h"

namespace facekiosk::pipeline {

namespace {

/* 50 um, an eighth of a pixel at 1280x720 in the default framing: the global solve moves most of the
 * head by a few um, which costs mixing time and shows nothing. */
constexpr float kSparseThresholdM = 5e-5f;
constexpr int kThreads = 2; /* the kiosk and the build machine have two cores */

bool follows(uint8_t material)
{
	return material == static_cast<uint8_t>(Material::Teeth) || material == static_cast<uint8_t>(Material::Tongue) ||
	       material == static_cast<uint8_t>(Material::MouthInterior);
}

const char *methodName(DeformMethod m)
{
	return m == DeformMethod::Aoi ? "aoi" : "laplacian";
}

/* How far eyeLook* turns the eyeballs: about ARKit's range at weight 1. */
constexpr double kEyeLookUpDownRad = 25.0 * 3.14159265358979 / 180.0;
constexpr double kEyeLookInOutRad = 30.0 * 3.14159265358979 / 180.0;

struct Eyeball {
	int side = 0; /* 0: the subject's right (landmarks 36-41), 1: left (42-47) */
	std::array<double, 3> centre{};
	std::vector<uint32_t> vertices;
};

/*
 * Eyeballs: components without control points whose bounding box is about a cube and whose centre
 * lies within an eye's width of that eye's landmarks. Works for any mesh, with or without materials.
 */
std::vector<Eyeball> findEyeballs(const Mesh &mesh, const std::array<uint32_t, 68> &landmarks,
				  const std::vector<bool> &controlled, const std::vector<uint32_t> &componentRoot)
{
	const size_t n = mesh.positions.size();
	struct Box {
		std::array<double, 3> lo{1e30, 1e30, 1e30}, hi{-1e30, -1e30, -1e30};
		std::vector<uint32_t> vertices;
	};
	std::vector<int> boxOf(n, -1);
	std::vector<Box> boxes;
	for (size_t v = 0; v < n; ++v) {
		if (controlled[v])
			continue;
		uint32_t r = componentRoot[v];
		if (boxOf[r] < 0) {
			boxOf[r] = static_cast<int>(boxes.size());
			boxes.emplace_back();
		}
		Box &b = boxes[boxOf[r]];
		b.vertices.push_back(static_cast<uint32_t>(v));
		for (int k = 0; k < 3; ++k) {
			b.lo[k] = std::min(b.lo[k], static_cast<double>(mesh.positions[v][k]));
			b.hi[k] = std::max(b.hi[k], static_cast<double>(mesh.positions[v][k]));
		}
	}
	std::vector<Eyeball> eyes;
	for (int side = 0; side < 2; ++side) {
		std::array<double, 3> c{0, 0, 0};
		for (int i = 36 + 6 * side; i < 42 + 6 * side; ++i)
			for (int k = 0; k < 3; ++k)
				c[k] += mesh.positions[landmarks[i]][k] / 6.0;
		const auto &a = mesh.positions[landmarks[36 + 6 * side]], &b = mesh.positions[landmarks[39 + 6 * side]];
		const double width = std::hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
		for (Box &box : boxes) {
			if (box.vertices.size() < 8)
				continue;
			std::array<double, 3> ext, ctr;
			for (int k = 0; k < 3; ++k) {
				ext[k] = box.hi[k] - box.lo[k];
				ctr[k] = 0.5 * (box.hi[k] + box.lo[k]);
			}
			const double emax = std::max({ext[0], ext[1], ext[2]}), emin = std::min({ext[0], ext[1], ext[2]});
			const double dist = std::hypot(ctr[0] - c[0], ctr[1] - c[1], ctr[2] - c[2]);
			if (emin < 0.7 * emax || emax > 2.5 * width || dist > width)
				continue;
			eyes.push_back({side, ctr, box.vertices});
		}
	}
	return eyes;
}

/* The eyeball rotation of an eyeLook* shape: axis (mesh frame: x the subject's left, y up, z out) and angle. */
bool eyeLookRotation(const std::string &name, int side, std::array<double, 3> &axis, double &angle)
{
	const bool left = name.ends_with("_L");
	if (!name.starts_with("eyeLook") || (left ? 1 : 0) != side || (!left && !name.ends_with("_R")))
		return false;
	const double outward = side == 1 ? 1.0 : -1.0; /* the gaze turns towards +x for the left eye's Out */
	if (name.starts_with("eyeLookUp"))
		axis = {-1, 0, 0}, angle = kEyeLookUpDownRad;
	else if (name.starts_with("eyeLookDown"))
		axis = {1, 0, 0}, angle = kEyeLookUpDownRad;
	else if (name.starts_with("eyeLookOut"))
		axis = {0, outward, 0}, angle = kEyeLookInOutRad;
	else if (name.starts_with("eyeLookIn"))
		axis = {0, -outward, 0}, angle = kEyeLookInOutRad;
	else
		return false;
	return true;
}

/* Rodrigues: the displacement of p when turned by `angle` about `axis` (unit) through `centre`. */
std::array<float, 3> rotationDelta(const std::array<float, 3> &p, const std::array<double, 3> &centre,
				   const std::array<double, 3> &k, double angle)
{
	const double v[3] = {p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]};
	const double c = std::cos(angle), s = std::sin(angle), kv = k[0] * v[0] + k[1] * v[1] + k[2] * v[2];
	const double kx[3] = {k[1] * v[2] - k[2] * v[1], k[2] * v[0] - k[0] * v[2], k[0] * v[1] - k[1] * v[0]};
	std::array<float, 3> d;
	for (int i = 0; i < 3; ++i)
		d[i] = static_cast<float>(v[i] * c + kx[i] * s + k[i] * kv * (1 - c) - v[i]);
	return d;
}

} /* namespace */

std::optional<Avatar> buildAvatar(const Mesh &neutral, const std::array<uint32_t, 68> &landmarks,
				  const std::vector<ControlTemplate> &templates, const AvatarBuildOptions &options,
				  std::string *error)
{
	const size_t n = neutral.positions.size();
	for (size_t i = 0; i < landmarks.size(); ++i) {
		if (landmarks[i] >= n) {
			if (error)
				*error = "landmark " + std::to_string(i) + " is vertex " + std::to_string(landmarks[i]) +
					 ", out of range (the mesh has " + std::to_string(n) + " vertices)";
			return std::nullopt;
		}
	}
	auto gen = BlendshapeGenerator::create(neutral, landmarks, options.generator, error);
	if (!gen)
		return std::nullopt;

	/* Free components that follow (teeth, tongue, mouth parts off the controlled surface) move rigidly
	 * with the mean of the controlled vertices nearest their centroid. */
	std::vector<uint8_t> vertexMaterial(n, 0);
	for (size_t t = 0; t < neutral.materials.size() && t < neutral.triangles.size(); ++t)
		for (uint32_t v : neutral.triangles[t])
			vertexMaterial[v] = neutral.materials[t];
	const std::vector<bool> &controlled = gen->controlled();
	const std::vector<uint32_t> componentRoot = componentRoots(neutral);
	struct Follower {
		std::vector<uint32_t> vertices;
		std::vector<uint32_t> anchors;
	};
	std::vector<Follower> followers;
	{
		std::vector<int> compOf(n, -1);
		for (size_t v = 0; v < n; ++v) {
			if (controlled[v] || !follows(vertexMaterial[v]))
				continue;
			uint32_t root = componentRoot[v];
			if (compOf[root] < 0) {
				compOf[root] = static_cast<int>(followers.size());
				followers.emplace_back();
			}
			followers[compOf[root]].vertices.push_back(static_cast<uint32_t>(v));
		}
		constexpr size_t kAnchors = 16;
		for (Follower &f : followers) {
			std::array<double, 3> c{0, 0, 0};
			for (uint32_t v : f.vertices)
				for (int k = 0; k < 3; ++k)
					c[k] += neutral.positions[v][k] / static_cast<double>(f.vertices.size());
			std::vector<std::pair<double, uint32_t>> byDistance;
			for (size_t v = 0; v < n; ++v) {
				if (!controlled[v])
					continue;
				const auto &q = neutral.positions[v];
				byDistance.push_back({(q[0] - c[0]) * (q[0] - c[0]) + (q[1] - c[1]) * (q[1] - c[1]) + (q[2] - c[2]) * (q[2] - c[2]),
						      static_cast<uint32_t>(v)});
			}
			size_t k = std::min(kAnchors, byDistance.size());
			std::partial_sort(byDistance.begin(), byDistance.begin() + k, byDistance.end());
			for (size_t i = 0; i < k; ++i)
				f.anchors.push_back(byDistance[i].second);
		}
	}

	const std::vector<Eyeball> eyeballs = findEyeballs(neutral, landmarks, controlled, componentRoot);

	std::array<std::array<float, 3>, 68> lmPos;
	for (size_t i = 0; i < 68; ++i)
		lmPos[i] = neutral.positions[landmarks[i]];

	Avatar a;
	a.name = options.name;
	a.mesh = neutral;
	a.landmarks = landmarks;
	if (a.mesh.normals.size() != n)
		computeVertexNormals(a.mesh.positions, a.mesh.triangles, a.mesh.normals);
	if (a.mesh.colors.size() != n) {
		a.mesh.colors.resize(n);
		for (size_t v = 0; v < n; ++v)
			a.mesh.colors[v] = kMaterialLooks[vertexMaterial[v] < kMaterialLooks.size() ? vertexMaterial[v] : 0].baseRgb;
	}
	if (a.mesh.materials.size() != a.mesh.triangles.size())
		a.mesh.materials.assign(a.mesh.triangles.size(), static_cast<uint8_t>(Material::Skin));

	/* All shapes at once, on both cores, with the one factorisation. */
	std::vector<std::array<std::array<float, 3>, 68>> controls;
	for (const ControlTemplate &t : templates)
		controls.push_back(controlDisplacements(t, lmPos));
	std::vector<std::vector<std::array<float, 3>>> generated;
	if (gen->generateBatch(controls, generated, kThreads) < 0) {
		if (error)
			*error = "the blendshapes could not be generated";
		return std::nullopt;
	}
	for (size_t ti = 0; ti < templates.size(); ++ti) {
		const ControlTemplate &t = templates[ti];
		AvatarShape s;
		s.name = t.name;
		if (!t.moves.empty()) {
			std::vector<std::array<float, 3>> &deltas = generated[ti];
			for (const Follower &f : followers) {
				std::array<float, 3> mean{0, 0, 0};
				for (uint32_t c : f.anchors)
					for (int k = 0; k < 3; ++k)
						mean[k] += deltas[c][k] / static_cast<float>(f.anchors.size());
				for (uint32_t v : f.vertices)
					deltas[v] = mean;
			}
			for (const Eyeball &e : eyeballs) {
				std::array<double, 3> axis;
				double angle = 0;
				if (eyeLookRotation(t.name, e.side, axis, angle))
					for (uint32_t v : e.vertices)
						deltas[v] = rotationDelta(neutral.positions[v], e.centre, axis, angle);
			}
			for (size_t v = 0; v < n; ++v) {
				const auto &dv = deltas[v];
				if (std::fabs(dv[0]) > kSparseThresholdM || std::fabs(dv[1]) > kSparseThresholdM ||
				    std::fabs(dv[2]) > kSparseThresholdM) {
					s.vertices.push_back(static_cast<uint32_t>(v));
					s.deltasM.push_back(dv);
				}
			}
		}
		a.shapes.push_back(std::move(s));
	}
	nlohmann::ordered_json meta;
	meta["generator"] = "facekiosk avatar-build";
	meta["method"] = methodName(options.generator.method);
	meta["iterations"] = options.generator.iterations;
	meta["convergenceM"] = options.generator.convergenceM;
	meta["aoiPropagationSteps"] = options.generator.aoiPropagationSteps;
	meta["aoiControlWeight"] = options.generator.aoiControlWeight;
	meta["aoiScale"] = options.generator.aoiScale;
	meta["constraintWeight"] = options.generator.constraintWeight;
	meta["source"] = options.source;
	meta["units"] = "metres";
	a.metadataJson = meta.dump();
	return a;
}

std::optional<std::array<uint32_t, 68>> readLandmarkIndices(const std::filesystem::path &path, size_t vertexCount,
								  std::string *error)
{
	auto fail = [&](const std::string &problem) -> std::optional<std::array<uint32_t, 68>> {
		if (error)
			*error = path.string() + ": " + problem;
		return std::nullopt;
	};
	std::ifstream in(path);
	if (!in)
		return fail("cannot open the landmark file");
	nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
	if (j.is_discarded())
		return fail("not valid JSON");
	const nlohmann::json *list = &j;
	if (j.is_object()) {
		if (j.contains("landmarks"))
			list = &j["landmarks"];
		else if (j.contains("idx_to_landmark_verts"))
			list = &j["idx_to_landmark_verts"];
		else
			return fail("no \"landmarks\" (or ICT \"idx_to_landmark_verts\") array");
	}
	if (!list->is_array())
		return fail("the landmarks are not an array");
	if (list->size() != 68)
		return fail("expected 68 landmark vertex indices (iBUG order), found " + std::to_string(list->size()));
	std::array<uint32_t, 68> out{};
	for (size_t i = 0; i < 68; ++i) {
		const auto &e = (*list)[i];
		if (!e.is_number_integer() || e.get<int64_t>() < 0)
			return fail("landmark " + std::to_string(i) + " is not a vertex index");
		int64_t v = e.get<int64_t>();
		if (vertexCount > 0 && static_cast<uint64_t>(v) >= vertexCount)
			return fail("landmark " + std::to_string(i) + " is vertex " + std::to_string(v) +
				    ", out of range (the mesh has " + std::to_string(vertexCount) + " vertices)");
		out[i] = static_cast<uint32_t>(v);
	}
	return out;
}

} /* namespace facekiosk::pipeline */
