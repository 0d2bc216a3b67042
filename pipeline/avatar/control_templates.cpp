/*
 * The project's control-point displacement templates: for each ARKit/ICT channel, how the iBUG-68
 * landmarks move, in units of the outer-eye-corner distance. Authored here by hand from the FACS
 * descriptions of each action (docs/avatars.md, "Templates"); _R and the Right shapes are mirrors
 * of _L and the Left ones.
 */
#include "pipeline/avatar/control_templates.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <map>

#include <nlohmann/json.hpp>

#include "pipeline/log.h"

namespace facekiosk::pipeline {

namespace {

struct M {
	int lm;
	float dx, dy, dz;
};

ControlTemplate shape(const char *name, std::initializer_list<M> moves)
{
	ControlTemplate t{name, {}};
	for (const M &m : moves)
		t.moves.push_back({m.lm, {m.dx, m.dy, m.dz}, -1, 0.0f});
	return t;
}

/* Jaw-driven shapes: the chin moves fully, the jaw line less towards the ears, the lower lip with it. */
ControlTemplate jaw(const char *name, float dx, float dy, float dz)
{
	ControlTemplate t{name, {}};
	for (int i = 2; i <= 14; ++i) {
		float w = std::pow(std::max(0.0f, std::sin(3.14159265f * (i - 2) / 12.0f)), 0.8f);
		t.moves.push_back({i, {dx * w, dy * w, dz * w}, -1, 0.0f});
	}
	for (int i : {55, 56, 57, 58, 59, 65, 66, 67}) {
		float w = (i == 55 || i == 59) ? 0.9f : 1.0f;
		t.moves.push_back({i, {dx * w, dy * w, dz * w * 0.8f}, -1, 0.0f});
	}
	for (int i : {48, 54, 60, 64})
		t.moves.push_back({i, {dx * 0.6f, dy * 0.35f, dz * 0.35f}, -1, 0.0f});
	return t;
}

/* The left-side templates (and the unsided ones); the right side is mirrored from them. */
std::vector<ControlTemplate> authoredTemplates()
{
	std::vector<ControlTemplate> t;
	/* The brow moves are about 1.3 times session 3's: on the default avatars a brow raise and a
	 * frown did not read at a glance (6 mm at most, on a forehead that cannot wrinkle). */
	t.push_back(shape("browDown_L", {{22, -0.024f, -0.060f, -0.005f}, {23, -0.016f, -0.060f, 0}, {24, 0, -0.048f, 0},
					 {25, 0, -0.032f, 0}, {26, 0, -0.018f, 0}, {43, 0, -0.010f, 0}, {44, 0, -0.007f, 0}}));
	t.push_back(shape("browInnerUp_L", {{22, 0, 0.085f, 0}, {23, 0, 0.072f, 0}, {24, 0, 0.040f, 0}, {25, 0, 0.016f, 0},
					    {43, 0, 0.008f, 0}}));
	t.push_back(shape("browOuterUp_L", {{24, 0, 0.042f, 0}, {25, 0, 0.072f, 0}, {26, 0, 0.076f, 0}, {44, 0, 0.008f, 0}}));
	t.push_back(shape("cheekPuff_L", {{11, 0.020f, 0, 0.010f}, {12, 0.030f, 0, 0.015f}, {13, 0.030f, 0.005f, 0.010f},
					  {14, 0.015f, 0, 0}, {54, 0.008f, 0, 0.010f}, {64, 0.008f, 0, 0.010f},
					  {53, 0, 0, 0.008f}, {55, 0, 0, 0.008f}}));
	/* The cheek pushed up and forward (it bunches under the eye) and the lids narrowed a little. */
	t.push_back(shape("cheekSquint_L", {{46, 0, 0.016f, 0.003f}, {47, 0, 0.014f, 0.003f}, {45, 0, 0.008f, 0}, {43, 0, -0.004f, 0},
					    {44, 0, -0.004f, 0}, {14, 0.004f, 0.016f, 0.010f}, {15, 0, 0.012f, 0.004f},
					    {13, 0.004f, 0.014f, 0.010f}}));
	{
		/* The upper lid travels all the way to the lower one and slides forward over the eyeball.
		 * Session 7: 0.88 of the way left a pink gap under the closed lid's middle (at 4x). */
		ControlTemplate b{"eyeBlink_L", {}};
		b.moves.push_back({43, {0, 0, 0.036f}, 47, 1.1f});
		b.moves.push_back({44, {0, 0, 0.036f}, 46, 1.1f});
		b.moves.push_back({47, {0, 0, 0.008f}, 43, 0.12f});
		b.moves.push_back({46, {0, 0, 0.008f}, 44, 0.12f});
		t.push_back(b);
	}
	t.push_back(shape("eyeLookDown_L", {{43, 0, -0.012f, 0.002f}, {44, 0, -0.012f, 0.002f}, {46, 0, -0.006f, 0}, {47, 0, -0.006f, 0}}));
	t.push_back(shape("eyeLookIn_L", {{43, -0.005f, 0, 0}, {44, -0.005f, 0, 0}, {46, -0.005f, 0, 0}, {47, -0.005f, 0, 0}}));
	t.push_back(shape("eyeLookOut_L", {{43, 0.005f, 0, 0}, {44, 0.005f, 0, 0}, {46, 0.005f, 0, 0}, {47, 0.005f, 0, 0}}));
	t.push_back(shape("eyeLookUp_L", {{43, 0, 0.010f, 0}, {44, 0, 0.010f, 0}, {46, 0, 0.006f, 0}, {47, 0, 0.006f, 0},
					  {22, 0, 0.004f, 0}, {23, 0, 0.004f, 0}, {24, 0, 0.004f, 0}, {25, 0, 0.004f, 0}, {26, 0, 0.004f, 0}}));
	{
		ControlTemplate s{"eyeSquint_L", {}};
		s.moves.push_back({46, {0, 0, 0}, 44, 0.25f});
		s.moves.push_back({47, {0, 0, 0}, 43, 0.25f});
		s.moves.push_back({43, {0, -0.006f, 0}, -1, 0});
		s.moves.push_back({44, {0, -0.006f, 0}, -1, 0});
		s.moves.push_back({45, {0, 0.004f, 0}, -1, 0});
		t.push_back(s);
	}
	t.push_back(shape("eyeWide_L", {{43, 0, 0.022f, 0.003f}, {44, 0, 0.022f, 0.003f}, {46, 0, -0.006f, 0}, {47, 0, -0.006f, 0},
					{22, 0, 0.008f, 0}, {23, 0, 0.008f, 0}, {24, 0, 0.008f, 0}, {25, 0, 0.008f, 0}, {26, 0, 0.008f, 0}}));
	t.push_back(jaw("jawForward", 0, 0, 0.045f));
	t.push_back(jaw("jawLeft", 0.050f, 0, 0));
	t.push_back(jaw("jawOpen", 0, -0.330f, -0.070f));
	{
		ControlTemplate c{"mouthClose", {}};
		for (int i : {55, 56, 57, 58, 59, 65, 66, 67})
			c.moves.push_back({i, {0, (i == 55 || i == 59) ? 0.27f : 0.31f, 0.04f}, -1, 0});
		for (int i : {48, 54, 60, 64})
			c.moves.push_back({i, {0, 0.10f, 0}, -1, 0});
		t.push_back(c);
	}
	t.push_back(shape("mouthDimple_L", {{54, 0.012f, 0, -0.012f}, {64, 0.010f, 0, -0.010f}, {53, 0.005f, 0, -0.004f}, {55, 0.005f, 0, -0.004f}}));
	t.push_back(shape("mouthFrown_L", {{54, 0.004f, -0.060f, -0.003f}, {64, 0.003f, -0.050f, 0}, {55, 0, -0.030f, 0},
					   {65, 0, -0.022f, 0}, {53, 0, -0.018f, 0}, {11, 0, -0.010f, 0}}));
	t.push_back(shape("mouthFunnel", {{48, 0.030f, 0, 0.020f}, {54, -0.030f, 0, 0.020f}, {60, 0.025f, 0, 0.020f}, {64, -0.025f, 0, 0.020f},
					  {49, 0.015f, 0, 0.035f}, {50, 0, 0.004f, 0.035f}, {51, 0, 0.004f, 0.035f}, {52, 0, 0.004f, 0.035f},
					  {53, -0.015f, 0, 0.035f}, {55, -0.015f, 0, 0.035f}, {56, 0, -0.004f, 0.035f}, {57, 0, -0.004f, 0.035f},
					  {58, 0, -0.004f, 0.035f}, {59, 0.015f, 0, 0.035f}, {61, 0.008f, 0.012f, 0.030f}, {62, 0, 0.012f, 0.030f},
					  {63, -0.008f, 0.012f, 0.030f}, {65, -0.008f, -0.015f, 0.030f}, {66, 0, -0.015f, 0.030f}, {67, 0.008f, -0.015f, 0.030f}}));
	{
		ControlTemplate l{"mouthLeft", {}};
		for (int i = 48; i <= 67; ++i) {
			float dx = (i == 54 || i == 64) ? 0.050f : (i == 48 || i == 60) ? 0.040f : 0.045f;
			l.moves.push_back({i, {dx, 0, (i == 54 || i == 64) ? -0.010f : 0.0f}, -1, 0});
		}
		t.push_back(l);
	}
	t.push_back(shape("mouthLowerDown_L", {{55, 0, -0.035f, 0}, {56, 0, -0.040f, 0.005f}, {57, 0, -0.020f, 0}, {65, 0, -0.030f, 0}, {66, 0, -0.015f, 0}}));
	t.push_back(shape("mouthPress_L", {{52, 0, -0.006f, -0.004f}, {53, 0, -0.006f, -0.004f}, {63, 0, -0.006f, -0.004f}, {55, 0, 0.008f, -0.004f},
					   {56, 0, 0.008f, -0.004f}, {65, 0, 0.008f, -0.004f}, {54, 0.004f, 0, -0.002f}, {64, 0.004f, 0, -0.002f}}));
	/* Session 13: the lips come in further (the corners 0.075 per side, were 0.045), forward further
	 * (0.055 in the middle, were 0.040) and pout taller (the outer border 0.014 up and down): the
	 * old pucker read as a slightly smaller mouth, not a kiss. The inner lips stay together. */
	t.push_back(shape("mouthPucker", {{48, 0.075f, 0, 0.030f}, {54, -0.075f, 0, 0.030f}, {60, 0.062f, 0, 0.026f}, {64, -0.062f, 0, 0.026f},
					  {49, 0.045f, 0.010f, 0.045f}, {53, -0.045f, 0.010f, 0.045f}, {50, 0.018f, 0.014f, 0.055f}, {52, -0.018f, 0.014f, 0.055f},
					  {51, 0, 0.014f, 0.055f}, {55, -0.045f, -0.010f, 0.045f}, {59, 0.045f, -0.010f, 0.045f}, {56, -0.018f, -0.014f, 0.055f},
					  {58, 0.018f, -0.014f, 0.055f}, {57, 0, -0.014f, 0.055f}, {61, 0.030f, 0, 0.048f}, {62, 0, 0, 0.048f},
					  {63, -0.030f, 0, 0.048f}, {65, -0.030f, 0, 0.048f}, {66, 0, 0, 0.048f}, {67, 0.030f, 0, 0.048f}}));
	t.push_back(shape("mouthRollLower", {{56, 0, 0.015f, -0.030f}, {57, 0, 0.015f, -0.030f}, {58, 0, 0.015f, -0.030f}, {55, 0, 0.006f, -0.015f},
					     {59, 0, 0.006f, -0.015f}, {65, 0, 0.010f, -0.030f}, {66, 0, 0.010f, -0.030f}, {67, 0, 0.010f, -0.030f}}));
	t.push_back(shape("mouthRollUpper", {{50, 0, -0.012f, -0.030f}, {51, 0, -0.012f, -0.030f}, {52, 0, -0.012f, -0.030f}, {49, 0, -0.005f, -0.015f},
					     {53, 0, -0.005f, -0.015f}, {61, 0, -0.008f, -0.030f}, {62, 0, -0.008f, -0.030f}, {63, 0, -0.008f, -0.030f}}));
	t.push_back(shape("mouthShrugLower", {{55, 0, 0.025f, 0.012f}, {56, 0, 0.025f, 0.012f}, {57, 0, 0.025f, 0.012f}, {58, 0, 0.025f, 0.012f},
					      {59, 0, 0.025f, 0.012f}, {65, 0, 0.018f, 0.010f}, {66, 0, 0.018f, 0.010f}, {67, 0, 0.018f, 0.010f},
					      {7, 0, 0.015f, 0.010f}, {8, 0, 0.015f, 0.010f}, {9, 0, 0.015f, 0.010f}}));
	t.push_back(shape("mouthShrugUpper", {{49, 0, 0.018f, 0.005f}, {50, 0, 0.018f, 0.005f}, {51, 0, 0.018f, 0.005f}, {52, 0, 0.018f, 0.005f},
					      {53, 0, 0.018f, 0.005f}, {61, 0, 0.015f, 0.005f}, {62, 0, 0.015f, 0.005f}, {63, 0, 0.015f, 0.005f}}));
	/* The corner pulled out, up and back, the lips near it following less, the middle of the lower lip
	 * held (a smile reads by the corners rising above the middle), the lips parting a little over the
	 * upper teeth, the cheek and the lower lid lifted. */
	/* Session 6: the corners rose further (0.125) and the points between moved out less: the whole
	 * mouth stretching read as a wide thin slot. Session 13: that corner, 11 mm up on ada, bent the
	 * mouth into a V (a grin). The corner rises 0.095; the lips between rise and move out with it
	 * along an arc, the upper lip's border as far as its inner line (the lip stays full), and the
	 * lower lip's middle drops a little, so the mouth is a crescent over the upper teeth. */
	t.push_back(shape("mouthSmile_L", {{54, 0.072f, 0.095f, -0.075f}, {64, 0.064f, 0.087f, -0.065f}, {53, 0.034f, 0.064f, -0.030f},
					   {55, 0.030f, 0.040f, -0.028f}, {63, 0.030f, 0.040f, -0.026f}, {65, 0.028f, 0.018f, -0.026f},
					   {52, 0.010f, 0.040f, -0.006f}, {51, 0, 0.016f, 0}, {50, -0.004f, 0.012f, 0}, {56, 0.012f, -0.008f, 0},
					   {57, 0, -0.012f, 0}, {62, 0.002f, 0.010f, 0}, {66, 0, -0.018f, 0},
					   {12, 0.010f, 0.030f, 0.012f}, {13, 0.008f, 0.028f, 0.014f}, {14, 0.004f, 0.018f, 0.008f},
					   {46, 0, 0.010f, 0.002f}, {47, 0, 0.010f, 0.002f}, {35, 0.006f, 0.010f, 0}}));
	t.push_back(shape("mouthStretch_L", {{54, 0.040f, -0.020f, -0.012f}, {64, 0.035f, -0.018f, -0.010f}, {55, 0.015f, -0.025f, 0},
					     {65, 0.012f, -0.020f, 0}, {53, 0.012f, -0.004f, 0}, {10, 0, -0.010f, 0}, {11, 0, -0.010f, 0}}));
	t.push_back(shape("mouthUpperUp_L", {{52, 0, 0.030f, 0.006f}, {53, 0, 0.022f, 0.004f}, {63, 0, 0.030f, 0.004f}, {62, 0, 0.012f, 0},
					     {51, 0, 0.010f, 0}, {35, 0, 0.008f, 0}}));
	t.push_back(shape("noseSneer_L", {{35, 0.004f, 0.020f, 0}, {34, 0.002f, 0.014f, 0}, {22, -0.006f, -0.018f, 0}, {23, 0, -0.010f, 0},
					  {52, 0, 0.012f, 0}, {53, 0, 0.012f, 0}, {47, 0, 0.006f, 0}}));
	return t;
}

std::string mirrorName(const std::string &name)
{
	auto swapSuffix = [&](const std::string &a, const std::string &b) -> std::string {
		if (name.size() > a.size() && name.compare(name.size() - a.size(), a.size(), a) == 0)
			return name.substr(0, name.size() - a.size()) + b;
		return {};
	};
	for (auto [a, b] : {std::pair{"_L", "_R"}, std::pair{"Left", "Right"}})
		if (std::string m = swapSuffix(a, b); !m.empty())
			return m;
	return {};
}

ControlTemplate mirrored(const ControlTemplate &t, const std::string &name)
{
	ControlTemplate m{name, {}};
	for (const ControlMove &c : t.moves)
		m.moves.push_back({mirrorLandmark(c.landmark), {-c.offset[0], c.offset[1], c.offset[2]},
				   c.toward < 0 ? -1 : mirrorLandmark(c.toward), c.fraction});
	return m;
}

} /* namespace */

int mirrorLandmark(int i)
{
	if (i <= 16)
		return 16 - i;
	if (i <= 26)
		return 43 - i; /* 17 <-> 26 */
	if (i <= 30)
		return i;
	if (i <= 35)
		return 66 - i; /* 31 <-> 35 */
	if (i <= 47) {
		static constexpr int kEye[12] = {45, 44, 43, 42, 47, 46, 39, 38, 37, 36, 41, 40};
		return kEye[i - 36];
	}
	if (i <= 54)
		return 102 - i; /* 48 <-> 54 */
	if (i <= 59)
		return 114 - i; /* 55 <-> 59 */
	if (i <= 64)
		return 124 - i; /* 60 <-> 64 */
	return 132 - i;         /* 65 <-> 67 */
}

const std::vector<ControlTemplate> &defaultControlTemplates()
{
	static const std::vector<ControlTemplate> kTemplates = [] {
		std::map<std::string, ControlTemplate> byName;
		for (const ControlTemplate &t : authoredTemplates()) {
			byName[t.name] = t;
			if (std::string m = mirrorName(t.name); !m.empty())
				byName[m] = mirrored(t, m);
		}
		std::vector<ControlTemplate> out;
		for (std::string_view n : kBlendshapeNames) {
			auto it = byName.find(std::string(n));
			out.push_back(it != byName.end() ? it->second : ControlTemplate{std::string(n), {}});
		}
		return out;
	}();
	return kTemplates;
}

std::string controlTemplatesJson(const std::vector<ControlTemplate> &templates)
{
	nlohmann::ordered_json j;
	j["faceSize"] = "outer-eye-corners";
	nlohmann::ordered_json shapes = nlohmann::ordered_json::object();
	for (const ControlTemplate &t : templates) {
		nlohmann::ordered_json moves = nlohmann::ordered_json::array();
		for (const ControlMove &m : t.moves) {
			nlohmann::ordered_json e;
			e["landmark"] = m.landmark;
			e["offset"] = {m.offset[0], m.offset[1], m.offset[2]};
			if (m.toward >= 0) {
				e["toward"] = m.toward;
				e["fraction"] = m.fraction;
			}
			moves.push_back(e);
		}
		shapes[t.name] = moves;
	}
	j["shapes"] = shapes;
	return j.dump(1, '\t') + "\n";
}

std::optional<std::vector<ControlTemplate>> readControlTemplates(const std::filesystem::path &path)
{
	std::ifstream in(path);
	if (!in) {
		log().error("{}: cannot open the templates file", path.string());
		return std::nullopt;
	}
	nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
	if (j.is_discarded() || !j.is_object() || !j.contains("shapes") || !j["shapes"].is_object()) {
		log().error("{}: not a templates file (JSON with a \"shapes\" object expected)", path.string());
		return std::nullopt;
	}
	std::vector<ControlTemplate> out = defaultControlTemplates();
	for (auto it = j["shapes"].begin(); it != j["shapes"].end(); ++it) {
		auto idx = blendshapeIndex(it.key());
		if (!idx) {
			log().error("{}: unknown blendshape \"{}\"", path.string(), it.key());
			return std::nullopt;
		}
		ControlTemplate t{it.key(), {}};
		if (!it.value().is_array()) {
			log().error("{}: shape \"{}\" must be an array of moves", path.string(), it.key());
			return std::nullopt;
		}
		for (const auto &e : it.value()) {
			ControlMove m;
			bool ok = e.is_object() && e.contains("landmark") && e["landmark"].is_number_integer();
			if (ok) {
				m.landmark = e["landmark"].get<int>();
				if (e.contains("offset")) {
					const auto &o = e["offset"];
					ok = o.is_array() && o.size() == 3 && o[0].is_number() && o[1].is_number() && o[2].is_number();
					if (ok)
						m.offset = {o[0].get<float>(), o[1].get<float>(), o[2].get<float>()};
				}
				if (ok && e.contains("toward")) {
					ok = e["toward"].is_number_integer() && (!e.contains("fraction") || e["fraction"].is_number());
					if (ok) {
						m.toward = e["toward"].get<int>();
						m.fraction = e.value("fraction", 0.0f);
					}
				}
			}
			if (!ok || m.landmark < 0 || m.landmark > 67 || m.toward > 67 || m.toward < -1) {
				log().error("{}: shape \"{}\": a move needs \"landmark\" 0..67, optional \"offset\" [x, y, z] and "
					    "\"toward\" 0..67 with \"fraction\"", path.string(), it.key());
				return std::nullopt;
			}
			t.moves.push_back(m);
		}
		out[*idx] = t;
	}
	return out;
}

std::array<std::array<float, 3>, 68> controlDisplacements(const ControlTemplate &t,
							   std::span<const std::array<float, 3>, 68> p)
{
	const auto &a = p[36], &b = p[45];
	const float face = std::hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
	std::array<std::array<float, 3>, 68> d{};
	for (const ControlMove &m : t.moves) {
		for (int k = 0; k < 3; ++k) {
			d[m.landmark][k] += m.offset[k] * face;
			if (m.toward >= 0)
				d[m.landmark][k] += m.fraction * (p[m.toward][k] - p[m.landmark][k]);
		}
	}
	return d;
}

} /* namespace facekiosk::pipeline */
