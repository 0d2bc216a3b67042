# build/bin/facekiosk: one executable, one source file per subcommand (cmd_<name>.cpp).
file(GLOB FACEKIOSK_CLI_COMMANDS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
add_executable(facekiosk main.cpp ${FACEKIOSK_CLI_COMMANDS})
facekiosk_target(facekiosk)
target_link_libraries(facekiosk PRIVATE facekiosk_appliance)
install(TARGETS facekiosk RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
