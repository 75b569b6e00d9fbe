#ifndef LIMO_TESTS_ALLOC_GUARD_ALLOC_GUARD_H_
#define LIMO_TESTS_ALLOC_GUARD_ALLOC_GUARD_H_

// tests::alloc_guard: proof of "no heap after start-up" (STYLE.md). Linking limo_alloc_guard
// into a test executable replaces every global operator new / delete form (plain, array,
// sized, aligned, nothrow) and malloc, calloc, realloc, free, posix_memalign, aligned_alloc,
// memalign, valloc and pvalloc with versions that forward to glibc's __libc_* functions and
// count, while armed, every allocation (and, separately, every free) in the process.
//
// Use: Arm(); <code under test, no gtest assertion or logging>; Disarm(); EXPECT_EQ(Count(), 0).
// Only for test executables labelled `alloc`, which sanitizer builds exclude (ASan and
// UBSan replace malloc themselves).
//
// Threads: the flag and the counters are atomics; any thread may allocate while armed and is
// counted. Allocates: never.

#include <cstdint>

namespace tests::alloc_guard {

// Zeroes the counters and starts counting.
void Arm();
// Stops counting; the counters keep their values.
void Disarm();
bool IsArmed();
// Allocations (new, malloc, calloc, realloc, memalign and friends) while armed.
std::int64_t Count();
// Allocations made by the calling thread while armed, since its last ResetThreadCount()
// (for a thread that must not allocate while others may).
std::int64_t ThreadCount();
void ResetThreadCount();
// Frees (delete, free, realloc to size 0) while armed.
std::int64_t FreeCount();

}  // namespace tests::alloc_guard

#endif  // LIMO_TESTS_ALLOC_GUARD_ALLOC_GUARD_H_
