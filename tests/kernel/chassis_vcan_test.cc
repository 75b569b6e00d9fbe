// limo::Chassis over hal::SocketCanBus on vcan0 against sim::LimoBaseModel on a second
// SocketCanBus on vcan0, both on their own threads on the real monotonic clock (the QEMU
// guest of scripts/kernel-tests): bring-up, closed-loop odometry and the deadman, seen on
// the wire by a third socket. Skips on a kernel without AF_CAN.

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <optional>
#include <thread>
#include <variant>
#include <vector>

#include "core/chassis_state.h"
#include "drivers/limo_base_can/chassis.h"
#include "drivers/limo_base_can/limo_codec.h"
#include "hal/clock.h"
#include "hal/linux/socket_can_bus.h"
#include "sim_hal/limo_base_model.h"
#include "tests/kernel/vcan_support.h"

namespace tests {
namespace {

constexpr int64_t kMs = 1'000'000;

struct WireCommand {
  int64_t time_ns = 0;  // kernel receive stamp on the sniffing socket
  double linear_mps = 0.0;
  double angular_radps = 0.0;
};

// Records every 0x111 on the bus (what the model receives) from a third socket.
class CommandSniffer {
 public:
  explicit CommandSniffer(hal::SocketCanBus& bus) : bus_(bus) {
    commands_.reserve(4096);
    thread_ = std::thread([this] { Run(); });
  }
  ~CommandSniffer() {
    stop_ = true;
    thread_.join();
  }
  std::vector<WireCommand> commands() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return commands_;
  }

 private:
  void Run() {
    hal::CanFrame f;
    while (!stop_.load()) {
      if (bus_.Receive(&f, 50 * kMs) != hal::CanStatus::kOk) continue;
      if (f.error || f.extended || f.id != limo::kIdMotionCommand) continue;
      const limo::DecodeResult r = limo::Decode(f);
      if (r.status != limo::DecodeStatus::kOk) continue;
      const auto* m = std::get_if<limo::MotionCommand>(&r.message);
      if (m == nullptr) continue;
      std::lock_guard<std::mutex> lock(mutex_);
      commands_.push_back({f.timestamp_ns, m->linear_mps, m->angular_radps});
    }
  }

  hal::SocketCanBus& bus_;
  mutable std::mutex mutex_;
  std::vector<WireCommand> commands_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

TEST(ChassisVcanTest, BringsUpDrivesInClosedLoopAndTheDeadmanStopsTheBase) {
  LIMO_REQUIRE_VCAN();
  ASSERT_TRUE(SetVcanLink(true));
  hal::MonotonicClock clock;
  hal::SocketCanBus base_bus;
  hal::SocketCanBus host_bus;
  hal::SocketCanBus sniff_bus;
  ASSERT_EQ(base_bus.Open(kVcan), hal::CanStatus::kOk);
  ASSERT_EQ(host_bus.Open(kVcan), hal::CanStatus::kOk);
  ASSERT_EQ(sniff_bus.Open(kVcan), hal::CanStatus::kOk);
  CommandSniffer sniffer(sniff_bus);

  sim::LimoBaseModelOptions model_options;
  model_options.battery_v = 11.7;
  sim::LimoBaseModel model(base_bus, model_options);
  limo::ChassisOptions chassis_options;
  limo::Chassis chassis(host_bus, chassis_options);
  ASSERT_TRUE(model.StartThread(clock));
  EXPECT_EQ(model.control_mode(), static_cast<uint8_t>(limo::ControlMode::kStandby));
  const int64_t start = clock.NowNs();
  ASSERT_TRUE(chassis.StartThread(clock));

  // Bring-up: the base leaves standby for command mode; its state reaches the chassis.
  core::ChassisState state;
  while (clock.NowNs() - start < 3000 * kMs) {
    state = chassis.state(clock.NowNs());
    if (state.link_ok && state.control == core::ChassisControl::kCommand) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const double bring_up_ms = (clock.NowNs() - start) / 1e6;
  ASSERT_TRUE(state.link_ok) << "no state from the base after " << bring_up_ms << " ms";
  ASSERT_EQ(state.control, core::ChassisControl::kCommand);
  EXPECT_EQ(model.control_mode(), static_cast<uint8_t>(limo::ControlMode::kCommand));
  EXPECT_NEAR(state.battery_v, 11.7, 0.051);
  EXPECT_GE(chassis.counters().enable_requests, 1u);

  // Closed loop: 0.3 m/s for 1 s, requested at 20 Hz as teleop does.
  const int64_t drive_start = clock.NowNs();
  int64_t last_request = drive_start;
  int refused = 0;
  while (clock.NowNs() - drive_start < 1000 * kMs) {
    last_request = clock.NowNs();
    if (!limo::Accepted(chassis.RequestVelocity(0.3, 0.0, 0.0, last_request))) ++refused;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_EQ(refused, 0);
  const sim::LimoBaseTruth moving = model.truth();
  EXPECT_NEAR(moving.linear_mps, 0.3, 0.02) << "the base did not reach the requested speed";

  // Stop requesting: the deadman zeroes the command; wait until the base stands still.
  std::this_thread::sleep_for(std::chrono::milliseconds(900));
  const sim::LimoBaseTruth truth = model.truth();
  const std::optional<core::OdometrySample> odometry = chassis.odometry();
  const core::ChassisState after = chassis.state(clock.NowNs());
  const limo::ChassisCounters counters = chassis.counters();
  chassis.StopThread();
  model.StopThread();

  EXPECT_EQ(truth.linear_mps, 0.0) << "the base still moves after the deadman";
  EXPECT_GT(truth.x_m, 0.2);
  EXPECT_LT(truth.x_m, 0.5);
  ASSERT_TRUE(odometry.has_value());
  std::printf(
      "closed loop: bring-up %.0f ms; base moved %.4f m (truth), odometry %.4f m, "
      "error %.4f m\n",
      bring_up_ms, truth.x_m, odometry->x_m,
      std::hypot(odometry->x_m - truth.x_m, odometry->y_m - truth.y_m));
  EXPECT_NEAR(odometry->x_m, truth.x_m, 0.03);
  EXPECT_NEAR(odometry->y_m, truth.y_m, 0.03);
  EXPECT_TRUE(after.deadman_active);
  EXPECT_EQ(after.commanded_linear_mps, 0.0);
  EXPECT_EQ(counters.deadman_trips, 1u);
  EXPECT_EQ(counters.command_send_errors, 0u);
  // The chassis kept commanding (zero): the base's own 500 ms command timeout never engaged.
  EXPECT_EQ(model.counters().command_timeouts, 0u);

  // The deadman on the wire: the first zero command after the last request.
  const std::vector<WireCommand> wire = sniffer.commands();
  std::optional<WireCommand> first_zero;
  int moving_commands = 0;
  for (const WireCommand& c : wire) {
    if (c.time_ns < drive_start) continue;
    if (c.time_ns <= last_request || !first_zero.has_value()) {
      if (c.linear_mps != 0.0) {
        ++moving_commands;
      } else if (c.time_ns > last_request) {
        first_zero = c;
      }
      continue;
    }
    EXPECT_EQ(c.linear_mps, 0.0) << "a moving command after the deadman, at "
                                 << (c.time_ns - last_request) / 1e6 << " ms";
  }
  EXPECT_GT(moving_commands, 40);  // about 50 Hz while driving
  ASSERT_TRUE(first_zero.has_value()) << "no zero command on the wire after the last request";
  const double delay_ms = (first_zero->time_ns - last_request) / 1e6;
  // 250 ms + one command period, plus 5 ms for the chassis thread's wake-up.
  const double limit_ms =
      (chassis_options.deadman_timeout_ns + chassis_options.command_period_ns) / 1e6 + 5.0;
  std::printf(
      "deadman: %zu commands on the wire, first zero %.1f ms after the last request "
      "(limit %.0f ms)\n",
      wire.size(), delay_ms, limit_ms);
  EXPECT_GE(delay_ms, chassis_options.deadman_timeout_ns / 1e6);
  EXPECT_LE(delay_ms, limit_ms);
}

}  // namespace
}  // namespace tests
