// core/internal/shared_data_test_support.h: with LIMO_REQUIRE_SHARED_DATA set (as .ci/run
// sets it), a test whose shared data is absent fails instead of skipping.

#include "core/internal/shared_data_test_support.h"

#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <cstdlib>

namespace core::internal {
namespace {

void AbsentData() {
  LIMO_SKIP_WITHOUT_SHARED_DATA("no "
                                << "intel.clf.bz2");
}

TEST(SharedDataTestSupport, TheVariableTurnsTheSkipIntoAFailure) {
  ASSERT_EQ(setenv("LIMO_REQUIRE_SHARED_DATA", "1", 1), 0);
  EXPECT_TRUE(SharedDataRequired());
  EXPECT_FATAL_FAILURE(AbsentData(), "the data is absent: no intel.clf.bz2");
  for (const char* off : {"", "0"}) {
    ASSERT_EQ(setenv("LIMO_REQUIRE_SHARED_DATA", off, 1), 0);
    EXPECT_FALSE(SharedDataRequired()) << "'" << off << "'";
  }
  ASSERT_EQ(unsetenv("LIMO_REQUIRE_SHARED_DATA"), 0);
  EXPECT_FALSE(SharedDataRequired());
}

}  // namespace
}  // namespace core::internal
