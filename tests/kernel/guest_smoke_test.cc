// The QEMU guest of scripts/kernel-tests, checked with plain system calls (no project code):
// the environment the kernel tests are promised (LIMO_GUEST_ROOT with the project files,
// LIMO_MAPPER_BIN, a writable TMPDIR), vcan0 present and up, and a raw CAN socket that
// sends frames another socket on vcan0 receives. Outside the guest (LIMO_GUEST_ROOT unset)
// the tests skip: this host's kernel may have no AF_CAN.

#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <string>

#include "gtest/gtest.h"

namespace {

constexpr char kInterface[] = "vcan0";

// The host kernel has no AF_CAN: these tests run only in the scripts/kernel-tests guest.
#define LIMO_SKIP_OUTSIDE_GUEST_NOW() \
  GTEST_SKIP() << "LIMO_GUEST_ROOT is unset: not in the guest"  // host: no AF_CAN

// Skips the current test outside the guest.
#define SKIP_OUTSIDE_GUEST()                                                               \
  do {                                                                                     \
    /* The host kernel has no AF_CAN: these run only in the scripts/kernel-tests guest. */ \
    if (std::getenv("LIMO_GUEST_ROOT") == nullptr) {                                       \
      LIMO_SKIP_OUTSIDE_GUEST_NOW();                                                       \
    }                                                                                      \
  } while (false)

bool IsRegularFile(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

// A raw CAN socket bound to vcan0 with a 2 s receive timeout; -1 (and a gtest failure) on error.
int OpenRawSocket() {
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    ADD_FAILURE() << "socket(PF_CAN, SOCK_RAW, CAN_RAW): " << std::strerror(errno);
    return -1;
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(::if_nametoindex(kInterface));
  if (addr.can_ifindex == 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    ADD_FAILURE() << "bind to " << kInterface << ": " << std::strerror(errno);
    ::close(fd);
    return -1;
  }
  return fd;
}

// Waits up to timeout_ms for a frame on fd; true with *frame filled when one came.
bool ReceiveFrame(int fd, can_frame* frame, int timeout_ms) {
  pollfd pfd{fd, POLLIN, 0};
  if (::poll(&pfd, 1, timeout_ms) != 1) return false;
  return ::read(fd, frame, sizeof(*frame)) == static_cast<ssize_t>(sizeof(*frame));
}

TEST(GuestSmokeTest, EnvironmentHoldsTheProjectFiles) {
  SKIP_OUTSIDE_GUEST();
  const std::string root = std::getenv("LIMO_GUEST_ROOT");
  EXPECT_TRUE(IsRegularFile(root + "/tests/daemon/furnished_room.world")) << root;
  EXPECT_TRUE(IsRegularFile(root + "/config/limo-mapper.toml")) << root;
  EXPECT_TRUE(IsRegularFile(root + "/config/sim-robot.toml")) << root;

  const char* mapper = std::getenv("LIMO_MAPPER_BIN");
  ASSERT_NE(mapper, nullptr) << "LIMO_MAPPER_BIN is unset";
  EXPECT_EQ(::access(mapper, X_OK), 0) << mapper << ": " << std::strerror(errno);

  const char* tmp = std::getenv("TMPDIR");
  ASSERT_NE(tmp, nullptr) << "TMPDIR is unset";
  const std::string probe = std::string(tmp) + "/guest_smoke_probe";
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  ASSERT_GE(fd, 0) << probe << ": " << std::strerror(errno);
  EXPECT_EQ(::write(fd, "x", 1), 1);
  ::close(fd);
  EXPECT_EQ(::unlink(probe.c_str()), 0);
}

TEST(GuestSmokeTest, Vcan0IsUp) {
  SKIP_OUTSIDE_GUEST();
  ASSERT_NE(::if_nametoindex(kInterface), 0u) << kInterface << ": " << std::strerror(errno);
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  ASSERT_GE(fd, 0) << std::strerror(errno);
  ifreq request{};
  std::strncpy(request.ifr_name, kInterface, IFNAMSIZ - 1);
  const int result = ::ioctl(fd, SIOCGIFFLAGS, &request);
  const int error = errno;
  ::close(fd);
  ASSERT_EQ(result, 0) << "SIOCGIFFLAGS: " << std::strerror(error);
  EXPECT_TRUE(request.ifr_flags & IFF_UP) << kInterface << " is down";
}

TEST(GuestSmokeTest, RawSocketFramesReachAnotherSocket) {
  SKIP_OUTSIDE_GUEST();
  const int sender = OpenRawSocket();
  const int receiver = OpenRawSocket();
  ASSERT_GE(sender, 0);
  ASSERT_GE(receiver, 0);

  can_frame standard{};
  standard.can_id = 0x123;
  standard.len = 3;
  standard.data[0] = 0xde;
  standard.data[1] = 0xad;
  standard.data[2] = 0x01;
  can_frame extended{};
  extended.can_id = 0x1abcdef0 | CAN_EFF_FLAG;
  extended.len = 8;
  for (int i = 0; i < 8; ++i) extended.data[i] = static_cast<__u8>(0x10 + i);

  for (const can_frame& sent : {standard, extended}) {
    ASSERT_EQ(::write(sender, &sent, sizeof(sent)), static_cast<ssize_t>(sizeof(sent)))
        << std::strerror(errno);
    can_frame got{};
    ASSERT_TRUE(ReceiveFrame(receiver, &got, 2000)) << "no frame within 2 s";
    EXPECT_EQ(got.can_id, sent.can_id);
    ASSERT_EQ(got.len, sent.len);
    EXPECT_EQ(std::memcmp(got.data, sent.data, sent.len), 0);
  }
  // Without CAN_RAW_RECV_OWN_MSGS the sender does not get its own frames back.
  can_frame own{};
  EXPECT_FALSE(ReceiveFrame(sender, &own, 100)) << "the sender received its own frame";
  ::close(sender);
  ::close(receiver);
}

}  // namespace
