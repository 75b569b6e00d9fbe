# app/: the limo-mapper binary. Subcommands live in cmd_<name>.cc beside main.cc.
limo_library(NAME limo_app FOLDER app
  PUBLIC_LIBS limo_core limo_solvers limo_hal limo_tmini_lidar limo_base_can limo_sim_hal
              CLI11::CLI11 PkgConfig::TOMLPP PkgConfig::SYSTEMD)
add_executable(limo-mapper main.cc
  cmd_bench.cc bench_plot.cc bench_solvers.cc bench_workloads.cc
  cmd_lidar.cc
  cmd_chassis.cc
  cmd_eval.cc relations_metric.cc trajectory_file.cc
  map_files.cc)
target_link_libraries(limo-mapper PRIVATE limo_app PNG::PNG BZip2::BZip2 limo_hal_linux)
target_compile_definitions(limo-mapper PRIVATE LIMO_VERSION="${PROJECT_VERSION}")
set_target_properties(limo-mapper PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")
install(TARGETS limo-mapper RUNTIME DESTINATION bin)
