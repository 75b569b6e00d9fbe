# Tests that need a real kernel CAN stack (vcan): built here, run inside the QEMU guest by
# scripts/kernel-tests (CTest test `kernel_tests`, label kernel; see cmake/kernel_tests.cmake).
# Each limo_kernel_test() executable runs in the guest with vcan0 up, LIMO_GUEST_ROOT,
# LIMO_MAPPER_BIN and TMPDIR set.

# The guest itself: the harness's contract (files, environment) and a raw CAN socket on vcan0.
limo_kernel_test(NAME guest_smoke_test SOURCES guest_smoke_test.cc)

# hal::SocketCanBus on vcan0: frames, filters, timestamps, error frames, down/up, a flood.
limo_kernel_test(NAME socket_can_vcan_test SOURCES socket_can_vcan_test.cc LIBS limo_hal_linux)
# limo::Chassis against sim::LimoBaseModel over vcan0 on the real clock.
limo_kernel_test(NAME chassis_vcan_test SOURCES chassis_vcan_test.cc
                 LIBS limo_base_can limo_sim_hal limo_hal_linux)
# `limo-mapper run` with its chassis on vcan0 and the base model in the test process.
limo_kernel_test(NAME daemon_vcan_test
                 SOURCES daemon_vcan_test.cc ${PROJECT_SOURCE_DIR}/app/map_files.cc
                         ${PROJECT_SOURCE_DIR}/app/trajectory_file.cc
                 LIBS limo_control limo_sim_hal limo_hal_linux PNG::PNG)
if(TARGET daemon_vcan_test)
  # Fallbacks for a run outside the guest (the guest sets LIMO_MAPPER_BIN, LIMO_GUEST_ROOT).
  target_compile_definitions(daemon_vcan_test PRIVATE
                             LIMO_HOST_MAPPER_BIN="$<TARGET_FILE:limo-mapper>"
                             LIMO_HOST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
