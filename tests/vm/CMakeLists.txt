# tests/vm: the USB/IP wire test (label unit) and the VM boot test of the installed Debian package
# (label vm). driver/emulator/usbip is built from here when driver/emulator has not added it itself.
if(NOT TARGET facekiosk_emulator_usbip AND TARGET facekiosk_emulator)
	add_subdirectory(${PROJECT_SOURCE_DIR}/driver/emulator/usbip ${CMAKE_BINARY_DIR}/driver/emulator/usbip)
endif()

if(TARGET facekiosk_emulator_usbip)
	facekiosk_add_test(facekiosk-test-usbip-wire
		SOURCES usbip_wire_test.cpp
		LIBS facekiosk_emulator_usbip
		LABELS unit
		TIMEOUT 60)
endif()
