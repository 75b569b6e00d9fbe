#ifndef LIMO_CORE_ODOMETRY_SAMPLE_H_
#define LIMO_CORE_ODOMETRY_SAMPLE_H_

// core::OdometrySample and core::ImuSample: the chassis' motion as drivers hand it to the
// SLAM core. Poses in the odometry frame (metres, radians, counter-clockwise), velocities
// in the robot frame, times in monotonic nanoseconds.
//
// Allocates: never.

#include <cstdint>

namespace core {

struct OdometrySample {
  int64_t time_ns = 0;
  double x_m = 0.0;
  double y_m = 0.0;
  double heading_rad = 0.0;
  double linear_velocity_mps = 0.0;   // forward
  double lateral_velocity_mps = 0.0;  // left (non-zero only in the omni and mecanum modes)
  double angular_velocity_radps = 0.0;
};

struct ImuSample {
  int64_t time_ns = 0;
  double angular_velocity_radps[3] = {0.0, 0.0, 0.0};    // x, y, z in the robot frame
  double linear_acceleration_mps2[3] = {0.0, 0.0, 0.0};  // x, y, z in the robot frame
};

}  // namespace core

#endif  // LIMO_CORE_ODOMETRY_SAMPLE_H_
