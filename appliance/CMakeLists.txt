# facekiosk_appliance: wiring, threads, states, display, buttons, watchdog, config, metrics, the daemon
# and the command-line tool. The only folder that sees both driver/ and pipeline/.
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(SDL2 REQUIRED)
pkg_check_modules(LIBDRM REQUIRED IMPORTED_TARGET libdrm)
# toml++ is used header-only (config.cpp defines TOML_HEADER_ONLY): only its include path is needed.
find_path(TOMLPP_INCLUDE_DIR toml++/toml.h REQUIRED)

# The runtime core: everything but the wiring of the real driver and pipeline (daemon.cpp), so that its
# tests build and run without them (only header-only pipeline/blendshapes.h is used).
add_library(facekiosk_appliance_core STATIC log.cpp
	config.cpp buttons.cpp metrics.cpp service_notify.cpp state.cpp canvas.cpp screens.cpp synthetic.cpp
	scanout.cpp display.cpp display_file.cpp display_drm.cpp display_fbdev.cpp display_window.cpp
	app.cpp frame.cpp)
target_link_libraries(facekiosk_appliance_core PUBLIC facekiosk_build_flags spdlog::spdlog
	PRIVATE ${OpenCV_LIBS} SDL2::SDL2 PkgConfig::LIBDRM)
target_include_directories(facekiosk_appliance_core PRIVATE ${TOMLPP_INCLUDE_DIR})

add_library(facekiosk_appliance STATIC daemon.cpp wiring_pipeline.cpp wiring_kinect.cpp)
add_library(facekiosk::appliance ALIAS facekiosk_appliance)
target_link_libraries(facekiosk_appliance PUBLIC facekiosk_build_flags facekiosk_appliance_core facekiosk_driver
	facekiosk_pipeline spdlog::spdlog CLI11::CLI11)

if(FACEKIOSK_WITH_GPIOD)
	pkg_check_modules(LIBGPIOD REQUIRED IMPORTED_TARGET libgpiod)
	target_sources(facekiosk_appliance_core PRIVATE gpiod_buttons.cpp)
	target_link_libraries(facekiosk_appliance_core PRIVATE PkgConfig::LIBGPIOD)
	target_compile_definitions(facekiosk_appliance_core PUBLIC FACEKIOSK_HAVE_GPIOD=1)
endif()
if(FACEKIOSK_WITH_SYSTEMD)
	pkg_check_modules(LIBSYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
	target_link_libraries(facekiosk_appliance_core PRIVATE PkgConfig::LIBSYSTEMD)
	target_compile_definitions(facekiosk_appliance_core PRIVATE FACEKIOSK_HAVE_SYSTEMD=1)
endif()

# The configuration parser alone, for the libFuzzer target (tests/appliance/fuzz).
add_library(facekiosk_appliance_config STATIC config.cpp)
target_link_libraries(facekiosk_appliance_config PUBLIC facekiosk_build_flags)
target_include_directories(facekiosk_appliance_config PRIVATE ${TOMLPP_INCLUDE_DIR})

add_executable(facekioskd daemon_main.cpp)
facekiosk_target(facekioskd)
target_link_libraries(facekioskd PRIVATE facekiosk_appliance)
install(TARGETS facekioskd RUNTIME DESTINATION ${CMAKE_INSTALL_SBINDIR})

add_subdirectory(cli)
