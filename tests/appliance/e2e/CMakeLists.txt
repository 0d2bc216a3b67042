find_package(OpenCV REQUIRED COMPONENTS core videoio)
# About 60 s: the issue's end-to-end scenario (FACEKIOSK_E2E_STEADY_S=N shortens the steady part).
facekiosk_add_test(facekiosk-test-appliance-e2e SOURCES e2e_test.cpp
	LIBS facekiosk_appliance_core facekiosk_appliance_test_support ${OpenCV_LIBS} LABELS appliance TIMEOUT 240)
# Its frame-rate and latency-spread assertions are the issue's acceptance criteria: run it alone so that
# the other tests do not compete for the two cores while it measures.
set_tests_properties(facekiosk-test-appliance-e2e PROPERTIES RUN_SERIAL TRUE)

# The same scenario on the real chain: facekiosk-emulator -> libusb -> KinectDevice -> FacePipeline -> GL
# avatars -> the file sink (about 90 s; FACEKIOSK_E2E_STEADY_S=N shortens the steady 60 s). It re-runs
# itself under the emulator, and skips (77) without the emulator, the recording or umockdev.
facekiosk_add_test(facekiosk-test-appliance-e2e-kinect SOURCES e2e_kinect_test.cpp
	LIBS facekiosk_appliance_kinect_support facekiosk_appliance_test_support ${OpenCV_LIBS}
	LABELS appliance TIMEOUT 300)
set_tests_properties(facekiosk-test-appliance-e2e-kinect PROPERTIES RUN_SERIAL TRUE)
add_dependencies(facekiosk-test-appliance-e2e-kinect kinect-chain-recording facekiosk-emulator)

# About 5 s: the watchdog pings go on while the metrics textfile's write is blocked.
facekiosk_add_test(facekiosk-test-appliance-slow-disk SOURCES slow_disk_test.cpp
	LIBS facekiosk_appliance_core facekiosk_appliance_test_support ${OpenCV_LIBS} LABELS appliance TIMEOUT 120)
