#include "sim_hal/sim_clock.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "hal/clock.h"

namespace sim {
namespace {

using std::chrono::milliseconds;

TEST(SimClockTest, ManualTimeMovesOnlyWhenTold) {
  SimClock clock(SimClock::Options{.start_ns = 1000});
  EXPECT_EQ(clock.NowNs(), 1000);
  std::this_thread::sleep_for(milliseconds(2));
  EXPECT_EQ(clock.NowNs(), 1000);
  clock.AdvanceNs(500);
  EXPECT_EQ(clock.NowNs(), 1500);
  clock.SetNs(10'000);
  EXPECT_EQ(clock.NowNs(), 10'000);
}

TEST(SimClockTest, ManualSleepReturnsAtOnceWhenDue) {
  SimClock clock(SimClock::Options{.start_ns = 5000});
  clock.SleepUntilNs(5000);
  clock.SleepUntilNs(10);
  EXPECT_EQ(clock.sleepers(), 0);
}

TEST(SimClockTest, ManualSleepBlocksUntilAnotherThreadAdvances) {
  SimClock clock;
  std::atomic<bool> woke{false};
  std::thread sleeper([&] {
    clock.SleepUntilNs(1'000'000);
    woke = true;
  });
  ASSERT_TRUE(clock.WaitForSleepers(1, std::chrono::seconds(5)));
  clock.AdvanceNs(999'999);
  std::this_thread::sleep_for(milliseconds(20));
  EXPECT_FALSE(woke.load()) << "woke before its time";
  EXPECT_EQ(clock.sleepers(), 1);
  clock.AdvanceNs(1);
  sleeper.join();
  EXPECT_TRUE(woke.load());
  EXPECT_EQ(clock.NowNs(), 1'000'000);
}

TEST(SimClockTest, StopReleasesSleepersAndLaterSleeps) {
  SimClock clock;
  std::thread sleeper([&] { clock.SleepUntilNs(1'000'000'000'000); });
  ASSERT_TRUE(clock.WaitForSleepers(1, std::chrono::seconds(5)));
  clock.Stop();
  sleeper.join();
  EXPECT_TRUE(clock.stopped());
  EXPECT_EQ(clock.NowNs(), 0);
  clock.SleepUntilNs(1'000'000'000'000);  // returns at once
}

TEST(SimClockTest, WaitForSleepersTimesOut) {
  SimClock clock;
  const auto start = std::chrono::steady_clock::now();
  EXPECT_FALSE(clock.WaitForSleepers(1, milliseconds(20)));
  EXPECT_GE(std::chrono::steady_clock::now() - start, milliseconds(20));
}

TEST(SimClockTest, ScaledTimeRunsAtTheScale) {
  SimClock clock(
      SimClock::Options{.mode = SimClock::Mode::kScaled, .start_ns = 1'000'000'000, .scale = 10.0});
  hal::MonotonicClock real;
  // Each virtual reading is bracketed by two real ones, so preemption cannot fake a result.
  const int64_t real_a = real.NowNs();
  const int64_t virt0 = clock.NowNs();
  const int64_t real_b = real.NowNs();
  EXPECT_GE(virt0, 1'000'000'000);
  std::this_thread::sleep_for(milliseconds(50));
  const int64_t real_c = real.NowNs();
  const int64_t virt1 = clock.NowNs();
  const int64_t real_d = real.NowNs();
  const int64_t slack = 1000;  // rounding, ns
  EXPECT_GE(virt1 - virt0, 10 * (real_c - real_b) - slack);
  EXPECT_LE(virt1 - virt0, 10 * (real_d - real_a) + slack);
  EXPECT_GE(virt1 - virt0, 10 * 50'000'000 - slack);
}

TEST(SimClockTest, ScaledSleepWaitsTheScaledRealTime) {
  SimClock clock(SimClock::Options{.mode = SimClock::Mode::kScaled, .scale = 4.0});
  const auto start = std::chrono::steady_clock::now();
  const int64_t target = clock.NowNs() + 200'000'000;  // 200 ms virtual = 50 ms real
  clock.SleepUntilNs(target);
  const auto real = std::chrono::steady_clock::now() - start;
  EXPECT_GE(clock.NowNs(), target);
  EXPECT_GE(real, milliseconds(49));
  EXPECT_LT(real, milliseconds(500));
}

TEST(SimClockTest, ScaledJumpWakesSleeper) {
  SimClock clock(SimClock::Options{.mode = SimClock::Mode::kScaled, .scale = 1.0});
  const int64_t target = clock.NowNs() + 3'600'000'000'000;  // an hour ahead
  std::thread sleeper([&] { clock.SleepUntilNs(target); });
  ASSERT_TRUE(clock.WaitForSleepers(1, std::chrono::seconds(5)));
  clock.AdvanceNs(3'600'000'000'000);
  sleeper.join();
  EXPECT_GE(clock.NowNs(), target);
}

}  // namespace
}  // namespace sim
