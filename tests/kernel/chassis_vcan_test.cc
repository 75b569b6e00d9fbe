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
  // Only 0x111 enters the sniffer's queue (the kernel filters), so it cannot overflow.
  const hal::CanFilter commands_only[] = {{limo::kIdMotionCommand, hal::kCanStandardIdMask, false}};
  ASSERT_EQ(sniff_bus.SetFilters(commands_only), hal::CanStatus::kOk);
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

  // 250 ms + one command period, plus 5 ms for the chassis thread's wake-up.
  const double limit_ms =
      (chassis_options.deadman_timeout_ns + chassis_options.command_period_ns) / 1e6 + 5.0;

  // Requests `linear_mps` at 20 Hz (as teleop does) for `duration_ns`, then stops requesting
  // and waits `wait_ns`. The deadman's delay is measured on the wire from the last request
  // to the first zero command; a measurement is void when the chassis thread was stalled
  // (late_ticks grew) inside its window, since no bound can hold for a thread that does not
  // run: it is then repeated.
  struct Trial {
    int refused = 0;
    int moving_commands = 0;    // non-zero commands on the wire while requesting
    int moving_after_zero = 0;  // non-zero commands after the first zero (must be none)
    std::optional<double> delay_ms;
    bool stalled = false;
    sim::LimoBaseTruth at_last_request;
  };
  auto run_trial = [&](double linear_mps, int64_t duration_ns, int64_t wait_ns) {
    Trial t;
    const int64_t begin = clock.NowNs();
    int64_t last_request = begin;
    uint64_t late_at_last_request = 0;
    while (clock.NowNs() - begin < duration_ns) {
      last_request = clock.NowNs();
      if (!limo::Accepted(chassis.RequestVelocity(linear_mps, 0.0, 0.0, last_request))) {
        ++t.refused;
      }
      late_at_last_request = chassis.counters().late_ticks;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    t.at_last_request = model.truth();
    std::this_thread::sleep_for(std::chrono::nanoseconds(wait_ns));
    t.stalled = chassis.counters().late_ticks != late_at_last_request;
    bool zero_seen = false;
    for (const WireCommand& c : sniffer.commands()) {
      if (c.time_ns < begin) continue;
      if (c.time_ns <= last_request) {
        t.moving_commands += c.linear_mps != 0.0;
      } else if (c.linear_mps == 0.0) {
        if (!zero_seen) t.delay_ms = (c.time_ns - last_request) / 1e6;
        zero_seen = true;
      } else if (zero_seen) {
        ++t.moving_after_zero;
      }
    }
    return t;
  };

  // Closed loop: 0.3 m/s for 1 s, then the deadman stops the base (0.9 s to stand still).
  const Trial drive = run_trial(0.3, 1000 * kMs, 900 * kMs);
  const sim::LimoBaseTruth truth = model.truth();
  const std::optional<core::OdometrySample> odometry = chassis.odometry();
  const core::ChassisState after = chassis.state(clock.NowNs());
  const limo::ChassisCounters counters = chassis.counters();
  EXPECT_EQ(drive.refused, 0);
  EXPECT_NEAR(drive.at_last_request.linear_mps, 0.3, 0.02) << "the base did not reach 0.3 m/s";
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
  EXPECT_GE(counters.deadman_trips, 1u);
  EXPECT_EQ(counters.command_send_errors, 0u);
  // The chassis kept commanding (zero): the base's own 500 ms command timeout never engaged.
  EXPECT_EQ(model.counters().command_timeouts, 0u);
  EXPECT_GT(drive.moving_commands, 25);  // 50 Hz while driving (fewer on a stalled guest)

  // The deadman: this stop and, while a measurement over the limit comes with a stall, up to
  // three more.
  auto over = [&](const Trial& t) { return !t.delay_ms.has_value() || *t.delay_ms > limit_ms; };
  std::vector<Trial> trials = {drive};
  while (over(trials.back()) && trials.back().stalled && trials.size() < 4) {
    trials.push_back(run_trial(0.2, 300 * kMs, 500 * kMs));
  }
  int within = 0;
  for (std::size_t i = 0; i < trials.size(); ++i) {
    const Trial& t = trials[i];
    ASSERT_TRUE(t.delay_ms.has_value()) << "trial " << i << ": no zero command on the wire";
    std::printf("deadman trial %zu: first zero %.1f ms after the last request (limit %.0f ms)%s\n",
                i, *t.delay_ms, limit_ms,
                t.stalled ? "; the chassis thread had a late tick in this window" : "");
    EXPECT_EQ(t.refused, 0) << i;
    EXPECT_EQ(t.moving_after_zero, 0) << "trial " << i << ": moving commands after the zero";
    EXPECT_GE(*t.delay_ms, chassis_options.deadman_timeout_ns / 1e6) << i;
    within += !over(t);
    if (!t.stalled) EXPECT_LE(*t.delay_ms, limit_ms) << "trial " << i;
  }
  EXPECT_GE(within, 1) << "no deadman measurement within the limit (all stalled)";
  std::printf("wire: %zu commands recorded, sniffer drops %llu; chassis late ticks %llu\n",
              sniffer.commands().size(),
              static_cast<unsigned long long>(sniff_bus.counters().rx_dropped),
              static_cast<unsigned long long>(chassis.counters().late_ticks));
  EXPECT_EQ(sniff_bus.counters().rx_dropped, 0u) << "the wire record has gaps";
  chassis.StopThread();
  model.StopThread();
}

}  // namespace
}  // namespace tests
