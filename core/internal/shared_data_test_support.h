#ifndef LIMO_CORE_INTERNAL_SHARED_DATA_TEST_SUPPORT_H_
#define LIMO_CORE_INTERNAL_SHARED_DATA_TEST_SUPPORT_H_

// Test support for the tests that read the recorded logs and Cartographer's dumped workloads in
// ../shared/data (beside the checkout, never in the repository). Where they are absent a test
// skips and says so; with the environment variable LIMO_REQUIRE_SHARED_DATA set (CI's .ci/run
// sets it), it fails instead, so that a run without the data can never pass unnoticed.
// Here, in core/internal/, because every folder's tests may include core/ (scripts/
// check_includes). Used inside a gtest test body; expands to GTEST_SKIP or GTEST_FAIL.

#include <cstdlib>

namespace core::internal {

[[nodiscard]] inline bool SharedDataRequired() {
  const char* value = std::getenv("LIMO_REQUIRE_SHARED_DATA");
  return value != nullptr && value[0] != '\0' && value[0] != '0';
}

}  // namespace core::internal

// Returns from the test with a skip, or a failure under LIMO_REQUIRE_SHARED_DATA, carrying
// `message` (a stream chain: LIMO_SKIP_WITHOUT_SHARED_DATA("no " << path)).
#define LIMO_SKIP_WITHOUT_SHARED_DATA(message)                                                \
  do {                                                                                        \
    if (::core::internal::SharedDataRequired()) {                                             \
      GTEST_FAIL() << "LIMO_REQUIRE_SHARED_DATA is set, but the data is absent: " << message; \
    }                                                                                         \
    /* Absent data outside CI: the logs are not in the repository, so the test skips. */      \
    GTEST_SKIP() << message;                                                                  \
  } while (0)

#endif  // LIMO_CORE_INTERNAL_SHARED_DATA_TEST_SUPPORT_H_
