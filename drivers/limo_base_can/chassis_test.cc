#include "drivers/limo_base_can/chassis.h"

#include <gtest/gtest.h>

#include <cmath>
#include <deque>
#include <limits>
#include <vector>

namespace limo {
namespace {

constexpr int64_t kMs = 1'000'000;

// A bus that records what is sent and hands out queued frames.
class FakeBus final : public hal::CanBus {
 public:
  hal::CanStatus Send(const hal::CanFrame& frame) override {
    if (fail_sends) return hal::CanStatus::kDown;
    sent.push_back(frame);
    return hal::CanStatus::kOk;
  }
  hal::CanStatus Receive(hal::CanFrame* frame, int64_t) override {
    if (rx.empty()) return hal::CanStatus::kTimeout;
    *frame = rx.front();
    rx.pop_front();
    return hal::CanStatus::kOk;
  }
  hal::CanStatus SetFilters(std::span<const hal::CanFilter>) override {
    return hal::CanStatus::kOk;
  }
  hal::CanBusState state() const override { return hal::CanBusState::kActive; }
  hal::CanCounters counters() const override { return {}; }

  void Queue(const Message& m, int64_t t) {
    auto f = Encode(m);
    ASSERT_TRUE(f);
    f->timestamp_ns = t;
    rx.push_back(*f);
  }
  std::vector<MotionCommand> Commands() const {
    std::vector<MotionCommand> out;
    for (const auto& f : sent) {
      if (f.id == kIdMotionCommand) out.push_back(std::get<MotionCommand>(Decode(f).message));
    }
    return out;
  }
  int EnableRequests() const {
    int n = 0;
    for (const auto& f : sent) n += f.id == kIdControlMode && f.data[0] == 0x01;
    return n;
  }

  std::deque<hal::CanFrame> rx;
  std::vector<hal::CanFrame> sent;
  bool fail_sends = false;
};

SystemState InMode(ControlMode mode, uint8_t motion_mode = 0) {
  SystemState s;
  s.control_mode = static_cast<uint8_t>(mode);
  s.battery_v = 12.3;
  s.motion_mode = motion_mode;
  return s;
}

TEST(Chassis, OptionsAreValidated) {
  EXPECT_TRUE(Validate(ChassisOptions{}).empty());
  ChassisOptions o;
  o.deadman_timeout_ns = 0;
  EXPECT_NE(Validate(o).find("deadman_timeout_ns"), std::string_view::npos);
  o = {};
  o.max_linear_mps = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(Validate(o).find("max_linear_mps"), std::string_view::npos);
}

TEST(Chassis, BringUpSendsCommandModeAndRetriesWhileInStandby) {
  FakeBus bus;
  Chassis chassis(bus, {});
  ASSERT_EQ(chassis.Start(0), hal::CanStatus::kOk);
  ASSERT_EQ(bus.sent.size(), 1u);
  EXPECT_EQ(bus.sent[0].id, kIdControlMode);
  EXPECT_EQ((std::array<uint8_t, 8>{1, 0, 0, 0, 0, 0, 0, 0}), bus.sent[0].data);
  // Standby reported: retried once a second.
  bus.Queue(InMode(ControlMode::kStandby), 10 * kMs);
  for (int64_t t = 0; t <= 2500 * kMs; t += 20 * kMs) chassis.Step(t);
  EXPECT_EQ(bus.EnableRequests(), 3);  // 0, 1 s, 2 s
  // The remote has control: never fought.
  bus.Queue(InMode(ControlMode::kRemote), 2510 * kMs);
  for (int64_t t = 2520 * kMs; t <= 6000 * kMs; t += 20 * kMs) chassis.Step(t);
  EXPECT_EQ(bus.EnableRequests(), 3);
  EXPECT_EQ(chassis.state(6000 * kMs).control, core::ChassisControl::kRemote);
}

TEST(Chassis, StateTracksTheSystemStateFrame) {
  FakeBus bus;
  Chassis chassis(bus, {});
  ASSERT_EQ(chassis.Start(0), hal::CanStatus::kOk);
  EXPECT_EQ(chassis.state(0).control, core::ChassisControl::kUnknown);
  EXPECT_FALSE(chassis.state(0).link_ok);
  SystemState s = InMode(ControlMode::kCommand, 0x02);
  s.battery_v = 11.1;
  s.error_code = kErrorBatteryUnderVoltageWarning | kErrorMotorDriver2;
  bus.Queue(s, 5 * kMs);
  bus.Queue(MotionState{}, 6 * kMs);
  chassis.Step(10 * kMs);
  const auto st = chassis.state(10 * kMs);
  EXPECT_TRUE(st.link_ok);
  EXPECT_NEAR(st.battery_v, 11.1, 1e-9);
  EXPECT_EQ(st.control, core::ChassisControl::kCommand);
  EXPECT_EQ(st.motion_mode, core::ChassisMotionMode::kMecanum);
  EXPECT_EQ(st.error_bits, kErrorBatteryUnderVoltageWarning | kErrorMotorDriver2);
  EXPECT_TRUE(st.deadman_active);
  // No 0x221 for over 200 ms: the link is reported lost.
  EXPECT_FALSE(chassis.state(300 * kMs).link_ok);
}

TEST(Chassis, CommandLoopCarriesTheLatestRequestAt50Hz) {
  FakeBus bus;
  ChassisOptions o;
  o.max_linear_accel_mps2 = 100.0;  // no ramp in this test
  o.max_angular_accel_radps2 = 100.0;
  Chassis chassis(bus, o);
  ASSERT_EQ(chassis.Start(0), hal::CanStatus::kOk);
  bus.Queue(InMode(ControlMode::kCommand), 1 * kMs);
  chassis.Step(1 * kMs);  // first tick at 1 ms: zero, nothing requested yet
  EXPECT_EQ(chassis.RequestVelocity(0.2, 0.5, 0.3, 2 * kMs), RequestStatus::kAccepted);
  // Steps every 5 ms for 200 ms: one command per 20 ms.
  for (int64_t t = 5 * kMs; t <= 200 * kMs; t += 5 * kMs) chassis.Step(t);
  const auto cmds = bus.Commands();
  ASSERT_EQ(cmds.size(), 11u);  // ticks at 1, 20, 40, ..., 200 ms
  EXPECT_DOUBLE_EQ(cmds[0].linear_mps, 0.0);
  EXPECT_DOUBLE_EQ(cmds[1].linear_mps, 0.2);
  EXPECT_DOUBLE_EQ(cmds[1].angular_radps, 0.5);
  EXPECT_DOUBLE_EQ(cmds[1].lateral_mps, 0.0);  // not in mecanum mode
  EXPECT_FALSE(chassis.state(100 * kMs).deadman_active);
  EXPECT_EQ(chassis.counters().commands_sent, 11u);
}

TEST(Chassis, AccelerationAndSpeedLimitsFromOptions) {
  FakeBus bus;
  ChassisOptions o;
  o.max_linear_mps = 0.5;
  o.max_linear_accel_mps2 = 1.0;  // 0.02 m/s per 20 ms tick
  Chassis chassis(bus, o);
  ASSERT_EQ(chassis.Start(0), hal::CanStatus::kOk);
  bus.Queue(InMode(ControlMode::kCommand), 0);
  chassis.Step(0);
  int64_t t = 0;
  for (int i = 1; i <= 40; ++i) {
    t = i * 20 * kMs;
    EXPECT_EQ(chassis.RequestVelocity(0.8, 0.0, 0.0, t), RequestStatus::kAcceptedLimited);
    chassis.Step(t);
  }
  const auto cmds = bus.Commands();
  ASSERT_EQ(cmds.size(), 41u);
  for (std::size_t i = 1; i < cmds.size(); ++i) {
    EXPECT_LE(cmds[i].linear_mps - cmds[i - 1].linear_mps, 0.02 + 1e-9) << i;
    EXPECT_LE(cmds[i].linear_mps, 0.5 + 1e-9);
  }
  EXPECT_NEAR(cmds[10].linear_mps, 0.2, 1e-9);
  EXPECT_NEAR(cmds.back().linear_mps, 0.5, 1e-9);
}

// The deadman: zero within one command period after 250 ms without a fresh request.
TEST(Chassis, DeadmanCommandsZeroWithinOnePeriodOfTheTimeout) {
  FakeBus bus;
  ChassisOptions o;
  o.max_linear_accel_mps2 = 100.0;
  Chassis chassis(bus, o);
  ASSERT_EQ(chassis.Start(0), hal::CanStatus::kOk);
  bus.Queue(InMode(ControlMode::kCommand), 0);
  chassis.Step(0);
  const int64_t request_at = 7 * kMs;
  ASSERT_TRUE(Accepted(chassis.RequestVelocity(0.4, 0.0, 0.0, request_at)));
  int64_t first_zero = -1;
  for (int64_t t = request_at; t <= 600 * kMs; t += kMs) {
    const std::size_t before = bus.Commands().size();
    chassis.Step(t);
    const auto cmds = bus.Commands();
    if (cmds.size() > before && t > request_at) {
      if (cmds.back().linear_mps == 0.0 && first_zero < 0) first_zero = t;
      const double expected = first_zero < 0 ? 0.4 : 0.0;
      EXPECT_DOUBLE_EQ(cmds.back().linear_mps, expected) << t;
    }
    EXPECT_EQ(chassis.state(t).deadman_active, t - request_at > 250 * kMs) << t;
  }
  ASSERT_GT(first_zero, 0);
  EXPECT_GT(first_zero - request_at, 250 * kMs);
  EXPECT_LE(first_zero - request_at, 250 * kMs + o.command_period_ns);
  EXPECT_EQ(chassis.counters().deadman_trips, 1u);
}

TEST(Chassis, RequestsAreRefusedWithAReasonWhenTheHostHasNoControl) {
  FakeBus bus;
  Chassis chassis(bus, {});
  ASSERT_EQ(chassis.Start(0), hal::CanStatus::kOk);
  EXPECT_EQ(chassis.RequestVelocity(0.1, 0, 0, 0), RequestStatus::kRefusedNoState);
  bus.Queue(InMode(ControlMode::kStandby), 0);
  chassis.Step(kMs);
  EXPECT_EQ(chassis.RequestVelocity(0.1, 0, 0, kMs), RequestStatus::kRefusedStandby);
  bus.Queue(InMode(ControlMode::kCommand), 2 * kMs);
  chassis.Step(2 * kMs);
  EXPECT_EQ(chassis.RequestVelocity(0.1, 0, 0, 2 * kMs), RequestStatus::kAccepted);
  EXPECT_EQ(chassis.RequestVelocity(std::nan(""), 0, 0, 2 * kMs), RequestStatus::kRefusedNotFinite);
  EXPECT_EQ(chassis.RequestVelocity(0.1, 0, 0, 3 * kMs), RequestStatus::kAccepted);
  // The remote takes over: the pending request is dropped, zero goes out, and new
  // requests are refused.
  bus.Queue(InMode(ControlMode::kRemote), 4 * kMs);
  for (int64_t t = 5 * kMs; t <= 100 * kMs; t += 5 * kMs) chassis.Step(t);
  EXPECT_EQ(chassis.RequestVelocity(0.1, 0, 0, 100 * kMs), RequestStatus::kRefusedRemote);
  EXPECT_NE(ToString(RequestStatus::kRefusedRemote).find("remote"), std::string_view::npos);
  EXPECT_DOUBLE_EQ(bus.Commands().back().linear_mps, 0.0);
  SystemState estop = InMode(ControlMode::kCommand);
  estop.vehicle_state = static_cast<uint8_t>(VehicleState::kEmergencyStop);
  bus.Queue(estop, 101 * kMs);
  chassis.Step(101 * kMs);
  EXPECT_EQ(chassis.RequestVelocity(0.1, 0, 0, 101 * kMs), RequestStatus::kRefusedEmergencyStop);
  EXPECT_EQ(chassis.counters().refused_requests, 5u);
  chassis.Shutdown(200 * kMs);
  EXPECT_EQ(chassis.RequestVelocity(0.1, 0, 0, 201 * kMs), RequestStatus::kRefusedStopped);
}

TEST(Chassis, LateralOnlyInMecanumMode) {
  FakeBus bus;
  ChassisOptions o;
  o.max_lateral_accel_mps2 = 100.0;
  Chassis chassis(bus, o);
  ASSERT_EQ(chassis.Start(0), hal::CanStatus::kOk);
  bus.Queue(InMode(ControlMode::kCommand, static_cast<uint8_t>(MotionMode::kMecanum)), 0);
  chassis.Step(0);
  ASSERT_TRUE(Accepted(chassis.RequestVelocity(0.0, 0.0, 0.3, kMs)));
  chassis.Step(20 * kMs);
  EXPECT_DOUBLE_EQ(bus.Commands().back().lateral_mps, 0.3);
}

TEST(Chassis, BadFramesAreCountedAndIgnoredAndImuYawIsNotUsed) {
  FakeBus bus;
  Chassis chassis(bus, {});
  ASSERT_EQ(chassis.Start(0), hal::CanStatus::kOk);
  hal::CanFrame unknown;
  unknown.id = 0x5AA;
  unknown.dlc = 8;
  bus.rx.push_back(unknown);
  auto short_frame = *Encode(MotionState{1.0, 0, 0, 0});
  short_frame.dlc = 6;
  bus.rx.push_back(short_frame);
  hal::CanFrame err;
  err.error = true;
  err.id = 0x40;
  bus.rx.push_back(err);
  bus.Queue(MotionState{}, 10 * kMs);
  bus.Queue(ImuEuler{1.0, 0.0, 0.0, 0}, 11 * kMs);  // yaw 57 deg: must not move the heading
  bus.Queue(MotionState{}, 30 * kMs);
  chassis.Step(40 * kMs);
  const auto c = chassis.counters();
  EXPECT_EQ(c.unknown_ids, 1u);
  EXPECT_EQ(c.wrong_length, 1u);
  EXPECT_EQ(c.error_frames, 1u);
  EXPECT_EQ(c.decoded, 3u);
  ASSERT_TRUE(chassis.odometry());
  EXPECT_DOUBLE_EQ(chassis.odometry()->heading_rad, 0.0);
  EXPECT_DOUBLE_EQ(chassis.odometry()->x_m, 0.0);
}

TEST(Chassis, MistypedSystemStatesAreDropped) {
  FakeBus bus;
  Chassis chassis(bus, {});
  ASSERT_EQ(chassis.Start(0), hal::CanStatus::kOk);
  bus.Queue(InMode(ControlMode::kCommand), 1 * kMs);
  SystemState odd = InMode(ControlMode::kStandby);
  odd.battery_v = 150.0;  // a wheel odometry frame read as 0x211
  bus.Queue(odd, 2 * kMs);
  chassis.Step(3 * kMs);
  EXPECT_EQ(chassis.state(3 * kMs).control, core::ChassisControl::kCommand);
  EXPECT_NEAR(chassis.state(3 * kMs).battery_v, 12.3, 1e-9);
  EXPECT_EQ(chassis.counters().implausible, 1u);
  // A sideways velocity in the differential mode is dropped too.
  bus.Queue(MotionState{0.1, 0.0, 0.98, 0.0}, 4 * kMs);
  chassis.Step(5 * kMs);
  EXPECT_EQ(chassis.counters().implausible, 2u);
}

TEST(Chassis, OdometrySamplesAreQueuedInOrder) {
  FakeBus bus;
  Chassis chassis(bus, {});
  ASSERT_EQ(chassis.Start(0), hal::CanStatus::kOk);
  for (int i = 0; i <= 10; ++i) bus.Queue(MotionState{0.5, 0.0, 0.0, 0.0}, (1 + 20 * i) * kMs);
  chassis.Step(300 * kMs);
  core::OdometrySample s;
  int n = 0;
  int64_t last = 0;
  double x = -1.0;
  while (chassis.PopOdometry(&s)) {
    EXPECT_GE(s.time_ns, last);
    EXPECT_GE(s.x_m, x);
    last = s.time_ns;
    x = s.x_m;
    ++n;
  }
  EXPECT_EQ(n, 11);
  EXPECT_NEAR(x, 0.1, 1e-12);
}

TEST(Chassis, ShutdownSendsZeroCommands) {
  FakeBus bus;
  Chassis chassis(bus, {});
  ASSERT_EQ(chassis.Start(0), hal::CanStatus::kOk);
  chassis.Shutdown(10 * kMs);
  const auto cmds = bus.Commands();
  ASSERT_EQ(cmds.size(), 3u);
  for (const auto& c : cmds) EXPECT_DOUBLE_EQ(c.linear_mps, 0.0);
  chassis.Step(100 * kMs);  // nothing more after the shutdown
  EXPECT_EQ(bus.Commands().size(), 3u);
}

}  // namespace
}  // namespace limo
