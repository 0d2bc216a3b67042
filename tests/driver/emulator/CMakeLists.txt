pkg_check_modules(EMU_TEST_LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)

facekiosk_add_test(facekiosk-test-emulator-model
	SOURCES device_model_test.cpp
	LIBS facekiosk::emulator
	LABELS unit)

facekiosk_add_test(facekiosk-test-emulator-libusb
	SOURCES umockdev_libusb_test.cpp
	LIBS facekiosk::emulator_umockdev PkgConfig::EMU_TEST_LIBUSB
	WRAPPER umockdev-wrapper
	ENV "ASAN_OPTIONS=verify_asan_link_order=0"
	    "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan-glib.supp"
	LABELS unit
	TIMEOUT 120)

facekiosk_add_test(facekiosk-test-emulator-cli
	SOURCES emulator_cli_test.cpp
	LABELS unit
	TIMEOUT 120)
add_dependencies(facekiosk-test-emulator-cli facekiosk-emulator)
target_compile_definitions(facekiosk-test-emulator-cli PRIVATE EMULATOR="$<TARGET_FILE:facekiosk-emulator>")

