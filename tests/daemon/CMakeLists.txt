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
endif()
