cmake_minimum_required(VERSION 3.25)
project(limo_mapper VERSION 0.1.0 DESCRIPTION "Real-time 2D lidar mapper for the AgileX LIMO"
        LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(LIMO_BUILD_TESTS "Build the unit and system tests" ON)
option(LIMO_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(LIMO_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(LIMO_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
set(LIMO_SHARED_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder with the recorded logs (read only; tests skip where it is absent)")

add_compile_options(-Wall -Wextra -Wpedantic -Wno-missing-field-initializers)
if(LIMO_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
  # Eigen assumes glibc's malloc is 16-byte aligned except under AddressSanitizer, where it
  # pads every block itself (handmade_aligned_malloc). Ceres comes prebuilt without the
  # sanitizer, and the linker keeps one copy of each Eigen template both use (for example the
  # AMD ordering), so a block Ceres' copy allocated would be freed the padded way. ASan's
  # malloc is 16-byte aligned on x86-64, so keep Eigen's usual assumption here too.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(BZip2 REQUIRED)
find_package(PNG REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(GPIOD REQUIRED IMPORTED_TARGET libgpiod>=1.6)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)
if(LIMO_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
  enable_testing()
endif()
if(LIMO_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

include(cmake/limo.cmake)

# The folders are the architecture; the order follows the dependency table in DESIGN.md.
add_subdirectory(solvers)
add_subdirectory(core)
add_subdirectory(hal)
add_subdirectory(drivers/tmini_lidar)
add_subdirectory(drivers/limo_base_can)
add_subdirectory(sim_hal)
add_subdirectory(app)
if(LIMO_BUILD_TESTS)
  add_subdirectory(tests)
endif()

# Install layout, the Debian package (CPack) and the packaging checks.
include(cmake/packaging.cmake)
# The kernel-level tests: the guest's manifest and the CTest test that boots it (label kernel).
include(cmake/kernel_tests.cmake)
