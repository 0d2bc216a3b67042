# The 10-minute soak is a benchmark (FACEKIOSK_SOAK_S=600), never a timed test; its smoke run lasts 2 s.
facekiosk_add_benchmark(facekiosk-bench-appliance-soak SOURCES soak_bench.cpp LIBS facekiosk_appliance_core)
if(TEST facekiosk-bench-appliance-soak-smoke)
	set_property(TEST facekiosk-bench-appliance-soak-smoke APPEND PROPERTY ENVIRONMENT FACEKIOSK_SOAK_S=2)
endif()
# The same soak on the real chain (emulator -> Kinect driver -> FacePipeline -> GL avatar): FACEKIOSK_SOAK_S=600
# for the issue's 10 minutes. Its smoke run streams 5 s, alone (the umockdev-paced stream wants the cores).
facekiosk_add_benchmark(facekiosk-bench-appliance-soak-kinect SOURCES soak_kinect_bench.cpp
	LIBS facekiosk_appliance_kinect_support)
if(TARGET facekiosk-bench-appliance-soak-kinect)
	add_dependencies(facekiosk-bench-appliance-soak-kinect kinect-chain-recording facekiosk-emulator)
endif()
if(TEST facekiosk-bench-appliance-soak-kinect-smoke)
	set_property(TEST facekiosk-bench-appliance-soak-kinect-smoke APPEND PROPERTY ENVIRONMENT FACEKIOSK_SOAK_S=5)
	set_tests_properties(facekiosk-bench-appliance-soak-kinect-smoke PROPERTIES RUN_SERIAL TRUE)
endif()
