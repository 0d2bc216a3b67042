# pipeline/face: the paper's face pipeline (segmentation, ICP pose, landmarks, measurements, ranges, weights).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc calib3d)
pkg_check_modules(DLIB REQUIRED IMPORTED_TARGET dlib-1)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
# FLANN is used header-only (its serialisation needs lz4); Debian's flann.pc also names the shared library.
find_path(FLANN_INCLUDE_DIR flann/flann.hpp REQUIRED)

target_sources(facekiosk_pipeline PRIVATE
	brow_refiner.cpp
	crosstalk.cpp
	dlib_landmark_detector.cpp
	expression.cpp
	face_pipeline.cpp
	generic_face.cpp
	head_segmenter.cpp
	icp.cpp
	lip_refiner.cpp
	measurements.cpp
	pose_bias.cpp
	sample_set.cpp)
target_include_directories(facekiosk_pipeline SYSTEM PUBLIC ${FLANN_INCLUDE_DIR} ${OpenCV_INCLUDE_DIRS})
# dlib.pc lists BLAS/LAPACK as bare paths, which CMake puts before the objects: name them again.
target_link_libraries(facekiosk_pipeline PUBLIC Eigen3::Eigen ${OpenCV_LIBS} PkgConfig::DLIB PkgConfig::LZ4 lapack blas)
# dlib's HOG detector and shape predictor are header templates: -O3 here makes them ~2x faster
# (FACE_DATA.md section 1); still no -march, the Debian baseline.
set_source_files_properties(dlib_landmark_detector.cpp PROPERTIES COMPILE_OPTIONS "-O3")
