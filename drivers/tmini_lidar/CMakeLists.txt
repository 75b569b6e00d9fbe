# drivers/tmini_lidar/: the T-mini Pro protocol on hal::SerialPort.
limo_library(NAME limo_tmini_lidar FOLDER drivers/tmini_lidar
  SOURCES
    protocol.cc
    scan_parser.cc
    revolution_assembler.cc
    packet_encoder.cc
    driver.cc
  PUBLIC_LIBS limo_hal limo_core)

limo_test(NAME tmini_protocol_test SOURCES protocol_test.cc LIBS limo_tmini_lidar LABELS lidar)
limo_test(NAME tmini_scan_parser_test SOURCES scan_parser_test.cc LIBS limo_tmini_lidar
          LABELS lidar)
limo_test(NAME tmini_revolution_assembler_test SOURCES revolution_assembler_test.cc
          LIBS limo_tmini_lidar LABELS lidar)
limo_test(NAME tmini_driver_test SOURCES driver_test.cc LIBS limo_tmini_lidar LABELS lidar)

limo_benchmark(NAME tmini_scan_parser_benchmark SOURCES scan_parser_benchmark.cc
               LIBS limo_tmini_lidar)

if(LIMO_FUZZ)
  # The parser sources are compiled into the target itself so that they, not only the
  # harness, carry the coverage and sanitizer instrumentation.
  add_executable(tmini_scan_parser_fuzz scan_parser_fuzz.cc scan_parser.cc
                                        revolution_assembler.cc protocol.cc)
  target_compile_options(tmini_scan_parser_fuzz PRIVATE -fsanitize=fuzzer,address,undefined
                                                        -fno-omit-frame-pointer)
  target_link_options(tmini_scan_parser_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  target_include_directories(tmini_scan_parser_fuzz PRIVATE
      $<TARGET_PROPERTY:limo_tmini_lidar,INTERFACE_INCLUDE_DIRECTORIES>)
  target_link_libraries(tmini_scan_parser_fuzz PRIVATE limo_core limo_hal)
endif()
