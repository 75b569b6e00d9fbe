#include "drivers/limo_base_can/chassis.h"

#include <algorithm>
#include <cmath>

#include "core/check.h"

namespace limo {
namespace {

constexpr double kNsToS = 1e-9;
constexpr int64_t kMaxThreadWaitNs = 5'000'000;

template <class... Ts>
struct Overloaded : Ts... {
  using Ts::operator()...;
};
template <class... Ts>
Overloaded(Ts...) -> Overloaded<Ts...>;

// Plausibility of 0x211 (the UART checksum does not cover the id, so another message can
// arrive as a system state): LIMO batteries are 8.25 V to 12.6 V; the codes have few values.
constexpr double kMinPlausibleBatteryV = 3.0;
constexpr double kMaxPlausibleBatteryV = 30.0;
constexpr double kMaxLateralOutsideMecanumMps = 0.1;
constexpr int kOutlierRun = 3;

bool PlausibleSystemState(const SystemState& m) {
  return m.battery_v >= kMinPlausibleBatteryV && m.battery_v <= kMaxPlausibleBatteryV &&
         m.vehicle_state <= static_cast<uint8_t>(VehicleState::kException) &&
         m.motion_mode <= static_cast<uint8_t>(MotionMode::kMecanum);
}

bool PositiveFinite(double v) { return std::isfinite(v) && v > 0.0; }

double Clamp(double v, double limit, bool* limited) {
  if (v > limit) {
    *limited = true;
    return limit;
  }
  if (v < -limit) {
    *limited = true;
    return -limit;
  }
  return v;
}

double Ramp(double from, double to, double max_step) {
  return from + std::clamp(to - from, -max_step, max_step);
}

core::ChassisControl ControlOf(uint8_t code) {
  switch (static_cast<ControlMode>(code)) {
    case ControlMode::kStandby:
      return core::ChassisControl::kStandby;
    case ControlMode::kCommand:
    case ControlMode::kSerial:
      return core::ChassisControl::kCommand;
    case ControlMode::kRemote:
      return core::ChassisControl::kRemote;
  }
  return core::ChassisControl::kUnknown;
}

core::ChassisMotionMode MotionModeOf(uint8_t code) {
  switch (static_cast<MotionMode>(code)) {
    case MotionMode::kFourWheelDiff:
      return core::ChassisMotionMode::kFourWheelDiff;
    case MotionMode::kAckermann:
      return core::ChassisMotionMode::kAckermann;
    case MotionMode::kMecanum:
      return core::ChassisMotionMode::kMecanum;
    case MotionMode::kUnknown:
      break;
  }
  return core::ChassisMotionMode::kUnknown;
}

}  // namespace

std::string_view Validate(const ChassisOptions& o) {
  if (o.command_period_ns <= 0) return "command_period_ns must be > 0";
  if (o.deadman_timeout_ns <= 0) return "deadman_timeout_ns must be > 0";
  if (!PositiveFinite(o.max_linear_mps)) return "max_linear_mps must be finite and > 0";
  if (!PositiveFinite(o.max_angular_radps)) return "max_angular_radps must be finite and > 0";
  if (!PositiveFinite(o.max_lateral_mps)) return "max_lateral_mps must be finite and > 0";
  if (!PositiveFinite(o.max_linear_accel_mps2)) {
    return "max_linear_accel_mps2 must be finite and > 0";
  }
  if (!PositiveFinite(o.max_angular_accel_radps2)) {
    return "max_angular_accel_radps2 must be finite and > 0";
  }
  if (!PositiveFinite(o.max_lateral_accel_mps2)) {
    return "max_lateral_accel_mps2 must be finite and > 0";
  }
  if (o.enable_retry_period_ns <= 0) return "enable_retry_period_ns must be > 0";
  if (o.system_state_timeout_ns <= 0) return "system_state_timeout_ns must be > 0";
  if (o.motion_state_timeout_ns <= 0) return "motion_state_timeout_ns must be > 0";
  if (o.stop_frames_on_shutdown < 0) return "stop_frames_on_shutdown must be >= 0";
  if (o.max_frames_per_poll <= 0) return "max_frames_per_poll must be > 0";
  if (o.odometry.source_timeout_ns <= 0) return "odometry.source_timeout_ns must be > 0";
  if (o.odometry.max_interval_ns <= 0) return "odometry.max_interval_ns must be > 0";
  if (o.odometry.bias_window <= 0) return "odometry.bias_window must be > 0";
  if (!PositiveFinite(o.odometry.max_plausible_speed_mps)) {
    return "odometry.max_plausible_speed_mps must be finite and > 0";
  }
  if (!PositiveFinite(o.odometry.max_plausible_rate_radps)) {
    return "odometry.max_plausible_rate_radps must be finite and > 0";
  }
  if (!PositiveFinite(o.odometry.max_gyro_jump_radps)) {
    return "odometry.max_gyro_jump_radps must be finite and > 0";
  }
  if (o.odometry.outlier_run <= 0) return "odometry.outlier_run must be > 0";
  return {};
}

std::string_view ToString(RequestStatus s) {
  switch (s) {
    case RequestStatus::kAccepted:
      return "accepted";
    case RequestStatus::kAcceptedLimited:
      return "accepted, clamped to the speed limits";
    case RequestStatus::kRefusedRemote:
      return "refused: the radio remote has control";
    case RequestStatus::kRefusedStandby:
      return "refused: the base is in standby, not in command mode";
    case RequestStatus::kRefusedNoState:
      return "refused: no system state from the base yet";
    case RequestStatus::kRefusedEmergencyStop:
      return "refused: the base reports an emergency stop or exception";
    case RequestStatus::kRefusedNotFinite:
      return "refused: a velocity is not finite";
    case RequestStatus::kRefusedStopped:
      return "refused: the chassis driver is shut down";
  }
  return "unknown";
}

Chassis::Chassis(hal::CanBus& bus, const ChassisOptions& options)
    : bus_(bus), options_(options), odometry_(options.odometry) {
  LIMO_CHECK(Validate(options_).empty());
}

Chassis::~Chassis() { StopThread(); }

hal::CanStatus Chassis::Start(int64_t now_ns) {
  std::lock_guard<std::mutex> lock(mutex_);
  started_ = true;
  stopped_ = false;
  next_tick_ns_ = now_ns;
  const ControlModeConfig enable{static_cast<uint8_t>(ControlMode::kCommand), 0};
  const auto frame = Encode(enable);
  LIMO_CHECK(frame.has_value());
  last_enable_ns_ = now_ns;
  ++counters_.enable_requests;
  return bus_.Send(*frame);
}

void Chassis::SendEnableLocked(int64_t now_ns) {
  const auto frame = Encode(ControlModeConfig{static_cast<uint8_t>(ControlMode::kCommand), 0});
  LIMO_CHECK(frame.has_value());
  last_enable_ns_ = now_ns;
  ++counters_.enable_requests;
  if (bus_.Send(*frame) != hal::CanStatus::kOk) ++counters_.command_send_errors;
}

int Chassis::Poll() {
  int taken = 0;
  while (taken < options_.max_frames_per_poll) {
    hal::CanFrame frame;
    if (bus_.Receive(&frame, 0) != hal::CanStatus::kOk) break;
    HandleFrame(frame);
    ++taken;
  }
  return taken;
}

void Chassis::Step(int64_t now_ns) {
  Poll();
  std::lock_guard<std::mutex> lock(mutex_);
  TickLocked(now_ns);
}

int64_t Chassis::next_tick_ns() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return next_tick_ns_;
}

bool Chassis::CanCommandLocked(RequestStatus* why) const {
  if (!have_system_state_) {
    *why = RequestStatus::kRefusedNoState;
    return false;
  }
  if (system_state_.vehicle_state != static_cast<uint8_t>(VehicleState::kNormal)) {
    *why = RequestStatus::kRefusedEmergencyStop;
    return false;
  }
  switch (ControlOf(system_state_.control_mode)) {
    case core::ChassisControl::kCommand:
      return true;
    case core::ChassisControl::kRemote:
      *why = RequestStatus::kRefusedRemote;
      return false;
    case core::ChassisControl::kStandby:
    case core::ChassisControl::kUnknown:  // a code the reference does not list
      break;
  }
  *why = RequestStatus::kRefusedStandby;
  return false;
}

void Chassis::TickLocked(int64_t now_ns) {
  if (!started_ || stopped_) return;
  // Bring-up: ask for command mode again while the base stays in standby (or silent); never
  // while the remote has control.
  const bool standby = !have_system_state_ ||
                       ControlOf(system_state_.control_mode) == core::ChassisControl::kStandby;
  if (standby && now_ns - last_enable_ns_ >= options_.enable_retry_period_ns) {
    SendEnableLocked(now_ns);
  }
  if (now_ns < next_tick_ns_) return;
  const int64_t period = options_.command_period_ns;
  if (now_ns - next_tick_ns_ >= period) {
    ++counters_.late_ticks;
    next_tick_ns_ = now_ns + period;
  } else {
    next_tick_ns_ += period;
  }

  RequestStatus why = RequestStatus::kAccepted;
  if (have_request_ && !CanCommandLocked(&why)) have_request_ = false;
  const bool fresh = have_request_ && now_ns - request_time_ns_ <= options_.deadman_timeout_ns;
  if (!fresh) {
    if (!deadman_active_) ++counters_.deadman_trips;
    deadman_active_ = true;
    cmd_linear_ = cmd_angular_ = cmd_lateral_ = 0.0;
  } else {
    deadman_active_ = false;
    const int64_t elapsed =
        last_command_ns_ == 0 ? period : std::min(now_ns - last_command_ns_, 2 * period);
    const double dt = static_cast<double>(elapsed) * kNsToS;
    cmd_linear_ = Ramp(cmd_linear_, request_linear_, options_.max_linear_accel_mps2 * dt);
    cmd_angular_ = Ramp(cmd_angular_, request_angular_, options_.max_angular_accel_radps2 * dt);
    const bool mecanum = have_system_state_ &&
                         system_state_.motion_mode == static_cast<uint8_t>(MotionMode::kMecanum);
    cmd_lateral_ =
        mecanum ? Ramp(cmd_lateral_, request_lateral_, options_.max_lateral_accel_mps2 * dt) : 0.0;
  }
  // Ackermann steering is not derived here (its wire scale is unconfirmed, §2.2): the
  // field stays 0 and the angular velocity is sent as in the differential mode.
  const auto frame = Encode(MotionCommand{cmd_linear_, cmd_angular_, cmd_lateral_, 0.0});
  LIMO_CHECK(frame.has_value());  // the values are finite and clamped
  last_command_ns_ = now_ns;
  if (bus_.Send(*frame) == hal::CanStatus::kOk) {
    ++counters_.commands_sent;
  } else {
    ++counters_.command_send_errors;
  }
}

void Chassis::Shutdown(int64_t now_ns) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!started_ || stopped_) return;
  stopped_ = true;
  have_request_ = false;
  deadman_active_ = true;
  cmd_linear_ = cmd_angular_ = cmd_lateral_ = 0.0;
  const auto frame = Encode(MotionCommand{});
  LIMO_CHECK(frame.has_value());
  for (int i = 0; i < options_.stop_frames_on_shutdown; ++i) {
    if (bus_.Send(*frame) == hal::CanStatus::kOk) {
      ++counters_.commands_sent;
    } else {
      ++counters_.command_send_errors;
    }
  }
  last_command_ns_ = now_ns;
}

RequestStatus Chassis::RequestVelocity(double linear_mps, double angular_radps, double lateral_mps,
                                       int64_t now_ns) {
  std::lock_guard<std::mutex> lock(mutex_);
  RequestStatus why = RequestStatus::kAccepted;
  if (stopped_) {
    why = RequestStatus::kRefusedStopped;
  } else if (!std::isfinite(linear_mps) || !std::isfinite(angular_radps) ||
             !std::isfinite(lateral_mps)) {
    why = RequestStatus::kRefusedNotFinite;
  } else if (CanCommandLocked(&why)) {
    bool limited = false;
    request_linear_ = Clamp(linear_mps, options_.max_linear_mps, &limited);
    request_angular_ = Clamp(angular_radps, options_.max_angular_radps, &limited);
    request_lateral_ = Clamp(lateral_mps, options_.max_lateral_mps, &limited);
    request_time_ns_ = now_ns;
    have_request_ = true;
    return limited ? RequestStatus::kAcceptedLimited : RequestStatus::kAccepted;
  }
  have_request_ = false;
  ++counters_.refused_requests;
  return why;
}

bool Chassis::PlausibleLocked(bool plausible, int* run) {
  if (plausible) {
    *run = 0;
    return true;
  }
  if (++*run >= kOutlierRun) {
    *run = 0;
    return true;  // persistent: the base really says so
  }
  ++counters_.implausible;
  return false;
}

void Chassis::PublishOdometryLocked() {
  latest_odometry_ = odometry_.sample();
  if (!latest_odometry_) return;
  if (!odometry_queue_.push(*latest_odometry_)) ++counters_.odometry_overflows;
}

void Chassis::HandleFrame(const hal::CanFrame& frame) {
  std::lock_guard<std::mutex> lock(mutex_);
  ++counters_.rx_frames;
  const DecodeResult r = Decode(frame);
  switch (r.status) {
    case DecodeStatus::kOk:
      break;
    case DecodeStatus::kUnknownId:
      ++counters_.unknown_ids;
      return;
    case DecodeStatus::kWrongLength:
      ++counters_.wrong_length;
      return;
    case DecodeStatus::kNotStandard:
      ++counters_.error_frames;
      return;
  }
  ++counters_.decoded;
  const int64_t t = frame.timestamp_ns;
  std::visit(Overloaded{
                 [&](const SystemState& m) {
                   if (!PlausibleLocked(PlausibleSystemState(m), &system_outliers_)) return;
                   system_state_ = m;
                   have_system_state_ = true;
                   system_state_time_ns_ = t;
                 },
                 [&](const MotionState& m) {
                   // A sideways velocity outside the mecanum mode is a mistyped frame.
                   const bool sideways_ok =
                       !have_system_state_ ||
                       system_state_.motion_mode == static_cast<uint8_t>(MotionMode::kMecanum) ||
                       std::abs(m.lateral_mps) <= kMaxLateralOutsideMecanumMps;
                   if (!PlausibleLocked(sideways_ok, &motion_outliers_)) return;
                   motion_state_time_ns_ = t;
                   if (odometry_.OnMotionState(m, t)) PublishOdometryLocked();
                 },
                 [&](const WheelOdometry& m) {
                   if (odometry_.OnWheelOdometry(m, t)) PublishOdometryLocked();
                 },
                 [&](const ImuGyro& m) {
                   if (odometry_.OnGyro(m, t)) PublishOdometryLocked();
                 },
                 [&](const MotionCommand&) { ++counters_.unexpected; },
                 [&](const LightCommand&) { ++counters_.unexpected; },
                 [&](const SetMotionMode&) { ++counters_.unexpected; },
                 [&](const VersionRequest&) { ++counters_.unexpected; },
                 [&](const ControlModeConfig&) { ++counters_.unexpected; },
                 [&](const StateReset&) { ++counters_.unexpected; },
                 [&](const SteeringNeutral&) { ++counters_.unexpected; },
                 [](const auto&) {},  // the rest is decoded and not needed here
             },
             r.message);
}

core::ChassisState Chassis::state(int64_t now_ns) const {
  std::lock_guard<std::mutex> lock(mutex_);
  core::ChassisState s;
  s.time_ns = now_ns;
  s.system_state_time_ns = system_state_time_ns_;
  s.link_ok = have_system_state_ &&
              now_ns - system_state_time_ns_ <= options_.system_state_timeout_ns &&
              motion_state_time_ns_ != 0 &&
              now_ns - motion_state_time_ns_ <= options_.motion_state_timeout_ns;
  if (have_system_state_) {
    s.battery_v = system_state_.battery_v;
    s.control = ControlOf(system_state_.control_mode);
    s.control_mode_code = system_state_.control_mode;
    s.motion_mode = MotionModeOf(system_state_.motion_mode);
    s.vehicle_state_code = system_state_.vehicle_state;
    s.error_bits = system_state_.error_code;
  }
  // Whether a fresh request exists as of now (the next tick acts on it).
  s.deadman_active = !have_request_ || now_ns - request_time_ns_ > options_.deadman_timeout_ns;
  s.commanded_linear_mps = cmd_linear_;
  s.commanded_angular_radps = cmd_angular_;
  s.commanded_lateral_mps = cmd_lateral_;
  s.last_command_time_ns = last_command_ns_;
  return s;
}

std::optional<core::OdometrySample> Chassis::odometry() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return latest_odometry_;
}

bool Chassis::PopOdometry(core::OdometrySample* sample) { return odometry_queue_.pop(*sample); }

ChassisCounters Chassis::counters() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return counters_;
}

ChassisOdometryCounters Chassis::odometry_counters() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return odometry_.counters();
}

double Chassis::gyro_bias_radps() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return odometry_.gyro_bias_radps();
}

bool Chassis::StartThread(hal::Clock& clock) {
  if (running_.exchange(true)) return false;
  if (Start(clock.NowNs()) != hal::CanStatus::kOk) {
    // The bus may come up later: the loop keeps retrying the enable request.
  }
  thread_ = std::thread([this, &clock] { RunThread(&clock); });
  return true;
}

void Chassis::StopThread() {
  if (!running_.exchange(false)) return;
  if (thread_.joinable()) thread_.join();
}

void Chassis::RunThread(hal::Clock* clock) {
  while (running_.load(std::memory_order_relaxed)) {
    const int64_t now = clock->NowNs();
    const int64_t next = next_tick_ns();
    if (now >= next) {
      Step(now);
      continue;
    }
    const int64_t wait = std::min(next - now, kMaxThreadWaitNs);
    hal::CanFrame frame;
    const hal::CanStatus status = bus_.Receive(&frame, wait);
    if (status == hal::CanStatus::kOk) {
      HandleFrame(frame);
    } else if (status != hal::CanStatus::kTimeout) {
      clock->SleepUntilNs(std::min(next, now + wait));  // the bus is down: do not spin
    }
  }
  Shutdown(clock->NowNs());
}

}  // namespace limo
