/* facekiosk avatar-build: generate an avatar package from a neutral mesh and its 68 landmarks (docs/avatars.md). */
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>

#include "appliance/cli/commands.h"
#include "pipeline/assets/obj_io.h"
#include "pipeline/avatar/avatar_builder.h"
#include "pipeline/render/materials.h"

namespace facekiosk::appliance::cli {

namespace {

namespace pl = facekiosk::pipeline;

/* OBJ material names to the renderer's materials, by the words artists commonly use. */
uint8_t materialFromName(std::string name)
{
	for (char &c : name)
		c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
	auto has = [&name](const char *w) { return name.find(w) != std::string::npos; };
	pl::Material m = pl::Material::Skin;
	if (has("teeth") || has("tooth"))
		m = pl::Material::Teeth;
	else if (has("tongue"))
		m = pl::Material::Tongue;
	else if (has("mouth") || has("socket") || has("gum"))
		m = pl::Material::MouthInterior;
	else if (has("iris"))
		m = pl::Material::Iris;
	else if (has("pupil"))
		m = pl::Material::Pupil;
	else if (has("eye") || has("sclera"))
		m = pl::Material::EyeWhite;
	else if (has("lash"))
		m = pl::Material::Eyelash;
	else if (has("brow"))
		m = pl::Material::Brow;
	else if (has("hair"))
		m = pl::Material::Hair;
	else if (has("lip"))
		m = pl::Material::Lips;
	return static_cast<uint8_t>(m);
}

} /* namespace */

int avatarBuild(int argc, char **argv)
{
	CLI::App app{"Generate an avatar package (blendshapes by AOI-constrained Laplacian deformation) from a neutral mesh"};
	app.name("facekiosk avatar-build");
	std::string meshPath, landmarksPath, outPath, templatesPath, method = "aoi", name;
	float scale = 1.0f;
	pl::GeneratorOptions gen;
	bool dump = false;
	app.add_option("--mesh", meshPath, "neutral mesh (Wavefront OBJ)");
	app.add_option("--landmarks", landmarksPath,
		       "68 iBUG landmark vertex indices, 0-based (JSON array, {\"landmarks\": [...]}, or ICT's vertex_indices.json)");
	app.add_option("--out", outPath, "the avatar package to write (.fkavatar)");
	app.add_option("--templates", templatesPath, "control-point templates (JSON; default: the built-in table)");
	app.add_option("--method", method, "aoi (the paper's AOI-constrained Laplacian) or laplacian (plain least squares)")
		->check(CLI::IsMember({"aoi", "laplacian"}));
	app.add_option("--scale", scale, "metres per mesh unit (ICT-FaceKit is in centimetres: 0.01)")->check(CLI::PositiveNumber);
	app.add_option("--name", name, "avatar name (default: the mesh file's stem)");
	app.add_option("--iterations", gen.iterations, "AOI iterations at most (process 1, step 4)")->check(CLI::Range(0, 100));
	app.add_option("--convergence", gen.convergenceM,
		       "stop the AOI iterations once no vertex moves by more, in metres (0: run all --iterations)")
		->check(CLI::Range(0.0, 1.0));
	app.add_option("--aoi-steps", gen.aoiPropagationSteps, "displacement propagation sweeps (eq. 12)")->check(CLI::Range(1, 1000));
	app.add_option("--aoi-scale", gen.aoiScale, "deformation-factor scale s (eq. 13), relative to the largest control move")
		->check(CLI::PositiveNumber);
	app.add_flag("--dump-templates", dump, "print the templates in use as JSON and exit");
	try {
		app.parse(argc, argv);
	} catch (const CLI::ParseError &e) {
		return app.exit(e) == 0 ? 0 : 2;
	}

	std::vector<pl::ControlTemplate> templates = pl::defaultControlTemplates();
	if (!templatesPath.empty()) {
		auto t = pl::readControlTemplates(templatesPath);
		if (!t)
			return 1; /* logged with the file name */
		templates = *t;
	}
	if (dump) {
		std::fputs(pl::controlTemplatesJson(templates).c_str(), stdout);
		return 0;
	}
	if (meshPath.empty() || landmarksPath.empty() || outPath.empty()) {
		std::fprintf(stderr, "facekiosk avatar-build: --mesh, --landmarks and --out are required (see --help)\n");
		return 2;
	}
	pl::ObjReadOptions ro;
	ro.scale = scale;
	auto obj = pl::readObj(meshPath, ro);
	if (!obj) {
		std::fprintf(stderr, "facekiosk avatar-build: %s: cannot read the mesh\n", meshPath.c_str());
		return 1;
	}
	for (uint8_t &m : obj->mesh.materials)
		m = m < obj->materialNames.size() ? materialFromName(obj->materialNames[m]) : 0;
	std::string error;
	auto landmarks = pl::readLandmarkIndices(landmarksPath, obj->mesh.positions.size(), &error);
	if (!landmarks) {
		std::fprintf(stderr, "facekiosk avatar-build: %s\n", error.c_str());
		return 1;
	}
	pl::AvatarBuildOptions bo;
	bo.generator = gen;
	bo.generator.method = method == "laplacian" ? pl::DeformMethod::Laplacian : pl::DeformMethod::Aoi;
	bo.name = name.empty() ? std::filesystem::path(meshPath).stem().string() : name;
	bo.source = std::filesystem::path(meshPath).filename().string();
	auto avatar = pl::buildAvatar(obj->mesh, *landmarks, templates, bo, &error);
	if (!avatar) {
		std::fprintf(stderr, "facekiosk avatar-build: %s: %s\n", meshPath.c_str(), error.c_str());
		return 1;
	}
	if (pl::writeAvatarPackage(outPath, *avatar) < 0)
		return 1;
	size_t moved = 0;
	for (const auto &s : avatar->shapes)
		moved += !s.vertices.empty();
	std::printf("%s: %zu vertices, %zu triangles, %zu blendshapes (%zu non-empty), method %s\n", outPath.c_str(),
		    avatar->mesh.positions.size(), avatar->mesh.triangles.size(), avatar->shapes.size(), moved, method.c_str());
	return 0;
}

} /* namespace facekiosk::appliance::cli */
