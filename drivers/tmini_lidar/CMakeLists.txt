# drivers/tmini_lidar/: the T-mini Pro protocol on hal::SerialPort.
limo_library(NAME limo_tmini_lidar FOLDER drivers/tmini_lidar PUBLIC_LIBS limo_hal limo_core)
