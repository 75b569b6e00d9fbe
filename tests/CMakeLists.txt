# System tests and repository checks.

add_subdirectory(support)
add_subdirectory(static_lm)
add_subdirectory(alloc_guard)
add_subdirectory(lidar)
add_subdirectory(slam)
add_subdirectory(daemon)
add_subdirectory(reliability)
add_subdirectory(kernel)

add_test(NAME include_boundaries
         COMMAND "${PROJECT_SOURCE_DIR}/scripts/check_includes" "${PROJECT_SOURCE_DIR}")
# The check must be able to fail: a fixture tree with crossing includes is rejected.
add_test(NAME include_boundaries_rejects_crossing
         COMMAND "${PROJECT_SOURCE_DIR}/scripts/check_includes"
                 "${PROJECT_SOURCE_DIR}/tests/boundary_fixture")
set_tests_properties(include_boundaries_rejects_crossing PROPERTIES
                     PASS_REGULAR_EXPRESSION "check_includes: 2 include\\(s\\) cross")
add_test(NAME format COMMAND "${PROJECT_SOURCE_DIR}/scripts/check_format" "${PROJECT_SOURCE_DIR}")
set_tests_properties(include_boundaries include_boundaries_rejects_crossing format
                     PROPERTIES LABELS "repo")

limo_test(NAME cli_test SOURCES cli_test.cc LABELS cli)
target_compile_definitions(cli_test PRIVATE LIMO_MAPPER_BIN="$<TARGET_FILE:limo-mapper>"
                                            LIMO_VERSION="${PROJECT_VERSION}")
add_dependencies(cli_test limo-mapper)
target_include_directories(cli_test PRIVATE "${PROJECT_SOURCE_DIR}")

# The Ceres backend against Cartographer's dumped results (skips when the data is absent).
limo_test(NAME ceres_workload_test SOURCES ceres_workload_test.cc
          LIBS limo_core limo_ceres_scan_matcher limo_test_workloads LABELS solvers)

# The static LM against Ceres on random problems (fewer of them under the sanitizers).
limo_test(NAME solver_agreement_test SOURCES solver_agreement_test.cc
          LIBS limo_core limo_static_lm limo_ceres_scan_matcher LABELS solvers)
if(LIMO_SANITIZE AND TARGET solver_agreement_test)
  target_compile_definitions(solver_agreement_test PRIVATE LIMO_SANITIZED_BUILD=1)
  target_compile_definitions(ceres_workload_test PRIVATE LIMO_SANITIZED_BUILD=1)
endif()

# limo-mapper bench solvers end to end (a few cases; speeds are not asserted).
limo_test(NAME bench_solvers_test SOURCES bench_solvers_test.cc LIBS limo_core LABELS bench_smoke)
target_compile_definitions(bench_solvers_test PRIVATE
                           LIMO_MAPPER_BIN="$<TARGET_FILE:limo-mapper>")
add_dependencies(bench_solvers_test limo-mapper)

# The relations metric and the trajectory file (app/), with the raw odometry of the Intel and
# ACES logs (skips when the data is absent); `limo-mapper eval` end to end.
limo_test(NAME relations_metric_test
          SOURCES ${PROJECT_SOURCE_DIR}/app/relations_metric_test.cc
                  ${PROJECT_SOURCE_DIR}/app/relations_metric.cc
                  ${PROJECT_SOURCE_DIR}/app/trajectory_file.cc
          LIBS limo_app BZip2::BZip2 LABELS eval)
limo_test(NAME eval_cli_test SOURCES eval_cli_test.cc LABELS eval cli)
if(TARGET eval_cli_test)
  target_compile_definitions(eval_cli_test PRIVATE LIMO_MAPPER_BIN="$<TARGET_FILE:limo-mapper>")
  add_dependencies(eval_cli_test limo-mapper)
endif()

limo_test(NAME limo_chassis_sim_test SOURCES limo_chassis_sim_test.cc
          LIBS limo_base_can limo_sim_hal LABELS chassis)
limo_test(NAME limo_chassis_cli_test
          SOURCES limo_chassis_cli_test.cc ${PROJECT_SOURCE_DIR}/app/cmd_chassis.cc
          LIBS limo_app limo_hal_linux LABELS chassis cli)
limo_test(NAME map_files_test
          SOURCES ${PROJECT_SOURCE_DIR}/app/map_files_test.cc ${PROJECT_SOURCE_DIR}/app/map_files.cc
          LIBS limo_app PNG::PNG LABELS map)
if(TARGET limo_alloc_guard)
  limo_test(NAME limo_chassis_alloc_test SOURCES limo_chassis_alloc_test.cc
            LIBS limo_alloc_guard limo_base_can limo_sim_hal LABELS alloc chassis)
endif()

# limo-mapper demo's simulation: the models, the real drivers and local SLAM on the shipped
# world (a shortened path).
limo_test(NAME demo_test SOURCES demo_test.cc ${PROJECT_SOURCE_DIR}/app/demo_sim.cc
          LIBS limo_app LABELS demo)
# The demo over the whole office floor (label long: 14 s under the sanitizers).
limo_test(NAME demo_long_test SOURCES demo_long_test.cc ${PROJECT_SOURCE_DIR}/app/demo_sim.cc
          LIBS limo_app LABELS demo long)
limo_test(NAME demo_cli_test SOURCES demo_cli_test.cc LABELS demo cli)
target_compile_definitions(demo_cli_test PRIVATE LIMO_MAPPER_BIN="$<TARGET_FILE:limo-mapper>"
    LIMO_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config" LIMO_LASER_CONFIG="freiburg.toml")
add_dependencies(demo_cli_test limo-mapper)

# limo-mapper replay end to end on a generated log.
limo_test(NAME replay_cli_test SOURCES replay_cli_test.cc LIBS limo_sim_hal BZip2::BZip2
          LABELS slam cli)
target_compile_definitions(replay_cli_test PRIVATE LIMO_MAPPER_BIN="$<TARGET_FILE:limo-mapper>")
target_include_directories(replay_cli_test PRIVATE "${PROJECT_SOURCE_DIR}" "${PROJECT_SOURCE_DIR}/tests/slam")
add_dependencies(replay_cli_test limo-mapper)

# Wrong loop closures injected into the replayed Intel graph: DCS keeps the trajectory, Huber
# does not (label data; about one replay of Intel).
limo_test(NAME loop_closure_outliers_test SOURCES loop_closure_outliers_test.cc
          ${PROJECT_SOURCE_DIR}/app/replay.cc ${PROJECT_SOURCE_DIR}/app/slam_config.cc
          ${PROJECT_SOURCE_DIR}/app/toml_limits.cc
          LIBS limo_app BZip2::BZip2 LABELS slam data)
target_include_directories(loop_closure_outliers_test PRIVATE "${PROJECT_SOURCE_DIR}")

# Whole-log replays of the Freiburg logs where they are at hand: the accuracy targets,
# determinism, the demo's Intel part (label data: the sanitizer preset leaves them out).
limo_test(NAME freiburg_replay_test SOURCES freiburg_replay_test.cc LABELS slam cli data)
target_compile_definitions(freiburg_replay_test PRIVATE
                           LIMO_MAPPER_BIN="$<TARGET_FILE:limo-mapper>")
target_include_directories(freiburg_replay_test PRIVATE "${PROJECT_SOURCE_DIR}")
add_dependencies(freiburg_replay_test limo-mapper)
