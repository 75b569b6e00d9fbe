// No heap after start-up: the T-mini Pro driver's run phase (reading, parsing, assembling,
// a watchdog restart, a disconnect and reopen) on the device model allocates nothing.

#include <gtest/gtest.h>

#include <memory>

#include "drivers/tmini_lidar/driver.h"
#include "sim_hal/sim_clock.h"
#include "sim_hal/sim_serial_port.h"
#include "sim_hal/tmini_pro_model.h"
#include "sim_hal/world_2d.h"
#include "tests/alloc_guard/alloc_guard.h"

namespace {

constexpr int64_t kMs = 1'000'000;
constexpr int64_t kS = 1'000'000'000;

TEST(TminiDriverAllocTest, RunPhaseAllocatesNothing) {
  sim::World2D world;
  world.AddBox(0.0, 0.0, 7.0, 5.0);
  world.AddBox(3.0, 3.0, 4.0, 4.0);
  sim::StaticTrajectory2D trajectory({2.0, 2.0, 0.3});
  sim::SimSerialLink link;
  sim::SimClock clock;
  sim::TminiProModel model(link.device(), world, trajectory, {});
  sim::SteppedSerialPort port(link, model, clock);
  sim::SteppedClock stepped(clock);
  auto driver = std::make_unique<tmini::Driver>(port, stepped, tmini::DriverOptions{});
  auto scan = std::make_unique<core::LaserScan>();
  ASSERT_EQ(port.Open("/dev/ttyUSB0", tmini::kBaudRate), hal::SerialStatus::kOk);
  ASSERT_EQ(driver->BringUp().status, tmini::BringUpStatus::kOk);
  link.SetCorruptProbability(sim::Direction::kDeviceToHost, 0.001);
  int warm = 0;
  while (warm < 2 && clock.NowNs() < 5 * kS) {
    if (driver->Poll(scan.get(), 50 * kMs) == tmini::PollStatus::kScan) ++warm;
  }
  ASSERT_EQ(warm, 2);

  // The guard is live in this executable.
  tests::alloc_guard::Arm();
  auto probe = std::make_unique<int>(1);
  tests::alloc_guard::Disarm();
  ASSERT_GT(tests::alloc_guard::Count(), 0);

  int scans = 0;
  int restarts = 0;
  int reconnects = 0;
  tests::alloc_guard::Arm();
  for (int phase = 0; phase < 3; ++phase) {
    if (phase == 1) model.StallScan();
    if (phase == 2) link.Disconnect();
    const int64_t end = clock.NowNs() + 3 * kS;
    while (clock.NowNs() < end) {
      if (phase == 2 && !link.connected() && clock.NowNs() > end - 2 * kS) link.Reconnect();
      switch (driver->Poll(scan.get(), 50 * kMs)) {
        case tmini::PollStatus::kScan:
          ++scans;
          break;
        case tmini::PollStatus::kRestarted:
          ++restarts;
          break;
        case tmini::PollStatus::kReconnected:
          ++reconnects;
          break;
        default:
          break;
      }
    }
  }
  tests::alloc_guard::Disarm();
  EXPECT_EQ(tests::alloc_guard::Count(), 0);
  EXPECT_GT(scans, 40);
  EXPECT_EQ(restarts, 1);
  EXPECT_EQ(reconnects, 1);
}

}  // namespace
