# The T-mini Pro driver with its device model, and `limo-mapper lidar` end to end.
limo_test(NAME tmini_driver_sim_test SOURCES tmini_driver_sim_test.cc
          LIBS limo_tmini_lidar limo_sim_hal LABELS lidar)

# `lidar capture` (the command function, against the model) and `lidar decode` (the binary).
limo_test(NAME lidar_cli_test SOURCES lidar_cli_test.cc ${PROJECT_SOURCE_DIR}/app/cmd_lidar.cc
          LIBS limo_app limo_hal_linux LABELS lidar cli)
if(TARGET lidar_cli_test)
  target_compile_definitions(lidar_cli_test PRIVATE LIMO_MAPPER_BIN="$<TARGET_FILE:limo-mapper>")
  add_dependencies(lidar_cli_test limo-mapper)
endif()

# The run phase allocates nothing (the guard is absent from sanitizer builds).
if(TARGET limo_alloc_guard)
  limo_test(NAME tmini_driver_alloc_test SOURCES tmini_driver_alloc_test.cc
            LIBS limo_alloc_guard limo_tmini_lidar limo_sim_hal LABELS alloc lidar)
endif()
