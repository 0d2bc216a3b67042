#pragma once

/* ICT-FaceKit for tests: a Requirement (skip when ../shared lacks the archive) and one shared load. */
#include <cstdlib>

#include "pipeline/assets/ict_facekit.h"
#include "tests/support/test_support.h"

namespace facekiosk::test {

inline const Requirement kIctRequirement{"ICT-FaceKit archive in ../shared/data/ict-facekit", [] {
	return std::filesystem::exists(pipeline::ictArchivePath(sharedDir()));
}};

/** \brief The model, extracted into a temporary cache once per test executable. */
inline const pipeline::IctFaceKit &ictFaceKit()
{
	static std::unique_ptr<pipeline::IctFaceKit> kit = [] {
		setenv("FACEKIOSK_CACHE_DIR", makeTempDir("ictcache").c_str(), 1);
		return pipeline::loadIctFaceKit(pipeline::ictArchivePath(sharedDir()));
	}();
	return *kit;
}

} /* namespace facekiosk::test */
