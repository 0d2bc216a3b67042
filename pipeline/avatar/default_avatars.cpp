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
 * corners); the skin only, one side (sign: +1 the subject's left, mouthSmile_L). Session 8 adds the
 * nasolabial fold beside the raised corner (fold: its depth, 1 for ada).
 */
void sculptSmile(Avatar &a, const std::string &shapeName, double sign, double fold)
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
	/* The nasolabial fold (session 8), in the neutral face: from just outside the nose wing (35) down
	 * and out to beside and a little below the corner, where the smile's skin ends up lateral to
	 * the raised corner. */
	const double foldX0 = sign * L(35)[0] + 0.06 * f, foldY0 = L(35)[1] + 0.05 * f;
	const double foldX1 = cornerX + 0.15 * f, foldY1 = cornerY - 0.02 * f;
	/* The upper lip: from the lips' meeting line (62) to its border (51). */
	const double slitY = L(62)[1], borderY = L(51)[1];
	const double foldLen = std::hypot(foldX1 - foldX0, foldY1 - foldY0);
	const double foldUx = (foldX1 - foldX0) / foldLen, foldUy = (foldY1 - foldY0) / foldLen;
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
		/* Session 8: 0.030 forward (was 0.045): in pip's three-quarter smile the far cheek bulged
		 * out of the silhouette. A little more lift instead. */
		d[v][1] += static_cast<float>(0.040 * f * apple);
		d[v][2] += static_cast<float>(0.030 * f * apple);
		/* The fold: the cheek beside it bunches forward over a groove (across > 0 is the cheek's
		 * side), faded in from the wing and out beyond the corner. Without it the smile did not read
		 * from the cheeks and the lower cheek looked flat in front. Session 13: the pad rises over
		 * 0.10 face sizes (was 0.05) to 0.018 (was 0.022) over a wider, shallower groove (0.004 back
		 * over 0.030, was 0.006 over 0.020): the crease drew a sharp dark line on the shaded side. */
		const double rx = x - foldX0, ry = y - foldY0;
		const double along = (rx * foldUx + ry * foldUy) / foldLen, across = (ry * foldUx - rx * foldUy) / f;
		const double fade = smooth01(0.05, 0.30, along) * (1 - smooth01(0.85, 1.20, along));
		if (fade > 0) {
			const double pad = smooth01(-0.01, 0.09, across) * std::exp(-0.5 * std::pow(std::max(0.0, across - 0.09) / 0.09, 2));
			const double groove = std::exp(-0.5 * std::pow(across / 0.030, 2));
			d[v][2] += static_cast<float>(fold * side * fade * f * (0.018 * pad - 0.004 * groove));
		}
		/* The upper lip a little taller (session 8): the smile stretched it into a thin line, and
		 * the mouth's corners read as smeared points. Its border rises, the meeting line stays. */
		const double wide = std::max(0.0, 1 - (x / cornerX) * (x / cornerX));
		const double lip = smooth01(slitY, borderY, y) * (1 - smooth01(borderY + 0.02 * f, borderY + 0.07 * f, y));
		d[v][1] += static_cast<float>(side * 0.012 * f * lip * std::sqrt(wide));
		/* The cheek's side does not widen (session 8): the corner's pull out carried the cheek from
		 * beside the corner to the jaw's side 3-5 mm outwards (pip), the far cheek's bulge in
		 * three-quarters. 70% of the outward move is taken out from 0.10 to 0.25 face sizes out of
		 * the corner, from under the corner's jaw line to below the eye. */
		const double cheekSide = side * smooth01(cornerX + 0.10 * f, cornerX + 0.25 * f, x) *
					 smooth01(cornerY - 0.30 * f, cornerY - 0.15 * f, y) * (1 - smooth01(eyeY - 0.12 * f, eyeY - 0.02 * f, y));
		if (sign * d[v][0] > 0)
			d[v][0] = static_cast<float>(d[v][0] * (1 - 0.70 * cheekSide));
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
	/* Session 13: pip's mouth is 0.39 face sizes wide, ada's 0.53, and the templates' moves are in
	 * face sizes: the same smile widened pip's small mouth far more for its size and bent it into a
	 * V. Her smile's moves at the lips are 0.75 of the template's. */
	const float smileScale = name == "pip" ? 0.75f : 1.0f;
	std::vector<ControlTemplate> templates = defaultControlTemplates();
	for (ControlTemplate &t : templates)
		if (t.name == "mouthSmile_L" || t.name == "mouthSmile_R")
			for (ControlMove &m : t.moves)
				if (m.landmark >= 48)
					for (float &c : m.offset)
						c *= smileScale;
	auto a = buildAvatar(head.mesh, head.landmarks, templates, o, &error);
	if (!a) {
		log().error("default avatar {}: {}", name, error);
		return a;
	}
	/* pip's fold softer: at ada's depth it aged the cartoon's round face. */
	const double fold = name == "pip" ? 0.6 : 1.0;
	sculptSmile(*a, "mouthSmile_L", 1.0, fold);
	sculptSmile(*a, "mouthSmile_R", -1.0, fold);
	return a;
}

} /* namespace facekiosk::pipeline */
