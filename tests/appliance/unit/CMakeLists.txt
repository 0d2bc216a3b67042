find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)
facekiosk_add_test(facekiosk-test-appliance-config SOURCES config_test.cpp LIBS facekiosk_appliance_core LABELS unit)
facekiosk_add_test(facekiosk-test-appliance-buttons SOURCES buttons_test.cpp LIBS facekiosk_appliance_core LABELS unit)
facekiosk_add_test(facekiosk-test-appliance-runtime-parts SOURCES runtime_parts_test.cpp
	LIBS facekiosk_appliance_core facekiosk_alloc_counter ${OpenCV_LIBS} LABELS unit)
