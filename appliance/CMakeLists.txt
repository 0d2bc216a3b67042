# facekiosk_appliance: wiring, threads, states, display, buttons, watchdog, config, metrics, the daemon
# and the command-line tool. The only folder that sees both driver/ and pipeline/.
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)

add_library(facekiosk_appliance STATIC log.cpp)
add_library(facekiosk::appliance ALIAS facekiosk_appliance)
target_link_libraries(facekiosk_appliance PUBLIC facekiosk_build_flags facekiosk_driver facekiosk_pipeline
	spdlog::spdlog CLI11::CLI11)

add_subdirectory(cli)
