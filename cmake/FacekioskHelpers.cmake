# Build helpers shared by every folder. Only target_* commands: no global flags.

# Flags every facekiosk target carries: warnings, -Werror on request, sanitizers, and the repository
# root as include directory (headers are included as "driver/x.h", "pipeline/x.h", ...).
add_library(facekiosk_build_flags INTERFACE)
target_include_directories(facekiosk_build_flags INTERFACE ${PROJECT_SOURCE_DIR})
target_compile_options(facekiosk_build_flags INTERFACE
	-Wall -Wextra -Wshadow -Wnon-virtual-dtor -Wformat=2 -Wno-missing-field-initializers
	$<$<COMPILE_LANGUAGE:CXX>:-Wmissing-declarations>)
if(FACEKIOSK_WERROR)
	target_compile_options(facekiosk_build_flags INTERFACE -Werror)
endif()
if(FACEKIOSK_SANITIZE)
	target_compile_options(facekiosk_build_flags INTERFACE -fsanitize=${FACEKIOSK_SANITIZE} -fno-omit-frame-pointer
		-fno-sanitize-recover=all)
	target_link_options(facekiosk_build_flags INTERFACE -fsanitize=${FACEKIOSK_SANITIZE})
endif()
target_link_libraries(facekiosk_build_flags INTERFACE Threads::Threads)

# facekiosk_target(<target>): apply the project flags to a target of ours.
function(facekiosk_target tgt)
	target_link_libraries(${tgt} PRIVATE facekiosk_build_flags)
endfunction()

# facekiosk_add_test(<name> SOURCES ... [LIBS ...] [LABELS ...] [ARGS ...] [ENV ...] [TIMEOUT s])
# One GoogleTest executable registered as one ctest test. An executable whose requirements are absent
# (see tests/support/test_support.h) exits 77, which ctest reports as skipped.
function(facekiosk_add_test name)
	cmake_parse_arguments(T "" "TIMEOUT" "SOURCES;LIBS;LABELS;ARGS;ENV;WRAPPER" ${ARGN})
	add_executable(${name} ${T_SOURCES})
	facekiosk_target(${name})
	target_link_libraries(${name} PRIVATE ${T_LIBS} facekiosk_test_support GTest::gtest GTest::gmock)
	set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
	add_test(NAME ${name} COMMAND ${T_WRAPPER} $<TARGET_FILE:${name}> ${T_ARGS})
	if(NOT T_TIMEOUT)
		set(T_TIMEOUT 300)
	endif()
	set_tests_properties(${name} PROPERTIES
		LABELS "${T_LABELS}"
		SKIP_RETURN_CODE 77
		TIMEOUT ${T_TIMEOUT}
		ENVIRONMENT "FACEKIOSK_SHARED_DIR=${FACEKIOSK_SHARED_DIR};FACEKIOSK_BUILD_DIR=${CMAKE_BINARY_DIR};FACEKIOSK_SOURCE_DIR=${PROJECT_SOURCE_DIR};${T_ENV}")
endfunction()

# facekiosk_add_benchmark(<name> SOURCES ... [LIBS ...]): a Google Benchmark program in build/bin,
# plus a ctest smoke run (label bench-smoke) that only checks it runs: timings are never asserted.
function(facekiosk_add_benchmark name)
	cmake_parse_arguments(B "" "" "SOURCES;LIBS;SMOKE_ARGS" ${ARGN})
	if(NOT FACEKIOSK_BUILD_BENCHMARKS)
		return()
	endif()
	add_executable(${name} ${B_SOURCES})
	facekiosk_target(${name})
	target_link_libraries(${name} PRIVATE ${B_LIBS} benchmark::benchmark)
	if(FACEKIOSK_BUILD_TESTS)
		add_test(NAME ${name}-smoke COMMAND ${name} --benchmark_min_time=0.001 ${B_SMOKE_ARGS})
		set_tests_properties(${name}-smoke PROPERTIES LABELS "bench-smoke" SKIP_RETURN_CODE 77 TIMEOUT 600
			ENVIRONMENT "FACEKIOSK_SHARED_DIR=${FACEKIOSK_SHARED_DIR};FACEKIOSK_BUILD_DIR=${CMAKE_BINARY_DIR};FACEKIOSK_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
	endif()
endfunction()
