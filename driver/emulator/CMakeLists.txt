# The emulated Kinect. facekiosk_emulator: the transport-independent device model (linked by tests and
# by every transport); facekiosk_emulator_umockdev: the umockdev usbdevfs transport; and the
# executable facekiosk-emulator that runs a command with the emulated device visible to libusb.
add_library(facekiosk_emulator STATIC device_model.cpp frame_sources.cpp)
add_library(facekiosk::emulator ALIAS facekiosk_emulator)
target_link_libraries(facekiosk_emulator PUBLIC facekiosk_driver facekiosk_build_flags)
