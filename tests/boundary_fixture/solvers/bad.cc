// A fixture for the include-boundary check: solvers/ must not see core/.
#include "core/laser_scan.h"
