# hal/linux/: the Linux implementations of the HAL (termios, SocketCAN, libgpiod v1).
limo_library(NAME limo_hal_linux FOLDER hal/linux
  SOURCES
    gpiod_gpio.cc
    socket_can_bus.cc
    socket_can_codec.cc
    termios_serial_port.cc
  PUBLIC_LIBS limo_hal PkgConfig::GPIOD)

limo_test(NAME termios_serial_port_test SOURCES termios_serial_port_test.cc
          LIBS limo_hal_linux LABELS hal)
limo_test(NAME socket_can_codec_test SOURCES socket_can_codec_test.cc LIBS limo_hal_linux
          LABELS hal)
limo_test(NAME socket_can_bus_test SOURCES socket_can_bus_test.cc LIBS limo_hal_linux LABELS hal)
limo_test(NAME gpiod_gpio_test SOURCES gpiod_gpio_test.cc LIBS limo_hal_linux LABELS hal)
