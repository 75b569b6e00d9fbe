# drivers/tmini_lidar/: the T-mini Pro protocol on hal::SerialPort.
limo_library(NAME limo_tmini_lidar FOLDER drivers/tmini_lidar
  SOURCES
    protocol.cc
    scan_parser.cc
    revolution_assembler.cc
    packet_encoder.cc
  PUBLIC_LIBS limo_hal limo_core)

limo_test(NAME tmini_protocol_test SOURCES protocol_test.cc LIBS limo_tmini_lidar LABELS lidar)
limo_test(NAME tmini_scan_parser_test SOURCES scan_parser_test.cc LIBS limo_tmini_lidar
          LABELS lidar)
limo_test(NAME tmini_revolution_assembler_test SOURCES revolution_assembler_test.cc
          LIBS limo_tmini_lidar LABELS lidar)
