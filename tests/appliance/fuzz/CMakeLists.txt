# The configuration parser under libFuzzer (clang, -DFACEKIOSK_BUILD_FUZZERS=ON), run for a bounded time
# by ctest -L fuzz. The fuzz build must not set FACEKIOSK_DRIVER_ONLY, or appliance/ is not built.
if(NOT FACEKIOSK_BUILD_FUZZERS)
	return()
endif()
add_executable(facekiosk-fuzz-config config_fuzz.cpp)
facekiosk_target(facekiosk-fuzz-config)
target_compile_options(facekiosk-fuzz-config PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_options(facekiosk-fuzz-config PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(facekiosk-fuzz-config PRIVATE facekiosk_appliance_config)
# The parser library itself carries the sanitizer coverage too.
target_compile_options(facekiosk_appliance_config PRIVATE -fsanitize=fuzzer-no-link,address,undefined)
set(FUZZ_SECONDS 60 CACHE STRING "Seconds each bounded fuzz run lasts under ctest")
add_test(NAME facekiosk-fuzz-config
	COMMAND facekiosk-fuzz-config -max_total_time=${FUZZ_SECONDS} -max_len=4096 -timeout=10
		${CMAKE_CURRENT_BINARY_DIR}/corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
set_tests_properties(facekiosk-fuzz-config PROPERTIES LABELS fuzz TIMEOUT 600)
file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/corpus)
