# Unit tests of the host side of the driver: protocol, assembly, conversions, registration, device
# logic over a fake transport. The device-level tests against the emulator carry the label "replay".
# The demosaic test compares with cv::cvtColor itself.
find_package(OpenCV REQUIRED COMPONENTS core imgproc)
facekiosk_add_test(facekiosk-test-driver-core
	SOURCES test_kinect_protocol.cpp test_packet_assembler.cpp test_conversions.cpp
	LIBS facekiosk_driver facekiosk_alloc_counter opencv_core opencv_imgproc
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

# `facekiosk probe` (the real binary) under facekiosk-emulator, as the README's demo runs it. The JSON
# keys are sorted, so one regular expression checks completion and the counters together. The clean
# run also needs depth/colour pairs (it printed "pairs 0" while the emulator stamped each stream alone).
if(TARGET facekiosk AND TARGET facekiosk-emulator)
	set(probe $<TARGET_FILE:facekiosk> probe --json --timeout 60)
	add_test(NAME probe-emulator-clean COMMAND facekiosk-emulator --pace -- ${probe} --frames 30)
	set_tests_properties(probe-emulator-clean PROPERTIES
		PASS_REGULAR_EXPRESSION "\"complete\":true.*\"dropped_frames\":0,.*\"frames_depth\":30,\"frames_rgb\":30,\"lost_packets\":0,\"pairs\":(1[5-9]|2[0-9]|30),")
	add_test(NAME probe-emulator-loss COMMAND facekiosk-emulator --faults loss=0.01 -- ${probe} --frames 3)
	set_tests_properties(probe-emulator-loss PROPERTIES
		PASS_REGULAR_EXPRESSION "\"complete\":true.*\"dropped_frames\":[1-9]")
	add_test(NAME probe-emulator-unplug COMMAND facekiosk-emulator --pace --faults unplug=20,replug=300 -- ${probe} --frames 40)
	set_tests_properties(probe-emulator-unplug PROPERTIES
		PASS_REGULAR_EXPRESSION "\"complete\":true.*\"replug_events\":1,.*\"unplug_events\":1"
		FAIL_REGULAR_EXPRESSION "motor 045e:02b0 not found")
	# Without the emulator (this host has no Kinect): one clear message, exit status 1.
	add_test(NAME probe-no-kinect COMMAND ${probe} --frames 1)
	set_tests_properties(probe-no-kinect PROPERTIES PASS_REGULAR_EXPRESSION "\"error\":\"no Kinect found")
	set_tests_properties(probe-emulator-clean probe-emulator-loss probe-emulator-unplug probe-no-kinect PROPERTIES
		LABELS replay TIMEOUT 120 RUN_SERIAL TRUE ENVIRONMENT "ASAN_OPTIONS=verify_asan_link_order=0")
endif()
