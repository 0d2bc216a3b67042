# pipeline/assets: OBJ read/write and the ICT-FaceKit loader (extracts ../shared's archive into a cache).
find_package(nlohmann_json REQUIRED)
target_sources(facekiosk_pipeline PRIVATE obj_io.cpp ict_facekit.cpp)
target_link_libraries(facekiosk_pipeline PRIVATE nlohmann_json::nlohmann_json)
