# The daemon on the simulated robot: as a child process driven through its control socket
# (daemon_test), and in this process with faults injected into the robot (daemon_faults_test).
set(LIMO_DAEMON_APP_SOURCES
    ${PROJECT_SOURCE_DIR}/app/daemon_config.cc ${PROJECT_SOURCE_DIR}/app/slam_config.cc
    ${PROJECT_SOURCE_DIR}/app/toml_limits.cc
    ${PROJECT_SOURCE_DIR}/app/sim_robot.cc ${PROJECT_SOURCE_DIR}/app/demo_sim.cc
    ${PROJECT_SOURCE_DIR}/app/gpio_panel.cc ${PROJECT_SOURCE_DIR}/app/systemd_notify.cc
    ${PROJECT_SOURCE_DIR}/app/map_files.cc ${PROJECT_SOURCE_DIR}/app/trajectory_file.cc)
limo_test(NAME daemon_test
          SOURCES daemon_test.cc ${PROJECT_SOURCE_DIR}/app/map_files.cc
                  ${PROJECT_SOURCE_DIR}/app/trajectory_file.cc
          LIBS limo_control PNG::PNG LABELS daemon)
limo_test(NAME daemon_faults_test SOURCES daemon_faults_test.cc ${LIMO_DAEMON_APP_SOURCES}
          LIBS limo_daemon PNG::PNG LABELS daemon)
if(TARGET daemon_test)
  foreach(test daemon_test daemon_faults_test)
    target_compile_definitions(${test} PRIVATE LIMO_MAPPER_BIN="$<TARGET_FILE:limo-mapper>")
    add_dependencies(${test} limo-mapper)
  endforeach()
  target_include_directories(daemon_test PRIVATE "${PROJECT_SOURCE_DIR}")
  target_include_directories(daemon_faults_test PRIVATE "${PROJECT_SOURCE_DIR}")
  # The end-to-end map is measured with the daemon on a machine of its own, as on the robot:
  # no other test beside it. Starved of the CPU (a sanitizer suite beside it) its map can
  # break at the start of a turn (docs/benchmarks.md, "Daemon"), which this test does not
  # measure.
  set(serial_script "${CMAKE_CURRENT_BINARY_DIR}/daemon_test_serial.cmake")
  file(WRITE "${serial_script}"
       "if(daemon_test_TESTS)
"
       "  set_tests_properties(DaemonTest.MapsTheFurnishedRoomAndItsRecordingReplaysToTheSameTrajectory
"
       "                       PROPERTIES RUN_SERIAL TRUE)
"
       "endif()
")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${serial_script}")
endif()
