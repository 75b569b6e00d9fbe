#include "core/check.h"

#include <cstdio>
#include <cstdlib>

namespace core::internal {

void CheckFailed(const char* condition, const char* file, int line) {
  std::fprintf(stderr, "limo-mapper: check failed: %s at %s:%d\n", condition, file, line);
  std::fflush(stderr);
  std::abort();
}

}  // namespace core::internal
