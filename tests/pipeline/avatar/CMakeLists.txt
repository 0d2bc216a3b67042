facekiosk_add_test(avatar-generator SOURCES generator_test.cpp LIBS facekiosk_pipeline LABELS unit)
facekiosk_add_test(avatar-package SOURCES package_test.cpp LIBS facekiosk_pipeline LABELS unit)
facekiosk_add_test(avatar-ict SOURCES ict_test.cpp LIBS facekiosk_pipeline LABELS unit TIMEOUT 600)
if(FACEKIOSK_WITH_OSMESA)
	find_package(dlib REQUIRED)
	facekiosk_add_test(avatar-render SOURCES avatar_render_test.cpp
		LIBS facekiosk_pipeline facekiosk_alloc_counter dlib::dlib LABELS render)
	facekiosk_add_benchmark(facekiosk-bench-avatar SOURCES avatar_bench.cpp LIBS facekiosk_pipeline)
endif()
