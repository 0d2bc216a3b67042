# Unit tests of the host side of the driver: protocol, assembly, conversions, registration, device
# logic over a fake transport. The device-level tests against the emulator carry the label "replay".
facekiosk_add_test(facekiosk-test-driver-core
	SOURCES test_kinect_protocol.cpp test_packet_assembler.cpp test_conversions.cpp
	LIBS facekiosk_driver facekiosk_alloc_counter
	LABELS unit)
