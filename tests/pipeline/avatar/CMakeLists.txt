facekiosk_add_test(avatar-generator SOURCES generator_test.cpp LIBS facekiosk_pipeline LABELS unit)
facekiosk_add_test(avatar-mixer SOURCES mixer_test.cpp LIBS facekiosk_pipeline facekiosk_alloc_counter LABELS unit)
facekiosk_add_test(avatar-package SOURCES package_test.cpp LIBS facekiosk_pipeline LABELS unit)
facekiosk_add_test(avatar-ict SOURCES ict_test.cpp LIBS facekiosk_pipeline LABELS unit TIMEOUT 600)
if(FACEKIOSK_WITH_OSMESA)
	find_package(dlib REQUIRED)
	facekiosk_add_test(avatar-render SOURCES avatar_render_test.cpp
		LIBS facekiosk_pipeline facekiosk_alloc_counter dlib::dlib LABELS render)
	facekiosk_add_benchmark(facekiosk-bench-avatar SOURCES avatar_bench.cpp LIBS facekiosk_pipeline)
	find_package(OpenCV REQUIRED COMPONENTS core imgcodecs imgproc)
	facekiosk_add_test(avatar-golden SOURCES golden_test.cpp
		LIBS facekiosk_pipeline opencv_core opencv_imgcodecs opencv_imgproc LABELS render)
endif()
facekiosk_add_test(avatar-cli SOURCES cli_test.cpp LABELS unit)
