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

# The boot test: one QEMU boot of the cached guest image runs every check (tests/vm/guest-run.sh).
# Not in driver-only builds (it packages the whole appliance). RUN_SERIAL: TCG wants both cores.
if(NOT FACEKIOSK_DRIVER_ONLY AND TARGET facekiosk-usbip-kinect)
	facekiosk_add_test(facekiosk-test-vm-boot
		SOURCES vm_boot_test.cpp
		LABELS vm
		TIMEOUT 3600)
	# The .deb is packaged from this build tree (packaging/build-deb.sh --prebuilt).
	add_dependencies(facekiosk-test-vm-boot facekiosk-usbip-kinect)
	foreach(t facekioskd facekiosk default-avatars)
		if(TARGET ${t})
			add_dependencies(facekiosk-test-vm-boot ${t})
		endif()
	endforeach()
	set_tests_properties(facekiosk-test-vm-boot PROPERTIES RUN_SERIAL TRUE)
endif()
