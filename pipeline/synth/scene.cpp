#include "pipeline/synth/scene.h"

#include <cerrno>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "pipeline/assets/obj_io.h"
#include "pipeline/avatar/default_avatars.h"
#include "pipeline/log.h"

namespace facekiosk::pipeline {

namespace {

constexpr double kPi = 3.14159265358979323846;
/* A hand's colour: a little darker and redder than the face so that it reads as something else. */
constexpr std::array<float, 3> kOccluderRgb{0.50f, 0.30f, 0.22f};

Mesh unitSphere(int rings, int segments)
{
	Mesh m;
	for (int r = 0; r <= rings; ++r) {
		const double theta = kPi * r / rings;
		for (int s = 0; s <= segments; ++s) {
			const double phi = 2.0 * kPi * s / segments;
			const std::array<float, 3> p{static_cast<float>(std::sin(theta) * std::cos(phi)),
						     static_cast<float>(std::cos(theta)),
						     static_cast<float>(std::sin(theta) * std::sin(phi))};
			m.positions.push_back(p);
			m.normals.push_back(p);
			m.colors.push_back(kOccluderRgb);
		}
	}
	const uint32_t stride = static_cast<uint32_t>(segments + 1);
	for (uint32_t r = 0; r < static_cast<uint32_t>(rings); ++r) {
		for (uint32_t s = 0; s < static_cast<uint32_t>(segments); ++s) {
			const uint32_t a = r * stride + s, b = a + stride;
			/* Counter-clockwise seen from outside. */
			m.triangles.push_back({a, a + 1, b});
			m.triangles.push_back({a + 1, b + 1, b});
			m.materials.push_back(static_cast<uint8_t>(Material::Skin));
			m.materials.push_back(static_cast<uint8_t>(Material::Skin));
		}
	}
	return m;
}

double smoothstep(double e0, double e1, double x)
{
	const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
	return t * t * (3.0 - 2.0 * t);
}

} /* namespace */

uint32_t synthTimestamp60MHz(const Scenario &scenario, int frame)
{
	return static_cast<uint32_t>(std::llround(frame * 60e6 / scenario.fps));
}

void applyIdentity(double identity, const std::array<float, 3> &noseTipM, std::vector<std::array<float, 3>> &positionsM)
{
	if (identity == 0.0)
		return;
	const double width = 1.0 + 0.08 * std::sin(1.0 * identity);
	const double height = 1.0 + 0.06 * std::sin(1.7 * identity + 0.3 * identity * identity);
	const double nose = 1.0 + 0.30 * std::sin(2.3 * identity);
	const double jaw = 1.0 + 0.10 * std::sin(3.1 * identity);
	const std::array<float, 3> &tip = noseTipM;
	const double noseBaseZ = tip[2] - 0.036;
	for (auto &p : positionsM) {
		double x = p[0], y = p[1], z = p[2];
		/* Nose: protrusion in front of 3.6 cm behind the tip, fading out 3 cm from the tip. */
		const double r = std::hypot(x - tip[0], y - tip[1]);
		const double wn = (1.0 - smoothstep(0.015, 0.03, r)) * smoothstep(noseBaseZ - 0.005, noseBaseZ + 0.005, z);
		z = noseBaseZ + (z - noseBaseZ) * (1.0 + (nose - 1.0) * wn);
		/* Jaw: wider or narrower below the mouth. */
		const double wj = smoothstep(-0.02, -0.08, y);
		x *= 1.0 + (jaw - 1.0) * wj;
		p = {static_cast<float>(x * width), static_cast<float>(y * height), static_cast<float>(z)};
	}
}

SceneRenderer::SceneRenderer(const Scenario &scenario, const IctFaceKit &head)
	: scenario_(scenario), head_(head), depthModel_(scenario.noise, kKinectColorIntrinsics)
{
}

SceneRenderer::~SceneRenderer() = default;

std::unique_ptr<SceneRenderer> SceneRenderer::create(const Scenario &scenario, const IctFaceKit &head)
{
	std::unique_ptr<SceneRenderer> s(new SceneRenderer(scenario, head));
	s->renderer_ = createRenderer(kKinectColorIntrinsics.width, kKinectColorIntrinsics.height);
	if (!s->renderer_)
		return nullptr;
	for (std::size_t i = 0; i < scenario.people.size(); ++i) {
		const int id = s->renderer_->addMesh(head.neutral);
		if (id < 0) {
			log().error("synth: cannot upload the head mesh: {}", id);
			return nullptr;
		}
		s->personMesh_.push_back(id);
	}
	s->sphereMesh_ = s->renderer_->addMesh(unitSphere(16, 24));
	if (s->sphereMesh_ < 0) {
		log().error("synth: cannot upload the occluder mesh: {}", s->sphereMesh_);
		return nullptr;
	}
	s->positions_.reserve(head.neutral.positions.size());
	s->normals_.reserve(head.neutral.positions.size());
	s->items_.reserve(scenario.people.size() + scenario.occluders.size());
	return s;
}

int SceneRenderer::render(int frame, SynthFrame &out)
{
	const CameraIntrinsics &cam = kKinectColorIntrinsics;
	const std::size_t pixels = static_cast<std::size_t>(cam.width) * cam.height;
	out.rgba.resize(pixels * 4);
	out.rgb.resize(pixels * 3);
	out.bayer.resize(pixels);
	out.depthM.resize(pixels);
	out.depth11.resize(pixels);

	const double tS = frame / scenario_.fps;
	items_.clear();
	for (std::size_t i = 0; i < scenario_.people.size(); ++i) {
		const ScenarioPerson &person = scenario_.people[i];
		if (!isPresent(person, tS))
			continue;
		const PersonState st = evaluate(person, tS);
		head_.mix(st.weights, positions_);
		applyIdentity(person.identity, head_.neutral.positions[head_.landmarkVertices[30]], positions_);
		computeVertexNormals(positions_, head_.neutral.triangles, normals_);
		int ret = renderer_->updateVertices(personMesh_[i], positions_, normals_);
		if (ret < 0) {
			log().error("synth: frame {}: cannot update person {}: {}", frame, person.id, ret);
			return ret;
		}
		items_.push_back({personMesh_[i], headToGlCamera(st.pose)});
	}
	for (const Occluder &o : scenario_.occluders) {
		if (tS < o.t0S || tS >= o.t1S)
			continue;
		const float r = static_cast<float>(o.rM);
		items_.push_back({sphereMesh_, {r, 0, 0, 0, 0, r, 0, 0, 0, 0, r, 0, static_cast<float>(o.xM),
						static_cast<float>(o.yM), static_cast<float>(-o.zM), 1}});
	}

	RenderParams params;
	params.camera = cam;
	params.lightIntensity = static_cast<float>(scenario_.lightIntensity);
	int ret = renderer_->render(params, items_, {out.rgba, out.depthM});
	if (ret < 0) {
		log().error("synth: frame {}: render failed: {}", frame, ret);
		return ret;
	}
	for (std::size_t i = 0; i < pixels; ++i) {
		out.rgb[3 * i + 0] = out.rgba[4 * i + 0];
		out.rgb[3 * i + 1] = out.rgba[4 * i + 1];
		out.rgb[3 * i + 2] = out.rgba[4 * i + 2];
	}
	/* What a Kinect delivers: the sensor's GRBG mosaic, demosaiced on the host. */
	bayerMosaicGrbg(out.rgb, out.bayer, cam.width, cam.height);
	bayerDemosaicGrbg(out.bayer, out.rgb, cam.width, cam.height);
	depthModel_.convert(out.depthM, out.depth11, scenario_.seed, static_cast<uint64_t>(frame));
	return 0;
}

void SceneRenderer::truth(int frame, std::vector<TruthRow> &rows) const
{
	rows.clear();
	const double tS = frame / scenario_.fps;
	for (const ScenarioPerson &person : scenario_.people) {
		if (!isPresent(person, tS))
			continue;
		const PersonState st = evaluate(person, tS);
		rows.push_back({frame, static_cast<int64_t>(synthTimestamp60MHz(scenario_, frame) / 60), person.id, st.pose,
				st.weights});
	}
}

std::unique_ptr<IctFaceKit> proceduralSynthHead()
{
	std::optional<Avatar> avatar = buildDefaultAvatar("ada");
	if (!avatar) {
		log().error("synth: cannot build the procedural head");
		return nullptr;
	}
	auto head = std::make_unique<IctFaceKit>();
	head->neutral = std::move(avatar->mesh);
	if (head->neutral.normals.size() != head->neutral.positions.size())
		computeVertexNormals(head->neutral.positions, head->neutral.triangles, head->neutral.normals);
	head->landmarkVertices = avatar->landmarks;
	for (AvatarShape &shape : avatar->shapes) {
		/* Shapes the generator does not make stay empty: their weights move nothing. */
		if (auto index = blendshapeIndex(shape.name))
			head->shapes[*index] = {std::move(shape.vertices), std::move(shape.deltasM)};
	}
	return head;
}

std::string truthCsvHeader()
{
	std::string h = "frame,timestamp_us,person,tx,ty,tz,yaw,pitch,roll";
	for (std::string_view name : kBlendshapeNames) {
		h += ',';
		h += name;
	}
	h += '\n';
	return h;
}

std::string truthCsvRow(const TruthRow &row)
{
	char buf[256];
	std::snprintf(buf, sizeof(buf), "%d,%lld,%d,%.6f,%.6f,%.6f,%.4f,%.4f,%.4f", row.frame,
		      static_cast<long long>(row.timestampUs), row.person, row.pose.xM, row.pose.yM, row.pose.zM,
		      row.pose.yawDeg, row.pose.pitchDeg, row.pose.rollDeg);
	std::string line = buf;
	for (float w : row.weights) {
		std::snprintf(buf, sizeof(buf), ",%.5f", static_cast<double>(w));
		line += buf;
	}
	line += '\n';
	return line;
}

} /* namespace facekiosk::pipeline */
