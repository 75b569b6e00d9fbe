#include "sim_hal/sim_can_bus.h"

#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <thread>
#include <vector>

#include "sim_hal/sim_clock.h"

namespace sim {
namespace {

using hal::CanBusState;
using hal::CanFilter;
using hal::CanFrame;
using hal::CanStatus;

CanFrame Frame(uint32_t id, bool extended = false, uint8_t dlc = 2) {
  CanFrame f;
  f.id = id;
  f.extended = extended;
  f.dlc = dlc;
  for (uint8_t i = 0; i < dlc && i < 8; ++i) {
    f.data[i] = static_cast<uint8_t>(id + i);
  }
  return f;
}

std::vector<uint32_t> ReceiveIds(hal::CanBus& bus) {
  std::vector<uint32_t> ids;
  CanFrame f;
  while (bus.Receive(&f, 0) == CanStatus::kOk) {
    ids.push_back(f.id);
  }
  return ids;
}

class SimCanBusTest : public ::testing::Test {
 protected:
  SimClock clock_{SimClock::Options{.start_ns = 1'000}};
  SimCanBus bus_{clock_, SimCanBus::Options{.max_endpoints = 4, .rx_queue_capacity = 4}};
  SimCanEndpoint& a_ = bus_.AddEndpoint();
  SimCanEndpoint& b_ = bus_.AddEndpoint();
  SimCanEndpoint& c_ = bus_.AddEndpoint();
};

TEST_F(SimCanBusTest, DeliversToEveryOtherEndpointWithTimestamp) {
  clock_.AdvanceNs(500);
  CanFrame sent = Frame(0x221, false, 8);
  sent.timestamp_ns = 77;  // ignored: the bus stamps
  ASSERT_EQ(a_.Send(sent), CanStatus::kOk);
  for (SimCanEndpoint* e : {&b_, &c_}) {
    CanFrame got;
    ASSERT_EQ(e->Receive(&got, 0), CanStatus::kOk);
    EXPECT_EQ(got.id, 0x221u);
    EXPECT_EQ(got.dlc, 8);
    EXPECT_EQ(got.data, sent.data);
    EXPECT_FALSE(got.error);
    EXPECT_EQ(got.timestamp_ns, 1'500);
    EXPECT_EQ(e->counters().rx_frames, 1u);
  }
  CanFrame none;
  EXPECT_EQ(a_.Receive(&none, 0), CanStatus::kTimeout);  // no echo to the sender
  EXPECT_EQ(a_.counters().tx_frames, 1u);
  EXPECT_EQ(bus_.frames_on_bus(), 1u);
  EXPECT_EQ(bus_.endpoint_count(), 3u);
}

TEST_F(SimCanBusTest, RejectsInvalidFrames) {
  EXPECT_EQ(a_.Send(Frame(0x800)), CanStatus::kInvalidFrame);
  EXPECT_EQ(a_.Send(Frame(0x2000'0000, true)), CanStatus::kInvalidFrame);
  CanFrame long_frame = Frame(0x10);
  long_frame.dlc = 9;
  EXPECT_EQ(a_.Send(long_frame), CanStatus::kInvalidFrame);
  CanFrame fake_error = Frame(0x10);
  fake_error.error = true;
  EXPECT_EQ(a_.Send(fake_error), CanStatus::kInvalidFrame);
  EXPECT_EQ(a_.counters().tx_errors, 4u);
  EXPECT_EQ(b_.queued(), 0u);
  EXPECT_EQ(a_.Send(Frame(0x1FFF'FFFF, true)), CanStatus::kOk);
}

TEST_F(SimCanBusTest, FiltersSelectByIdMaskAndFormat) {
  const std::array<CanFilter, 2> filters{
      CanFilter{.id = 0x200, .mask = 0x7F0},
      CanFilter{.id = 0x18FF0000, .mask = 0x1FFF0000, .extended = true}};
  ASSERT_EQ(b_.SetFilters(filters), CanStatus::kOk);
  ASSERT_EQ(a_.Send(Frame(0x201)), CanStatus::kOk);
  ASSERT_EQ(a_.Send(Frame(0x211)), CanStatus::kOk);
  ASSERT_EQ(a_.Send(Frame(0x201, true)), CanStatus::kOk);  // extended: the standard filter fails
  ASSERT_EQ(a_.Send(Frame(0x18FF1234, true)), CanStatus::kOk);
  EXPECT_EQ(ReceiveIds(b_), (std::vector<uint32_t>{0x201, 0x18FF1234}));
  EXPECT_EQ(ReceiveIds(c_).size(), 4u);  // no filters: everything
  ASSERT_EQ(b_.SetFilters({}), CanStatus::kOk);
  ASSERT_EQ(a_.Send(Frame(0x211)), CanStatus::kOk);
  EXPECT_EQ(ReceiveIds(b_), (std::vector<uint32_t>{0x211}));
}

TEST_F(SimCanBusTest, ValidatesFilters) {
  std::array<CanFilter, hal::kMaxCanFilters + 1> many{};
  EXPECT_EQ(b_.SetFilters(many), CanStatus::kInvalidArgument);
  EXPECT_EQ(b_.SetFilters(std::span(many).first(hal::kMaxCanFilters)), CanStatus::kOk);
  const std::array<CanFilter, 1> wide{CanFilter{.id = 0x900}};
  EXPECT_EQ(b_.SetFilters(wide), CanStatus::kInvalidArgument);
  // The failed call left the 32 filters (all id 0 mask 0x7FF) in place.
  ASSERT_EQ(a_.Send(Frame(0x001)), CanStatus::kOk);
  ASSERT_EQ(a_.Send(Frame(0x000)), CanStatus::kOk);
  EXPECT_EQ(ReceiveIds(b_), (std::vector<uint32_t>{0x000}));
}

TEST_F(SimCanBusTest, FullQueueDropsTheNewest) {
  for (uint32_t id = 1; id <= 6; ++id) {
    ASSERT_EQ(a_.Send(Frame(id)), CanStatus::kOk);
  }
  EXPECT_EQ(b_.counters().rx_dropped, 2u);
  EXPECT_EQ(ReceiveIds(b_), (std::vector<uint32_t>{1, 2, 3, 4}));
}

TEST_F(SimCanBusTest, TimedReceiveWaitsAndWakes) {
  CanFrame f;
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(b_.Receive(&f, 20'000'000), CanStatus::kTimeout);
  EXPECT_GE(std::chrono::steady_clock::now() - start, std::chrono::milliseconds(20));
  std::thread sender([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    (void)a_.Send(Frame(0x42));
  });
  EXPECT_EQ(b_.Receive(&f, 5'000'000'000), CanStatus::kOk);
  sender.join();
  EXPECT_EQ(f.id, 0x42u);
}

TEST_F(SimCanBusTest, ErrorFramesPassFiltersAndAreCounted) {
  const std::array<CanFilter, 1> only{CanFilter{.id = 0x100, .mask = 0x7FF}};
  ASSERT_EQ(b_.SetFilters(only), CanStatus::kOk);
  const std::array<uint8_t, 3> data{0, 0, 0x08};
  b_.InjectErrorFrame(kCanErrorProtocol | kCanErrorBusError, data);
  CanFrame f;
  ASSERT_EQ(b_.Receive(&f, 0), CanStatus::kOk);
  EXPECT_TRUE(f.error);
  EXPECT_EQ(f.id, kCanErrorProtocol | kCanErrorBusError);
  EXPECT_EQ(f.data[2], 0x08);
  EXPECT_EQ(f.timestamp_ns, 1'000);
  EXPECT_EQ(b_.counters().error_frames, 1u);
  EXPECT_EQ(b_.counters().rx_frames, 0u);
  EXPECT_EQ(b_.state(), CanBusState::kActive);
  EXPECT_EQ(c_.queued(), 0u);  // only that controller reports it
}

TEST_F(SimCanBusTest, ErrorPassiveStillWorksAndRecovers) {
  b_.EnterErrorPassive();
  EXPECT_EQ(b_.state(), CanBusState::kErrorPassive);
  CanFrame f;
  ASSERT_EQ(b_.Receive(&f, 0), CanStatus::kOk);
  EXPECT_TRUE(f.error);
  EXPECT_EQ(f.id, kCanErrorController);
  EXPECT_EQ(f.data[1], kCanControllerRxPassive | kCanControllerTxPassive);
  ASSERT_EQ(b_.Send(Frame(0x10)), CanStatus::kOk);
  ASSERT_EQ(a_.Send(Frame(0x11)), CanStatus::kOk);
  EXPECT_EQ(ReceiveIds(b_), (std::vector<uint32_t>{0x11}));
  b_.Recover();
  EXPECT_EQ(b_.state(), CanBusState::kActive);
  ASSERT_EQ(b_.Receive(&f, 0), CanStatus::kOk);
  EXPECT_TRUE(f.error);
  EXPECT_EQ(f.id, kCanErrorRestarted);
}

TEST_F(SimCanBusTest, BusOffStopsTrafficUntilRecovery) {
  b_.EnterBusOff();
  EXPECT_EQ(b_.state(), CanBusState::kBusOff);
  EXPECT_EQ(b_.counters().bus_off_events, 1u);
  EXPECT_EQ(b_.Send(Frame(0x10)), CanStatus::kBusOff);
  EXPECT_EQ(b_.counters().tx_errors, 1u);
  ASSERT_EQ(a_.Send(Frame(0x11)), CanStatus::kOk);  // b is off the bus: it misses this
  CanFrame f;
  ASSERT_EQ(b_.Receive(&f, 0), CanStatus::kOk);
  EXPECT_TRUE(f.error);
  EXPECT_EQ(f.id, kCanErrorBusOff);
  EXPECT_EQ(b_.Receive(&f, 0), CanStatus::kTimeout);
  EXPECT_EQ(ReceiveIds(c_), (std::vector<uint32_t>{0x11}));

  b_.Recover();
  EXPECT_EQ(b_.state(), CanBusState::kActive);
  ASSERT_EQ(b_.Receive(&f, 0), CanStatus::kOk);
  EXPECT_EQ(f.id, kCanErrorRestarted);
  ASSERT_EQ(b_.Send(Frame(0x12)), CanStatus::kOk);
  ASSERT_EQ(a_.Send(Frame(0x13)), CanStatus::kOk);
  EXPECT_EQ(ReceiveIds(a_), (std::vector<uint32_t>{0x12}));
  EXPECT_EQ(ReceiveIds(b_), (std::vector<uint32_t>{0x13}));
}

TEST_F(SimCanBusTest, DownAndUp) {
  ASSERT_EQ(a_.Send(Frame(0x20)), CanStatus::kOk);
  b_.SetDown();
  EXPECT_EQ(b_.state(), CanBusState::kDown);
  CanFrame f;
  EXPECT_EQ(b_.Receive(&f, 0), CanStatus::kDown);
  EXPECT_EQ(b_.Send(Frame(0x21)), CanStatus::kDown);
  ASSERT_EQ(a_.Send(Frame(0x22)), CanStatus::kOk);
  b_.SetUp();
  EXPECT_EQ(b_.state(), CanBusState::kActive);
  EXPECT_EQ(b_.Receive(&f, 0), CanStatus::kTimeout);  // the queue went with the interface
  ASSERT_EQ(a_.Send(Frame(0x23)), CanStatus::kOk);
  EXPECT_EQ(ReceiveIds(b_), (std::vector<uint32_t>{0x23}));
}

TEST_F(SimCanBusTest, DownWakesABlockedReceiver) {
  std::thread down([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    b_.SetDown();
  });
  CanFrame f;
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(b_.Receive(&f, 5'000'000'000), CanStatus::kDown);
  down.join();
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(2));
}

TEST_F(SimCanBusTest, TxBufferFull) {
  a_.SetTxBufferFull(true);
  EXPECT_EQ(a_.Send(Frame(0x30)), CanStatus::kTxBufferFull);
  EXPECT_EQ(b_.queued(), 0u);
  a_.SetTxBufferFull(false);
  EXPECT_EQ(a_.Send(Frame(0x30)), CanStatus::kOk);
  EXPECT_EQ(b_.queued(), 1u);
}

TEST_F(SimCanBusTest, ConcurrentSendersLoseNothing) {
  SimCanBus bus(clock_, SimCanBus::Options{.rx_queue_capacity = 4000});
  SimCanEndpoint& s1 = bus.AddEndpoint();
  SimCanEndpoint& s2 = bus.AddEndpoint();
  SimCanEndpoint& rx = bus.AddEndpoint();
  auto send = [](SimCanEndpoint* e, uint32_t base) {
    for (uint32_t i = 0; i < 1000; ++i) {
      (void)e->Send(Frame(base + i, true));
    }
  };
  std::thread t1(send, &s1, 0x10000);
  std::thread t2(send, &s2, 0x20000);
  t1.join();
  t2.join();
  EXPECT_EQ(rx.queued(), 2000u);
  EXPECT_EQ(s1.queued(), 1000u);
  EXPECT_EQ(rx.counters().rx_dropped, 0u);
}

}  // namespace
}  // namespace sim
