# drivers/limo_base_can/: the LIMO chassis protocol (AgileX v2) on hal::CanBus.
limo_library(NAME limo_base_can FOLDER drivers/limo_base_can PUBLIC_LIBS limo_hal limo_core)
