facekiosk_add_test(facekiosk-test-emulator-model
	SOURCES device_model_test.cpp
	LIBS facekiosk::emulator
	LABELS unit)
