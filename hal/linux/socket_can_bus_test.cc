#include "hal/linux/socket_can_bus.h"

#include <sys/socket.h>
#include <unistd.h>

#include <linux/can.h>

#include <gtest/gtest.h>

#include <array>
#include <cerrno>
#include <string>

namespace hal {
namespace {

// Whether this kernel offers AF_CAN at all (the build machine does not; a QEMU guest does).
bool KernelHasCan(int* error) {
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    *error = errno;
    return false;
  }
  ::close(fd);
  return true;
}

TEST(SocketCanBusTest, BadInterfaceNames) {
  SocketCanBus bus;
  EXPECT_EQ(bus.Open(""), CanStatus::kInvalidArgument);
  EXPECT_EQ(bus.Open(std::string(IFNAMSIZ, 'c')), CanStatus::kInvalidArgument);
  EXPECT_EQ(bus.Open("can/0"), CanStatus::kInvalidArgument);
  EXPECT_EQ(bus.Open("can 0"), CanStatus::kInvalidArgument);
  EXPECT_FALSE(bus.IsOpen());
}

TEST(SocketCanBusTest, OpenFailsCleanly) {
  SocketCanBus bus;
  int error = 0;
  if (!KernelHasCan(&error)) {
    // No AF_CAN: a clear status and the reason, no crash.
    EXPECT_EQ(bus.Open("can0"), CanStatus::kIoError);
    EXPECT_EQ(bus.last_errno(), error);
    EXPECT_TRUE(error == EAFNOSUPPORT || error == EPROTONOSUPPORT) << error;
  } else {
    EXPECT_EQ(bus.Open("nosuchcan9"), CanStatus::kDown);
    EXPECT_EQ(bus.last_errno(), ENODEV);
  }
  EXPECT_FALSE(bus.IsOpen());
}

TEST(SocketCanBusTest, UnopenedBusRefusesIo) {
  SocketCanBus bus;
  CanFrame frame;
  frame.id = 0x10;
  EXPECT_EQ(bus.Send(frame), CanStatus::kNotOpen);
  EXPECT_EQ(bus.Receive(&frame, 0), CanStatus::kNotOpen);
  EXPECT_EQ(bus.SetFilters({}), CanStatus::kNotOpen);
  EXPECT_EQ(bus.state(), CanBusState::kActive);
}

TEST(SocketCanBusTest, ValidatesBeforeTouchingTheSocket) {
  SocketCanBus bus;
  CanFrame bad;
  bad.id = 0x800;
  EXPECT_EQ(bus.Send(bad), CanStatus::kInvalidFrame);
  bad.id = 1;
  bad.dlc = 9;
  EXPECT_EQ(bus.Send(bad), CanStatus::kInvalidFrame);
  EXPECT_EQ(bus.counters().tx_errors, 2u);
  std::array<CanFilter, kMaxCanFilters + 1> many{};
  EXPECT_EQ(bus.SetFilters(many), CanStatus::kInvalidArgument);
  const std::array<CanFilter, 1> wide{CanFilter{.id = 0x800}};
  EXPECT_EQ(bus.SetFilters(wide), CanStatus::kInvalidArgument);
  EXPECT_EQ(bus.Receive(nullptr, 0), CanStatus::kInvalidArgument);
}

}  // namespace
}  // namespace hal
