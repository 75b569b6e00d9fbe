#ifndef LIMO_CORE_CHASSIS_STATE_H_
#define LIMO_CORE_CHASSIS_STATE_H_

// core::ChassisState: what the chassis driver knows about the base, as the daemon reports
// it (battery, who has control, motion mode, faults, the deadman). Values in SI units,
// times in monotonic nanoseconds; the raw protocol codes are kept next to their meaning.
//
// Allocates: never.

#include <cstdint>

namespace core {

enum class ChassisControl : uint8_t {
  kUnknown,  // no system state received yet
  kStandby,  // the base accepts only a control-mode change
  kCommand,  // the host commands the base (CAN/UART command mode)
  kRemote,   // the radio remote (or the phone app) has control; host requests are refused
};

enum class ChassisMotionMode : uint8_t { kUnknown, kFourWheelDiff, kAckermann, kMecanum };

struct ChassisState {
  int64_t time_ns = 0;               // when this state was assembled
  int64_t system_state_time_ns = 0;  // receive time of the last system-state frame, 0 if none
  bool link_ok = false;              // system and motion state frames are arriving in time
  double battery_v = 0.0;
  ChassisControl control = ChassisControl::kUnknown;
  uint8_t control_mode_code = 0xFF;  // the raw protocol value, 0xFF before the first frame
  ChassisMotionMode motion_mode = ChassisMotionMode::kUnknown;
  uint8_t vehicle_state_code = 0;  // 0 normal, 1 emergency stop, 2 exception
  uint16_t error_bits = 0;         // the protocol's error bit field; names via the driver
  bool deadman_active = false;     // no fresh velocity request: zero is being commanded
  // The velocity the last command frame carried.
  double commanded_linear_mps = 0.0;
  double commanded_angular_radps = 0.0;
  double commanded_lateral_mps = 0.0;
  int64_t last_command_time_ns = 0;  // when it was sent, 0 if never
};

}  // namespace core

#endif  // LIMO_CORE_CHASSIS_STATE_H_
