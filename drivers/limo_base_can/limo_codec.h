#ifndef LIMO_DRIVERS_LIMO_BASE_CAN_LIMO_CODEC_H_
#define LIMO_DRIVERS_LIMO_BASE_CAN_LIMO_CODEC_H_

// The AgileX protocol v2 payload codec of the LIMO base (docs/reference/limo_can_protocol.md
// §2): one struct per message, Encode() into a hal::CanFrame and Decode() back. Pure code,
// no I/O.
//
// Wire rules: 11-bit standard ids, 8 data bytes, big-endian two's-complement fields. Encode
// rounds to nearest and saturates to the field's range; it refuses non-finite values
// (returns std::nullopt). Decode refuses unknown ids, frames whose DLC is not 8, and
// extended, remote or error frames, each with its own status, so callers can count them.
//
// Units in the structs are SI (m, m/s, rad, rad/s, V, A, m/s^2); the wire's deg, deg/s, RPM
// and 0.1 units are converted here. Temperatures stay in degrees Celsius.
//
// Threads: any (no state). Allocates: never.

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>
#include <variant>

#include "hal/can_bus.h"

namespace limo {

// Message identifiers (§2.1).
inline constexpr uint32_t kIdMotionCommand = 0x111;
inline constexpr uint32_t kIdLightCommand = 0x121;
inline constexpr uint32_t kIdSetMotionMode = 0x141;
inline constexpr uint32_t kIdSystemState = 0x211;
inline constexpr uint32_t kIdMotionState = 0x221;
inline constexpr uint32_t kIdLightState = 0x231;
inline constexpr uint32_t kIdActuatorHighSpeed1 = 0x251;  // ..0x254, one per motor
inline constexpr uint32_t kIdActuatorLowSpeed1 = 0x261;   // ..0x264, one per motor
inline constexpr uint32_t kIdMotionModeState = 0x291;
inline constexpr uint32_t kIdWheelOdometry = 0x311;
inline constexpr uint32_t kIdImuAccel = 0x321;
inline constexpr uint32_t kIdImuGyro = 0x322;
inline constexpr uint32_t kIdImuEuler = 0x323;
inline constexpr uint32_t kIdBmsBasic = 0x361;
inline constexpr uint32_t kIdBmsExtended = 0x362;
inline constexpr uint32_t kIdVersionRequest = 0x411;
inline constexpr uint32_t kIdVersionResponse = 0x41A;
inline constexpr uint32_t kIdVersionText = 0x4A1;  // the SDK's response id (§2.12)
inline constexpr uint32_t kIdControlMode = 0x421;
inline constexpr uint32_t kIdSteeringNeutral = 0x431;
inline constexpr uint32_t kIdSteeringNeutralReply = 0x43A;
inline constexpr uint32_t kIdStateReset = 0x441;
inline constexpr int kActuatorCount = 4;
inline constexpr uint8_t kPayloadSize = 8;

// 0x211 D1 and 0x421 D0.
enum class ControlMode : uint8_t {
  kStandby = 0x00,
  kCommand = 0x01,  // "CAN command mode"; the LIMO uses it over its UART too
  kSerial = 0x02,
  kRemote = 0x03,  // the radio remote has control
};
// 0x211 D6 (LIMO-specific).
enum class MotionMode : uint8_t {
  kFourWheelDiff = 0x00,
  kAckermann = 0x01,
  kMecanum = 0x02,
  kUnknown = 0xFF,  // host-side only: no 0x211 seen yet
};
// 0x211 D0.
enum class VehicleState : uint8_t { kNormal = 0x00, kEmergencyStop = 0x01, kException = 0x02 };

// Names for logs and JSON ("standby", "command", ...); unlisted values give "unknown".
[[nodiscard]] std::string_view ToString(ControlMode mode);
[[nodiscard]] std::string_view ToString(MotionMode mode);
[[nodiscard]] std::string_view ToString(VehicleState state);

// 0x211 error-code bits (D4 high, D5 low), §2.4.
inline constexpr uint16_t kErrorBatteryUnderVoltageFault = 0x0001;
inline constexpr uint16_t kErrorBatteryUnderVoltageWarning = 0x0002;
inline constexpr uint16_t kErrorRemoteLinkLost = 0x0004;
inline constexpr uint16_t kErrorMotorDriver1 = 0x0008;
inline constexpr uint16_t kErrorMotorDriver2 = 0x0010;
inline constexpr uint16_t kErrorMotorDriver3 = 0x0020;
inline constexpr uint16_t kErrorMotorDriver4 = 0x0040;
inline constexpr uint16_t kErrorSteeringEncoder = 0x0080;
inline constexpr uint16_t kErrorDriveStatus = 0x0100;
inline constexpr uint16_t kErrorHostCommunication = 0x0200;
inline constexpr int kErrorBitCount = 16;

// The name of one error bit (`bit` 0..15): "battery_under_voltage_fault", ...; bits the
// reference does not define give "reserved_bit_<n>".
[[nodiscard]] std::string_view ErrorBitName(int bit);

// Calls f(std::string_view name) for each set bit of `code`, lowest bit first.
template <typename F>
void ForEachErrorName(uint16_t code, F&& f) {
  for (int bit = 0; bit < kErrorBitCount; ++bit) {
    if ((code >> bit) & 1u) f(ErrorBitName(bit));
  }
}

// 0x111, H->B. Steering is the firmware's raw steering quantity (0.001 units on the wire;
// see §2.2: its scale is unconfirmed, Ackermann mode only).
struct MotionCommand {
  double linear_mps = 0.0;
  double angular_radps = 0.0;  // + counter-clockwise
  double lateral_mps = 0.0;    // + left, mecanum only
  double steering = 0.0;       // raw firmware units (wire value / 1000)
};

// 0x121, H->B (sibling spec).
struct LightCommand {
  bool enable = false;
  uint8_t front_mode = 0;  // 0 off, 1 on, 2 breathing, 3 custom
  uint8_t front_brightness_pct = 0;
  uint8_t rear_mode = 0;
  uint8_t rear_brightness_pct = 0;
  uint8_t count = 0;
};

// 0x141, H->B (Ranger): D0 the requested mode.
struct SetMotionMode {
  uint8_t mode = 0;
};

// 0x211, B->H.
struct SystemState {
  uint8_t vehicle_state = 0;  // VehicleState values
  uint8_t control_mode = 0;   // ControlMode values
  double battery_v = 0.0;     // 0.1 V on the wire
  uint16_t error_code = 0;
  uint8_t motion_mode = 0;  // MotionMode values
  uint8_t count = 0;
};

// 0x221, B->H: same layout and scaling as 0x111.
struct MotionState {
  double linear_mps = 0.0;
  double angular_radps = 0.0;
  double lateral_mps = 0.0;
  double steering = 0.0;
};

// 0x231, B->H (sibling spec): D0 whether lights follow commands, then the modes.
struct LightState {
  bool enable = false;
  uint8_t front_mode = 0;
  uint8_t front_brightness_pct = 0;
  uint8_t rear_mode = 0;
  uint8_t rear_brightness_pct = 0;
  uint8_t count = 0;
};

// 0x251..0x254, B->H.
struct ActuatorHighSpeed {
  int motor = 0;                // 0..3 (id - 0x251)
  double speed_radps = 0.0;     // RPM on the wire
  double current_a = 0.0;       // 0.1 A on the wire
  int32_t position_pulses = 0;  // accumulated encoder pulses
};

// 0x261..0x264, B->H.
struct ActuatorLowSpeed {
  int motor = 0;  // 0..3 (id - 0x261)
  double driver_voltage_v = 0.0;
  double driver_temperature_c = 0.0;
  double motor_temperature_c = 0.0;
  uint8_t driver_state = 0;  // bit field, §2.7
};

// 0x291, B->H (Ranger).
struct MotionModeState {
  uint8_t mode = 0;
  bool changing = false;
};

// 0x311, B->H: accumulated wheel distances (mm on the wire).
struct WheelOdometry {
  double left_m = 0.0;
  double right_m = 0.0;
};

// 0x321, B->H (0.01 m/s^2 on the wire, gravity included).
struct ImuAccel {
  double x_mps2 = 0.0;
  double y_mps2 = 0.0;
  double z_mps2 = 0.0;
  uint8_t count = 0;
};

// 0x322, B->H (0.01 deg/s on the wire).
struct ImuGyro {
  double x_radps = 0.0;
  double y_radps = 0.0;
  double z_radps = 0.0;
  uint8_t count = 0;
};

// 0x323, B->H (0.01 deg on the wire; order yaw, pitch, roll).
struct ImuEuler {
  double yaw_rad = 0.0;
  double pitch_rad = 0.0;
  double roll_rad = 0.0;
  uint8_t count = 0;
};

// 0x361, B->H (sibling spec).
struct BmsBasic {
  uint8_t soc_pct = 0;
  uint8_t soh_pct = 0;
  double voltage_v = 0.0;
  double current_a = 0.0;
  double temperature_c = 0.0;
};

// 0x362, B->H (sibling spec).
struct BmsExtended {
  uint8_t alarm1 = 0;
  uint8_t alarm2 = 0;
  uint8_t warning1 = 0;
  uint8_t warning2 = 0;
};

// 0x411, H->B: D0 = 0x01.
struct VersionRequest {
  uint8_t request = 0x01;
};

// 0x41A, B->H (SCOUT manual layout): high byte major, low byte minor.
struct VersionResponse {
  uint16_t controller_hw = 0;
  uint16_t driver_hw = 0;
  uint16_t controller_sw = 0;
  uint16_t driver_sw = 0;
};

// 0x4A1, B->H (ugv_sdk): 8 bytes of ASCII version text per frame, to be concatenated.
struct VersionText {
  std::array<char, 8> text{};
};

// 0x431, H->B (Hunter): set the steering neutral; D0 the request code (0xAA sheet, 0xEE SDK).
struct SteeringNeutral {
  uint8_t request = 0xEE;
};

// 0x43A, B->H (Hunter): D0 0xEE success, 0xFF failure.
struct SteeringNeutralReply {
  uint8_t result = 0;
};

// 0x421, H->B.
struct ControlModeConfig {
  uint8_t control_mode = static_cast<uint8_t>(ControlMode::kCommand);
  uint8_t mecanum_request = 0;  // D2: 0x01 asks for mecanum mode (LIMO extension)
};

// 0x441, H->B: 0x00 clears all faults, 0x01..0x04 those of one motor.
struct StateReset {
  uint8_t target = 0;
};

using Message =
    std::variant<MotionCommand, LightCommand, SetMotionMode, SystemState, MotionState, LightState,
                 ActuatorHighSpeed, ActuatorLowSpeed, MotionModeState, WheelOdometry, ImuAccel,
                 ImuGyro, ImuEuler, BmsBasic, BmsExtended, VersionRequest, VersionResponse,
                 VersionText, SteeringNeutral, SteeringNeutralReply, ControlModeConfig, StateReset>;

enum class DecodeStatus : uint8_t {
  kOk,
  kUnknownId,    // a standard frame whose id the codec does not know
  kWrongLength,  // a known id with a DLC other than 8
  kNotStandard,  // an extended, remote or error frame
};
[[nodiscard]] std::string_view ToString(DecodeStatus s);

struct DecodeResult {
  DecodeStatus status = DecodeStatus::kUnknownId;
  Message message;  // meaningful only when status == kOk
};

// True for every id Decode() knows.
[[nodiscard]] bool IsKnownId(uint32_t id);
// "motion_command", "system_state", ...; "unknown" for ids the codec does not know.
[[nodiscard]] std::string_view MessageName(uint32_t id);

[[nodiscard]] DecodeResult Decode(const hal::CanFrame& frame);
// The frame (standard id, DLC 8, timestamp 0) or std::nullopt when a value is not finite
// or a motor index is outside 0..3.
[[nodiscard]] std::optional<hal::CanFrame> Encode(const Message& message);
// The id a message is sent with (the motor index picks the actuator ids).
[[nodiscard]] uint32_t IdOf(const Message& message);

// Field helpers, exposed for the base model's tests and the decoder tools.
// Round to nearest and saturate; NaN gives std::nullopt.
[[nodiscard]] std::optional<int16_t> ScaleToI16(double value, double units_per_lsb);
[[nodiscard]] std::optional<uint16_t> ScaleToU16(double value, double units_per_lsb);
[[nodiscard]] std::optional<int32_t> ScaleToI32(double value, double units_per_lsb);

}  // namespace limo

#endif  // LIMO_DRIVERS_LIMO_BASE_CAN_LIMO_CODEC_H_
