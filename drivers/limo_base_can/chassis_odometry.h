#ifndef LIMO_DRIVERS_LIMO_BASE_CAN_CHASSIS_ODOMETRY_H_
#define LIMO_DRIVERS_LIMO_BASE_CAN_CHASSIS_ODOMETRY_H_

// limo::ChassisOdometry: dead reckoning of the LIMO base from its feedback frames
// (docs/reference/limo_can_protocol.md §4), into core::OdometrySample.
//
// Distance: from the accumulated wheel distances of 0x311, Δs = (ΔL + ΔR) / 2, when the base
// sends them; else from the 0x221 velocities integrated (trapezoid) over the real intervals
// between the frames' receive times. Heading: integrated from the 0x221 angular velocity or
// from the gyro z of 0x322 (minus a bias learnt while the wheels stand still), never from
// the dead-banded IMU yaw the vendor driver uses (§4.3, §5). Each step moves along the
// heading at the step's midpoint. The sources are options; kAuto picks the best present:
// wheel distances over velocities, gyro over angular velocity, a source counting as present
// while its frames are younger than `source_timeout_ns`.
//
// Units: metres, radians, seconds; times in monotonic nanoseconds (frame receive stamps).
// Threads: one thread (the chassis owns it under its lock). Allocates: never.

#include <cstdint>
#include <optional>
#include <string_view>

#include "core/odometry_sample.h"
#include "drivers/limo_base_can/limo_codec.h"

namespace limo {

enum class OdometrySource : uint8_t { kAuto, kWheelDistance, kMotionState };
enum class HeadingSource : uint8_t { kAuto, kAngularVelocity, kGyro };
[[nodiscard]] std::string_view ToString(OdometrySource s);
[[nodiscard]] std::string_view ToString(HeadingSource s);

struct ChassisOdometryOptions {
  OdometrySource distance_source = OdometrySource::kAuto;
  HeadingSource heading_source = HeadingSource::kAuto;
  int64_t source_timeout_ns = 200'000'000;
  // Intervals longer than this are not integrated (a gap in the feedback): the integration
  // restarts from the next frame.
  int64_t max_interval_ns = 500'000'000;
  // Gyro bias: averaged over gyro frames while the base reports zero velocity.
  bool estimate_gyro_bias = true;
  int bias_window = 200;  // frames; the average becomes an exponential one after this
  // Plausibility: the UART checksum does not cover the id, so a corrupted id byte can turn
  // one message into another. Frames beyond these limits are dropped and counted, unless
  // `outlier_run` of them come in a row (then the new values are taken as real).
  double max_plausible_speed_mps = 3.0;    // 0x221 velocities and 0x311 steps
  double max_plausible_rate_radps = 10.0;  // 0x221 angular velocity and gyro z
  double max_gyro_jump_radps = 0.5;        // between consecutive gyro frames (50 rad/s^2)
  int outlier_run = 3;
};

struct ChassisOdometryCounters {
  uint64_t motion_states = 0;
  uint64_t wheel_odometry = 0;
  uint64_t gyro = 0;
  uint64_t gaps = 0;             // intervals over max_interval_ns (not integrated)
  uint64_t out_of_order = 0;     // frames older than the previous one of their kind
  uint64_t source_switches = 0;  // the effective distance or heading source changed
  uint64_t implausible = 0;      // frames dropped by the plausibility limits
};

class ChassisOdometry {
 public:
  explicit ChassisOdometry(const ChassisOdometryOptions& options);

  // Each returns true when the pose changed.
  bool OnMotionState(const MotionState& m, int64_t time_ns);
  bool OnWheelOdometry(const WheelOdometry& w, int64_t time_ns);
  bool OnGyro(const ImuGyro& g, int64_t time_ns);

  // The pose and velocities as of the last frame; std::nullopt before any motion frame.
  [[nodiscard]] std::optional<core::OdometrySample> sample() const;
  [[nodiscard]] double gyro_bias_radps() const { return gyro_bias_; }
  [[nodiscard]] bool using_wheel_distance(int64_t now_ns) const;
  [[nodiscard]] bool using_gyro(int64_t now_ns) const;
  [[nodiscard]] const ChassisOdometryCounters& counters() const { return counters_; }
  // Sets the pose (x, y, heading) and keeps the velocities and references.
  void ResetPose(double x_m, double y_m, double heading_rad);

 private:
  // Heading extrapolated to `time_ns` from the last heading update.
  [[nodiscard]] double HeadingAt(int64_t time_ns) const;
  void AdvanceHeading(double rate_prev, double rate_now, int64_t from_ns, int64_t to_ns);
  void Move(double ds, double dlateral, double heading_mid);
  // Counts and drops an implausible frame unless it is the outlier_run-th in a row.
  bool Plausible(bool plausible, int* run);

  const ChassisOdometryOptions options_;
  ChassisOdometryCounters counters_;

  double x_ = 0.0;
  double y_ = 0.0;
  double heading_ = 0.0;
  int64_t heading_time_ns_ = 0;  // time heading_ refers to
  double heading_rate_ = 0.0;    // the rate at heading_time_ns_ (for extrapolation)
  int64_t pose_time_ns_ = 0;
  bool have_pose_ = false;

  // 0x221.
  bool have_motion_ = false;
  int64_t motion_time_ns_ = 0;
  MotionState motion_;
  double motion_heading_ = 0.0;  // heading at motion_time_ns_ (for the midpoint)
  // 0x311.
  bool have_wheels_ = false;
  int64_t wheel_time_ns_ = 0;
  WheelOdometry wheels_;
  double wheel_heading_ = 0.0;
  bool wheels_moved_ = false;  // the last 0x311 step was non-zero
  double wheel_speed_ = 0.0;   // m/s over the last 0x311 step
  // 0x322.
  bool have_gyro_ = false;
  int64_t gyro_time_ns_ = 0;
  double gyro_rate_ = 0.0;  // bias removed
  double gyro_bias_ = 0.0;
  int bias_samples_ = 0;
  int motion_outliers_ = 0;  // consecutive implausible frames, per kind
  int wheel_outliers_ = 0;
  int gyro_outliers_ = 0;
  bool last_distance_wheels_ = false;
  bool last_heading_gyro_ = false;
};

}  // namespace limo

#endif  // LIMO_DRIVERS_LIMO_BASE_CAN_CHASSIS_ODOMETRY_H_
