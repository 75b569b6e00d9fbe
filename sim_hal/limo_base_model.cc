#include "sim_hal/limo_base_model.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/check.h"

namespace sim {
namespace {

// The wire as the base sees it (docs/reference/limo_can_protocol.md §1.3, §2).
constexpr uint32_t kIdMotionCommand = 0x111;
constexpr uint32_t kIdSystemState = 0x211;
constexpr uint32_t kIdMotionState = 0x221;
constexpr uint32_t kIdWheelOdometry = 0x311;
constexpr uint32_t kIdImuAccel = 0x321;
constexpr uint32_t kIdImuGyro = 0x322;
constexpr uint32_t kIdImuEuler = 0x323;
constexpr uint32_t kIdControlMode = 0x421;
constexpr uint8_t kModeStandby = 0x00;
constexpr uint8_t kModeCommand = 0x01;
constexpr uint8_t kModeSerial = 0x02;
constexpr uint8_t kModeRemote = 0x03;
constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr double kGravity = 9.81;
constexpr double kNsToS = 1e-9;
constexpr int kMaxFramesPerStep = 256;

// Round to nearest and saturate into a big-endian int16 / int32 field.
void PutI16(std::array<uint8_t, 8>& d, int at, double value) {
  const double r = std::clamp(std::round(value), -32768.0, 32767.0);
  const auto u = static_cast<uint16_t>(static_cast<int16_t>(r));
  d[at] = static_cast<uint8_t>(u >> 8);
  d[at + 1] = static_cast<uint8_t>(u & 0xFF);
}
void PutI32(std::array<uint8_t, 8>& d, int at, double value) {
  const double r = std::clamp(std::round(value), -2147483648.0, 2147483647.0);
  const auto u = static_cast<uint32_t>(static_cast<int32_t>(r));
  for (int i = 0; i < 4; ++i) d[at + i] = static_cast<uint8_t>((u >> (24 - 8 * i)) & 0xFF);
}
int16_t GetI16(const std::array<uint8_t, 8>& d, int at) {
  return static_cast<int16_t>(static_cast<uint16_t>((d[at] << 8) | d[at + 1]));
}
uint8_t Checksum(const uint8_t* data) {
  unsigned sum = 0;
  for (int i = 0; i < 8; ++i) sum += data[i];
  return static_cast<uint8_t>(sum & 0xFF);
}
double WrapDeg(double deg) {
  double w = std::remainder(deg, 360.0);
  return w <= -180.0 ? w + 360.0 : w;
}
bool NonNegative(double v) { return std::isfinite(v) && v >= 0.0; }
bool Positive(double v) { return std::isfinite(v) && v > 0.0; }

}  // namespace

std::string_view Validate(const LimoBaseModelOptions& o) {
  if (!Positive(o.max_linear_mps)) return "max_linear_mps must be finite and > 0";
  if (!Positive(o.max_angular_radps)) return "max_angular_radps must be finite and > 0";
  if (!Positive(o.linear_accel_mps2)) return "linear_accel_mps2 must be finite and > 0";
  if (!Positive(o.angular_accel_radps2)) return "angular_accel_radps2 must be finite and > 0";
  if (o.command_timeout_ns <= 0) return "command_timeout_ns must be > 0";
  if (!Positive(o.track_m)) return "track_m must be finite and > 0";
  if (o.system_state_period_ns < 0 || o.motion_state_period_ns < 0 ||
      o.wheel_odometry_period_ns < 0 || o.imu_period_ns < 0) {
    return "message periods must be >= 0 (0 turns a message off)";
  }
  if (o.physics_step_ns <= 0) return "physics_step_ns must be > 0";
  if (!NonNegative(o.battery_v)) return "battery_v must be finite and >= 0";
  if (!std::isfinite(o.linear_slip) || o.linear_slip < 0.0 || o.linear_slip >= 1.0) {
    return "linear_slip must be in [0, 1)";
  }
  if (!std::isfinite(o.angular_slip) || o.angular_slip < 0.0 || o.angular_slip >= 1.0) {
    return "angular_slip must be in [0, 1)";
  }
  if (!std::isfinite(o.gyro_bias_radps)) return "gyro_bias_radps must be finite";
  if (!NonNegative(o.gyro_noise_radps)) return "gyro_noise_radps must be finite and >= 0";
  if (!NonNegative(o.accel_noise_mps2)) return "accel_noise_mps2 must be finite and >= 0";
  return {};
}

LimoBaseModel::LimoBaseModel(hal::CanBus& bus, const LimoBaseModelOptions& options)
    : bus_(&bus), options_(options), rng_(options.seed), battery_v_(options.battery_v) {
  LIMO_CHECK(Validate(options_).empty());
}

LimoBaseModel::LimoBaseModel(hal::SerialPort& port, const LimoBaseModelOptions& options)
    : port_(&port), options_(options), rng_(options.seed), battery_v_(options.battery_v) {
  LIMO_CHECK(Validate(options_).empty());
}

LimoBaseModel::~LimoBaseModel() { StopThread(); }

double LimoBaseModel::Gaussian(double stddev) {
  return stddev > 0.0 ? stddev * normal_(rng_) : 0.0;
}

void LimoBaseModel::SetRemoteControl(bool remote) {
  std::lock_guard<std::mutex> lock(mutex_);
  remote_ = remote;
  control_mode_ = remote ? kModeRemote : kModeStandby;
  command_live_ = false;
  if (!remote) remote_linear_ = remote_angular_ = 0.0;
}

void LimoBaseModel::SetRemoteVelocity(double linear_mps, double angular_radps) {
  std::lock_guard<std::mutex> lock(mutex_);
  remote_linear_ = std::isfinite(linear_mps) ? linear_mps : 0.0;
  remote_angular_ = std::isfinite(angular_radps) ? angular_radps : 0.0;
}

void LimoBaseModel::SetErrorCode(uint16_t code) {
  std::lock_guard<std::mutex> lock(mutex_);
  error_code_ = code;
}

void LimoBaseModel::SetBatteryVoltage(double volts) {
  std::lock_guard<std::mutex> lock(mutex_);
  battery_v_ = std::isfinite(volts) ? volts : 0.0;
}

void LimoBaseModel::SetVehicleState(uint8_t state) {
  std::lock_guard<std::mutex> lock(mutex_);
  vehicle_state_ = state;
}

void LimoBaseModel::SetSilent(bool silent) {
  std::lock_guard<std::mutex> lock(mutex_);
  silent_ = silent;
}

uint8_t LimoBaseModel::control_mode() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return control_mode_;
}

LimoBaseTruth LimoBaseModel::truth() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return truth_;
}

LimoBaseModelCounters LimoBaseModel::counters() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return counters_;
}

bool LimoBaseModel::PushUartByte(uint8_t byte, uint32_t* id, Payload* data) {
  uart_window_[uart_size_++] = byte;
  while (uart_size_ > 0) {
    bool bad = false;
    if (uart_window_[0] != 0x55) {
      bad = true;
    } else if (uart_size_ >= 2 && uart_window_[1] != 0x0E) {
      ++counters_.uart_bad_headers;
      bad = true;
    } else if (uart_size_ == 14) {
      if (Checksum(&uart_window_[4]) != uart_window_[13]) {
        ++counters_.uart_checksum_errors;
        bad = true;
      } else {
        *id = (static_cast<uint32_t>(uart_window_[2]) << 8) | uart_window_[3];
        std::copy(uart_window_.begin() + 4, uart_window_.begin() + 12, data->begin());
        uart_size_ = 0;
        return true;
      }
    }
    if (!bad) return false;
    // Rescan from the byte after the rejected start.
    std::copy(uart_window_.begin() + 1, uart_window_.begin() + static_cast<long>(uart_size_),
              uart_window_.begin());
    --uart_size_;
  }
  return false;
}

void LimoBaseModel::ReceiveAll(int64_t now_ns) {
  if (bus_ != nullptr) {
    for (int i = 0; i < kMaxFramesPerStep; ++i) {
      hal::CanFrame f;
      if (bus_->Receive(&f, 0) != hal::CanStatus::kOk) break;
      if (f.error || f.extended || f.rtr) {
        ++counters_.unknown_frames;
        continue;
      }
      Handle(f.id, f.dlc, f.data, now_ns);
    }
    return;
  }
  std::array<uint8_t, 128> buf{};
  for (int i = 0; i < kMaxFramesPerStep; ++i) {
    const hal::SerialResult r = port_->Read(buf, 0);
    for (std::size_t k = 0; k < r.bytes; ++k) {
      uint32_t id = 0;
      Payload data{};
      if (PushUartByte(buf[k], &id, &data)) Handle(id, 8, data, now_ns);
    }
    if (r.status != hal::SerialStatus::kOk || r.bytes == 0) break;
  }
}

void LimoBaseModel::Handle(uint32_t id, uint8_t dlc, const Payload& data, int64_t now_ns) {
  ++counters_.frames_received;
  if (silent_) {
    ++counters_.silent_ignored_frames;
    return;
  }
  if (dlc != 8) {
    ++counters_.unknown_frames;
    return;
  }
  switch (id) {
    case kIdControlMode:
      ++counters_.mode_requests;
      if (remote_) return;  // the remote has the highest authority
      if (data[0] == kModeCommand || data[0] == kModeSerial) {
        control_mode_ = data[0];
      } else if (data[0] == kModeStandby) {
        control_mode_ = kModeStandby;
        command_live_ = false;
      }
      return;
    case kIdMotionCommand: {
      const bool commanded = !remote_ && vehicle_state_ == 0 &&
                             (control_mode_ == kModeCommand || control_mode_ == kModeSerial);
      if (!commanded) {
        ++counters_.ignored_commands;
        return;
      }
      ++counters_.motion_commands;
      target_linear_ =
          std::clamp(GetI16(data, 0) * 0.001, -options_.max_linear_mps, options_.max_linear_mps);
      target_angular_ = std::clamp(GetI16(data, 2) * 0.001, -options_.max_angular_radps,
                                   options_.max_angular_radps);
      last_command_ns_ = now_ns;
      command_live_ = true;
      return;
    }
    default:
      ++counters_.unknown_frames;
      return;
  }
}

void LimoBaseModel::Physics(double dt) {
  double want_linear = 0.0;
  double want_angular = 0.0;
  if (remote_) {
    want_linear = remote_linear_;
    want_angular = remote_angular_;
  } else if (command_live_ && vehicle_state_ == 0) {
    want_linear = target_linear_;
    want_angular = target_angular_;
  }
  const double v0 = truth_.wheel_linear_mps;
  const double w0 = truth_.wheel_angular_radps;
  const double v1 = v0 + std::clamp(want_linear - v0, -options_.linear_accel_mps2 * dt,
                                    options_.linear_accel_mps2 * dt);
  const double w1 = w0 + std::clamp(want_angular - w0, -options_.angular_accel_radps2 * dt,
                                    options_.angular_accel_radps2 * dt);
  truth_.wheel_linear_mps = v1;
  truth_.wheel_angular_radps = w1;
  wheel_accel_mps2_ = (v1 - v0) / dt;
  // Wheel velocities ramp linearly within the step: their averages are exact.
  const double v_wheels = 0.5 * (v0 + v1);
  const double w_wheels = 0.5 * (w0 + w1);
  truth_.left_m += (v_wheels - 0.5 * options_.track_m * w_wheels) * dt;
  truth_.right_m += (v_wheels + 0.5 * options_.track_m * w_wheels) * dt;
  const double v_body = v_wheels * (1.0 - options_.linear_slip);
  const double w_body = w_wheels * (1.0 - options_.angular_slip);
  const double mid = truth_.heading_rad + 0.5 * w_body * dt;
  truth_.x_m += v_body * std::cos(mid) * dt;
  truth_.y_m += v_body * std::sin(mid) * dt;
  truth_.heading_rad += w_body * dt;
  truth_.path_length_m += std::abs(v_body) * dt;
  truth_.turned_rad += std::abs(w_body) * dt;
  truth_.linear_mps = v1 * (1.0 - options_.linear_slip);
  truth_.angular_radps = w1 * (1.0 - options_.angular_slip);
}

void LimoBaseModel::SendFrame(uint32_t id, const Payload& data) {
  bool ok = false;
  if (bus_ != nullptr) {
    hal::CanFrame f;
    f.id = id;
    f.dlc = 8;
    f.data = data;
    ok = bus_->Send(f) == hal::CanStatus::kOk;
  } else {
    std::array<uint8_t, 14> bytes{};
    bytes[0] = 0x55;
    bytes[1] = 0x0E;
    bytes[2] = static_cast<uint8_t>(id >> 8);
    bytes[3] = static_cast<uint8_t>(id & 0xFF);
    std::copy(data.begin(), data.end(), bytes.begin() + 4);
    bytes[12] = uart_count_++;
    bytes[13] = Checksum(data.data());
    const hal::SerialResult r = port_->Write(bytes);
    ok = r.status == hal::SerialStatus::kOk && r.bytes == bytes.size();
  }
  if (ok) {
    ++counters_.frames_sent;
  } else {
    ++counters_.send_failures;
  }
}

void LimoBaseModel::EmitDue(int64_t now) {
  const auto due = [now](int64_t period, int64_t* next) {
    if (period <= 0 || now < *next) return false;
    *next = (now - *next >= period) ? now + period : *next + period;
    return true;
  };
  if (due(options_.system_state_period_ns, &next_system_ns_)) {
    Payload d{};
    d[0] = vehicle_state_;
    d[1] = control_mode_;
    const double dv = std::clamp(std::round(battery_v_ * 10.0), 0.0, 65535.0);
    const auto v = static_cast<uint16_t>(dv);
    d[2] = static_cast<uint8_t>(v >> 8);
    d[3] = static_cast<uint8_t>(v & 0xFF);
    d[4] = static_cast<uint8_t>(error_code_ >> 8);
    d[5] = static_cast<uint8_t>(error_code_ & 0xFF);
    d[6] = options_.motion_mode;
    d[7] = system_count_++;
    SendFrame(kIdSystemState, d);
  }
  if (due(options_.motion_state_period_ns, &next_motion_ns_)) {
    Payload d{};
    PutI16(d, 0, truth_.wheel_linear_mps * 1000.0);
    PutI16(d, 2, truth_.wheel_angular_radps * 1000.0);
    SendFrame(kIdMotionState, d);
  }
  if (due(options_.wheel_odometry_period_ns, &next_wheel_ns_)) {
    Payload d{};
    PutI32(d, 0, truth_.left_m * 1000.0);
    PutI32(d, 4, truth_.right_m * 1000.0);
    SendFrame(kIdWheelOdometry, d);
  }
  if (due(options_.imu_period_ns, &next_imu_ns_)) {
    const double measured =
        truth_.angular_radps + options_.gyro_bias_radps + Gaussian(options_.gyro_noise_radps);
    if (last_imu_ns_ != 0) {
      imu_yaw_rad_ +=
          0.5 * (gyro_z_radps_ + measured) * static_cast<double>(now - last_imu_ns_) * kNsToS;
    }
    gyro_z_radps_ = measured;
    last_imu_ns_ = now;
    const uint8_t count = imu_count_++;
    Payload a{};
    PutI16(a, 0, (wheel_accel_mps2_ + Gaussian(options_.accel_noise_mps2)) * 100.0);
    PutI16(
        a, 2,
        (truth_.linear_mps * truth_.angular_radps + Gaussian(options_.accel_noise_mps2)) * 100.0);
    PutI16(a, 4, (kGravity + Gaussian(options_.accel_noise_mps2)) * 100.0);
    a[7] = count;
    SendFrame(kIdImuAccel, a);
    Payload g{};
    PutI16(g, 0, Gaussian(options_.gyro_noise_radps) * kRadToDeg * 100.0);
    PutI16(g, 2, Gaussian(options_.gyro_noise_radps) * kRadToDeg * 100.0);
    PutI16(g, 4, measured * kRadToDeg * 100.0);
    g[7] = count;
    SendFrame(kIdImuGyro, g);
    Payload e{};
    PutI16(e, 0, WrapDeg(imu_yaw_rad_ * kRadToDeg) * 100.0);
    e[7] = count;
    SendFrame(kIdImuEuler, e);
  }
}

void LimoBaseModel::Step(int64_t now_ns) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!started_) {
    started_ = true;
    physics_time_ns_ = now_ns;
    next_system_ns_ = next_motion_ns_ = next_wheel_ns_ = next_imu_ns_ = now_ns;
    truth_.time_ns = now_ns;
  }
  ReceiveAll(now_ns);
  if (command_live_ && now_ns - last_command_ns_ > options_.command_timeout_ns) {
    command_live_ = false;  // the base stops by itself
    ++counters_.command_timeouts;
  }
  while (physics_time_ns_ < now_ns) {
    const int64_t step = std::min(options_.physics_step_ns, now_ns - physics_time_ns_);
    Physics(static_cast<double>(step) * kNsToS);
    physics_time_ns_ += step;
  }
  truth_.time_ns = now_ns;
  if (!silent_) EmitDue(now_ns);
}

bool LimoBaseModel::StartThread(hal::Clock& clock) {
  if (running_.exchange(true)) return false;
  thread_ = std::thread([this, &clock] {
    while (running_.load(std::memory_order_relaxed)) {
      const int64_t now = clock.NowNs();
      Step(now);
      clock.SleepUntilNs(now + options_.physics_step_ns);
    }
  });
  return true;
}

void LimoBaseModel::StopThread() {
  if (!running_.exchange(false)) return;
  if (thread_.joinable()) thread_.join();
}

}  // namespace sim
