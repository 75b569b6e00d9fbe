# Helpers shared by every folder's CMakeLists.txt.
#
# Include boundaries are enforced by the target graph: a folder's headers are reachable as
# "<folder>/x.h" only through an include directory that its own target exports, built here as
# a symbolic link under the build tree. A target that does not link hal, for instance, cannot
# compile '#include "hal/serial_port.h"'.

set(LIMO_INCLUDE_ROOT "${CMAKE_BINARY_DIR}/limo_include")

# limo_library(NAME <target> FOLDER <path from the source root> [SOURCES ...]
#              [PUBLIC_LIBS ...] [PRIVATE_LIBS ...])
# Makes the folder's library (INTERFACE when it has no sources), exports its headers as
# "<FOLDER>/..." and adds <target>_headers, which compiles every header on its own.
function(limo_library)
  cmake_parse_arguments(ARG "" "NAME;FOLDER" "SOURCES;PUBLIC_LIBS;PRIVATE_LIBS" ${ARGN})
  set(export_dir "${LIMO_INCLUDE_ROOT}/${ARG_NAME}")
  get_filename_component(link_parent "${export_dir}/${ARG_FOLDER}" DIRECTORY)
  file(MAKE_DIRECTORY "${link_parent}")
  if(NOT EXISTS "${export_dir}/${ARG_FOLDER}")
    file(CREATE_LINK "${PROJECT_SOURCE_DIR}/${ARG_FOLDER}" "${export_dir}/${ARG_FOLDER}" SYMBOLIC)
  endif()
  if(ARG_SOURCES)
    add_library(${ARG_NAME} STATIC ${ARG_SOURCES})
    target_include_directories(${ARG_NAME} PUBLIC "${export_dir}")
    target_link_libraries(${ARG_NAME} PUBLIC ${ARG_PUBLIC_LIBS} PRIVATE ${ARG_PRIVATE_LIBS})
  else()
    add_library(${ARG_NAME} INTERFACE)
    target_include_directories(${ARG_NAME} INTERFACE "${export_dir}")
    target_link_libraries(${ARG_NAME} INTERFACE ${ARG_PUBLIC_LIBS})
  endif()

  # Every header compiles on its own (STYLE.md habit 3).
  file(GLOB_RECURSE headers CONFIGURE_DEPENDS RELATIVE "${PROJECT_SOURCE_DIR}"
       "${PROJECT_SOURCE_DIR}/${ARG_FOLDER}/*.h")
  set(stubs)
  foreach(header IN LISTS headers)
    # A subfolder that is a library of its own is checked by that library.
    file(RELATIVE_PATH rel "${PROJECT_SOURCE_DIR}/${ARG_FOLDER}" "${PROJECT_SOURCE_DIR}/${header}")
    get_filename_component(rel_dir "${rel}" DIRECTORY)
    if(rel_dir AND NOT rel_dir MATCHES "^internal" AND
       EXISTS "${PROJECT_SOURCE_DIR}/${ARG_FOLDER}/${rel_dir}/CMakeLists.txt")
      continue()
    endif()
    string(MAKE_C_IDENTIFIER "${header}" stub_name)
    set(stub "${CMAKE_CURRENT_BINARY_DIR}/header_check/${stub_name}.cc")
    set(content "#include \"${header}\"  // must compile alone\n")
    if(EXISTS "${stub}")
      file(READ "${stub}" old)
    else()
      set(old "")
    endif()
    if(NOT old STREQUAL content)
      file(WRITE "${stub}" "${content}")
    endif()
    list(APPEND stubs "${stub}")
  endforeach()
  if(stubs)
    add_library(${ARG_NAME}_headers OBJECT ${stubs})
    target_link_libraries(${ARG_NAME}_headers PRIVATE ${ARG_NAME})
  endif()
endfunction()

# limo_test(NAME <exe> SOURCES ... [LIBS ...] [LABELS ...])
# A GoogleTest executable; each test case becomes a CTest test carrying LABELS.
function(limo_test)
  if(NOT LIMO_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_LIBS} GTest::gmock GTest::gtest_main)
  target_compile_definitions(${ARG_NAME} PRIVATE
      LIMO_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      LIMO_SHARED_DATA_DIR="${LIMO_SHARED_DATA_DIR}"
      LIMO_TEST_TMP_DIR="${CMAKE_BINARY_DIR}/test_tmp")
  set(labels unit ${ARG_LABELS})
  gtest_discover_tests(${ARG_NAME} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS unit)
  # gtest_discover_tests splits a property's list on the way to the discovered tests (only
  # the first label would survive), so the labels are set by a script that CTest runs after
  # discovery, on the list of test names that discovery leaves in <exe>_TESTS.
  set(labels_script "${CMAKE_CURRENT_BINARY_DIR}/${ARG_NAME}_labels.cmake")
  file(CONFIGURE OUTPUT "${labels_script}" CONTENT
       "if(@ARG_NAME@_TESTS)\n  set_tests_properties(\${@ARG_NAME@_TESTS} PROPERTIES LABELS \"@labels@\")\nendif()\n"
       @ONLY)
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${labels_script}")
endfunction()

# limo_benchmark(NAME <exe> SOURCES ... [LIBS ...])
function(limo_benchmark)
  if(NOT LIMO_BUILD_BENCHMARKS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;LIBS" ${ARGN})
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_LIBS} benchmark::benchmark)
endfunction()

# limo_kernel_test(NAME <exe> SOURCES ... [LIBS ...])
# A GoogleTest executable that needs a real kernel CAN stack (vcan): it is not run on the
# host but inside the QEMU guest that scripts/kernel-tests boots (CTest label `kernel`). The
# names of these executables are collected in the global property LIMO_KERNEL_TESTS, from
# which the build writes the guest's manifest. Inside the guest the tests find the files they
# need through the environment (LIMO_GUEST_ROOT: the folder holding the project files copied
# into the guest; LIMO_MAPPER_BIN: the limo-mapper binary; TMPDIR: a writable folder).
function(limo_kernel_test)
  if(NOT LIMO_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;LIBS" ${ARGN})
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_LIBS} GTest::gmock GTest::gtest_main)
  target_include_directories(${ARG_NAME} PRIVATE "${PROJECT_SOURCE_DIR}")
  set_property(GLOBAL APPEND PROPERTY LIMO_KERNEL_TESTS ${ARG_NAME})
endfunction()
