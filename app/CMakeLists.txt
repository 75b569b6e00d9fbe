# app/: the limo-mapper binary. Subcommands live in cmd_<name>.cc beside main.cc.
limo_library(NAME limo_app FOLDER app SOURCES atomic_file.cc
  PUBLIC_LIBS limo_core limo_solvers limo_hal limo_tmini_lidar limo_base_can limo_sim_hal
              CLI11::CLI11 PkgConfig::TOMLPP PkgConfig::SYSTEMD)
add_executable(limo-mapper main.cc
  cmd_bench.cc bench_plot.cc bench_slam.cc bench_solvers.cc bench_workloads.cc
  slam_config.cc daemon_config.cc toml_limits.cc preflight.cc
  cmd_lidar.cc
  cmd_chassis.cc
  cmd_demo.cc demo_sim.cc ${CMAKE_CURRENT_BINARY_DIR}/demo_world_embedded.cc
  sim_robot.cc
  cmd_eval.cc relations_metric.cc trajectory_file.cc
  map_files.cc
  gpio_panel.cc
  cmd_replay.cc replay.cc replay_outputs.cc raw_replay.cc)
# limo-mapper demo's default world is compiled in, so the demo runs from any folder.
set(LIMO_DEMO_WORLD "${PROJECT_SOURCE_DIR}/config/worlds/apartment.world")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${LIMO_DEMO_WORLD}")
file(READ "${LIMO_DEMO_WORLD}" LIMO_DEMO_WORLD_TEXT)
file(CONFIGURE OUTPUT "${CMAKE_CURRENT_BINARY_DIR}/demo_world_embedded.cc" CONTENT
     "#include \"app/demo_world.h\"\n\nnamespace app {\n\nstd::string_view EmbeddedDemoWorld() {\n  return R\"limo_world(${LIMO_DEMO_WORLD_TEXT})limo_world\";\n}\n\n}  // namespace app\n"
     @ONLY)
# And the Freiburg-log options the demo's recorded-data part replays Intel with (global SLAM).
set(LIMO_FREIBURG_CONFIG "${PROJECT_SOURCE_DIR}/config/freiburg.toml")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${LIMO_FREIBURG_CONFIG}")
file(READ "${LIMO_FREIBURG_CONFIG}" LIMO_FREIBURG_CONFIG_TEXT)
file(CONFIGURE OUTPUT "${CMAKE_CURRENT_BINARY_DIR}/freiburg_config_embedded.cc" CONTENT
     "#include \"app/demo_world.h\"\n\nnamespace app {\n\nstd::string_view EmbeddedFreiburgConfig() {\n  return R\"limo_toml(${LIMO_FREIBURG_CONFIG_TEXT})limo_toml\";\n}\n\n}  // namespace app\n"
     @ONLY)
target_sources(limo-mapper PRIVATE "${CMAKE_CURRENT_BINARY_DIR}/freiburg_config_embedded.cc")
target_link_libraries(limo-mapper PRIVATE limo_app PNG::PNG BZip2::BZip2 limo_hal_linux)
target_compile_definitions(limo-mapper PRIVATE LIMO_VERSION="${PROJECT_VERSION}")
set_target_properties(limo-mapper PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")
install(TARGETS limo-mapper RUNTIME DESTINATION bin)

# A raw recording of the real drivers on the simulated robot replays to the same poses.
limo_test(NAME raw_replay_test
          SOURCES raw_replay_test.cc raw_replay.cc replay.cc slam_config.cc toml_limits.cc
                  preflight.cc daemon_config.cc
                  demo_sim.cc
          LIBS limo_app LABELS recording slam)

# The [trajectory_builder_2d] config loader, compiled in beside its test (as limo-mapper does).
limo_test(NAME slam_config_test SOURCES slam_config_test.cc slam_config.cc toml_limits.cc
          LIBS limo_app LABELS config)
# The daemon's config (app/daemon_config.h) and the shipped config files.
limo_test(NAME daemon_config_test SOURCES daemon_config_test.cc daemon_config.cc slam_config.cc
          toml_limits.cc LIBS limo_app LABELS config)
# The bounded pre-check of TOML text (depth, line length, size) before toml++ parses it.
# How bench slam judges a loop closure against the truth.
limo_test(NAME bench_slam_test SOURCES bench_slam_test.cc LIBS limo_app LABELS slam)
limo_test(NAME toml_limits_test SOURCES toml_limits_test.cc toml_limits.cc slam_config.cc
          daemon_config.cc LIBS limo_app LABELS config)
# Whether a valid config can run here (memory of the capacities, output folder).
limo_test(NAME preflight_test SOURCES preflight_test.cc preflight.cc daemon_config.cc
          slam_config.cc toml_limits.cc LIBS limo_app LABELS config)
# The simulated LIMO in real time (the daemon's simulated devices) under the real drivers.
limo_test(NAME sim_robot_test SOURCES sim_robot_test.cc sim_robot.cc demo_sim.cc LIBS limo_app
          LABELS sim_hal lidar chassis)
# The daemon's GPIO panel (status LED, save-map button, lidar power) on the simulated GPIO.
limo_test(NAME gpio_panel_test SOURCES gpio_panel_test.cc gpio_panel.cc LIBS limo_app
          LABELS gpio)

# systemd notification (READY, STATUS, WATCHDOG, STOPPING) and the SLAM loop's heartbeat.
target_sources(limo-mapper PRIVATE systemd_notify.cc)
limo_test(NAME systemd_notify_test SOURCES systemd_notify_test.cc systemd_notify.cc
          LIBS limo_app LABELS systemd)

# The control socket (protocol, server, client) and teleop's key decoding: the daemon,
# `limo-mapper ctl` and `limo-mapper teleop` share them.
add_library(limo_control STATIC control_protocol.cc control_socket.cc teleop.cc)
target_link_libraries(limo_control PUBLIC limo_app)
target_sources(limo-mapper PRIVATE cmd_ctl.cc cmd_teleop.cc)
target_link_libraries(limo-mapper PRIVATE limo_control)
limo_test(NAME control_protocol_test SOURCES control_protocol_test.cc LIBS limo_control
          LABELS control)
limo_test(NAME control_socket_test SOURCES control_socket_test.cc LIBS limo_control
          LABELS control)
if(TARGET control_socket_test)
  # tests/support/socket_path.h: socket paths short enough for any build folder.
  target_include_directories(control_socket_test PRIVATE "${PROJECT_SOURCE_DIR}")
endif()
limo_test(NAME teleop_test SOURCES teleop_test.cc LIBS limo_control LABELS control)
# ctl and teleop end to end against a server in the test process.
limo_test(NAME ctl_cli_test SOURCES ${PROJECT_SOURCE_DIR}/tests/ctl_cli_test.cc
          LIBS limo_control LABELS control cli)
if(TARGET ctl_cli_test)
  target_compile_definitions(ctl_cli_test PRIVATE LIMO_MAPPER_BIN="$<TARGET_FILE:limo-mapper>")
  target_include_directories(ctl_cli_test PRIVATE "${PROJECT_SOURCE_DIR}")
  add_dependencies(ctl_cli_test limo-mapper)
endif()

# The daemon (`limo-mapper run`, app/daemon.h): the SLAM loop, the map writer and the wiring
# of devices, threads, control socket, recorder and systemd.
add_library(limo_daemon STATIC daemon.cc slam_loop.cc map_writer.cc map_archive.cc map_verdict.cc)
target_link_libraries(limo_daemon PUBLIC limo_app limo_control limo_hal_linux)
target_sources(limo-mapper PRIVATE cmd_run.cc)
target_link_libraries(limo-mapper PRIVATE limo_daemon)

# Files written through names the program made (app/atomic_file.h), and the start-up clean-up.
limo_test(NAME atomic_file_test SOURCES atomic_file_test.cc LIBS limo_app LABELS files)
if(TARGET atomic_file_test)
  target_include_directories(atomic_file_test PRIVATE "${PROJECT_SOURCE_DIR}")
endif()
# Map generations archived under maps/ (app/map_archive.h).
limo_test(NAME map_archive_test SOURCES map_archive_test.cc LIBS limo_daemon LABELS files)
if(TARGET map_archive_test)
  target_include_directories(map_archive_test PRIVATE "${PROJECT_SOURCE_DIR}")
endif()

if(LIMO_FUZZ)
  # The config loaders and a recording's header (as replay parses it), with their sources
  # compiled into the targets so that they carry the instrumentation.
  add_executable(config_fuzz config_fuzz.cc daemon_config.cc slam_config.cc toml_limits.cc)
  add_executable(lmlog_header_fuzz lmlog_header_fuzz.cc slam_config.cc toml_limits.cc
                 ../sim_hal/raw_log.cc)
  foreach(fuzzer config_fuzz lmlog_header_fuzz)
    target_compile_options(${fuzzer} PRIVATE -fsanitize=fuzzer,address,undefined
                                             -fno-omit-frame-pointer)
    target_link_options(${fuzzer} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_include_directories(${fuzzer} PRIVATE
        $<TARGET_PROPERTY:limo_app,INTERFACE_INCLUDE_DIRECTORIES>
        $<TARGET_PROPERTY:limo_sim_hal,INTERFACE_INCLUDE_DIRECTORIES>)
    target_link_libraries(${fuzzer} PRIVATE limo_core limo_hal PkgConfig::TOMLPP)
  endforeach()
endif()
