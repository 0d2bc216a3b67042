# libFuzzer targets for the driver's parsers (clang only: CC=clang CXX=clang++ -DFACEKIOSK_BUILD_FUZZERS=ON).
# Each is also a ctest test (label fuzz) running for a bounded time from an empty corpus directory.
# The parsers are compiled into the fuzzers directly so that they carry the coverage instrumentation.
if(NOT FACEKIOSK_BUILD_FUZZERS)
	return()
endif()
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
	message(FATAL_ERROR "FACEKIOSK_BUILD_FUZZERS needs clang (CC=clang CXX=clang++)")
endif()

set(FACEKIOSK_FUZZ_SECONDS 20 CACHE STRING "Run time of each fuzz target under ctest")
foreach(name packets replies)
	set(tgt facekiosk-fuzz-${name})
	add_executable(${tgt} fuzz_${name}.cpp
		${PROJECT_SOURCE_DIR}/driver/kinect_protocol.cpp ${PROJECT_SOURCE_DIR}/driver/packet_assembler.cpp)
	facekiosk_target(${tgt})
	target_compile_options(${tgt} PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all)
	target_link_options(${tgt} PRIVATE -fsanitize=fuzzer,address,undefined)
	set(corpus ${CMAKE_CURRENT_BINARY_DIR}/corpus-${name})
	file(MAKE_DIRECTORY ${corpus})
	add_test(NAME fuzz-${name} COMMAND ${tgt} -max_total_time=${FACEKIOSK_FUZZ_SECONDS} -rss_limit_mb=2048
		-timeout=10 ${corpus})
	set_tests_properties(fuzz-${name} PROPERTIES LABELS "fuzz" TIMEOUT 300)
endforeach()
