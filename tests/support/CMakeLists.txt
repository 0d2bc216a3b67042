# Shared test helpers: requirement-based skipping (exit 77), the shared-data location, and an
# allocation counter for "no allocation per frame" assertions.
add_library(facekiosk_test_support STATIC test_main.cpp test_support.cpp)
facekiosk_target(facekiosk_test_support)
target_link_libraries(facekiosk_test_support PUBLIC GTest::gtest)

# Replaces the global operator new/delete: link it only into executables that count allocations.
add_library(facekiosk_alloc_counter STATIC alloc_counter.cpp)
facekiosk_target(facekiosk_alloc_counter)
