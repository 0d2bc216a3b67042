# The renderer: pipeline/render/osmesa_renderer.cpp is the OSMesa backend of renderer.h (GL 3.3 core on
# llvmpipe) and the only file that includes GL/osmesa.h.
if(FACEKIOSK_WITH_OSMESA)
	pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
	target_sources(facekiosk_pipeline PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/osmesa_renderer.cpp)
	target_link_libraries(facekiosk_pipeline PUBLIC PkgConfig::OSMESA)
endif()
