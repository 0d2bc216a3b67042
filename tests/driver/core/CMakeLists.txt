# Unit tests of the host side of the driver: protocol, assembly, conversions, registration, device
# logic over a fake transport. The device-level tests against the emulator carry the label "replay".
facekiosk_add_test(facekiosk-test-driver-core
	SOURCES test_kinect_protocol.cpp test_packet_assembler.cpp test_conversions.cpp
	LIBS facekiosk_driver facekiosk_alloc_counter
	LABELS unit)

# KinectDevice over the emulator's in-process device model: protocol, faults and recovery, no libusb.
if(TARGET facekiosk_emulator)
	facekiosk_add_test(facekiosk-test-driver-device
		SOURCES test_kinect_device.cpp
		LIBS facekiosk_driver facekiosk_emulator
		LABELS unit TIMEOUT 120)
endif()

# The real libusb transport against the emulated Kinect served by umockdev in-process (label replay).
if(TARGET facekiosk_emulator_umockdev)
	facekiosk_add_test(facekiosk-test-driver-libusb
		SOURCES test_libusb_replay.cpp
		LIBS facekiosk_driver facekiosk::emulator_umockdev
		WRAPPER umockdev-wrapper
		ENV "ASAN_OPTIONS=verify_asan_link_order=0"
		LABELS replay TIMEOUT 240)
endif()
