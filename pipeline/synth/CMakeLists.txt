# pipeline/synth: scenarios, scene composition, the Kinect depth and Bayer models, truth rows
# (facekiosk synth, docs/synth.md).
find_package(OpenCV REQUIRED COMPONENTS core imgproc)
find_package(nlohmann_json REQUIRED)
target_sources(facekiosk_pipeline PRIVATE scenario.cpp kinect_model.cpp scene.cpp)
target_link_libraries(facekiosk_pipeline PRIVATE nlohmann_json::nlohmann_json opencv_core opencv_imgproc)
