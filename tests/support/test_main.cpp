/* main() of every facekiosk test executable: skip with 77 when a declared requirement is missing. */
#include <cstdio>

#include <gtest/gtest.h>

#include "tests/support/test_support.h"

int main(int argc, char **argv)
{
	testing::InitGoogleTest(&argc, argv);
	if (auto missing = facekiosk::test::missingRequirement()) {
		std::fprintf(stderr, "SKIP: missing %s\n", missing->c_str());
		return 77;
	}
	return RUN_ALL_TESTS();
}
