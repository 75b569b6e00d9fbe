#include "hal/linux/socket_can_codec.h"

#include <linux/can/error.h>

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <random>

namespace hal {
namespace {

can_frame ErrorFrame(canid_t error_class, uint8_t controller_status = 0) {
  can_frame f{};
  f.can_id = CAN_ERR_FLAG | error_class;
  f.len = CAN_ERR_DLC;
  f.data[1] = controller_status;
  return f;
}

TEST(SocketCanCodecTest, StandardFrameToKernel) {
  CanFrame f;
  f.id = 0x221;
  f.dlc = 3;
  f.data = {1, 2, 3, 4, 5, 6, 7, 8};
  const can_frame k = ToKernelFrame(f);
  EXPECT_EQ(k.can_id, 0x221u);
  EXPECT_EQ(k.len, 3);
  EXPECT_EQ(k.data[0], 1);
  EXPECT_EQ(k.data[2], 3);
  EXPECT_EQ(k.data[3], 0);  // beyond the DLC: zero on the wire
}

TEST(SocketCanCodecTest, ExtendedAndRemoteFramesToKernel) {
  CanFrame f;
  f.id = 0x18FF1234;
  f.extended = true;
  f.dlc = 8;
  f.data.fill(0xAB);
  can_frame k = ToKernelFrame(f);
  EXPECT_EQ(k.can_id, 0x18FF1234u | CAN_EFF_FLAG);
  EXPECT_EQ(k.len, 8);
  EXPECT_EQ(k.data[7], 0xAB);

  f.rtr = true;
  f.dlc = 4;
  k = ToKernelFrame(f);
  EXPECT_EQ(k.can_id, 0x18FF1234u | CAN_EFF_FLAG | CAN_RTR_FLAG);
  EXPECT_EQ(k.len, 4);
  EXPECT_EQ(k.data[0], 0);  // a remote request carries no data

  CanFrame s;
  s.id = 0x7FF;
  s.rtr = true;
  s.dlc = 0;
  EXPECT_EQ(ToKernelFrame(s).can_id, 0x7FFu | CAN_RTR_FLAG);
}

TEST(SocketCanCodecTest, KernelFramesToHal) {
  can_frame k{};
  k.can_id = 0x123;
  k.len = 2;
  k.data[0] = 9;
  k.data[1] = 8;
  k.data[2] = 7;  // beyond len: not copied
  CanFrame f = FromKernelFrame(k, 42);
  EXPECT_EQ(f.id, 0x123u);
  EXPECT_FALSE(f.extended);
  EXPECT_FALSE(f.rtr);
  EXPECT_FALSE(f.error);
  EXPECT_EQ(f.dlc, 2);
  EXPECT_EQ(f.data[1], 8);
  EXPECT_EQ(f.data[2], 0);
  EXPECT_EQ(f.timestamp_ns, 42);

  k.can_id = 0x1ABCDEF0 | CAN_EFF_FLAG | CAN_RTR_FLAG;
  k.len = 15;  // clamped
  f = FromKernelFrame(k, 0);
  EXPECT_EQ(f.id, 0x1ABCDEF0u);
  EXPECT_TRUE(f.extended);
  EXPECT_TRUE(f.rtr);
  EXPECT_EQ(f.dlc, 8);
  EXPECT_EQ(f.data[0], 0);

  f = FromKernelFrame(ErrorFrame(CAN_ERR_CRTL, CAN_ERR_CRTL_RX_PASSIVE), 5);
  EXPECT_TRUE(f.error);
  EXPECT_EQ(f.id, CAN_ERR_CRTL);
  EXPECT_EQ(f.data[1], CAN_ERR_CRTL_RX_PASSIVE);
  EXPECT_EQ(f.dlc, 8);
}

TEST(SocketCanCodecTest, RoundTripKeepsEveryValidFrame) {
  std::mt19937 rng(5);
  for (int i = 0; i < 2000; ++i) {
    CanFrame f;
    f.extended = (rng() & 1) != 0;
    f.id = rng() & (f.extended ? kCanExtendedIdMask : kCanStandardIdMask);
    f.rtr = rng() % 8 == 0;
    f.dlc = static_cast<uint8_t>(rng() % 9);
    for (uint8_t b = 0; b < f.dlc && !f.rtr; ++b) {
      f.data[b] = static_cast<uint8_t>(rng());
    }
    const CanFrame back = FromKernelFrame(ToKernelFrame(f), 7);
    ASSERT_EQ(back.id, f.id);
    ASSERT_EQ(back.extended, f.extended);
    ASSERT_EQ(back.rtr, f.rtr);
    ASSERT_EQ(back.dlc, f.dlc);
    ASSERT_EQ(back.data, f.data);
    ASSERT_FALSE(back.error);
  }
}

TEST(SocketCanCodecTest, FilterConversion) {
  const can_filter s = ToKernelFilter(CanFilter{.id = 0x200, .mask = 0x7F0});
  EXPECT_EQ(s.can_id, 0x200u);
  EXPECT_EQ(s.can_mask, 0x7F0u | CAN_EFF_FLAG);
  EXPECT_EQ(s.can_mask & CAN_RTR_FLAG, 0u);
  const can_filter e =
      ToKernelFilter(CanFilter{.id = 0x18FF0000, .mask = 0xFFFFFFFF, .extended = true});
  EXPECT_EQ(e.can_id, 0x18FF0000u | CAN_EFF_FLAG);
  EXPECT_EQ(e.can_mask, CAN_EFF_MASK | CAN_EFF_FLAG);  // mask bits beyond 29 dropped
}

// The kernel rule on converted filters agrees with hal::Matches for data and remote frames.
TEST(SocketCanCodecTest, KernelRuleAgreesWithHalMatches) {
  std::mt19937 rng(9);
  int passes = 0;
  for (int i = 0; i < 20000; ++i) {
    CanFilter filter;
    filter.extended = (rng() & 1) != 0;
    const uint32_t width = filter.extended ? kCanExtendedIdMask : kCanStandardIdMask;
    filter.id = rng() & width;
    filter.mask = (rng() % 4 == 0) ? 0 : (rng() | rng()) & width;
    CanFrame frame;
    frame.extended = (rng() & 1) != 0;
    const uint32_t frame_width = frame.extended ? kCanExtendedIdMask : kCanStandardIdMask;
    // Often the filter's own id with a few bits flipped, so that both outcomes occur.
    frame.id = (rng() % 2 == 0 ? filter.id ^ (1u << (rng() % 11)) : rng()) & frame_width;
    frame.rtr = (rng() & 1) != 0;
    const bool want = Matches(filter, frame);
    const bool got = KernelFilterPasses(ToKernelFilter(filter), ToKernelFrame(frame).can_id);
    ASSERT_EQ(got, want) << "filter id " << filter.id << " mask " << filter.mask << " ext "
                         << filter.extended << " frame id " << frame.id << " ext " << frame.extended
                         << " rtr " << frame.rtr;
    passes += want ? 1 : 0;
  }
  EXPECT_GT(passes, 1000);
  EXPECT_LT(passes, 19000);
}

TEST(SocketCanCodecTest, EmptyFilterListPassesEverything) {
  std::array<can_filter, kMaxCanFilters> out{};
  ASSERT_EQ(ToKernelFilters({}, out), 1u);
  EXPECT_TRUE(KernelFilterPasses(out[0], 0x123));
  EXPECT_TRUE(KernelFilterPasses(out[0], 0x1234567 | CAN_EFF_FLAG));
  const std::array<CanFilter, 2> two{CanFilter{.id = 1}, CanFilter{.id = 2}};
  ASSERT_EQ(ToKernelFilters(two, out), 2u);
  EXPECT_EQ(out[1].can_id, 2u);
}

TEST(SocketCanCodecTest, ErrorFrameStateTransitions) {
  using S = CanBusState;
  CanStateUpdate u = NextCanState(S::kActive, ErrorFrame(CAN_ERR_BUSOFF));
  EXPECT_EQ(u.state, S::kBusOff);
  EXPECT_TRUE(u.bus_off_event);
  u = NextCanState(S::kBusOff, ErrorFrame(CAN_ERR_BUSOFF));
  EXPECT_EQ(u.state, S::kBusOff);
  EXPECT_FALSE(u.bus_off_event);  // one event per bus-off
  EXPECT_EQ(NextCanState(S::kBusOff, ErrorFrame(CAN_ERR_RESTARTED)).state, S::kActive);
  EXPECT_EQ(NextCanState(S::kActive, ErrorFrame(CAN_ERR_CRTL, CAN_ERR_CRTL_RX_PASSIVE)).state,
            S::kErrorPassive);
  EXPECT_EQ(NextCanState(S::kActive, ErrorFrame(CAN_ERR_CRTL, CAN_ERR_CRTL_TX_PASSIVE)).state,
            S::kErrorPassive);
  EXPECT_EQ(NextCanState(S::kErrorPassive, ErrorFrame(CAN_ERR_CRTL, CAN_ERR_CRTL_ACTIVE)).state,
            S::kActive);
  // Warnings and protocol errors leave the state alone.
  EXPECT_EQ(NextCanState(S::kActive, ErrorFrame(CAN_ERR_CRTL, CAN_ERR_CRTL_RX_WARNING)).state,
            S::kActive);
  EXPECT_EQ(NextCanState(S::kErrorPassive, ErrorFrame(CAN_ERR_PROT | CAN_ERR_BUSERROR)).state,
            S::kErrorPassive);
  // Passive bits do not lift a bus-off.
  EXPECT_EQ(NextCanState(S::kBusOff, ErrorFrame(CAN_ERR_CRTL, CAN_ERR_CRTL_TX_PASSIVE)).state,
            S::kBusOff);
  // Bus-off wins when one frame carries several classes.
  EXPECT_EQ(
      NextCanState(S::kActive, ErrorFrame(CAN_ERR_CRTL | CAN_ERR_BUSOFF, CAN_ERR_CRTL_TX_PASSIVE))
          .state,
      S::kBusOff);
}

TEST(SocketCanCodecTest, NormalFrameStateTransitions) {
  using S = CanBusState;
  can_frame data{};
  data.can_id = 0x100;
  data.len = 1;
  EXPECT_EQ(NextCanState(S::kBusOff, data).state, S::kActive);
  EXPECT_EQ(NextCanState(S::kDown, data).state, S::kActive);
  EXPECT_EQ(NextCanState(S::kErrorPassive, data).state, S::kErrorPassive);
  EXPECT_EQ(NextCanState(S::kActive, data).state, S::kActive);
  EXPECT_FALSE(NextCanState(S::kBusOff, data).bus_off_event);
}

TEST(SocketCanCodecTest, RealtimeStampToMonotonic) {
  const timespec stamp{1'700'000'000, 250'000'000};
  const int64_t realtime_now = 1'700'000'000'300'000'000;  // 50 ms after the stamp
  const int64_t monotonic_now = 12'000'000'000;
  EXPECT_EQ(RealtimeToMonotonicNs(stamp, realtime_now, monotonic_now), 11'950'000'000);
}

}  // namespace
}  // namespace hal
