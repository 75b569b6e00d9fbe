// The LIMO chassis driver against the simulated base: the deadman on SimClock, the UART
// bridge under split and corrupted streams, the remote taking control, and a closed loop
// that drives a 2 m square on the driver's odometry and compares it with the model's truth.

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>
#include <string>
#include <thread>
#include <vector>

#include "drivers/limo_base_can/chassis.h"
#include "drivers/limo_base_can/limo_codec.h"
#include "drivers/limo_base_can/uart_can_bridge.h"
#include "drivers/limo_base_can/uart_frame.h"
#include "sim_hal/limo_base_model.h"
#include "sim_hal/sim_can_bus.h"
#include "sim_hal/sim_clock.h"
#include "sim_hal/sim_serial_port.h"

namespace {

constexpr int64_t kMs = 1'000'000;
constexpr double kPi = std::numbers::pi;

double Wrap(double a) { return std::remainder(a, 2.0 * kPi); }

// The chassis and the base model on one SimCanBus (or one SimSerialLink through the UART
// bridge), stepped together in 1 ms steps of a manual SimClock. A third CAN endpoint sniffs
// what the chassis sends.
class Rig {
 public:
  Rig(const limo::ChassisOptions& chassis_options, const sim::LimoBaseModelOptions& model_options,
      bool uart)
      : bus_(clock_, sim::SimCanBus::Options{8, 1024}) {
    if (uart) {
      link_ = std::make_unique<sim::SimSerialLink>(sim::SimSerialLink::Options{8192, 3});
      EXPECT_EQ(link_->host().Open("/dev/ttyTHS1", 460800), hal::SerialStatus::kOk);
      bridge_ = std::make_unique<limo::UartCanBridge>(link_->host(), clock_);
      model_ = std::make_unique<sim::LimoBaseModel>(link_->device(), model_options);
      chassis_ = std::make_unique<limo::Chassis>(*bridge_, chassis_options);
    } else {
      auto& base_end = bus_.AddEndpoint();
      auto& host_end = bus_.AddEndpoint();
      sniffer_ = &bus_.AddEndpoint();
      model_ = std::make_unique<sim::LimoBaseModel>(base_end, model_options);
      chassis_ = std::make_unique<limo::Chassis>(host_end, chassis_options);
    }
    EXPECT_EQ(chassis_->Start(clock_.NowNs()), hal::CanStatus::kOk);
  }

  void Step() {
    clock_.AdvanceNs(kMs);
    const int64_t now = clock_.NowNs();
    model_->Step(now);
    chassis_->Step(now);
    if (sniffer_ != nullptr) {
      hal::CanFrame f;
      while (sniffer_->Receive(&f, 0) == hal::CanStatus::kOk) {
        if (f.id == limo::kIdMotionCommand) commands_.push_back(f);
      }
    }
  }
  void RunFor(int64_t ns) {
    const int64_t until = clock_.NowNs() + ns;
    while (clock_.NowNs() < until) Step();
  }
  // Runs until the base reports command mode (bring-up).
  bool BringUp() {
    for (int i = 0; i < 2000; ++i) {
      Step();
      if (chassis_->state(now()).control == core::ChassisControl::kCommand) return true;
    }
    return false;
  }

  int64_t now() const { return clock_.NowNs(); }
  limo::Chassis& chassis() { return *chassis_; }
  sim::LimoBaseModel& model() { return *model_; }
  sim::SimSerialLink& link() { return *link_; }
  limo::UartCanBridge& bridge() { return *bridge_; }
  const std::vector<hal::CanFrame>& commands() const { return commands_; }

 private:
  sim::SimClock clock_;
  sim::SimCanBus bus_;
  std::unique_ptr<sim::SimSerialLink> link_;
  std::unique_ptr<limo::UartCanBridge> bridge_;
  std::unique_ptr<sim::LimoBaseModel> model_;
  std::unique_ptr<limo::Chassis> chassis_;
  sim::SimCanEndpoint* sniffer_ = nullptr;
  std::vector<hal::CanFrame> commands_;
};

TEST(LimoChassisSim, BringUpTakesCommandModeAndTracksState) {
  Rig rig({}, {}, false);
  ASSERT_TRUE(rig.BringUp());
  rig.model().SetErrorCode(limo::kErrorBatteryUnderVoltageWarning);
  rig.model().SetBatteryVoltage(11.1);
  rig.RunFor(300 * kMs);
  const auto s = rig.chassis().state(rig.now());
  EXPECT_TRUE(s.link_ok);
  EXPECT_NEAR(s.battery_v, 11.1, 1e-9);
  EXPECT_EQ(s.error_bits, limo::kErrorBatteryUnderVoltageWarning);
  EXPECT_EQ(s.motion_mode, core::ChassisMotionMode::kFourWheelDiff);
  // 50 Hz: 15 command frames in 300 ms.
  const auto before = rig.commands().size();
  rig.RunFor(300 * kMs);
  EXPECT_EQ(rig.commands().size() - before, 15u);
}

// Zero velocity commanded within one command period after 250 ms of silence, on SimClock,
// as seen on the bus; and the base stops.
TEST(LimoChassisSim, DeadmanStopsTheBaseOnSimClock) {
  Rig rig({}, {}, false);
  ASSERT_TRUE(rig.BringUp());
  int64_t last_request = 0;
  for (int i = 0; i < 50; ++i) {  // 1 s of requests at 50 Hz
    last_request = rig.now();
    ASSERT_TRUE(limo::Accepted(rig.chassis().RequestVelocity(0.3, 0.0, 0.0, last_request)));
    rig.RunFor(20 * kMs);
  }
  EXPECT_GT(rig.model().truth().wheel_linear_mps, 0.29);
  const auto first_after = rig.commands().size();
  rig.RunFor(600 * kMs);
  // Each command after the last request, with its bus time.
  int64_t first_zero = -1;
  for (std::size_t i = first_after; i < rig.commands().size(); ++i) {
    const auto& f = rig.commands()[i];
    const auto m = std::get<limo::MotionCommand>(limo::Decode(f).message);
    const int64_t since = f.timestamp_ns - last_request;
    if (since <= 250 * kMs) {
      EXPECT_GT(m.linear_mps, 0.0) << since;
    } else if (first_zero < 0) {
      EXPECT_EQ(m.linear_mps, 0.0) << since;
      first_zero = since;
    } else {
      EXPECT_EQ(m.linear_mps, 0.0) << since;
    }
  }
  ASSERT_GT(first_zero, 0);
  EXPECT_LE(first_zero, 250 * kMs + rig.chassis().options().command_period_ns);
  EXPECT_TRUE(rig.chassis().state(rig.now()).deadman_active);
  EXPECT_DOUBLE_EQ(rig.model().truth().wheel_linear_mps, 0.0);  // 0.3 m/s at 1 m/s^2: 0.3 s
  EXPECT_EQ(rig.chassis().counters().deadman_trips, 1u);
}

TEST(LimoChassisSim, RemoteControlRefusesRequestsAndCommandModeReturns) {
  limo::ChassisOptions o;
  o.enable_retry_period_ns = 200 * kMs;
  Rig rig(o, {}, false);
  ASSERT_TRUE(rig.BringUp());
  rig.model().SetRemoteControl(true);
  rig.RunFor(200 * kMs);
  EXPECT_EQ(rig.chassis().RequestVelocity(0.2, 0.0, 0.0, rig.now()),
            limo::RequestStatus::kRefusedRemote);
  EXPECT_EQ(rig.chassis().state(rig.now()).control, core::ChassisControl::kRemote);
  const auto enables = rig.chassis().counters().enable_requests;
  rig.RunFor(1000 * kMs);
  EXPECT_EQ(rig.chassis().counters().enable_requests, enables);  // the remote is not fought
  // Released: the base drops to standby, the chassis asks for command mode again.
  rig.model().SetRemoteControl(false);
  ASSERT_TRUE(rig.BringUp());
  EXPECT_GT(rig.chassis().counters().enable_requests, enables);
  EXPECT_TRUE(limo::Accepted(rig.chassis().RequestVelocity(0.2, 0.0, 0.0, rig.now())));
}

// Drives a 2 m square on the chassis odometry; returns truth minus odometry at the end.
struct SquareResult {
  double position_error_m = 0.0;
  double heading_error_rad = 0.0;
  double odometry_path_m = 0.0;
  double duration_s = 0.0;
  double turned_rad = 0.0;
  double max_position_error_m = 0.0;  // truth against odometry, during the drive
  double turning_s = 0.0;             // time spent in the turns
  int refused = 0;                    // requests the chassis refused
  bool finished = false;
};

SquareResult DriveSquare(Rig& rig) {
  SquareResult r;
  EXPECT_TRUE(rig.BringUp());
  rig.RunFor(2000 * kMs);  // at rest: the gyro bias is learnt
  const int64_t start = rig.now();
  int side = 0;
  bool turning = false;
  double seg_x = 0.0;
  double seg_y = 0.0;
  double target_heading = 0.0;
  double last_x = 0.0;
  double last_y = 0.0;
  while (side < 4 && rig.now() - start < 120'000 * kMs) {
    rig.RunFor(20 * kMs);
    const auto odo = rig.chassis().odometry();
    if (!odo) continue;
    const auto now_truth = rig.model().truth();
    r.max_position_error_m = std::max(
        r.max_position_error_m, std::hypot(now_truth.x_m - odo->x_m, now_truth.y_m - odo->y_m));
    r.odometry_path_m += std::hypot(odo->x_m - last_x, odo->y_m - last_y);
    last_x = odo->x_m;
    last_y = odo->y_m;
    double v = 0.0;
    double w = 0.0;
    if (!turning) {
      const double done = std::hypot(odo->x_m - seg_x, odo->y_m - seg_y);
      const double remaining = 2.0 - done;
      const double heading_err = Wrap(target_heading - odo->heading_rad);
      if (remaining <= 0.0005) {
        turning = true;
        target_heading = Wrap(target_heading + kPi / 2.0);
      } else {
        v = std::clamp(1.2 * remaining, 0.02, 0.4);
        w = std::clamp(2.0 * heading_err, -0.3, 0.3);
      }
    } else {
      const double err = Wrap(target_heading - odo->heading_rad);
      if (std::abs(err) < 0.0005 && std::abs(odo->angular_velocity_radps) < 0.02) {
        turning = false;
        ++side;
        seg_x = odo->x_m;
        seg_y = odo->y_m;
      } else {
        w = std::clamp(2.5 * err, -0.8, 0.8);
        if (std::abs(w) < 0.01) w = std::copysign(0.01, err);
      }
      r.turning_s += 0.02;
    }
    const auto status = rig.chassis().RequestVelocity(v, w, 0.0, rig.now());
    r.refused += !limo::Accepted(status);
  }
  r.finished = side == 4;
  rig.RunFor(1000 * kMs);  // let the deadman stop it and the feedback settle
  const auto odo = rig.chassis().odometry();
  const auto truth = rig.model().truth();
  EXPECT_TRUE(odo.has_value());
  if (!odo) return r;
  r.position_error_m = std::hypot(truth.x_m - odo->x_m, truth.y_m - odo->y_m);
  r.heading_error_rad = std::abs(Wrap(truth.heading_rad - odo->heading_rad));
  r.duration_s = static_cast<double>(rig.now() - start) * 1e-9;
  r.turned_rad = truth.turned_rad;
  // The square closes on the odometry.
  EXPECT_LT(std::hypot(odo->x_m, odo->y_m), 0.01);
  return r;
}

// With the noise off the odometry is exact: what is left is the wire's quantisation (1 mm
// wheel distances, 0.01 deg/s gyro, 1 ms steps).
TEST(LimoChassisSim, SquareWithoutNoiseIsExact) {
  Rig rig({}, {}, false);
  const SquareResult r = DriveSquare(rig);
  ASSERT_TRUE(r.finished);
  EXPECT_EQ(r.refused, 0);
  // Gyro rates are rounded to 0.01 deg/s: at most half of that, during the turns.
  const double heading_bound = 0.005 * kPi / 180.0 * r.turning_s + 2e-4;
  // Wheel distances are rounded to 1 mm; the heading error swings the 2 m sides.
  const double position_bound = 0.001 + heading_bound * 2.0;
  RecordProperty("position_error_mm", std::to_string(r.position_error_m * 1000.0));
  RecordProperty("heading_error_mrad", std::to_string(r.heading_error_rad * 1000.0));
  std::printf(
      "square, no noise: position error %.3f mm (bound %.3f), heading error %.4f mrad (bound "
      "%.4f), %.1f s, %.1f s turning\n",
      r.position_error_m * 1e3, position_bound * 1e3, r.heading_error_rad * 1e3,
      heading_bound * 1e3, r.duration_s, r.turning_s);
  EXPECT_LT(r.position_error_m, position_bound);
  EXPECT_LT(r.heading_error_rad, heading_bound);
  EXPECT_EQ(rig.chassis().counters().implausible, 0u);
  EXPECT_EQ(rig.chassis().odometry_counters().implausible, 0u);
}

// Slip, gyro bias and noise: the error stays within what they explain.
TEST(LimoChassisSim, SquareErrorIsExplainedBySlipAndBias) {
  sim::LimoBaseModelOptions m;
  m.linear_slip = 0.03;
  m.angular_slip = 0.2;  // skid steering: the wheels turn 25 % more than the body
  m.gyro_bias_radps = 0.01;
  m.gyro_noise_radps = 0.005;
  m.accel_noise_mps2 = 0.05;
  m.seed = 11;
  Rig rig({}, m, false);
  const SquareResult r = DriveSquare(rig);
  ASSERT_TRUE(r.finished);
  // Heading from the gyro: the bias is learnt at rest, so what remains is the noise's random
  // walk (sigma * sqrt(T * dt)) and the bias estimate's error; angular slip does not enter.
  const double walk = m.gyro_noise_radps * std::sqrt(r.duration_s * 0.01);
  const double heading_bound = 4.0 * walk + 0.1 * m.gyro_bias_radps * r.duration_s;
  // Position: the wheels over-report by the linear slip along the whole path, plus the
  // heading error swung over (on average) half the path.
  // The comparison during the drive adds up to one feedback period of lag (0.4 m/s * 20 ms).
  const double position_bound =
      m.linear_slip * r.odometry_path_m + heading_bound * r.odometry_path_m / 2.0 + 0.01;
  std::printf(
      "square, slip/bias/noise: max position error %.1f mm (bound %.1f), final %.1f mm, "
      "heading error %.2f mrad (bound %.2f), learnt bias %.5f rad/s\n",
      r.max_position_error_m * 1e3, position_bound * 1e3, r.position_error_m * 1e3,
      r.heading_error_rad * 1e3, heading_bound * 1e3, rig.chassis().gyro_bias_radps());
  EXPECT_EQ(r.refused, 0);
  EXPECT_LT(r.heading_error_rad, heading_bound);
  EXPECT_LT(r.max_position_error_m, position_bound);
  EXPECT_LT(r.position_error_m, position_bound);
  // And the slip is visible: at the first corner the body is 6 cm short of the wheels.
  EXPECT_GT(r.max_position_error_m, 0.5 * m.linear_slip * 2.0);
  EXPECT_NEAR(rig.chassis().gyro_bias_radps(), m.gyro_bias_radps, 0.1 * m.gyro_bias_radps);
}

// Heading from the base's angular velocity instead: the angular slip now shows, and is
// what explains the heading error.
TEST(LimoChassisSim, HeadingFromAngularVelocityCarriesTheAngularSlip) {
  sim::LimoBaseModelOptions m;
  m.angular_slip = 0.02;
  limo::ChassisOptions o;
  o.odometry.heading_source = limo::HeadingSource::kAngularVelocity;
  Rig rig(o, m, false);
  const SquareResult r = DriveSquare(rig);
  ASSERT_TRUE(r.finished);
  // Odometry counts the wheel rotation; the body turned (1 - slip) of it.
  const double explained = m.angular_slip / (1.0 - m.angular_slip) * r.turned_rad;
  std::printf(
      "square, heading from angular velocity: heading error %.2f mrad (slip explains "
      "%.2f)\n",
      r.heading_error_rad * 1e3, explained * 1e3);
  EXPECT_NEAR(r.heading_error_rad, explained, 0.1 * explained + 0.002);
}

TEST(LimoChassisSim, SquareThroughTheUartBridgeWithSplitAndCorruptedBytes) {
  Rig rig({}, {}, true);
  rig.link().SplitRandomly(sim::Direction::kDeviceToHost, 0.3);
  rig.link().SplitRandomly(sim::Direction::kHostToDevice, 0.3);
  rig.link().SetCorruptProbability(sim::Direction::kDeviceToHost, 0.0005);
  const SquareResult r = DriveSquare(rig);
  ASSERT_TRUE(r.finished);
  const auto c = rig.bridge().bridge_counters();
  std::printf(
      "square over the UART bridge: position error %.2f mm, checksum errors %llu, "
      "header errors %llu, frames %llu\n",
      r.position_error_m * 1e3, static_cast<unsigned long long>(c.parser.checksum_errors),
      static_cast<unsigned long long>(c.parser.header_errors),
      static_cast<unsigned long long>(c.parser.frames));
  EXPECT_GT(c.parser.checksum_errors + c.parser.header_errors, 0u);
  EXPECT_GT(c.parser.frames, 10000u);
  // A mistyped frame (a corrupted id) can make one system state look like standby.
  EXPECT_LE(r.refused, 5);
  // A corrupted data byte fails the checksum; a corrupted id byte can pass it and give an
  // unknown id or a valid frame of another kind: what survives must be decodable or
  // counted, and the loss of a few feedback frames costs little accuracy.
  EXPECT_LT(r.position_error_m, 0.02);
}

TEST(LimoChassisSim, UartBridgeReceivesStreamsSplitAtEveryByte) {
  sim::SimClock clock;
  sim::SimSerialLink link;
  ASSERT_EQ(link.host().Open("/dev/ttyTHS1", 460800), hal::SerialStatus::kOk);
  limo::UartCanBridge bridge(link.host(), clock);
  link.SplitEvery(sim::Direction::kDeviceToHost, 1);
  // Three reference frames, the middle one with a corrupted checksum at first.
  const std::vector<uint8_t> a = {0x55, 0x0E, 0x02, 0x21, 0x00, 0xC8, 0x01,
                                  0xF4, 0,    0,    0,    0,    0x10, 0xBD};
  const std::vector<uint8_t> b = {0x55, 0x0E, 0x03, 0x11, 0x00, 0x00, 0x05,
                                  0xDC, 0x00, 0x00, 0x05, 0xF0, 0x33, 0xD6};
  for (int round = 0; round < 2; ++round) {
    std::vector<uint8_t> bytes = a;
    bytes.insert(bytes.end(), b.begin(), b.end());
    bytes.insert(bytes.end(), a.begin(), a.end());
    if (round == 1) {
      ASSERT_TRUE(link.CorruptAt(sim::Direction::kDeviceToHost, 14 + 7, 0x01));
    }
    ASSERT_EQ(link.device().Write(bytes).status, hal::SerialStatus::kOk);
    std::vector<hal::CanFrame> got;
    hal::CanFrame f;
    while (bridge.Receive(&f, 0) == hal::CanStatus::kOk) got.push_back(f);
    ASSERT_EQ(got.size(), round == 0 ? 3u : 2u);
    EXPECT_EQ(got.front().id, 0x221u);
    EXPECT_EQ(got.back().id, 0x221u);
    if (round == 0) {
      const auto odo = std::get<limo::WheelOdometry>(limo::Decode(got[1]).message);
      EXPECT_DOUBLE_EQ(odo.left_m, 1.5);
    }
  }
  EXPECT_EQ(bridge.bridge_counters().parser.checksum_errors, 1u);
  EXPECT_EQ(bridge.counters().rx_frames, 5u);
  EXPECT_GT(link.fault_counters(sim::Direction::kDeviceToHost).split_boundaries, 40u);

  // Sends: the reference bytes of §7.1 arrive at the device.
  hal::CanFrame cmd = *limo::Encode(limo::MotionCommand{0.2, 0.5, 0.0, 0.0});
  ASSERT_EQ(bridge.Send(cmd), hal::CanStatus::kOk);
  std::array<uint8_t, 64> buf{};
  const auto r = link.device().Read(buf, 0);
  ASSERT_EQ(r.bytes, 14u);
  EXPECT_EQ((std::vector<uint8_t>(buf.begin(), buf.begin() + 14)),
            (std::vector<uint8_t>{0x55, 0x0E, 0x01, 0x11, 0x00, 0xC8, 0x01, 0xF4, 0, 0, 0, 0, 0x00,
                                  0xBD}));
  hal::CanFrame ext = cmd;
  ext.extended = true;
  EXPECT_EQ(bridge.Send(ext), hal::CanStatus::kInvalidFrame);
}

TEST(LimoChassisSim, UartBridgeReportsDownAndRecoversAfterAReconnect) {
  sim::SimClock clock;
  sim::SimSerialLink link;
  ASSERT_EQ(link.host().Open("/dev/ttyTHS1", 460800), hal::SerialStatus::kOk);
  limo::UartCanBridgeOptions o;
  o.reopen_period_ns = 0;
  limo::UartCanBridge bridge(link.host(), clock, o);
  link.Disconnect();
  hal::CanFrame f;
  EXPECT_EQ(bridge.Receive(&f, 0), hal::CanStatus::kDown);
  EXPECT_EQ(bridge.state(), hal::CanBusState::kDown);
  EXPECT_NE(bridge.Send(*limo::Encode(limo::MotionCommand{})), hal::CanStatus::kOk);
  link.Reconnect();
  EXPECT_EQ(bridge.Receive(&f, 0), hal::CanStatus::kTimeout);  // reopened, nothing yet
  EXPECT_EQ(bridge.state(), hal::CanBusState::kActive);
  const std::vector<uint8_t> a = {0x55, 0x0E, 0x02, 0x21, 0x00, 0xC8, 0x01,
                                  0xF4, 0,    0,    0,    0,    0x10, 0xBD};
  ASSERT_EQ(link.device().Write(a).status, hal::SerialStatus::kOk);
  EXPECT_EQ(bridge.Receive(&f, 0), hal::CanStatus::kOk);
  EXPECT_EQ(f.id, 0x221u);
}

// The same driver on its own thread on the real clock, with the model on another thread.
TEST(LimoChassisSim, RunsAsThreadsOnTheRealClock) {
  hal::MonotonicClock clock;
  sim::SimCanBus bus(clock, sim::SimCanBus::Options{8, 1024});
  auto& base_end = bus.AddEndpoint();
  auto& host_end = bus.AddEndpoint();
  sim::LimoBaseModel model(base_end, {});
  limo::Chassis chassis(host_end, {});
  ASSERT_TRUE(model.StartThread(clock));
  ASSERT_TRUE(chassis.StartThread(clock));
  const int64_t t0 = clock.NowNs();
  bool accepted = false;
  while (clock.NowNs() - t0 < 1500 * kMs) {
    accepted |= limo::Accepted(chassis.RequestVelocity(0.3, 0.0, 0.0, clock.NowNs()));
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  model.StopThread();
  chassis.StopThread();
  const auto commands = chassis.counters().commands_sent;
  EXPECT_TRUE(accepted);
  const auto truth = model.truth();
  EXPECT_GT(truth.x_m, 0.05);
  // About 50 Hz for 1.5 s (plus the stop frames); generous bounds for a loaded machine.
  EXPECT_GT(commands, 40u);
  EXPECT_LT(commands, 90u);
  const auto odo = chassis.odometry();
  ASSERT_TRUE(odo);
  EXPECT_NEAR(odo->x_m, truth.x_m, 0.05);
}

}  // namespace
