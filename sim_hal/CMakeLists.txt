# sim_hal/: the HAL in memory, a virtual clock, and the device models.
limo_library(NAME limo_sim_hal FOLDER sim_hal PUBLIC_LIBS limo_hal limo_core)
