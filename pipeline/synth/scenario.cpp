#include "pipeline/synth/scenario.h"

#include <cmath>
#include <fstream>
#include <initializer_list>
#include <iterator>
#include <string_view>

#include <nlohmann/json.hpp>

namespace facekiosk::pipeline {

namespace {

using Json = nlohmann::json;

/* Walks a JSON object, checks types and ranges, and records the first error with the key's path. */
class Reader
{
public:
	explicit Reader(std::string &error) : error_(error) {}

	bool failed() const { return !error_.empty(); }

	bool fail(const std::string &path, const std::string &what)
	{
		if (error_.empty())
			error_ = path + ": " + what;
		return false;
	}

	bool object(const Json &j, const std::string &path, std::initializer_list<std::string_view> keys)
	{
		if (!j.is_object())
			return fail(path.empty() ? "(top level)" : path, "expected an object");
		for (auto it = j.begin(); it != j.end(); ++it) {
			bool known = false;
			for (std::string_view k : keys)
				known = known || k == it.key();
			if (!known)
				return fail(join(path, it.key()), "unknown key");
		}
		return true;
	}

	/* An optional number within [lo, hi]; `value` keeps its default when the key is absent. */
	bool number(const Json &j, const std::string &path, const char *key, double &value, double lo, double hi,
		    bool required = false)
	{
		if (!j.contains(key))
			return required ? fail(join(path, key), "missing (required)") : true;
		const Json &v = j[key];
		if (!v.is_number())
			return fail(join(path, key), "expected a number");
		const double d = v.get<double>();
		if (!std::isfinite(d) || d < lo || d > hi)
			return fail(join(path, key), "out of range [" + fmt(lo) + ", " + fmt(hi) + "]: " + fmt(d));
		value = d;
		return true;
	}

	static std::string join(const std::string &path, const std::string &key)
	{
		return path.empty() ? key : path + "." + key;
	}

	static std::string fmt(double d)
	{
		std::string s = std::to_string(d);
		while (s.size() > 1 && s.back() == '0')
			s.pop_back();
		if (!s.empty() && s.back() == '.')
			s.pop_back();
		return s;
	}

private:
	std::string &error_;
};

constexpr double kBig = 1e9;

bool parseKeyframe(Reader &r, const Json &j, const std::string &path, Keyframe &kf)
{
	if (!r.object(j, path, {"t", "pose", "weights"}) || !r.number(j, path, "t", kf.tS, 0, kBig, true))
		return false;
	if (j.contains("pose")) {
		const Json &pose = j["pose"];
		const std::string pp = path + ".pose";
		if (!r.object(pose, pp, {"x", "y", "z", "yaw", "pitch", "roll"}))
			return false;
		static constexpr std::array<double, kPoseChannels> lo = {-10, -10, 0.05, -180, -90, -180};
		static constexpr std::array<double, kPoseChannels> hi = {10, 10, 20, 180, 90, 180};
		for (int c = 0; c < kPoseChannels; ++c) {
			if (!pose.contains(kPoseChannelNames[c]))
				continue;
			double v = 0;
			if (!r.number(pose, pp, kPoseChannelNames[c], v, lo[c], hi[c]))
				return false;
			kf.pose[c] = v;
		}
	}
	if (j.contains("weights")) {
		const Json &w = j["weights"];
		const std::string wp = path + ".weights";
		if (!w.is_object())
			return r.fail(wp, "expected an object");
		for (auto it = w.begin(); it != w.end(); ++it) {
			const auto index = blendshapeIndex(it.key());
			if (!index)
				return r.fail(wp + "." + it.key(), "unknown blendshape (names as in pipeline/blendshapes.h)");
			double v = 0;
			if (!r.number(w, wp, it.key().c_str(), v, 0, 1))
				return false;
			kf.weights[*index] = v;
		}
	}
	return true;
}

bool parsePerson(Reader &r, const Json &j, const std::string &path, double durationS, ScenarioPerson &p)
{
	if (!r.object(j, path, {"id", "identity", "enter_s", "leave_s", "keyframes"}))
		return false;
	if (!j.contains("id"))
		return r.fail(path + ".id", "missing (required)");
	if (!j["id"].is_number_integer() || j["id"].get<int64_t>() < 0 || j["id"].get<int64_t>() > 1000000)
		return r.fail(path + ".id", "expected an integer in [0, 1000000]");
	p.id = j["id"].get<int>();
	p.leaveS = durationS;
	if (!r.number(j, path, "identity", p.identity, -kBig, kBig) || !r.number(j, path, "enter_s", p.enterS, 0, kBig) ||
	    !r.number(j, path, "leave_s", p.leaveS, 0, kBig))
		return false;
	if (p.leaveS < p.enterS)
		return r.fail(path + ".leave_s", "before enter_s");
	if (!j.contains("keyframes") || !j["keyframes"].is_array() || j["keyframes"].empty())
		return r.fail(path + ".keyframes", "expected a non-empty array");
	const Json &kfs = j["keyframes"];
	for (std::size_t k = 0; k < kfs.size(); ++k) {
		Keyframe kf;
		const std::string kp = path + ".keyframes[" + std::to_string(k) + "]";
		if (!parseKeyframe(r, kfs[k], kp, kf))
			return false;
		if (!p.keyframes.empty() && kf.tS < p.keyframes.back().tS)
			return r.fail(kp + ".t", "keyframes must be in time order");
		p.keyframes.push_back(kf);
	}
	return true;
}

bool parseNoise(Reader &r, const Json &j, DepthNoise &n)
{
	const std::string path = "depth";
	if (!r.object(j, path, {"sigma_raw", "shadows", "baseline_m", "edge_dropout", "edge_jump_m", "speckle_dropout"}))
		return false;
	if (j.contains("shadows")) {
		if (!j["shadows"].is_boolean())
			return r.fail("depth.shadows", "expected true or false");
		n.shadows = j["shadows"].get<bool>();
	}
	return r.number(j, path, "sigma_raw", n.sigmaRaw, 0, 100) && r.number(j, path, "baseline_m", n.baselineM, 0, 1) &&
	       r.number(j, path, "edge_dropout", n.edgeDropout, 0, 1) &&
	       r.number(j, path, "edge_jump_m", n.edgeJumpM, 0.001, 10) &&
	       r.number(j, path, "speckle_dropout", n.speckleDropout, 0, 1);
}

/* Linear interpolation over the keyframes that set channel `get`; `before` is used before the first. */
template<typename Get>
double channelAt(const std::vector<Keyframe> &kfs, double tS, Get get, std::optional<double> before)
{
	const Keyframe *prev = nullptr;
	for (const Keyframe &kf : kfs) {
		const std::optional<double> v = get(kf);
		if (!v)
			continue;
		if (kf.tS > tS) {
			if (!prev)
				return before ? *before : *v;
			const double span = kf.tS - prev->tS;
			const double a = span > 0 ? (tS - prev->tS) / span : 1.0;
			return *get(*prev) + a * (*v - *get(*prev));
		}
		prev = &kf;
	}
	return prev ? *get(*prev) : (before ? *before : 0.0);
}

} /* namespace */

int Scenario::frameCount() const
{
	return static_cast<int>(std::lround(durationS * fps));
}

std::optional<Scenario> parseScenario(const std::string &jsonText, std::string &error)
{
	error.clear();
	const Json j = Json::parse(jsonText, nullptr, false);
	if (j.is_discarded()) {
		error = "(top level): not valid JSON";
		return std::nullopt;
	}
	Reader r(error);
	Scenario s;
	if (!r.object(j, "", {"seed", "duration_s", "fps", "people", "occluders", "lighting", "head", "depth"}))
		return std::nullopt;
	if (j.contains("seed")) {
		if (!j["seed"].is_number_integer() || j["seed"].get<int64_t>() < 0) {
			r.fail("seed", "expected a non-negative integer");
			return std::nullopt;
		}
		s.seed = j["seed"].get<uint64_t>();
	}
	if (!r.number(j, "", "duration_s", s.durationS, 1e-3, 3600, true) || !r.number(j, "", "fps", s.fps, 1, 120))
		return std::nullopt;
	if (j.contains("head")) {
		const Json &h = j["head"];
		if (h == "ict")
			s.head = HeadSource::Ict;
		else if (h == "procedural")
			s.head = HeadSource::Procedural;
		else if (h == "auto")
			s.head = HeadSource::Auto;
		else {
			r.fail("head", "expected \"ict\", \"procedural\" or \"auto\"");
			return std::nullopt;
		}
	}
	if (j.contains("people")) {
		if (!j["people"].is_array()) {
			r.fail("people", "expected an array");
			return std::nullopt;
		}
		for (std::size_t i = 0; i < j["people"].size(); ++i) {
			ScenarioPerson p;
			const std::string path = "people[" + std::to_string(i) + "]";
			if (!parsePerson(r, j["people"][i], path, s.durationS, p))
				return std::nullopt;
			for (const ScenarioPerson &other : s.people) {
				if (other.id == p.id) {
					r.fail(path + ".id", "duplicate id " + std::to_string(p.id));
					return std::nullopt;
				}
			}
			s.people.push_back(std::move(p));
		}
	}
	if (j.contains("occluders")) {
		if (!j["occluders"].is_array()) {
			r.fail("occluders", "expected an array");
			return std::nullopt;
		}
		for (std::size_t i = 0; i < j["occluders"].size(); ++i) {
			const Json &o = j["occluders"][i];
			const std::string path = "occluders[" + std::to_string(i) + "]";
			Occluder occ;
			occ.t1S = s.durationS;
			if (!r.object(o, path, {"t0", "t1", "x", "y", "z", "r"}) || !r.number(o, path, "t0", occ.t0S, 0, kBig) ||
			    !r.number(o, path, "t1", occ.t1S, 0, kBig) || !r.number(o, path, "x", occ.xM, -10, 10) ||
			    !r.number(o, path, "y", occ.yM, -10, 10) || !r.number(o, path, "z", occ.zM, 0.05, 20) ||
			    !r.number(o, path, "r", occ.rM, 0.001, 2))
				return std::nullopt;
			if (occ.t1S < occ.t0S) {
				r.fail(path + ".t1", "before t0");
				return std::nullopt;
			}
			s.occluders.push_back(occ);
		}
	}
	if (j.contains("lighting")) {
		const Json &l = j["lighting"];
		if (!r.object(l, "lighting", {"intensity"}) || !r.number(l, "lighting", "intensity", s.lightIntensity, 0, 10))
			return std::nullopt;
	}
	if (j.contains("depth") && !parseNoise(r, j["depth"], s.noise))
		return std::nullopt;
	return s;
}

std::optional<Scenario> loadScenario(const std::string &path, std::string &error)
{
	std::ifstream in(path, std::ios::binary);
	if (!in) {
		error = path + ": cannot read";
		return std::nullopt;
	}
	const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
	auto s = parseScenario(text, error);
	if (!s)
		error = path + ": " + error;
	return s;
}

std::array<double, 9> headRotation(const HeadPose &pose)
{
	constexpr double kDeg = 3.14159265358979323846 / 180.0;
	const double cy = std::cos(pose.yawDeg * kDeg), sy = std::sin(pose.yawDeg * kDeg);
	const double cp = std::cos(-pose.pitchDeg * kDeg), sp = std::sin(-pose.pitchDeg * kDeg);
	const double cr = std::cos(-pose.rollDeg * kDeg), sr = std::sin(-pose.rollDeg * kDeg);
	/* Ry * Rx * Rz, then the last row negated (M0). */
	const std::array<double, 9> r = {
		cy * cr + sy * sp * sr, -cy * sr + sy * sp * cr, sy * cp,
		cp * sr, cp * cr, -sp,
		-sy * cr + cy * sp * sr, sy * sr + cy * sp * cr, cy * cp,
	};
	return {r[0], r[1], r[2], r[3], r[4], r[5], -r[6], -r[7], -r[8]};
}

std::array<float, 16> headToGlCamera(const HeadPose &pose)
{
	/* GL camera = scenario camera with z negated, which undoes M0's reflection. */
	const std::array<double, 9> r = headRotation(pose);
	std::array<float, 16> m{};
	for (int row = 0; row < 3; ++row) {
		const double sign = row == 2 ? -1.0 : 1.0;
		for (int col = 0; col < 3; ++col)
			m[col * 4 + row] = static_cast<float>(sign * r[row * 3 + col]);
	}
	m[12] = static_cast<float>(pose.xM);
	m[13] = static_cast<float>(pose.yM);
	m[14] = static_cast<float>(-pose.zM);
	m[15] = 1.0f;
	return m;
}

bool isPresent(const ScenarioPerson &person, double tS)
{
	return tS >= person.enterS && tS < person.leaveS;
}

PersonState evaluate(const ScenarioPerson &person, double tS)
{
	PersonState st;
	std::array<double, kPoseChannels> pose{};
	for (int c = 0; c < kPoseChannels; ++c)
		pose[c] = channelAt(person.keyframes, tS, [c](const Keyframe &k) { return k.pose[c]; },
				    std::nullopt);
	/* channelAt returns 0 for a channel no keyframe sets; that is the default only for some channels. */
	for (int c = 0; c < kPoseChannels; ++c) {
		bool set = false;
		for (const Keyframe &k : person.keyframes)
			set = set || k.pose[c].has_value();
		if (!set)
			pose[c] = kDefaultPose[c];
	}
	st.pose = {pose[kPoseX], pose[kPoseY], pose[kPoseZ], pose[kPoseYaw], pose[kPosePitch], pose[kPoseRoll]};
	for (std::size_t s = 0; s < kBlendshapeCount; ++s)
		st.weights[s] = static_cast<float>(
			channelAt(person.keyframes, tS, [s](const Keyframe &k) { return k.weights[s]; }, 0.0));
	return st;
}

} /* namespace facekiosk::pipeline */
