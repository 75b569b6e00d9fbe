#include "tests/alloc_guard/alloc_guard.h"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <new>

extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* pointer, std::size_t size);
void __libc_free(void* pointer);
void* __libc_memalign(std::size_t alignment, std::size_t size);
}

namespace tests::alloc_guard {
namespace {

std::atomic<bool> armed{false};
std::atomic<std::int64_t> allocations{0};
std::atomic<std::int64_t> frees{0};
// This thread's allocations while armed (a plain thread_local: no allocation to reach it).
thread_local std::int64_t thread_allocations = 0;

inline void CountAllocation() {
  if (armed.load(std::memory_order_relaxed)) {
    allocations.fetch_add(1, std::memory_order_relaxed);
    ++thread_allocations;
  }
}
inline void CountFree(const void* pointer) {
  if (pointer != nullptr && armed.load(std::memory_order_relaxed)) {
    frees.fetch_add(1, std::memory_order_relaxed);
  }
}

void* NewOrThrow(std::size_t size) {
  CountAllocation();
  void* p = __libc_malloc(size == 0 ? 1 : size);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
void* NewAlignedOrThrow(std::size_t size, std::align_val_t alignment) {
  CountAllocation();
  void* p = __libc_memalign(static_cast<std::size_t>(alignment), size == 0 ? 1 : size);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
void* NewNoThrow(std::size_t size) noexcept {
  CountAllocation();
  return __libc_malloc(size == 0 ? 1 : size);
}
void* NewAlignedNoThrow(std::size_t size, std::align_val_t alignment) noexcept {
  CountAllocation();
  return __libc_memalign(static_cast<std::size_t>(alignment), size == 0 ? 1 : size);
}
void Delete(void* pointer) noexcept {
  CountFree(pointer);
  __libc_free(pointer);
}

}  // namespace

void Arm() {
  allocations.store(0);
  frees.store(0);
  armed.store(true);
}
void Disarm() { armed.store(false); }
bool IsArmed() { return armed.load(); }
std::int64_t Count() { return allocations.load(); }
std::int64_t ThreadCount() { return thread_allocations; }
void ResetThreadCount() { thread_allocations = 0; }
std::int64_t FreeCount() { return frees.load(); }

}  // namespace tests::alloc_guard

namespace guard = tests::alloc_guard;

// The C allocator.
extern "C" {
void* malloc(std::size_t size) noexcept {
  guard::CountAllocation();
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) noexcept {
  guard::CountAllocation();
  return __libc_calloc(count, size);
}
void* realloc(void* pointer, std::size_t size) noexcept {
  if (pointer != nullptr && size == 0) {
    guard::CountFree(pointer);
  } else {
    guard::CountAllocation();
  }
  return __libc_realloc(pointer, size);
}
void free(void* pointer) noexcept {
  guard::CountFree(pointer);
  __libc_free(pointer);
}
void* memalign(std::size_t alignment, std::size_t size) noexcept {
  guard::CountAllocation();
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) noexcept {
  guard::CountAllocation();
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) noexcept {
  guard::CountAllocation();
  if (alignment < sizeof(void*) || (alignment & (alignment - 1)) != 0) return EINVAL;
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}
void* valloc(std::size_t size) noexcept {
  guard::CountAllocation();
  return __libc_memalign(static_cast<std::size_t>(sysconf(_SC_PAGESIZE)), size);
}
void* pvalloc(std::size_t size) noexcept {
  guard::CountAllocation();
  const std::size_t page = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
  return __libc_memalign(page, (size + page - 1) / page * page);
}
}  // extern "C"

// Every global operator new and delete.
void* operator new(std::size_t size) { return guard::NewOrThrow(size); }
void* operator new[](std::size_t size) { return guard::NewOrThrow(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  return guard::NewNoThrow(size);
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  return guard::NewNoThrow(size);
}
void* operator new(std::size_t size, std::align_val_t alignment) {
  return guard::NewAlignedOrThrow(size, alignment);
}
void* operator new[](std::size_t size, std::align_val_t alignment) {
  return guard::NewAlignedOrThrow(size, alignment);
}
void* operator new(std::size_t size, std::align_val_t alignment, const std::nothrow_t&) noexcept {
  return guard::NewAlignedNoThrow(size, alignment);
}
void* operator new[](std::size_t size, std::align_val_t alignment, const std::nothrow_t&) noexcept {
  return guard::NewAlignedNoThrow(size, alignment);
}
void operator delete(void* p) noexcept { guard::Delete(p); }
void operator delete[](void* p) noexcept { guard::Delete(p); }
void operator delete(void* p, std::size_t) noexcept { guard::Delete(p); }
void operator delete[](void* p, std::size_t) noexcept { guard::Delete(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { guard::Delete(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { guard::Delete(p); }
void operator delete(void* p, std::align_val_t) noexcept { guard::Delete(p); }
void operator delete[](void* p, std::align_val_t) noexcept { guard::Delete(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { guard::Delete(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { guard::Delete(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept {
  guard::Delete(p);
}
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept {
  guard::Delete(p);
}
