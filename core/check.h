#ifndef LIMO_CORE_CHECK_H_
#define LIMO_CORE_CHECK_H_

// LIMO_CHECK: the one check for programmer errors (a broken invariant, never bad input).
// On failure it writes the condition and its place to stderr and aborts. Bad input gets a
// status value or a counted fault instead (DESIGN.md, Contracts).
//
// Allocates: never.

namespace core::internal {
[[noreturn]] void CheckFailed(const char* condition, const char* file, int line);
}  // namespace core::internal

#define LIMO_CHECK(condition)                                        \
  do {                                                               \
    if (!(condition)) [[unlikely]] {                                 \
      ::core::internal::CheckFailed(#condition, __FILE__, __LINE__); \
    }                                                                \
  } while (false)

#endif  // LIMO_CORE_CHECK_H_
