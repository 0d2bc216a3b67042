find_package(GTest REQUIRED)
if(FACEKIOSK_BUILD_BENCHMARKS)
	find_package(benchmark REQUIRED)
endif()

add_subdirectory(support)
add_subdirectory(driver)
if(NOT FACEKIOSK_DRIVER_ONLY)
	add_subdirectory(pipeline)
	add_subdirectory(appliance)
endif()
# The USB/IP wire test and the VM boot test of the Debian package (packaging engineer).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/vm/CMakeLists.txt)
	add_subdirectory(vm)
endif()

# Layering is part of the architecture: driver/ and pipeline/ never include each other, and only
# appliance/ sees both. This check fails the suite when a header crosses the line.
add_test(NAME layering COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
	-P ${CMAKE_CURRENT_SOURCE_DIR}/check_layering.cmake)
set_tests_properties(layering PROPERTIES LABELS "unit")
