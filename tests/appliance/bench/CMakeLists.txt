# The 10-minute soak is a benchmark (FACEKIOSK_SOAK_S=600), never a timed test; its smoke run lasts 2 s.
facekiosk_add_benchmark(facekiosk-bench-appliance-soak SOURCES soak_bench.cpp LIBS facekiosk_appliance_core)
if(TEST facekiosk-bench-appliance-soak-smoke)
	set_property(TEST facekiosk-bench-appliance-soak-smoke APPEND PROPERTY ENVIRONMENT FACEKIOSK_SOAK_S=2)
endif()
