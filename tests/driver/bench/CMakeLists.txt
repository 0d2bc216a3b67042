# Driver benchmarks (Google Benchmark, build*/bin/facekiosk-bench-driver-*).
find_package(OpenCV REQUIRED COMPONENTS core imgproc) # BM_DemosaicPaced's plain cv::cvtColor
facekiosk_add_benchmark(facekiosk-bench-driver-conversions
	SOURCES bench_conversions.cpp
	LIBS facekiosk_driver opencv_core opencv_imgproc)

# CPU of our driver against Debian's libfreenect on the same paced emulated stream (side by side).
pkg_check_modules(BENCH_FREENECT IMPORTED_TARGET libfreenect)
if(FACEKIOSK_BUILD_BENCHMARKS AND BENCH_FREENECT_FOUND AND TARGET facekiosk-emulator)
	add_executable(facekiosk-bench-freenect-cpu-client freenect_cpu_client.c)
	target_link_libraries(facekiosk-bench-freenect-cpu-client PRIVATE PkgConfig::BENCH_FREENECT)
	target_include_directories(facekiosk-bench-freenect-cpu-client PRIVATE ${PROJECT_SOURCE_DIR})
	add_executable(facekiosk-bench-driver-cpu-client driver_cpu_client.cpp)
	facekiosk_target(facekiosk-bench-driver-cpu-client)
	target_link_libraries(facekiosk-bench-driver-cpu-client PRIVATE facekiosk_driver)
	set_target_properties(facekiosk-bench-freenect-cpu-client facekiosk-bench-driver-cpu-client PROPERTIES
		RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
	facekiosk_add_benchmark(facekiosk-bench-driver-cpu SOURCES bench_cpu.cpp)
	add_dependencies(facekiosk-bench-driver-cpu facekiosk-bench-freenect-cpu-client
		facekiosk-bench-driver-cpu-client facekiosk-emulator)
	target_compile_definitions(facekiosk-bench-driver-cpu PRIVATE
		EMULATOR="$<TARGET_FILE:facekiosk-emulator>"
		DRIVER_CLIENT="$<TARGET_FILE:facekiosk-bench-driver-cpu-client>"
		FREENECT_CLIENT="$<TARGET_FILE:facekiosk-bench-freenect-cpu-client>")
endif()
