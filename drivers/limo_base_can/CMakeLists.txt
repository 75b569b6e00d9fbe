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
