#ifndef LIMO_CORE_POSE_EXTRAPOLATOR_2D_H_
#define LIMO_CORE_POSE_EXTRAPOLATOR_2D_H_

// core::PoseExtrapolator2D: Cartographer's constant-velocity PoseExtrapolator
// (mapping/pose_extrapolator.cc; reference cartographer_2d.md section 4.6) restricted to the
// plane, where the gravity alignment is the identity.
//
// It keeps the scan-matched poses of the last pose_queue_duration (at least two), the
// odometry samples since just before the last pose, and the gyro's yaw rate when an IMU
// feeds it. ExtrapolatePose(t) moves the last pose forward to t:
//   * translation: Cartographer's rule, the last pose plus (t - t_last) times the odometry
//     velocity (from the oldest and newest kept odometry samples, rotated into the local
//     frame) when two odometry samples exist, else the velocity of the pose queue;
//   * rotation: the last angle plus (t - t_last) times the yaw rate: the gyro's when IMU
//     samples came, else the odometry's, else the pose queue's.
// With `integrate_odometry` (ours, on by default; off in Cartographer), the motion between t_last
// and t is instead the odometry's own pose change between those times (interpolated between
// samples, extrapolated at the newest samples' velocity beyond them), which follows a turning robot
// more closely than a constant velocity.
//
// With `estimate_odometry_scale` as well (ours), that pose change's translation is scaled by
// an estimate of the odometry's scale error, learnt online where the scans hold the
// translation: over every pair of consecutive poses both matched with a translation
// information ratio of at least kScaleMinInformationRatio (a room, a corridor's end: not a
// corridor, where the odometry itself decides), scale = sum(m . o) / sum(o . o) of the matched
// displacements m and the odometry's o over the same interval, with a memory of
// kScaleMemoryMetres of such travel (older pairs fade exponentially with the distance), used
// once kScaleMinMetres of it were seen and kept within [kMinOdometryScale,
// kMaxOdometryScale]. A systematic wheel slip of a few percent otherwise lengthens or
// shortens every corridor the lidar cannot see the ends of by as much, and closing a loop
// made of such corridors cannot see it. InterpolateOdometry hands out the odometry's own
// poses; CorrectedOdometry the odometry with every step between added poses scaled by the
// estimate in use then (for the pose graph's odometry constraints).
//
// Units: nanoseconds of the monotonic clock, metres, radians (angles not wrapped). Owns
// fixed-capacity queues (kMaxQueuedPoses, kMaxQueuedOdometry; the oldest entries are dropped
// when full). Not thread safe. Allocates: never.

#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

#include "core/odometry_sample.h"
#include "solvers/scan_match_problem.h"

namespace core {

// trajectory_builder_2d.pose_extrapolator.* (the constant_velocity type, the only one in 2D).
struct PoseExtrapolatorOptions2D {
  struct ConstantVelocity {
    double imu_gravity_time_constant = 10.0;  // parsed for compatibility; no effect in 2D
    double pose_queue_duration = 0.001;       // seconds
  } constant_velocity;
  // Ours: move by the odometry's own pose change rather than its velocity. On by default,
  // for the LIMO's wheel odometry (its base starts, stops and turns in place); false is
  // Cartographer's behaviour (config/freiburg.toml and config/revo_lds.toml keep it).
  bool integrate_odometry = true;
  // Ours: with integrate_odometry, scale that change by the odometry's learnt scale error
  // (without integrate_odometry it has no effect).
  bool estimate_odometry_scale = true;
};

[[nodiscard]] std::string_view ValidatePoseExtrapolatorOptions2D(
    const PoseExtrapolatorOptions2D& options);

class PoseExtrapolator2D {
 public:
  static constexpr int kMaxQueuedPoses = 64;
  static constexpr int kMaxQueuedOdometry = 256;
  // The odometry scale estimate (estimate_odometry_scale); the ratio is a room's
  // (PoseGraph2DTest.TranslationInformationRatioTellsACorridorFromARoom: a corridor below
  // 0.02, a closed room above 0.2).
  static constexpr double kScaleMinInformationRatio = 0.2;
  static constexpr double kScaleMemoryMetres = 100.0;
  static constexpr double kScaleMinMetres = 5.0;
  static constexpr double kMinOdometryScale = 0.8;
  static constexpr double kMaxOdometryScale = 1.25;
  // The corrected odometry extrapolates its newest sample by at most this (five periods of
  // odometry at 50 Hz, the chassis frames' nominal rate); a longer gap restarts it (a new
  // epoch).
  static constexpr int64_t kMaxCorrectedExtrapolationNs = 100'000'000;
  // One period of the chassis' motion-state frames (50 Hz): the shortest span a rate is
  // taken over when extrapolating the odometry (OdometryPoseAt).
  static constexpr int64_t kMinExtrapolationBaselineNs = 20'000'000;

  explicit PoseExtrapolator2D(const PoseExtrapolatorOptions2D& options);

  bool initialized() const { return num_poses_ > 0; }
  // Time of the last pose added; only when initialized().
  int64_t last_pose_time_ns() const;

  // A scan-matched (or initial) pose at `time_ns`, which must not be before the last one
  // (earlier poses are ignored and counted in rejected_samples()).
  void AddPose(int64_t time_ns, const solvers::Pose2D& pose) { AddPose(time_ns, pose, 0.0); }
  // The same for a matched pose whose scan had this translation information ratio (for the
  // odometry scale estimate; 0: not informative).
  void AddPose(int64_t time_ns, const solvers::Pose2D& pose, double translation_information_ratio);
  // Samples older than the newest one already added are ignored and counted.
  void AddOdometry(const OdometrySample& sample);
  void AddImu(const ImuSample& sample);

  // The pose at `time_ns`; only when initialized(). Times before the last pose are
  // extrapolated from the last pose as if they were at it (Cartographer CHECKs instead).
  solvers::Pose2D ExtrapolatePose(int64_t time_ns) const;

  uint64_t rejected_samples() const { return rejected_samples_; }
  // At the last added pose's time: the odometry pose with every step between added poses
  // scaled by the scale estimate in use then (the odometry's own pose without
  // estimate_odometry_scale). False when the odometry does not cover that time.
  bool CorrectedOdometry(solvers::Pose2D* pose) const;
  // Incremented whenever the corrected odometry starts again from the odometry's own pose
  // (at the first pose, and after a gap in the odometry's samples: they no longer reach back
  // to the last pose, or the newest is more than kMaxCorrectedExtrapolationNs old):
  // corrected poses of different epochs are in different frames and must not be compared.
  uint64_t corrected_odometry_epoch() const { return corrected_epoch_; }
  // estimate_odometry_scale takes effect with integrate_odometry only.
  bool EstimatesScale() const {
    return options_.integrate_odometry && options_.estimate_odometry_scale;
  }
  // The odometry scale in use (1 until estimated) and the informative travel it rests on.
  double odometry_scale() const { return odometry_scale_; }
  double odometry_scale_metres() const { return scale_metres_; }

  // The odometry pose (its own frame) at `time_ns`, interpolated between the kept samples
  // around it; false when they do not cover the time (fewer than two, or outside them).
  bool InterpolateOdometry(int64_t time_ns, solvers::Pose2D* pose) const;

 private:
  struct TimedPose {
    int64_t time_ns = 0;
    solvers::Pose2D pose;
  };
  const TimedPose& pose_at(int i) const { return poses_[(pose_head_ + i) % kMaxQueuedPoses]; }
  const OdometrySample& odom_at(int i) const {
    return odometry_[(odom_head_ + i) % kMaxQueuedOdometry];
  }
  void TrimPoses();
  void TrimOdometry();
  // The odometry covers [from_ns, to_ns] as the corrected odometry's steps and the scale
  // estimate need it: back to from_ns, and to_ns at most kMaxCorrectedExtrapolationNs beyond
  // its newest sample (in real time a scan is newer than the wheels' last report).
  bool OdometryReaches(int64_t from_ns, int64_t to_ns) const;
  void UpdatePoseVelocity();
  double YawRate() const;
  // The odometry pose at `time_ns`: interpolated between the samples around `time_ns`; outside them
  // extrapolated along the motion between the outermost sample and the next one at least
  // kMinExtrapolationBaselineNs from it (two sources' samples can be microseconds apart: their
  // difference is no rate).
  solvers::Pose2D OdometryPoseAt(int64_t time_ns) const;

  const PoseExtrapolatorOptions2D options_;
  const int64_t pose_queue_duration_ns_;
  std::array<TimedPose, kMaxQueuedPoses> poses_{};
  int pose_head_ = 0;
  int num_poses_ = 0;
  std::array<OdometrySample, kMaxQueuedOdometry> odometry_{};
  int odom_head_ = 0;
  int num_odometry_ = 0;
  Eigen::Vector2d pose_linear_velocity_ = Eigen::Vector2d::Zero();  // local frame
  double pose_angular_velocity_ = 0.0;
  bool have_odometry_velocity_ = false;
  Eigen::Vector2d odometry_linear_velocity_ = Eigen::Vector2d::Zero();  // local frame
  double odometry_angular_velocity_ = 0.0;
  std::optional<double> imu_yaw_rate_;
  uint64_t rejected_samples_ = 0;
  // The odometry scale estimate.
  void UpdateOdometryScale(int64_t time_ns, const solvers::Pose2D& pose, double ratio);
  double last_ratio_ = 0.0;  // of the last pose added
  double scale_mo_ = 0.0;    // sum of m . o, faded
  double scale_oo_ = 0.0;    // sum of o . o, faded
  double scale_metres_ = 0.0;
  double odometry_scale_ = 1.0;
  // The corrected odometry at the last pose's time, and whether it has a start yet.
  solvers::Pose2D corrected_odometry_;
  bool corrected_valid_ = false;
  uint64_t corrected_epoch_ = 0;
};

}  // namespace core

#endif  // LIMO_CORE_POSE_EXTRAPOLATOR_2D_H_
