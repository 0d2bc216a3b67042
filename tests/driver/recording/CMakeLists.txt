facekiosk_add_test(facekiosk-test-fakenect
	SOURCES fakenect_test.cpp
	LIBS facekiosk::driver
	LABELS unit)
