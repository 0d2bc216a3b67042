# pipeline tests: each sub-folder registers its executables with facekiosk_add_test().
file(GLOB subdirs LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(sub ${subdirs})
	if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
		add_subdirectory(${sub})
	endif()
endforeach()
