# facekiosk_driver: the Kinect only (USB, protocol, streams, motor, record/replay, the emulated device).
# No vision code, and no include of pipeline/ or appliance/ headers (tests/check_layering.cmake).
find_package(spdlog REQUIRED)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
# Debayering only (cv::cvtColor); no other vision code lives in driver/.
find_package(OpenCV REQUIRED COMPONENTS core imgproc)

add_library(facekiosk_driver STATIC log.cpp kinect_protocol.cpp packet_assembler.cpp conversions.cpp registration.cpp
	libusb_transport.cpp kinect_device.cpp motor.cpp)
add_library(facekiosk::driver ALIAS facekiosk_driver)
target_link_libraries(facekiosk_driver PUBLIC facekiosk_build_flags spdlog::spdlog PRIVATE PkgConfig::LIBUSB opencv_core opencv_imgproc)

# Sub-folders add their sources to facekiosk_driver (target_sources) or define their own executables.
foreach(sub recording emulator)
	if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
		add_subdirectory(${sub})
	endif()
endforeach()
