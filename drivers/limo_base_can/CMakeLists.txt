# drivers/limo_base_can/: the LIMO chassis protocol (AgileX v2) on hal::CanBus.
limo_library(NAME limo_base_can FOLDER drivers/limo_base_can
  SOURCES
    chassis.cc
    chassis_odometry.cc
    limo_codec.cc
    uart_can_bridge.cc
    uart_frame.cc
  PUBLIC_LIBS limo_hal limo_core Boost::headers)

limo_test(NAME limo_codec_test SOURCES limo_codec_test.cc LIBS limo_base_can LABELS chassis)
limo_test(NAME uart_frame_test SOURCES uart_frame_test.cc LIBS limo_base_can LABELS chassis)
limo_test(NAME chassis_odometry_test SOURCES chassis_odometry_test.cc LIBS limo_base_can
          LABELS chassis)
limo_test(NAME chassis_test SOURCES chassis_test.cc LIBS limo_base_can LABELS chassis)
limo_benchmark(NAME limo_codec_benchmark SOURCES limo_codec_benchmark.cc LIBS limo_base_can)

if(LIMO_FUZZ)
  # The driver sources are compiled into the target so that they carry the instrumentation.
  add_executable(limo_uart_frame_fuzz uart_frame_fuzz.cc uart_frame.cc limo_codec.cc chassis.cc
                                      chassis_odometry.cc)
  target_compile_options(limo_uart_frame_fuzz PRIVATE -fsanitize=fuzzer,address,undefined
                                                      -fno-omit-frame-pointer)
  target_link_options(limo_uart_frame_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  target_include_directories(limo_uart_frame_fuzz PRIVATE
      $<TARGET_PROPERTY:limo_base_can,INTERFACE_INCLUDE_DIRECTORIES>)
  target_link_libraries(limo_uart_frame_fuzz PRIVATE limo_core limo_hal Boost::headers)
endif()
