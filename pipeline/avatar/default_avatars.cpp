/* The project's default avatars: procedural heads turned into avatar packages by the generator. */
#include "pipeline/avatar/default_avatars.h"

#include <algorithm>
#include <cmath>

#include "pipeline/avatar/avatar_builder.h"
#include "pipeline/avatar/control_templates.h"
#include "pipeline/log.h"
#include "pipeline/render/materials.h"

namespace facekiosk::pipeline {

namespace {

double smooth01(double e0, double e1, double x)
{
	const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
	return t * t * (3 - 2 * t);
}

/*
 * A sculpted corrective on the generated smile (the procedural heads only). The 68 landmarks have
 * none on the cheek's apple, so the generated smile could not bunch the cheek; and the corner's pull
 * back (7 mm) pushed the skin between the corner, the chin and the jaw line forward by up to 3 mm
 * (the Laplacian keeps the surface's detail and moves the surplus out): the lower cheek swelled in
 * three-quarter views. So: the apple, below the outer half of the eye, rises and comes forward, and
 * the forward push under the corner is taken out. Lengths in units of the face size (outer eye
 * corners); the skin only, one side (sign: +1 the subject's left, mouthSmile_L).
 */
void sculptSmile(Avatar &a, const std::string &shapeName, double sign)
{
	auto shape = std::find_if(a.shapes.begin(), a.shapes.end(), [&](const AvatarShape &s) { return s.name == shapeName; });
	if (shape == a.shapes.end())
		return;
	const auto &pos = a.mesh.positions;
	const size_t n = pos.size();
	std::vector<uint8_t> skin(n, 0);
	for (size_t t = 0; t < a.mesh.triangles.size(); ++t) {
		const auto m = static_cast<Material>(a.mesh.materials[t]);
		if (m == Material::Skin || m == Material::Lips || m == Material::Hair || m == Material::Brow || m == Material::Eyelash)
			for (uint32_t v : a.mesh.triangles[t])
				skin[v] = 1;
	}
	const auto &lm = a.landmarks;
	const auto L = [&](int i) { return pos[lm[sign > 0 ? i : mirrorLandmark(i)]]; };
	const double f = std::hypot(pos[lm[45]][0] - pos[lm[36]][0], pos[lm[45]][1] - pos[lm[36]][1]);
	const double eyeX = sign * 0.5 * (L(42)[0] + L(45)[0]), eyeY = 0.25 * (L(43)[1] + L(44)[1] + L(46)[1] + L(47)[1]);
	const double cornerY = L(54)[1], cornerX = sign * L(54)[0];
	/* The apple: under the eye's outer half, about a third of the way down to the corner. */
	const double appleX = eyeX + 0.06 * f, appleY = eyeY - 0.26 * f;
	std::vector<std::array<float, 3>> d(n, {0, 0, 0});
	std::vector<uint8_t> stored(n, 0);
	for (size_t i = 0; i < shape->vertices.size(); ++i) {
		d[shape->vertices[i]] = shape->deltasM[i];
		stored[shape->vertices[i]] = 1;
	}
	for (size_t v = 0; v < n; ++v) {
		if (!skin[v] || pos[v][2] < 0.0f)
			continue;
		const double x = sign * pos[v][0], y = pos[v][1];
		const double side = smooth01(-0.05 * f, 0.05 * f, x);
		if (side <= 0)
			continue;
		const double ax = (x - appleX) / (0.13 * f), ay = (y - appleY) / (0.10 * f);
		const double apple = side * std::exp(-0.5 * (ax * ax + ay * ay));
		d[v][1] += static_cast<float>(0.034 * f * apple);
		d[v][2] += static_cast<float>(0.045 * f * apple);
		/* Under the corner and out to the jaw line: no forward swelling. */
		const double below = side * smooth01(cornerY - 0.03 * f, cornerY - 0.12 * f, y) * smooth01(cornerX - 0.25 * f, cornerX, x);
		if (d[v][2] > 0)
			d[v][2] = static_cast<float>(d[v][2] * (1 - 0.85 * below));
	}
	shape->vertices.clear();
	shape->deltasM.clear();
	for (size_t v = 0; v < n; ++v)
		/* The generator's sparse threshold (50 um) for the vertices the corrective adds. */
		if (stored[v] || std::max({std::fabs(d[v][0]), std::fabs(d[v][1]), std::fabs(d[v][2])}) >= 5e-5f) {
			shape->vertices.push_back(static_cast<uint32_t>(v));
			shape->deltasM.push_back(d[v]);
		}
}

} /* namespace */

std::vector<std::string> defaultAvatarNames()
{
	return {"ada", "pip"};
}

std::optional<HeadStyle> defaultAvatarStyle(const std::string &name)
{
	if (name == "ada")
		return humanHeadStyle();
	if (name == "pip")
		return stylisedHeadStyle();
	return std::nullopt;
}

std::optional<Avatar> buildDefaultAvatar(const std::string &name)
{
	auto style = defaultAvatarStyle(name);
	if (!style) {
		log().error("no default avatar named \"{}\"", name);
		return std::nullopt;
	}
	ProceduralHead head = makeProceduralHead(*style);
	AvatarBuildOptions o;
	o.name = name;
	o.source = "procedural:" + name;
	std::string error;
	auto a = buildAvatar(head.mesh, head.landmarks, defaultControlTemplates(), o, &error);
	if (!a) {
		log().error("default avatar {}: {}", name, error);
		return a;
	}
	sculptSmile(*a, "mouthSmile_L", 1.0);
	sculptSmile(*a, "mouthSmile_R", -1.0);
	return a;
}

} /* namespace facekiosk::pipeline */
