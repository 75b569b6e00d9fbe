// A fixture for the include-boundary check: core/ must not see hal/.
#include "hal/serial_port.h"
