/* facekiosk-make-default-avatars OUTDIR: build the default avatar packages (run at build time). */
#include <cstdio>
#include <filesystem>

#include "pipeline/avatar/default_avatars.h"

int main(int argc, char **argv)
{
	if (argc != 2) {
		std::fprintf(stderr, "usage: facekiosk-make-default-avatars OUTDIR\n");
		return 2;
	}
	std::filesystem::path out = argv[1];
	std::error_code ec;
	std::filesystem::create_directories(out, ec);
	for (const std::string &name : facekiosk::pipeline::defaultAvatarNames()) {
		auto a = facekiosk::pipeline::buildDefaultAvatar(name);
		if (!a)
			return 1;
		std::filesystem::path p = out / (name + ".fkavatar");
		if (facekiosk::pipeline::writeAvatarPackage(p, *a) < 0)
			return 1;
		std::printf("%s: %zu vertices, %zu triangles, %zu blendshapes\n", p.c_str(), a->mesh.positions.size(),
			    a->mesh.triangles.size(), a->shapes.size());
	}
	return 0;
}
