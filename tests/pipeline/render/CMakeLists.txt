if(FACEKIOSK_WITH_OSMESA)
	facekiosk_add_test(render-osmesa SOURCES osmesa_renderer_test.cpp LIBS facekiosk_pipeline LABELS render)
endif()
