# fakenect record/replay: part of facekiosk_driver.
find_package(nlohmann_json REQUIRED)
target_sources(facekiosk_driver PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/fakenect.cpp)
target_link_libraries(facekiosk_driver PRIVATE nlohmann_json::nlohmann_json)
