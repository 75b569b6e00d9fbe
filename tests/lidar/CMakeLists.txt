# The T-mini Pro driver with its device model, and `limo-mapper lidar` end to end.
limo_test(NAME tmini_driver_sim_test SOURCES tmini_driver_sim_test.cc
          LIBS limo_tmini_lidar limo_sim_hal LABELS lidar)
