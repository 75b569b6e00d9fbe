// The chassis driver's run phase allocates nothing: the command loop, the deadman, frame
// handling and odometry on SimCanBus, and the same through the UART bridge on SimSerialLink
// (the base model and the sim HAL are allocation-free after construction too).

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>

#include "drivers/limo_base_can/chassis.h"
#include "drivers/limo_base_can/uart_can_bridge.h"
#include "sim_hal/limo_base_model.h"
#include "sim_hal/sim_can_bus.h"
#include "sim_hal/sim_clock.h"
#include "sim_hal/sim_serial_port.h"
#include "tests/alloc_guard/alloc_guard.h"

namespace {

constexpr int64_t kMs = 1'000'000;

// Drives the base forward and round for `steps` ms, with a pause that trips the deadman.
template <typename StepFn>
void Drive(sim::SimClock& clock, limo::Chassis& chassis, StepFn&& step, int steps) {
  for (int i = 0; i < steps; ++i) {
    clock.AdvanceNs(kMs);
    step(clock.NowNs());
    if (i % 20 == 0 && (i / 1000) % 3 != 2) {
      (void)chassis.RequestVelocity(0.3, 0.4, 0.0, clock.NowNs());
    }
    core::OdometrySample s;
    while (chassis.PopOdometry(&s)) {
    }
    (void)chassis.state(clock.NowNs());
  }
}

TEST(LimoChassisAlloc, TheGuardIsLiveInThisExecutable) {
  static void* volatile sink = nullptr;  // volatile: the allocation cannot be elided
  tests::alloc_guard::Arm();
  sink = std::malloc(64);
  tests::alloc_guard::Disarm();
  std::free(sink);
  EXPECT_GE(tests::alloc_guard::Count(), 1);
}

TEST(LimoChassisAlloc, RunPhaseOnSimCanBusAllocatesNothing) {
  sim::SimClock clock;
  sim::SimCanBus bus(clock, sim::SimCanBus::Options{8, 1024});
  auto& base_end = bus.AddEndpoint();
  auto& host_end = bus.AddEndpoint();
  sim::LimoBaseModelOptions mo;
  mo.gyro_noise_radps = 0.002;
  mo.gyro_bias_radps = 0.01;
  sim::LimoBaseModel model(base_end, mo);
  limo::Chassis chassis(host_end, {});
  ASSERT_EQ(chassis.Start(0), hal::CanStatus::kOk);
  auto step = [&](int64_t now) {
    model.Step(now);
    chassis.Step(now);
  };
  Drive(clock, chassis, step, 2000);  // warm-up: bring-up, first frames
  ASSERT_EQ(chassis.state(clock.NowNs()).control, core::ChassisControl::kCommand);
  tests::alloc_guard::Arm();
  Drive(clock, chassis, step, 6000);
  tests::alloc_guard::Disarm();
  EXPECT_EQ(tests::alloc_guard::Count(), 0);
  EXPECT_GT(chassis.counters().commands_sent, 350u);
  EXPECT_GE(chassis.counters().deadman_trips, 1u);
  EXPECT_GT(model.truth().path_length_m, 0.5);
}

TEST(LimoChassisAlloc, RunPhaseThroughTheUartBridgeAllocatesNothing) {
  sim::SimClock clock;
  sim::SimSerialLink link(sim::SimSerialLink::Options{8192, 5});
  ASSERT_EQ(link.host().Open("/dev/ttyTHS1", 460800), hal::SerialStatus::kOk);
  limo::UartCanBridge bridge(link.host(), clock);
  sim::LimoBaseModel model(link.device(), {});
  limo::Chassis chassis(bridge, {});
  link.SplitRandomly(sim::Direction::kDeviceToHost, 0.2);
  link.SetCorruptProbability(sim::Direction::kDeviceToHost, 0.001);
  ASSERT_EQ(chassis.Start(0), hal::CanStatus::kOk);
  auto step = [&](int64_t now) {
    model.Step(now);
    chassis.Step(now);
  };
  Drive(clock, chassis, step, 2000);
  ASSERT_EQ(chassis.state(clock.NowNs()).control, core::ChassisControl::kCommand);
  tests::alloc_guard::Arm();
  Drive(clock, chassis, step, 6000);
  tests::alloc_guard::Disarm();
  EXPECT_EQ(tests::alloc_guard::Count(), 0);
  EXPECT_GT(bridge.bridge_counters().parser.checksum_errors, 0u);
  EXPECT_GT(model.truth().path_length_m, 0.5);
}

}  // namespace
