# Helpers of the appliance tests: the test NOTIFY_SOCKET.
add_library(facekiosk_appliance_test_support STATIC notify_listener.cpp)
facekiosk_target(facekiosk_appliance_test_support)
