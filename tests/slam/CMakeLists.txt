# Local SLAM end to end on simulated scans.
limo_test(NAME local_slam_test SOURCES local_slam_test.cc LIBS limo_core limo_sim_hal LABELS slam)
if(LIMO_SANITIZE AND TARGET local_slam_test)
  # Shorter runs where they are slow in Debug with ASan/UBSan (Ceres above all).
  target_compile_definitions(local_slam_test PRIVATE LIMO_SANITIZED_BUILD=1)
endif()
