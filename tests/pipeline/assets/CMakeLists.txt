facekiosk_add_test(facekiosk-test-obj-io SOURCES test_obj_io.cpp LIBS facekiosk_pipeline LABELS unit)
facekiosk_add_test(facekiosk-test-ict-facekit SOURCES test_ict_facekit.cpp LIBS facekiosk_pipeline LABELS unit)
