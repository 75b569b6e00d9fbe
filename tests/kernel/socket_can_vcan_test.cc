// hal::SocketCanBus on a real kernel CAN stack (vcan0 in the QEMU guest of
// scripts/kernel-tests): frames between two buses, kernel id filters, kernel receive
// timestamps, error frames, the interface going down and up, and a flood of frames whose
// losses must all be counted. Skips on a kernel without AF_CAN.

#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <thread>
#include <vector>

#include "hal/can_bus.h"
#include "hal/linux/socket_can_bus.h"
#include "tests/kernel/vcan_support.h"

namespace tests {
namespace {

constexpr int64_t kMs = 1'000'000;

hal::CanFrame DataFrame(uint32_t id, bool extended, uint32_t value) {
  hal::CanFrame f;
  f.id = id;
  f.extended = extended;
  f.dlc = 4;
  std::memcpy(f.data.data(), &value, sizeof(value));
  return f;
}

uint32_t PayloadValue(const hal::CanFrame& f) {
  uint32_t value = 0;
  std::memcpy(&value, f.data.data(), sizeof(value));
  return value;
}

// Receives until `quiet_ns` passes without a frame.
std::vector<hal::CanFrame> ReceiveUntilQuiet(hal::SocketCanBus& bus, int64_t quiet_ns) {
  std::vector<hal::CanFrame> frames;
  hal::CanFrame f;
  while (bus.Receive(&f, quiet_ns) == hal::CanStatus::kOk) frames.push_back(f);
  return frames;
}

class SocketCanVcanTest : public ::testing::Test {
 protected:
  void SetUp() override {
    LIMO_REQUIRE_VCAN();
    ASSERT_TRUE(SetVcanLink(true));
    ASSERT_EQ(a_.Open(kVcan), hal::CanStatus::kOk) << std::strerror(a_.last_errno());
    ASSERT_EQ(b_.Open(kVcan), hal::CanStatus::kOk) << std::strerror(b_.last_errno());
  }

  hal::SocketCanBus a_;
  hal::SocketCanBus b_;
};

TEST_F(SocketCanVcanTest, FramesTravelBothWaysWithTheirContent) {
  hal::CanFrame sent = DataFrame(0x123, false, 0);
  sent.dlc = 8;
  for (int i = 0; i < 8; ++i) sent.data[i] = static_cast<uint8_t>(0xA0 + i);
  ASSERT_EQ(a_.Send(sent), hal::CanStatus::kOk);
  hal::CanFrame got;
  ASSERT_EQ(b_.Receive(&got, 500 * kMs), hal::CanStatus::kOk);
  EXPECT_EQ(got.id, 0x123u);
  EXPECT_FALSE(got.extended);
  EXPECT_FALSE(got.error);
  EXPECT_EQ(got.dlc, 8);
  EXPECT_EQ(got.data, sent.data);

  hal::CanFrame ext = DataFrame(0x1ABCDE01, true, 0xDEADBEEF);
  ASSERT_EQ(b_.Send(ext), hal::CanStatus::kOk);
  ASSERT_EQ(a_.Receive(&got, 500 * kMs), hal::CanStatus::kOk);
  EXPECT_EQ(got.id, 0x1ABCDE01u);
  EXPECT_TRUE(got.extended);
  EXPECT_EQ(got.dlc, 4);
  EXPECT_EQ(PayloadValue(got), 0xDEADBEEFu);

  hal::CanFrame rtr;
  rtr.id = 0x7FF;
  rtr.rtr = true;
  rtr.dlc = 2;
  ASSERT_EQ(a_.Send(rtr), hal::CanStatus::kOk);
  ASSERT_EQ(b_.Receive(&got, 500 * kMs), hal::CanStatus::kOk);
  EXPECT_EQ(got.id, 0x7FFu);
  EXPECT_TRUE(got.rtr);
  EXPECT_EQ(got.dlc, 2);

  // A sender does not receive its own frames (no CAN_RAW_RECV_OWN_MSGS).
  EXPECT_EQ(a_.Receive(&got, 50 * kMs), hal::CanStatus::kTimeout);
  EXPECT_EQ(a_.counters().tx_frames, 2u);
  EXPECT_EQ(b_.counters().rx_frames, 2u);
  EXPECT_EQ(a_.counters().rx_frames, 1u);
}

TEST_F(SocketCanVcanTest, KernelFiltersPassOnlyMatchingIds) {
  const hal::CanFilter filters[] = {
      {0x123, hal::kCanStandardIdMask, false},      // exactly standard 0x123
      {0x18FF0001, hal::kCanExtendedIdMask, true},  // exactly extended 0x18FF0001
      {0x200, 0x700, false},                        // standard 0x200..0x2FF
      {0x0CF00400, 0x1FFFFF00, true},               // extended 0x0CF00400..0x0CF004FF
  };
  ASSERT_EQ(b_.SetFilters(filters), hal::CanStatus::kOk);

  struct Case {
    uint32_t id;
    bool extended;
    bool passes;
  };
  const Case cases[] = {
      {0x123, false, true},     {0x124, false, false},     {0x122, false, false},
      {0x123, true, false},  // same number, other format
      {0x18FF0001, true, true}, {0x18FF0002, true, false}, {0x08FF0001, true, false},
      {0x200, false, true},     {0x2FF, false, true},      {0x250, false, true},
      {0x300, false, false},    {0x1FF, false, false},     {0x250, true, false},
      {0x0CF00400, true, true}, {0x0CF004FE, true, true},  {0x0CF00500, true, false},
      {0x400, false, false},
  };
  std::vector<uint32_t> expected;
  for (uint32_t i = 0; i < std::size(cases); ++i) {
    ASSERT_EQ(a_.Send(DataFrame(cases[i].id, cases[i].extended, i)), hal::CanStatus::kOk);
    if (cases[i].passes) expected.push_back(i);
  }
  std::vector<uint32_t> received;
  for (const hal::CanFrame& f : ReceiveUntilQuiet(b_, 200 * kMs)) {
    const uint32_t i = PayloadValue(f);
    ASSERT_LT(i, std::size(cases));
    EXPECT_EQ(f.id, cases[i].id);
    EXPECT_EQ(f.extended, cases[i].extended);
    received.push_back(i);
  }
  EXPECT_EQ(received, expected);

  // An empty filter list receives everything again.
  ASSERT_EQ(b_.SetFilters({}), hal::CanStatus::kOk);
  for (uint32_t i = 0; i < std::size(cases); ++i) {
    ASSERT_EQ(a_.Send(DataFrame(cases[i].id, cases[i].extended, i)), hal::CanStatus::kOk);
  }
  EXPECT_EQ(ReceiveUntilQuiet(b_, 200 * kMs).size(), std::size(cases));
}

// The stamp is the kernel's receive time on the monotonic clock, not the time Receive()
// read it: a frame read 100 ms after it was sent still carries the send time. Every stamp
// lies between the send and the read and they increase; "within 5 ms of the send" is
// required of 16 of the 20 frames and "not the read time" of 3 of the 4 late reads, because
// an emulated guest on a loaded host can hold the vCPU (and so the stamping softirq) back.
TEST_F(SocketCanVcanTest, KernelTimestampsAreMonotonicTimesOfTheSend) {
  constexpr int kFrames = 20;
  int64_t previous = 0;
  int64_t max_delay = 0;
  int near_send = 0;
  int late_reads_with_send_stamp = 0;
  for (int i = 0; i < kFrames; ++i) {
    const int64_t before = MonotonicNowNs();
    ASSERT_EQ(a_.Send(DataFrame(0x100, false, static_cast<uint32_t>(i))), hal::CanStatus::kOk);
    const int64_t after_send = MonotonicNowNs();
    const bool late_read = i % 5 == 4;
    if (late_read) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    hal::CanFrame got;
    ASSERT_EQ(b_.Receive(&got, 500 * kMs), hal::CanStatus::kOk);
    const int64_t received = MonotonicNowNs();
    ASSERT_EQ(PayloadValue(got), static_cast<uint32_t>(i));
    // The realtime-to-monotonic conversion reads two clocks: allow 1 ms either side.
    EXPECT_GE(got.timestamp_ns, before - 1 * kMs) << i;
    EXPECT_LE(got.timestamp_ns, received + 1 * kMs) << i;
    near_send += got.timestamp_ns <= after_send + 5 * kMs;
    if (late_read) late_reads_with_send_stamp += received - got.timestamp_ns > 90 * kMs;
    EXPECT_GT(got.timestamp_ns, previous) << i;
    previous = got.timestamp_ns;
    max_delay = std::max(max_delay, got.timestamp_ns - before);
  }
  std::printf(
      "kernel timestamps: %d frames, %d stamped within 5 ms of the send (at most %.3f ms "
      "after it), %d of %d late reads carry the send time\n",
      kFrames, near_send, max_delay / 1e6, late_reads_with_send_stamp, kFrames / 5);
  EXPECT_GE(near_send, 16);
  EXPECT_GE(late_reads_with_send_stamp, 3) << "the stamp is the read time";
}

// Error frames. Whether vcan carries a frame with CAN_ERR_FLAG that user space wrote is the
// kernel's choice: the test writes one with a plain raw socket and reports which way it went.
// When the kernel carries it, the receive path's handling is checked on the real stack
// (state changes, counters, frame.error); hal::SocketCanBus itself refuses to send one.
TEST_F(SocketCanVcanTest, ErrorFramesFromTheKernelUpdateTheState) {
  hal::CanFrame as_error = DataFrame(0x040, false, 0);
  as_error.error = true;
  EXPECT_EQ(a_.Send(as_error), hal::CanStatus::kInvalidFrame);

  const int raw = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  ASSERT_GE(raw, 0) << std::strerror(errno);
  sockaddr_can address{};
  address.can_family = AF_CAN;
  address.can_ifindex = static_cast<int>(if_nametoindex(kVcan));
  ASSERT_EQ(bind(raw, reinterpret_cast<const sockaddr*>(&address), sizeof(address)), 0)
      << std::strerror(errno);
  auto write_error = [&](canid_t error_class, uint8_t d1) {
    can_frame f{};
    f.can_id = CAN_ERR_FLAG | error_class;
    f.len = CAN_ERR_DLC;
    f.data[1] = d1;
    const ssize_t n = ::write(raw, &f, sizeof(f));
    return n == static_cast<ssize_t>(sizeof(f)) ? 0 : errno;
  };

  const int refused = write_error(CAN_ERR_BUSOFF, 0);
  if (refused != 0) {
    ::close(raw);
    std::printf(
        "error frames: this kernel refuses a user-written CAN_ERR_FLAG frame on vcan (%s)\n",
        std::strerror(refused));
    // Kernels that refuse user-written error frames on vcan leave nothing to receive here.
    GTEST_SKIP() << "the kernel refuses to send an error frame on vcan (" << std::strerror(refused)
                 << "); the decoding is covered by socket_can_codec_test";
  }
  std::printf("error frames: vcan carries a user-written CAN_ERR_FLAG frame to other sockets\n");
  hal::CanFrame got;
  ASSERT_EQ(b_.Receive(&got, 500 * kMs), hal::CanStatus::kOk);
  EXPECT_TRUE(got.error);
  EXPECT_EQ(got.id, static_cast<uint32_t>(CAN_ERR_BUSOFF));
  EXPECT_EQ(b_.state(), hal::CanBusState::kBusOff);
  EXPECT_EQ(b_.counters().bus_off_events, 1u);
  EXPECT_EQ(b_.counters().error_frames, 1u);
  EXPECT_EQ(b_.counters().rx_frames, 0u);

  // A data frame: the controller receives again.
  ASSERT_EQ(a_.Send(DataFrame(0x10, false, 1)), hal::CanStatus::kOk);
  ASSERT_EQ(b_.Receive(&got, 500 * kMs), hal::CanStatus::kOk);
  EXPECT_FALSE(got.error);
  EXPECT_EQ(b_.state(), hal::CanBusState::kActive);

  // Controller problems: passive, then active again.
  ASSERT_EQ(write_error(CAN_ERR_CRTL, CAN_ERR_CRTL_RX_PASSIVE), 0);
  ASSERT_EQ(b_.Receive(&got, 500 * kMs), hal::CanStatus::kOk);
  EXPECT_TRUE(got.error);
  EXPECT_EQ(got.data[1], CAN_ERR_CRTL_RX_PASSIVE);
  EXPECT_EQ(b_.state(), hal::CanBusState::kErrorPassive);
  ASSERT_EQ(write_error(CAN_ERR_CRTL, CAN_ERR_CRTL_ACTIVE), 0);
  ASSERT_EQ(b_.Receive(&got, 500 * kMs), hal::CanStatus::kOk);
  EXPECT_EQ(b_.state(), hal::CanBusState::kActive);
  EXPECT_EQ(b_.counters().error_frames, 3u);
  EXPECT_EQ(b_.counters().bus_off_events, 1u);

  // The error filter reaches past the id filters (CAN_RAW_ERR_FILTER), as on a real bus.
  const hal::CanFilter only[] = {{0x321, hal::kCanStandardIdMask, false}};
  ASSERT_EQ(b_.SetFilters(only), hal::CanStatus::kOk);
  ASSERT_EQ(write_error(CAN_ERR_BUSOFF, 0), 0);
  ASSERT_EQ(b_.Receive(&got, 500 * kMs), hal::CanStatus::kOk);
  EXPECT_TRUE(got.error);
  EXPECT_EQ(b_.state(), hal::CanBusState::kBusOff);
  EXPECT_EQ(b_.counters().bus_off_events, 2u);
  ::close(raw);
}

TEST_F(SocketCanVcanTest, InterfaceDownGivesDownAndTheSameBusesRecoverWhenItIsUp) {
  VcanUpGuard guard;
  ASSERT_EQ(a_.Send(DataFrame(0x55, false, 1)), hal::CanStatus::kOk);
  hal::CanFrame got;
  ASSERT_EQ(b_.Receive(&got, 500 * kMs), hal::CanStatus::kOk);

  ASSERT_TRUE(SetVcanLink(false));
  // The receiver learns it from the socket error the kernel posts (ENETDOWN).
  EXPECT_EQ(b_.Receive(&got, 500 * kMs), hal::CanStatus::kDown);
  EXPECT_EQ(b_.state(), hal::CanBusState::kDown);
  EXPECT_EQ(b_.last_errno(), ENETDOWN);
  // The sender: the first send hits the down interface.
  EXPECT_EQ(a_.Send(DataFrame(0x55, false, 2)), hal::CanStatus::kDown);
  EXPECT_EQ(a_.state(), hal::CanBusState::kDown);
  EXPECT_EQ(a_.last_errno(), ENETDOWN);
  EXPECT_EQ(a_.Send(DataFrame(0x55, false, 3)), hal::CanStatus::kDown);
  EXPECT_GE(a_.counters().tx_errors, 2u);
  // Nothing is received while down.
  EXPECT_NE(b_.Receive(&got, 100 * kMs), hal::CanStatus::kOk);

  ASSERT_TRUE(SetVcanLink(true));
  // The same objects, not reopened: frames flow both ways, the states go back to active.
  ASSERT_EQ(a_.Send(DataFrame(0x55, false, 4)), hal::CanStatus::kOk);
  EXPECT_EQ(a_.state(), hal::CanBusState::kActive);
  ASSERT_EQ(b_.Receive(&got, 500 * kMs), hal::CanStatus::kOk);
  EXPECT_EQ(PayloadValue(got), 4u);
  EXPECT_EQ(b_.state(), hal::CanBusState::kActive);
  ASSERT_EQ(b_.Send(DataFrame(0x56, false, 5)), hal::CanStatus::kOk);
  ASSERT_EQ(a_.Receive(&got, 500 * kMs), hal::CanStatus::kOk);
  EXPECT_EQ(PayloadValue(got), 5u);
  EXPECT_TRUE(a_.IsOpen());
  EXPECT_TRUE(b_.IsOpen());
}

// At least 10000 frames per second for about 2 s: every frame sent is received in order or
// counted by the kernel as dropped for the receiving socket (SO_RXQ_OVFL).
TEST_F(SocketCanVcanTest, FloodFramesAreReceivedOrCountedAsDropped) {
  constexpr double kRateHz = 14000.0;  // the target; at least 10000 must be reached
  constexpr int64_t kDurationNs = 2'000'000'000;
  constexpr uint32_t kFloodId = 0x321;
  constexpr uint32_t kTrailerId = 0x322;
  constexpr int kTrailers = 3;

  std::atomic<bool> sending{true};
  std::atomic<uint64_t> received{0};
  std::atomic<uint64_t> out_of_order{0};
  std::atomic<int> trailers{0};
  std::thread receiver([&] {
    uint32_t next = 0;
    hal::CanFrame f;
    for (;;) {
      const hal::CanStatus s = b_.Receive(&f, 300 * kMs);
      if (s == hal::CanStatus::kTimeout && !sending.load()) break;
      if (s != hal::CanStatus::kOk) continue;
      if (f.id == kTrailerId) {
        if (++trailers == kTrailers) break;
        continue;
      }
      const uint32_t seq = PayloadValue(f);
      if (seq < next) ++out_of_order;  // duplicates or reordering: never on one socket
      next = seq + 1;
      ++received;
    }
  });

  const uint64_t dropped_before = b_.counters().rx_dropped;
  uint32_t sent = 0;
  uint64_t tx_full = 0;
  const int64_t start = MonotonicNowNs();
  int64_t now = start;
  while (now - start < kDurationNs) {
    const auto due = static_cast<uint32_t>(static_cast<double>(now - start) * kRateHz / 1e9) + 1;
    while (sent < due) {
      const hal::CanStatus s = a_.Send(DataFrame(kFloodId, false, sent));
      if (s == hal::CanStatus::kOk) {
        ++sent;
      } else if (s == hal::CanStatus::kTxBufferFull) {
        ++tx_full;  // not sent: the same sequence number goes again
        std::this_thread::yield();
      } else {
        ADD_FAILURE() << "send failed: " << hal::ToString(s);
        break;
      }
    }
    std::this_thread::sleep_for(std::chrono::microseconds(500));
    now = MonotonicNowNs();
  }
  const double seconds = static_cast<double>(now - start) / 1e9;
  // The trailers carry the kernel's final drop count (it comes with the next queued frame).
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  for (int i = 0; i < kTrailers; ++i) {
    ASSERT_EQ(a_.Send(DataFrame(kTrailerId, false, static_cast<uint32_t>(i))), hal::CanStatus::kOk);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  sending = false;
  receiver.join();

  const uint64_t dropped = b_.counters().rx_dropped - dropped_before;
  const double rate = sent / seconds;
  std::printf(
      "flood: sent %u frames in %.2f s (%.0f frames/s, %llu sends refused as full), "
      "received %llu, dropped %llu (%.2f%%), out of order %llu\n",
      sent, seconds, rate, static_cast<unsigned long long>(tx_full),
      static_cast<unsigned long long>(received.load()), static_cast<unsigned long long>(dropped),
      100.0 * dropped / std::max(sent, 1u), static_cast<unsigned long long>(out_of_order.load()));
  EXPECT_GE(rate, 10000.0);
  EXPECT_EQ(trailers.load(), kTrailers);
  EXPECT_EQ(received.load() + dropped, sent);
  EXPECT_EQ(out_of_order.load(), 0u);
  EXPECT_EQ(b_.counters().rx_frames, received.load() + static_cast<uint64_t>(trailers.load()));
}

}  // namespace
}  // namespace tests
