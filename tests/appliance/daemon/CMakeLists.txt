# facekioskd as a process (needs the daemon built; the test skips with 77 otherwise).
facekiosk_add_test(facekiosk-test-appliance-daemon SOURCES daemon_test.cpp
	LIBS facekiosk_appliance_test_support LABELS appliance TIMEOUT 120)
if(TARGET facekioskd)
	add_dependencies(facekiosk-test-appliance-daemon facekioskd)
endif()
