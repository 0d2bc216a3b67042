# The libgpiod button source on a gpio-sim chip: skips (77) without gpio-sim; run as root in the VM test.
if(FACEKIOSK_WITH_GPIOD)
	facekiosk_add_test(facekiosk-test-appliance-gpiod SOURCES gpiod_buttons_test.cpp
		LIBS facekiosk_appliance_core LABELS appliance)
endif()
