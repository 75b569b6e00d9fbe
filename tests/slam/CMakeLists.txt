# Local SLAM end to end on simulated scans.
limo_test(NAME local_slam_test SOURCES local_slam_test.cc LIBS limo_core limo_sim_hal LABELS slam)
