# Helpers of the appliance tests: the test NOTIFY_SOCKET and what the end-to-end tests share.
find_package(OpenCV REQUIRED COMPONENTS core videoio)
add_library(facekiosk_appliance_test_support STATIC notify_listener.cpp e2e_helpers.cpp)
facekiosk_target(facekiosk_appliance_test_support)
target_link_libraries(facekiosk_appliance_test_support PUBLIC facekiosk_appliance_core PRIVATE ${OpenCV_LIBS})
