# The real chain (emulator -> Kinect driver -> face pipeline -> GL avatars) for the e2e test and the soak.
add_library(facekiosk_appliance_kinect_support STATIC kinect_chain.cpp)
facekiosk_target(facekiosk_appliance_kinect_support)
target_link_libraries(facekiosk_appliance_kinect_support PUBLIC facekiosk_appliance facekiosk_appliance_test_support)

# Their recording: two procedural visitors opening the jaw in turn, 3 s looped by the emulator. Rendered
# at build time (about 130 MB, build tree only; ~10 s of CPU).
add_custom_command(OUTPUT ${CMAKE_BINARY_DIR}/kinect-chain-recording/INDEX.txt
	COMMAND ${CMAKE_COMMAND} -E rm -rf ${CMAKE_BINARY_DIR}/kinect-chain-recording
	COMMAND $<TARGET_FILE:facekiosk> synth --scenario ${CMAKE_CURRENT_SOURCE_DIR}/two_visitors.json
		--out ${CMAKE_BINARY_DIR}/kinect-chain-recording --head procedural --quiet
	DEPENDS facekiosk ${CMAKE_CURRENT_SOURCE_DIR}/two_visitors.json
	COMMENT "Rendering the two-visitor recording of the appliance's real-chain tests")
add_custom_target(kinect-chain-recording DEPENDS ${CMAKE_BINARY_DIR}/kinect-chain-recording/INDEX.txt)
