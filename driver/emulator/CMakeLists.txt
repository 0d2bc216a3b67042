# The emulated Kinect. facekiosk_emulator: the transport-independent device model (linked by tests and
# by every transport); facekiosk_emulator_umockdev: the umockdev usbdevfs transport; and the
# executable facekiosk-emulator that runs a command with the emulated device visible to libusb.
add_library(facekiosk_emulator STATIC device_model.cpp frame_sources.cpp)
add_library(facekiosk::emulator ALIAS facekiosk_emulator)
target_link_libraries(facekiosk_emulator PUBLIC facekiosk_driver facekiosk_build_flags)

pkg_check_modules(UMOCKDEV REQUIRED IMPORTED_TARGET umockdev-1.0 glib-2.0 gobject-2.0)
pkg_get_variable(UMOCKDEV_LIBDIR umockdev-1.0 libdir)
add_library(facekiosk_emulator_umockdev STATIC umockdev_kinect.cpp)
add_library(facekiosk::emulator_umockdev ALIAS facekiosk_emulator_umockdev)
target_link_libraries(facekiosk_emulator_umockdev PUBLIC facekiosk_emulator PkgConfig::UMOCKDEV)
target_compile_definitions(facekiosk_emulator_umockdev PRIVATE FACEKIOSK_UMOCKDEV_LIBDIR="${UMOCKDEV_LIBDIR}")

add_executable(facekiosk-emulator emulator_main.cpp)
facekiosk_target(facekiosk-emulator)
target_link_libraries(facekiosk-emulator PRIVATE facekiosk_emulator_umockdev)

# The USB/IP transport (its own engineer's sub-folder), when present; tests/vm adds it otherwise.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/usbip/CMakeLists.txt)
	add_subdirectory(usbip)
endif()
