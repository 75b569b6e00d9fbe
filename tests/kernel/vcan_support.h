#ifndef LIMO_TESTS_KERNEL_VCAN_SUPPORT_H_
#define LIMO_TESTS_KERNEL_VCAN_SUPPORT_H_

// Test support for the kernel-level tests that run on vcan0 inside the QEMU guest
// (scripts/kernel-tests): whether this kernel has AF_CAN and vcan0 at all (on a host
// without them the tests skip with a message saying so; inside the guest, where
// LIMO_GUEST_ROOT is set, a missing vcan0 is a failure), `ip link set vcan0 up/down`, and
// a guard that brings the link back up when a test leaves it down.
// Test code only: allocates freely.

#include <linux/can.h>
#include <net/if.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>

namespace tests {

inline constexpr const char* kVcan = "vcan0";

// True inside the guest (the harness sets LIMO_GUEST_ROOT).
inline bool InGuest() {
  const char* root = std::getenv("LIMO_GUEST_ROOT");
  return root != nullptr && root[0] != '\0';
}

// Empty when this kernel has AF_CAN and vcan0 exists; else why not.
inline std::string VcanUnavailableReason() {
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    return std::string("this kernel has no AF_CAN raw sockets (socket(PF_CAN): ") +
           std::strerror(errno) +
           "); the kernel-level tests run in the QEMU guest of scripts/kernel-tests";
  }
  ::close(fd);
  if (if_nametoindex(kVcan) == 0) {
    return std::string("no interface ") + kVcan +
           " (create it with `ip link add vcan0 type vcan && ip link set vcan0 up`, or run "
           "scripts/kernel-tests)";
  }
  return "";
}

// A host without AF_CAN or vcan0 skips: the scripts/kernel-tests guest runs these tests.
#define LIMO_SKIP_ON_HOST(why) GTEST_SKIP() << (why)  // no CAN stack here: the guest runs it

// Use at the start of every test: skips on a host without the CAN stack, fails in the guest.
#define LIMO_REQUIRE_VCAN()                                       \
  do {                                                            \
    const std::string why_ = ::tests::VcanUnavailableReason();    \
    if (!why_.empty()) {                                          \
      if (::tests::InGuest()) FAIL() << "in the guest: " << why_; \
      LIMO_SKIP_ON_HOST(why_);                                    \
    }                                                             \
  } while (0)

// `ip link set vcan0 up|down`; true when ip succeeded.
inline bool SetVcanLink(bool up) {
  const std::string command =
      std::string("ip link set ") + kVcan + (up ? " up" : " down") + " 2>&1";
  return std::system(command.c_str()) == 0;
}

// Brings vcan0 back up at scope exit (a failed test must not leave it down for the next).
class VcanUpGuard {
 public:
  VcanUpGuard() = default;
  VcanUpGuard(const VcanUpGuard&) = delete;
  VcanUpGuard& operator=(const VcanUpGuard&) = delete;
  ~VcanUpGuard() { (void)SetVcanLink(true); }
};

inline int64_t MonotonicNowNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

}  // namespace tests

#endif  // LIMO_TESTS_KERNEL_VCAN_SUPPORT_H_
