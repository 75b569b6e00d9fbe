# sim_hal/: the HAL in memory, a virtual clock, and the device models.
limo_library(NAME limo_sim_hal FOLDER sim_hal
  SOURCES
    sim_can_bus.cc
    sim_clock.cc
    sim_gpio.cc
    sim_serial_port.cc
    limo_base_model.cc
    tmini_pro_model.cc
    world_2d.cc
    world_file.cc
    office_generator.cc
    laser_log_simulator.cc
    carmen_log.cc
    raw_log.cc
    raw_log_player.cc
  PUBLIC_LIBS limo_hal limo_core
  PRIVATE_LIBS BZip2::BZip2)

limo_test(NAME sim_clock_test SOURCES sim_clock_test.cc LIBS limo_sim_hal LABELS sim_hal)
limo_test(NAME sim_serial_port_test SOURCES sim_serial_port_test.cc LIBS limo_sim_hal
          LABELS sim_hal)
limo_test(NAME sim_can_bus_test SOURCES sim_can_bus_test.cc LIBS limo_sim_hal LABELS sim_hal)
limo_test(NAME sim_gpio_test SOURCES sim_gpio_test.cc LIBS limo_sim_hal LABELS sim_hal)
limo_test(NAME limo_base_model_test SOURCES limo_base_model_test.cc LIBS limo_sim_hal
          LABELS sim_hal chassis)
limo_test(NAME world_file_test SOURCES world_file_test.cc LIBS limo_sim_hal LABELS sim_hal)
limo_test(NAME office_generator_test SOURCES office_generator_test.cc LIBS limo_sim_hal
          LABELS sim_hal)
limo_test(NAME laser_log_simulator_test SOURCES laser_log_simulator_test.cc LIBS limo_sim_hal
          LABELS sim_hal carmen)
limo_test(NAME carmen_log_test SOURCES carmen_log_test.cc LIBS limo_sim_hal BZip2::BZip2
          LABELS sim_hal carmen)
limo_test(NAME raw_log_test SOURCES raw_log_test.cc LIBS limo_sim_hal LABELS sim_hal recording)
limo_benchmark(NAME carmen_log_benchmark SOURCES carmen_log_benchmark.cc
               LIBS limo_sim_hal BZip2::BZip2)
if(TARGET carmen_log_benchmark)
  target_compile_definitions(carmen_log_benchmark PRIVATE
      LIMO_SHARED_DATA_DIR="${LIMO_SHARED_DATA_DIR}" LIMO_TEST_TMP_DIR="${CMAKE_BINARY_DIR}/test_tmp")
endif()

if(LIMO_FUZZ)
  # The reader's sources are compiled into the target so that they carry the instrumentation.
  add_executable(carmen_log_fuzz carmen_log_fuzz.cc carmen_log.cc ../core/check.cc)
  target_compile_options(carmen_log_fuzz PRIVATE -fsanitize=fuzzer,address,undefined
                                                 -fno-omit-frame-pointer)
  target_link_options(carmen_log_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  target_include_directories(carmen_log_fuzz PRIVATE
      $<TARGET_PROPERTY:limo_sim_hal,INTERFACE_INCLUDE_DIRECTORIES>
      $<TARGET_PROPERTY:limo_core,INTERFACE_INCLUDE_DIRECTORIES>)
  target_link_libraries(carmen_log_fuzz PRIVATE BZip2::BZip2 Boost::headers)
  add_executable(raw_log_fuzz raw_log_fuzz.cc raw_log.cc)
  target_compile_options(raw_log_fuzz PRIVATE -fsanitize=fuzzer,address,undefined
                                              -fno-omit-frame-pointer)
  target_link_options(raw_log_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  target_include_directories(raw_log_fuzz PRIVATE
      $<TARGET_PROPERTY:limo_sim_hal,INTERFACE_INCLUDE_DIRECTORIES>
      $<TARGET_PROPERTY:limo_hal,INTERFACE_INCLUDE_DIRECTORIES>)
endif()
