# Interop with Debian's libfreenect 0.5.3 (libfreenect-dev, libfreenect-bin): our emulator serves
# libfreenect, fakenect-record records from it, and fakenect replays our recordings.
pkg_check_modules(INTEROP_FREENECT REQUIRED IMPORTED_TARGET libfreenect)

add_executable(facekiosk-interop-freenect-client freenect_client.c)
target_link_libraries(facekiosk-interop-freenect-client PRIVATE PkgConfig::INTEROP_FREENECT)
target_compile_options(facekiosk-interop-freenect-client PRIVATE -Wall -Wextra $<$<BOOL:${FACEKIOSK_WERROR}>:-Werror>)
set_target_properties(facekiosk-interop-freenect-client PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)

facekiosk_add_test(facekiosk-test-interop-freenect
	SOURCES interop_test.cpp
	LIBS facekiosk::emulator
	LABELS interop
	TIMEOUT 300)
add_dependencies(facekiosk-test-interop-freenect facekiosk-interop-freenect-client facekiosk-emulator)
target_compile_definitions(facekiosk-test-interop-freenect PRIVATE
	FREENECT_CLIENT="$<TARGET_FILE:facekiosk-interop-freenect-client>"
	EMULATOR="$<TARGET_FILE:facekiosk-emulator>"
	FAKENECT_LIBDIR="${INTEROP_FREENECT_LIBDIR}/fakenect")

# Paced streams through umockdev: run alone, not beside another test on 2 cores.
set_tests_properties(facekiosk-test-interop-freenect PROPERTIES RUN_SERIAL TRUE)
