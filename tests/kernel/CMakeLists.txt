# Tests that need a real kernel CAN stack (vcan): built here, run inside the QEMU guest by
# scripts/kernel-tests (CTest test `kernel_tests`, label kernel; see cmake/kernel_tests.cmake).
# Each limo_kernel_test() executable runs in the guest with vcan0 up, LIMO_GUEST_ROOT,
# LIMO_MAPPER_BIN and TMPDIR set.

# The guest itself: the harness's contract (files, environment) and a raw CAN socket on vcan0.
limo_kernel_test(NAME guest_smoke_test SOURCES guest_smoke_test.cc)
