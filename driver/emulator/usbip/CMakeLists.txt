# The USB/IP transport of the emulated Kinect: the wire format, the server, and the executable
# facekiosk-usbip-kinect that the VM boot test (tests/vm) runs inside the guest.
add_library(facekiosk_emulator_usbip STATIC usbip_protocol.cpp usbip_server.cpp)
add_library(facekiosk::emulator_usbip ALIAS facekiosk_emulator_usbip)
target_link_libraries(facekiosk_emulator_usbip PUBLIC facekiosk_emulator facekiosk_build_flags)

add_executable(facekiosk-usbip-kinect usbip_kinect_main.cpp)
facekiosk_target(facekiosk-usbip-kinect)
target_link_libraries(facekiosk-usbip-kinect PRIVATE facekiosk_emulator_usbip)
