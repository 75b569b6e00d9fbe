# hal/: abstract device interfaces, and the monotonic clock.
limo_library(NAME limo_hal FOLDER hal SOURCES clock.cc)
add_subdirectory(linux)
