# pipeline/avatar: the procedural default heads, the AOI-constrained Laplacian blendshape generator,
# avatar packages and the per-frame avatar renderer (docs/avatars.md).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
target_sources(facekiosk_pipeline PRIVATE
	${CMAKE_CURRENT_SOURCE_DIR}/procedural_head.cpp)
target_link_libraries(facekiosk_pipeline PRIVATE Eigen3::Eigen)

# Tools (build/bin): renders for docs/images.
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs imgproc)
if(FACEKIOSK_WITH_OSMESA)
	add_executable(facekiosk-avatar-shots ${CMAKE_CURRENT_SOURCE_DIR}/tools/avatar_shots.cpp)
	facekiosk_target(facekiosk-avatar-shots)
	target_link_libraries(facekiosk-avatar-shots PRIVATE facekiosk_pipeline opencv_core opencv_imgcodecs opencv_imgproc)
endif()
