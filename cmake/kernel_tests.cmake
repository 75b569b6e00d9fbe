# The kernel-level tests (issue #8): every limo_kernel_test() executable runs inside a QEMU
# guest booted by scripts/kernel-tests, which needs the build's binaries listed in
# ${CMAKE_BINARY_DIR}/kernel/manifest.txt. Included at the end of the top-level
# CMakeLists.txt, after every folder has added its tests.
#
# manifest.txt, one binary a line: "test <path>" for each kernel test, "mapper <path>" for
# limo-mapper (LIMO_MAPPER_BIN in the guest).

if(NOT LIMO_BUILD_TESTS OR NOT TARGET limo-mapper)
  return()
endif()

get_property(limo_kernel_tests GLOBAL PROPERTY LIMO_KERNEL_TESTS)
set(limo_kernel_manifest "")
foreach(test IN LISTS limo_kernel_tests)
  string(APPEND limo_kernel_manifest "test $<TARGET_FILE:${test}>\n")
endforeach()
string(APPEND limo_kernel_manifest "mapper $<TARGET_FILE:limo-mapper>\n")
file(GENERATE OUTPUT "${CMAKE_BINARY_DIR}/kernel/manifest.txt" CONTENT "${limo_kernel_manifest}")

# Built by default (ALL), so `cmake --build` leaves every binary of the manifest in place.
add_custom_target(kernel_test_binaries ALL)
add_dependencies(kernel_test_binaries limo-mapper ${limo_kernel_tests})

# One CTest test boots the guest and runs them all. 77: qemu or busybox is not installed (a
# skip, unless LIMO_REQUIRE_KERNEL_TESTS=1). RUN_SERIAL: the emulated guest keeps both cores
# busy, and the timing-sensitive tests of the rest of the suite should not share them.
add_test(NAME kernel_tests
         COMMAND "${PROJECT_SOURCE_DIR}/scripts/kernel-tests" "${CMAKE_BINARY_DIR}")
set_tests_properties(kernel_tests PROPERTIES
                     LABELS kernel SKIP_RETURN_CODE 77 TIMEOUT 900 RUN_SERIAL TRUE PROCESSORS 2)
