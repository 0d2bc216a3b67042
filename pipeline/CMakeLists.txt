# facekiosk_pipeline: algorithms only (segmentation, pose, landmarks, measurements, ranges, weights,
# avatars and rendering). No device code, and no include of driver/ or appliance/ headers.
find_package(spdlog REQUIRED)

add_library(facekiosk_pipeline STATIC log.cpp)
add_library(facekiosk::pipeline ALIAS facekiosk_pipeline)
target_link_libraries(facekiosk_pipeline PUBLIC facekiosk_build_flags spdlog::spdlog)

# Each sub-folder adds its sources and dependencies to facekiosk_pipeline with target_sources().
foreach(sub assets render avatar face synth)
	if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
		add_subdirectory(${sub})
	endif()
endforeach()
