# build/bin/facekiosk: one executable, one source file per subcommand (cmd_<name>.cpp).
file(GLOB FACEKIOSK_CLI_COMMANDS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
add_executable(facekiosk main.cpp ${FACEKIOSK_CLI_COMMANDS})
facekiosk_target(facekiosk)
target_link_libraries(facekiosk PRIVATE facekiosk_appliance)
install(TARGETS facekiosk RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# The demo's synthetic visitor: a short recording of the project's own procedural head going through
# expressions, rendered at build time (ICT-FaceKit is not there on a fresh machine). About 135 MB for
# 90 frames, in the build tree only.
add_custom_command(OUTPUT ${CMAKE_BINARY_DIR}/demo-recording/INDEX.txt
	COMMAND ${CMAKE_COMMAND} -E rm -rf ${CMAKE_BINARY_DIR}/demo-recording
	COMMAND $<TARGET_FILE:facekiosk> synth --scenario ${PROJECT_SOURCE_DIR}/tests/scenarios/demo.json
		--out ${CMAKE_BINARY_DIR}/demo-recording --head procedural --quiet
	DEPENDS facekiosk ${PROJECT_SOURCE_DIR}/tests/scenarios/demo.json
	COMMENT "Rendering the synthetic demo recording")
add_custom_target(demo-recording DEPENDS ${CMAKE_BINARY_DIR}/demo-recording/INDEX.txt)
