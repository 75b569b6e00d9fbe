#include "sim_hal/sim_gpio.h"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "sim_hal/sim_clock.h"

namespace sim {
namespace {

using hal::GpioEdge;
using hal::GpioEvent;
using hal::GpioLineSpec;
using hal::GpioStatus;

class SimGpioTest : public ::testing::Test {
 protected:
  void SetUp() override {
    led_ = gpio_.AddLine("gpiochip0", 3, "status-led");
    button_ = gpio_.AddLine("gpiochip0", 5, "save-button");
    power_ = gpio_.AddLine("gpiochip1", 0, "lidar-power", true);
  }
  SimClock clock_{SimClock::Options{.start_ns = 100}};
  SimGpio gpio_{clock_};
  int led_ = -1;
  int button_ = -1;
  int power_ = -1;
};

TEST_F(SimGpioTest, OutputByChipAndOffsetDrivesTheLevel) {
  GpioStatus status = GpioStatus::kIoError;
  auto led =
      gpio_.RequestOutput(GpioLineSpec{.chip = "/dev/gpiochip0", .offset = 3}, true, &status);
  ASSERT_NE(led, nullptr);
  EXPECT_EQ(status, GpioStatus::kOk);
  EXPECT_TRUE(gpio_.Level(led_));
  EXPECT_EQ(led->Set(false), GpioStatus::kOk);
  EXPECT_FALSE(gpio_.Level(led_));
  EXPECT_TRUE(gpio_.Requested(led_));
  led.reset();
  EXPECT_FALSE(gpio_.Requested(led_));
}

TEST_F(SimGpioTest, OutputByNameActiveLow) {
  GpioStatus status;
  auto power =
      gpio_.RequestOutput(GpioLineSpec{.name = "lidar-power", .active_low = true}, false, &status);
  ASSERT_NE(power, nullptr);
  EXPECT_TRUE(gpio_.Level(power_));  // inactive = high on an active-low line
  EXPECT_EQ(power->Set(true), GpioStatus::kOk);
  EXPECT_FALSE(gpio_.Level(power_));
}

TEST_F(SimGpioTest, LookupErrors) {
  GpioStatus status = GpioStatus::kOk;
  EXPECT_EQ(gpio_.RequestOutput(GpioLineSpec{.chip = "gpiochip9", .offset = 0}, false, &status),
            nullptr);
  EXPECT_EQ(status, GpioStatus::kNoChip);
  EXPECT_EQ(gpio_.RequestOutput(GpioLineSpec{.chip = "gpiochip0", .offset = 4}, false, &status),
            nullptr);
  EXPECT_EQ(status, GpioStatus::kNoLine);
  EXPECT_EQ(gpio_.RequestInput(GpioLineSpec{.name = "nope"}, GpioEdge::kBoth, &status), nullptr);
  EXPECT_EQ(status, GpioStatus::kNoLine);
  // By name on the wrong chip.
  EXPECT_EQ(gpio_.RequestInput(GpioLineSpec{.chip = "gpiochip1", .name = "save-button"},
                               GpioEdge::kBoth, &status),
            nullptr);
  EXPECT_EQ(status, GpioStatus::kNoLine);
  EXPECT_EQ(gpio_.RequestInput(GpioLineSpec{}, GpioEdge::kBoth, &status), nullptr);
  EXPECT_EQ(status, GpioStatus::kInvalidArgument);
  EXPECT_EQ(gpio_.RequestInput(GpioLineSpec{.offset = 3}, GpioEdge::kBoth, &status), nullptr);
  EXPECT_EQ(status, GpioStatus::kInvalidArgument);
}

TEST_F(SimGpioTest, BusyLines) {
  GpioStatus status;
  gpio_.SetBusy(button_, true);
  EXPECT_EQ(gpio_.RequestInput(GpioLineSpec{.name = "save-button"}, GpioEdge::kBoth, &status),
            nullptr);
  EXPECT_EQ(status, GpioStatus::kBusy);
  gpio_.SetBusy(button_, false);
  auto first = gpio_.RequestInput(GpioLineSpec{.name = "save-button"}, GpioEdge::kBoth, &status);
  ASSERT_NE(first, nullptr);
  // Requested already (by us): busy too.
  EXPECT_EQ(gpio_.RequestOutput(GpioLineSpec{.chip = "gpiochip0", .offset = 5}, false, &status),
            nullptr);
  EXPECT_EQ(status, GpioStatus::kBusy);
}

TEST_F(SimGpioTest, EdgesWithTimestampsAndKinds) {
  GpioStatus status;
  auto both = gpio_.RequestInput(GpioLineSpec{.name = "save-button"}, GpioEdge::kBoth, &status);
  ASSERT_NE(both, nullptr);
  bool active = true;
  ASSERT_EQ(both->Get(&active), GpioStatus::kOk);
  EXPECT_FALSE(active);
  clock_.AdvanceNs(1000);
  gpio_.Drive(button_, true);
  clock_.AdvanceNs(1000);
  gpio_.Drive(button_, true);  // no change, no edge
  gpio_.Drive(button_, false);
  GpioEvent e;
  ASSERT_EQ(both->WaitEdge(0, &e), GpioStatus::kOk);
  EXPECT_TRUE(e.rising);
  EXPECT_EQ(e.timestamp_ns, 1100);
  ASSERT_EQ(both->WaitEdge(0, &e), GpioStatus::kOk);
  EXPECT_FALSE(e.rising);
  EXPECT_EQ(e.timestamp_ns, 2100);
  EXPECT_EQ(both->WaitEdge(0, &e), GpioStatus::kTimeout);
  both.reset();

  auto falling = gpio_.RequestInput(GpioLineSpec{.chip = "gpiochip0", .offset = 5},
                                    GpioEdge::kFalling, &status);
  ASSERT_NE(falling, nullptr);
  gpio_.Drive(button_, true);
  gpio_.Drive(button_, false);
  ASSERT_EQ(falling->WaitEdge(0, &e), GpioStatus::kOk);
  EXPECT_FALSE(e.rising);
  EXPECT_EQ(falling->WaitEdge(0, &e), GpioStatus::kTimeout);
}

TEST_F(SimGpioTest, ActiveLowInputInvertsValueAndEdges) {
  GpioStatus status;
  auto line = gpio_.RequestInput(GpioLineSpec{.name = "save-button", .active_low = true},
                                 GpioEdge::kRising, &status);
  ASSERT_NE(line, nullptr);
  bool active = false;
  ASSERT_EQ(line->Get(&active), GpioStatus::kOk);
  EXPECT_TRUE(active);          // low level = active
  gpio_.Drive(button_, true);   // becomes inactive: a falling edge, not wanted
  gpio_.Drive(button_, false);  // becomes active: rising
  GpioEvent e;
  ASSERT_EQ(line->WaitEdge(0, &e), GpioStatus::kOk);
  EXPECT_TRUE(e.rising);
  EXPECT_EQ(line->WaitEdge(0, &e), GpioStatus::kTimeout);
}

TEST_F(SimGpioTest, WaitEdgeTimesOutAndWakes) {
  GpioStatus status;
  auto line = gpio_.RequestInput(GpioLineSpec{.name = "save-button"}, GpioEdge::kBoth, &status);
  ASSERT_NE(line, nullptr);
  GpioEvent e;
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(line->WaitEdge(30'000'000, &e), GpioStatus::kTimeout);
  const auto waited = std::chrono::steady_clock::now() - start;
  EXPECT_GE(waited, std::chrono::milliseconds(30));
  EXPECT_LT(waited, std::chrono::seconds(1));
  std::thread press([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    gpio_.Drive(button_, true);
  });
  EXPECT_EQ(line->WaitEdge(5'000'000'000, &e), GpioStatus::kOk);
  press.join();
  EXPECT_TRUE(e.rising);
}

TEST_F(SimGpioTest, EventQueueOverflowDropsTheNewest) {
  GpioStatus status;
  auto line = gpio_.RequestInput(GpioLineSpec{.name = "save-button"}, GpioEdge::kBoth, &status);
  ASSERT_NE(line, nullptr);
  for (std::size_t i = 0; i < SimGpio::kEventCapacity + 3; ++i) {
    clock_.AdvanceNs(1);
    gpio_.Drive(button_, i % 2 == 0);
  }
  EXPECT_EQ(gpio_.dropped_events(button_), 3u);
  GpioEvent e;
  ASSERT_EQ(line->WaitEdge(0, &e), GpioStatus::kOk);
  EXPECT_EQ(e.timestamp_ns, 101);  // the oldest stays
}

TEST_F(SimGpioTest, UnrequestedInputKeepsNoEvents) {
  gpio_.Drive(button_, true);
  GpioStatus status;
  auto line = gpio_.RequestInput(GpioLineSpec{.name = "save-button"}, GpioEdge::kBoth, &status);
  ASSERT_NE(line, nullptr);
  GpioEvent e;
  EXPECT_EQ(line->WaitEdge(0, &e), GpioStatus::kTimeout);
  bool active = false;
  ASSERT_EQ(line->Get(&active), GpioStatus::kOk);
  EXPECT_TRUE(active);
}

}  // namespace
}  // namespace sim
