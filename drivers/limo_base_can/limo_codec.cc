#include "drivers/limo_base_can/limo_codec.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace limo {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;
constexpr double kRpmToRadps = 2.0 * std::numbers::pi / 60.0;

using Payload = std::array<uint8_t, 8>;

// Big-endian field access, built from unsigned types (no shifts of promoted signed bytes).
uint16_t GetU16(const Payload& d, int at) {
  return static_cast<uint16_t>((static_cast<uint32_t>(d[at]) << 8) | d[at + 1]);
}
int16_t GetI16(const Payload& d, int at) { return static_cast<int16_t>(GetU16(d, at)); }
uint32_t GetU32(const Payload& d, int at) {
  return (static_cast<uint32_t>(d[at]) << 24) | (static_cast<uint32_t>(d[at + 1]) << 16) |
         (static_cast<uint32_t>(d[at + 2]) << 8) | static_cast<uint32_t>(d[at + 3]);
}
int32_t GetI32(const Payload& d, int at) { return static_cast<int32_t>(GetU32(d, at)); }

void PutU16(Payload& d, int at, uint16_t v) {
  d[at] = static_cast<uint8_t>(v >> 8);
  d[at + 1] = static_cast<uint8_t>(v & 0xFF);
}
void PutI16(Payload& d, int at, int16_t v) { PutU16(d, at, static_cast<uint16_t>(v)); }
void PutI32(Payload& d, int at, int32_t v) {
  const auto u = static_cast<uint32_t>(v);
  d[at] = static_cast<uint8_t>(u >> 24);
  d[at + 1] = static_cast<uint8_t>((u >> 16) & 0xFF);
  d[at + 2] = static_cast<uint8_t>((u >> 8) & 0xFF);
  d[at + 3] = static_cast<uint8_t>(u & 0xFF);
}

template <typename T>
std::optional<T> ScaleTo(double value, double units_per_lsb) {
  if (!std::isfinite(value) || !std::isfinite(units_per_lsb) || units_per_lsb <= 0.0) {
    return std::nullopt;
  }
  const double scaled = std::round(value / units_per_lsb);
  if (std::isnan(scaled)) return std::nullopt;
  constexpr double kLo = static_cast<double>(std::numeric_limits<T>::min());
  constexpr double kHi = static_cast<double>(std::numeric_limits<T>::max());
  if (scaled <= kLo) return std::numeric_limits<T>::min();
  if (scaled >= kHi) return std::numeric_limits<T>::max();
  return static_cast<T>(scaled);
}

// Encoding builds the payload and flags any non-finite field.
class Writer {
 public:
  void I16(int at, double value, double lsb) {
    const auto v = ScaleToI16(value, lsb);
    if (!v) {
      ok_ = false;
      return;
    }
    PutI16(data_, at, *v);
  }
  void U16(int at, double value, double lsb) {
    const auto v = ScaleToU16(value, lsb);
    if (!v) {
      ok_ = false;
      return;
    }
    PutU16(data_, at, *v);
  }
  void I32(int at, double value, double lsb) {
    const auto v = ScaleToI32(value, lsb);
    if (!v) {
      ok_ = false;
      return;
    }
    PutI32(data_, at, *v);
  }
  void RawU16(int at, uint16_t v) { PutU16(data_, at, v); }
  void RawI32(int at, int32_t v) { PutI32(data_, at, v); }
  void Byte(int at, uint8_t v) { data_[at] = v; }
  void Int8(int at, double value) {
    if (!std::isfinite(value)) {
      ok_ = false;
      return;
    }
    const double r = std::round(value);
    data_[at] =
        static_cast<uint8_t>(static_cast<int8_t>(r < -128.0 ? -128.0 : (r > 127.0 ? 127.0 : r)));
  }
  void Fail() { ok_ = false; }

  std::optional<hal::CanFrame> Finish(uint32_t id) const {
    if (!ok_) return std::nullopt;
    hal::CanFrame f;
    f.id = id;
    f.dlc = kPayloadSize;
    f.data = data_;
    return f;
  }

 private:
  Payload data_{};
  bool ok_ = true;
};

template <class... Ts>
struct Overloaded : Ts... {
  using Ts::operator()...;
};
template <class... Ts>
Overloaded(Ts...) -> Overloaded<Ts...>;

}  // namespace

std::optional<int16_t> ScaleToI16(double value, double units_per_lsb) {
  return ScaleTo<int16_t>(value, units_per_lsb);
}
std::optional<uint16_t> ScaleToU16(double value, double units_per_lsb) {
  return ScaleTo<uint16_t>(value, units_per_lsb);
}
std::optional<int32_t> ScaleToI32(double value, double units_per_lsb) {
  return ScaleTo<int32_t>(value, units_per_lsb);
}

std::string_view ToString(ControlMode mode) {
  switch (mode) {
    case ControlMode::kStandby:
      return "standby";
    case ControlMode::kCommand:
      return "command";
    case ControlMode::kSerial:
      return "serial";
    case ControlMode::kRemote:
      return "remote";
  }
  return "unknown";
}

std::string_view ToString(MotionMode mode) {
  switch (mode) {
    case MotionMode::kFourWheelDiff:
      return "four_wheel_diff";
    case MotionMode::kAckermann:
      return "ackermann";
    case MotionMode::kMecanum:
      return "mecanum";
    case MotionMode::kUnknown:
      return "unknown";
  }
  return "unknown";
}

std::string_view ToString(VehicleState state) {
  switch (state) {
    case VehicleState::kNormal:
      return "normal";
    case VehicleState::kEmergencyStop:
      return "emergency_stop";
    case VehicleState::kException:
      return "exception";
  }
  return "unknown";
}

std::string_view ToString(DecodeStatus s) {
  switch (s) {
    case DecodeStatus::kOk:
      return "ok";
    case DecodeStatus::kUnknownId:
      return "unknown id";
    case DecodeStatus::kWrongLength:
      return "wrong length";
    case DecodeStatus::kNotStandard:
      return "not a standard data frame";
  }
  return "unknown";
}

std::string_view ErrorBitName(int bit) {
  static constexpr std::array<std::string_view, kErrorBitCount> kNames = {
      "battery_under_voltage_fault",
      "battery_under_voltage_warning",
      "remote_link_lost",
      "motor_driver_1_error",
      "motor_driver_2_error",
      "motor_driver_3_error",
      "motor_driver_4_error",
      "steering_encoder_fault",
      "drive_status_error",
      "host_communication_fault",
      "reserved_bit_10",
      "reserved_bit_11",
      "reserved_bit_12",
      "reserved_bit_13",
      "reserved_bit_14",
      "reserved_bit_15",
  };
  if (bit < 0 || bit >= kErrorBitCount) return "invalid_bit";
  return kNames[static_cast<std::size_t>(bit)];
}

bool IsKnownId(uint32_t id) {
  switch (id) {
    case kIdMotionCommand:
    case kIdLightCommand:
    case kIdSetMotionMode:
    case kIdSystemState:
    case kIdMotionState:
    case kIdLightState:
    case kIdMotionModeState:
    case kIdWheelOdometry:
    case kIdImuAccel:
    case kIdImuGyro:
    case kIdImuEuler:
    case kIdBmsBasic:
    case kIdBmsExtended:
    case kIdVersionRequest:
    case kIdVersionResponse:
    case kIdVersionText:
    case kIdSteeringNeutral:
    case kIdSteeringNeutralReply:
    case kIdControlMode:
    case kIdStateReset:
      return true;
    default:
      break;
  }
  return (id >= kIdActuatorHighSpeed1 && id < kIdActuatorHighSpeed1 + kActuatorCount) ||
         (id >= kIdActuatorLowSpeed1 && id < kIdActuatorLowSpeed1 + kActuatorCount);
}

std::string_view MessageName(uint32_t id) {
  switch (id) {
    case kIdMotionCommand:
      return "motion_command";
    case kIdLightCommand:
      return "light_command";
    case kIdSetMotionMode:
      return "set_motion_mode";
    case kIdSystemState:
      return "system_state";
    case kIdMotionState:
      return "motion_state";
    case kIdLightState:
      return "light_state";
    case kIdMotionModeState:
      return "motion_mode_state";
    case kIdWheelOdometry:
      return "wheel_odometry";
    case kIdImuAccel:
      return "imu_accel";
    case kIdImuGyro:
      return "imu_gyro";
    case kIdImuEuler:
      return "imu_euler";
    case kIdBmsBasic:
      return "bms_basic";
    case kIdBmsExtended:
      return "bms_extended";
    case kIdVersionRequest:
      return "version_request";
    case kIdVersionResponse:
      return "version_response";
    case kIdVersionText:
      return "version_text";
    case kIdSteeringNeutral:
      return "steering_neutral";
    case kIdSteeringNeutralReply:
      return "steering_neutral_reply";
    case kIdControlMode:
      return "control_mode";
    case kIdStateReset:
      return "state_reset";
    default:
      break;
  }
  if (id >= kIdActuatorHighSpeed1 && id < kIdActuatorHighSpeed1 + kActuatorCount) {
    return "actuator_high_speed_state";
  }
  if (id >= kIdActuatorLowSpeed1 && id < kIdActuatorLowSpeed1 + kActuatorCount) {
    return "actuator_low_speed_state";
  }
  return "unknown";
}

DecodeResult Decode(const hal::CanFrame& frame) {
  DecodeResult r;
  if (frame.extended || frame.rtr || frame.error) {
    r.status = DecodeStatus::kNotStandard;
    return r;
  }
  if (!IsKnownId(frame.id)) {
    r.status = DecodeStatus::kUnknownId;
    return r;
  }
  if (frame.dlc != kPayloadSize) {
    r.status = DecodeStatus::kWrongLength;
    return r;
  }
  const Payload& d = frame.data;
  r.status = DecodeStatus::kOk;
  const uint32_t id = frame.id;
  if (id >= kIdActuatorHighSpeed1 && id < kIdActuatorHighSpeed1 + kActuatorCount) {
    ActuatorHighSpeed m;
    m.motor = static_cast<int>(id - kIdActuatorHighSpeed1);
    m.speed_radps = GetI16(d, 0) * kRpmToRadps;
    m.current_a = GetI16(d, 2) * 0.1;
    m.position_pulses = GetI32(d, 4);
    r.message = m;
    return r;
  }
  if (id >= kIdActuatorLowSpeed1 && id < kIdActuatorLowSpeed1 + kActuatorCount) {
    ActuatorLowSpeed m;
    m.motor = static_cast<int>(id - kIdActuatorLowSpeed1);
    m.driver_voltage_v = GetU16(d, 0) * 0.1;
    m.driver_temperature_c = GetI16(d, 2);
    m.motor_temperature_c = static_cast<int8_t>(d[4]);
    m.driver_state = d[5];
    r.message = m;
    return r;
  }
  switch (id) {
    case kIdMotionCommand:
    case kIdMotionState: {
      const double v = GetI16(d, 0) * 0.001;
      const double w = GetI16(d, 2) * 0.001;
      const double l = GetI16(d, 4) * 0.001;
      const double s = GetI16(d, 6) * 0.001;
      if (id == kIdMotionCommand) {
        r.message = MotionCommand{v, w, l, s};
      } else {
        r.message = MotionState{v, w, l, s};
      }
      return r;
    }
    case kIdLightCommand:
      r.message = LightCommand{d[0] == 0x01, d[1], d[2], d[3], d[4], d[7]};
      return r;
    case kIdLightState:
      r.message = LightState{d[0] == 0x01, d[1], d[2], d[3], d[4], d[7]};
      return r;
    case kIdSetMotionMode:
      r.message = SetMotionMode{d[0]};
      return r;
    case kIdSystemState: {
      SystemState m;
      m.vehicle_state = d[0];
      m.control_mode = d[1];
      m.battery_v = GetU16(d, 2) * 0.1;
      m.error_code = GetU16(d, 4);
      m.motion_mode = d[6];
      m.count = d[7];
      r.message = m;
      return r;
    }
    case kIdMotionModeState:
      r.message = MotionModeState{d[0], d[1] != 0};
      return r;
    case kIdWheelOdometry:
      r.message = WheelOdometry{GetI32(d, 0) * 0.001, GetI32(d, 4) * 0.001};
      return r;
    case kIdImuAccel:
      r.message = ImuAccel{GetI16(d, 0) * 0.01, GetI16(d, 2) * 0.01, GetI16(d, 4) * 0.01, d[7]};
      return r;
    case kIdImuGyro:
      r.message = ImuGyro{GetI16(d, 0) * 0.01 * kDegToRad, GetI16(d, 2) * 0.01 * kDegToRad,
                          GetI16(d, 4) * 0.01 * kDegToRad, d[7]};
      return r;
    case kIdImuEuler:
      r.message = ImuEuler{GetI16(d, 0) * 0.01 * kDegToRad, GetI16(d, 2) * 0.01 * kDegToRad,
                           GetI16(d, 4) * 0.01 * kDegToRad, d[7]};
      return r;
    case kIdBmsBasic:
      r.message = BmsBasic{d[0], d[1], GetI16(d, 2) * 0.1, GetI16(d, 4) * 0.1, GetI16(d, 6) * 0.1};
      return r;
    case kIdBmsExtended:
      r.message = BmsExtended{d[0], d[1], d[2], d[3]};
      return r;
    case kIdVersionRequest:
      r.message = VersionRequest{d[0]};
      return r;
    case kIdVersionResponse:
      r.message = VersionResponse{GetU16(d, 0), GetU16(d, 2), GetU16(d, 4), GetU16(d, 6)};
      return r;
    case kIdVersionText: {
      VersionText m;
      std::copy(d.begin(), d.end(), m.text.begin());
      r.message = m;
      return r;
    }
    case kIdSteeringNeutral:
      r.message = SteeringNeutral{d[0]};
      return r;
    case kIdSteeringNeutralReply:
      r.message = SteeringNeutralReply{d[0]};
      return r;
    case kIdControlMode:
      r.message = ControlModeConfig{d[0], d[2]};
      return r;
    case kIdStateReset:
      r.message = StateReset{d[0]};
      return r;
    default:
      break;
  }
  r.status = DecodeStatus::kUnknownId;
  return r;
}

uint32_t IdOf(const Message& message) {
  return std::visit(Overloaded{
                        [](const MotionCommand&) { return kIdMotionCommand; },
                        [](const LightCommand&) { return kIdLightCommand; },
                        [](const SetMotionMode&) { return kIdSetMotionMode; },
                        [](const SystemState&) { return kIdSystemState; },
                        [](const MotionState&) { return kIdMotionState; },
                        [](const LightState&) { return kIdLightState; },
                        [](const ActuatorHighSpeed& m) {
                          return kIdActuatorHighSpeed1 + static_cast<uint32_t>(m.motor);
                        },
                        [](const ActuatorLowSpeed& m) {
                          return kIdActuatorLowSpeed1 + static_cast<uint32_t>(m.motor);
                        },
                        [](const MotionModeState&) { return kIdMotionModeState; },
                        [](const WheelOdometry&) { return kIdWheelOdometry; },
                        [](const ImuAccel&) { return kIdImuAccel; },
                        [](const ImuGyro&) { return kIdImuGyro; },
                        [](const ImuEuler&) { return kIdImuEuler; },
                        [](const BmsBasic&) { return kIdBmsBasic; },
                        [](const BmsExtended&) { return kIdBmsExtended; },
                        [](const VersionRequest&) { return kIdVersionRequest; },
                        [](const VersionResponse&) { return kIdVersionResponse; },
                        [](const VersionText&) { return kIdVersionText; },
                        [](const SteeringNeutral&) { return kIdSteeringNeutral; },
                        [](const SteeringNeutralReply&) { return kIdSteeringNeutralReply; },
                        [](const ControlModeConfig&) { return kIdControlMode; },
                        [](const StateReset&) { return kIdStateReset; },
                    },
                    message);
}

std::optional<hal::CanFrame> Encode(const Message& message) {
  Writer w;
  std::visit(Overloaded{
                 [&](const MotionCommand& m) {
                   w.I16(0, m.linear_mps, 0.001);
                   w.I16(2, m.angular_radps, 0.001);
                   w.I16(4, m.lateral_mps, 0.001);
                   w.I16(6, m.steering, 0.001);
                 },
                 [&](const MotionState& m) {
                   w.I16(0, m.linear_mps, 0.001);
                   w.I16(2, m.angular_radps, 0.001);
                   w.I16(4, m.lateral_mps, 0.001);
                   w.I16(6, m.steering, 0.001);
                 },
                 [&](const LightCommand& m) {
                   w.Byte(0, m.enable ? 0x01 : 0x00);
                   w.Byte(1, m.front_mode);
                   w.Byte(2, m.front_brightness_pct);
                   w.Byte(3, m.rear_mode);
                   w.Byte(4, m.rear_brightness_pct);
                   w.Byte(7, m.count);
                 },
                 [&](const LightState& m) {
                   w.Byte(0, m.enable ? 0x01 : 0x00);
                   w.Byte(1, m.front_mode);
                   w.Byte(2, m.front_brightness_pct);
                   w.Byte(3, m.rear_mode);
                   w.Byte(4, m.rear_brightness_pct);
                   w.Byte(7, m.count);
                 },
                 [&](const SetMotionMode& m) { w.Byte(0, m.mode); },
                 [&](const SystemState& m) {
                   w.Byte(0, m.vehicle_state);
                   w.Byte(1, m.control_mode);
                   w.U16(2, m.battery_v, 0.1);
                   w.RawU16(4, m.error_code);
                   w.Byte(6, m.motion_mode);
                   w.Byte(7, m.count);
                 },
                 [&](const ActuatorHighSpeed& m) {
                   if (m.motor < 0 || m.motor >= kActuatorCount) w.Fail();
                   w.I16(0, m.speed_radps, kRpmToRadps);
                   w.I16(2, m.current_a, 0.1);
                   w.RawI32(4, m.position_pulses);
                 },
                 [&](const ActuatorLowSpeed& m) {
                   if (m.motor < 0 || m.motor >= kActuatorCount) w.Fail();
                   w.U16(0, m.driver_voltage_v, 0.1);
                   w.I16(2, m.driver_temperature_c, 1.0);
                   w.Int8(4, m.motor_temperature_c);
                   w.Byte(5, m.driver_state);
                 },
                 [&](const MotionModeState& m) {
                   w.Byte(0, m.mode);
                   w.Byte(1, m.changing ? 1 : 0);
                 },
                 [&](const WheelOdometry& m) {
                   w.I32(0, m.left_m, 0.001);
                   w.I32(4, m.right_m, 0.001);
                 },
                 [&](const ImuAccel& m) {
                   w.I16(0, m.x_mps2, 0.01);
                   w.I16(2, m.y_mps2, 0.01);
                   w.I16(4, m.z_mps2, 0.01);
                   w.Byte(7, m.count);
                 },
                 [&](const ImuGyro& m) {
                   w.I16(0, m.x_radps, 0.01 * kDegToRad);
                   w.I16(2, m.y_radps, 0.01 * kDegToRad);
                   w.I16(4, m.z_radps, 0.01 * kDegToRad);
                   w.Byte(7, m.count);
                 },
                 [&](const ImuEuler& m) {
                   w.I16(0, m.yaw_rad, 0.01 * kDegToRad);
                   w.I16(2, m.pitch_rad, 0.01 * kDegToRad);
                   w.I16(4, m.roll_rad, 0.01 * kDegToRad);
                   w.Byte(7, m.count);
                 },
                 [&](const BmsBasic& m) {
                   w.Byte(0, m.soc_pct);
                   w.Byte(1, m.soh_pct);
                   w.I16(2, m.voltage_v, 0.1);
                   w.I16(4, m.current_a, 0.1);
                   w.I16(6, m.temperature_c, 0.1);
                 },
                 [&](const BmsExtended& m) {
                   w.Byte(0, m.alarm1);
                   w.Byte(1, m.alarm2);
                   w.Byte(2, m.warning1);
                   w.Byte(3, m.warning2);
                 },
                 [&](const VersionRequest& m) { w.Byte(0, m.request); },
                 [&](const VersionResponse& m) {
                   w.RawU16(0, m.controller_hw);
                   w.RawU16(2, m.driver_hw);
                   w.RawU16(4, m.controller_sw);
                   w.RawU16(6, m.driver_sw);
                 },
                 [&](const VersionText& m) {
                   for (int i = 0; i < 8; ++i) w.Byte(i, static_cast<uint8_t>(m.text[i]));
                 },
                 [&](const SteeringNeutral& m) { w.Byte(0, m.request); },
                 [&](const SteeringNeutralReply& m) { w.Byte(0, m.result); },
                 [&](const ControlModeConfig& m) {
                   w.Byte(0, m.control_mode);
                   w.Byte(2, m.mecanum_request);
                 },
                 [&](const StateReset& m) { w.Byte(0, m.target); },
             },
             message);
  return w.Finish(IdOf(message));
}

}  // namespace limo
