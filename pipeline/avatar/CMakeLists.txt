# pipeline/avatar: the procedural default heads, the AOI-constrained Laplacian blendshape generator,
# avatar packages and the per-frame avatar renderer (docs/avatars.md).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json REQUIRED)
target_sources(facekiosk_pipeline PRIVATE
	${CMAKE_CURRENT_SOURCE_DIR}/procedural_head.cpp
	${CMAKE_CURRENT_SOURCE_DIR}/blendshape_generator.cpp
	${CMAKE_CURRENT_SOURCE_DIR}/control_templates.cpp
	${CMAKE_CURRENT_SOURCE_DIR}/avatar_package.cpp
	${CMAKE_CURRENT_SOURCE_DIR}/avatar_builder.cpp
	${CMAKE_CURRENT_SOURCE_DIR}/default_avatars.cpp
	${CMAKE_CURRENT_SOURCE_DIR}/blendshape_mixer.cpp)
target_link_libraries(facekiosk_pipeline PRIVATE Eigen3::Eigen nlohmann_json::nlohmann_json)
if(FACEKIOSK_WITH_OSMESA)
	target_sources(facekiosk_pipeline PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/avatar_renderer.cpp)
endif()

# The default avatars are generated at build time into build/share/facekiosk/avatars/.
add_executable(facekiosk-make-default-avatars ${CMAKE_CURRENT_SOURCE_DIR}/tools/make_default_avatars.cpp)
facekiosk_target(facekiosk-make-default-avatars)
target_link_libraries(facekiosk-make-default-avatars PRIVATE facekiosk_pipeline)
set(FACEKIOSK_AVATAR_DIR ${CMAKE_BINARY_DIR}/share/facekiosk/avatars)
set(FACEKIOSK_DEFAULT_AVATARS ${FACEKIOSK_AVATAR_DIR}/ada.fkavatar ${FACEKIOSK_AVATAR_DIR}/pip.fkavatar)
add_custom_command(OUTPUT ${FACEKIOSK_DEFAULT_AVATARS}
	COMMAND facekiosk-make-default-avatars ${FACEKIOSK_AVATAR_DIR}
	DEPENDS facekiosk-make-default-avatars
	COMMENT "Generating the default avatar packages (ada, pip)")
add_custom_target(default-avatars ALL DEPENDS ${FACEKIOSK_DEFAULT_AVATARS})
install(FILES ${FACEKIOSK_DEFAULT_AVATARS} DESTINATION ${CMAKE_INSTALL_DATADIR}/facekiosk/avatars)

# Tools (build/bin): renders for docs/images and the ICT-FaceKit accuracy evaluation.
if(FACEKIOSK_WITH_OSMESA)
	find_package(OpenCV REQUIRED COMPONENTS core imgcodecs imgproc)
	add_executable(facekiosk-avatar-shots ${CMAKE_CURRENT_SOURCE_DIR}/tools/avatar_shots.cpp)
	facekiosk_target(facekiosk-avatar-shots)
	target_link_libraries(facekiosk-avatar-shots PRIVATE facekiosk_pipeline opencv_core opencv_imgcodecs opencv_imgproc)
endif()
if(FACEKIOSK_WITH_OSMESA)
	add_executable(facekiosk-render-frames ${CMAKE_CURRENT_SOURCE_DIR}/tools/render_frames.cpp)
	facekiosk_target(facekiosk-render-frames)
	target_link_libraries(facekiosk-render-frames PRIVATE facekiosk_pipeline)
	add_executable(facekiosk-ict-eval ${CMAKE_CURRENT_SOURCE_DIR}/tools/ict_eval.cpp)
	facekiosk_target(facekiosk-ict-eval)
	target_link_libraries(facekiosk-ict-eval PRIVATE facekiosk_pipeline opencv_core opencv_imgcodecs opencv_imgproc)
endif()
