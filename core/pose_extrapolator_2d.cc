#include "core/pose_extrapolator_2d.h"

#include <algorithm>
#include <cmath>

#include "core/check.h"

namespace core {
namespace {

constexpr double kNsToS = 1e-9;

double NormalizeAngle(double angle) { return std::remainder(angle, 2.0 * M_PI); }

// a^-1 * b
solvers::Pose2D Between(const solvers::Pose2D& a, const solvers::Pose2D& b) {
  const double c = std::cos(a.theta);
  const double s = std::sin(a.theta);
  const double dx = b.x - a.x;
  const double dy = b.y - a.y;
  return {c * dx + s * dy, -s * dx + c * dy, b.theta - a.theta};
}

// a * b
solvers::Pose2D Compose(const solvers::Pose2D& a, const solvers::Pose2D& b) {
  const double c = std::cos(a.theta);
  const double s = std::sin(a.theta);
  return {a.x + c * b.x - s * b.y, a.y + s * b.x + c * b.y, a.theta + b.theta};
}

solvers::Pose2D FromSample(const OdometrySample& sample) {
  return {sample.x_m, sample.y_m, sample.heading_rad};
}

}  // namespace

std::string_view ValidatePoseExtrapolatorOptions2D(const PoseExtrapolatorOptions2D& options) {
  const auto& cv = options.constant_velocity;
  if (!(cv.pose_queue_duration >= 0.0 && cv.pose_queue_duration <= 60.0)) {
    return "pose_extrapolator.constant_velocity.pose_queue_duration must be in [0, 60] s";
  }
  if (!(cv.imu_gravity_time_constant > 0.0 && std::isfinite(cv.imu_gravity_time_constant))) {
    return "pose_extrapolator.constant_velocity.imu_gravity_time_constant must be positive";
  }
  return {};
}

PoseExtrapolator2D::PoseExtrapolator2D(const PoseExtrapolatorOptions2D& options)
    : options_(options),
      pose_queue_duration_ns_(
          static_cast<int64_t>(std::llround(options.constant_velocity.pose_queue_duration * 1e9))) {
  LIMO_CHECK(ValidatePoseExtrapolatorOptions2D(options).empty());
}

int64_t PoseExtrapolator2D::last_pose_time_ns() const {
  LIMO_CHECK(num_poses_ > 0);
  return pose_at(num_poses_ - 1).time_ns;
}

void PoseExtrapolator2D::AddPose(int64_t time_ns, const solvers::Pose2D& pose,
                                 double translation_information_ratio) {
  if (num_poses_ > 0 && time_ns < last_pose_time_ns()) {
    ++rejected_samples_;
    return;
  }
  if (EstimatesScale()) {
    // The step since the last pose at the scale in use so far, then the estimate.
    const bool covered = num_poses_ > 0 && OdometryReaches(last_pose_time_ns(), time_ns);
    if (covered && corrected_valid_) {
      solvers::Pose2D step = Between(OdometryPoseAt(last_pose_time_ns()), OdometryPoseAt(time_ns));
      step.x *= odometry_scale_;
      step.y *= odometry_scale_;
      corrected_odometry_ = Compose(corrected_odometry_, step);
    } else {
      solvers::Pose2D raw;
      const bool was_valid = corrected_valid_;
      corrected_valid_ = InterpolateOdometry(time_ns, &raw);
      if (corrected_valid_) corrected_odometry_ = raw;
      if (corrected_valid_ || was_valid) ++corrected_epoch_;
    }
    UpdateOdometryScale(time_ns, pose, translation_information_ratio);
  }
  if (num_poses_ == kMaxQueuedPoses) {
    pose_head_ = (pose_head_ + 1) % kMaxQueuedPoses;
    --num_poses_;
  }
  poses_[(pose_head_ + num_poses_) % kMaxQueuedPoses] = {time_ns, pose};
  ++num_poses_;
  TrimPoses();
  UpdatePoseVelocity();
  TrimOdometry();
}

void PoseExtrapolator2D::UpdateOdometryScale(int64_t time_ns, const solvers::Pose2D& pose,
                                             double ratio) {
  const double previous_ratio = last_ratio_;
  last_ratio_ = std::isfinite(ratio) ? ratio : 0.0;
  if (num_poses_ == 0 || num_odometry_ < 2 || previous_ratio < kScaleMinInformationRatio ||
      last_ratio_ < kScaleMinInformationRatio) {
    return;
  }
  const TimedPose& last = pose_at(num_poses_ - 1);
  if (time_ns <= last.time_ns || !OdometryReaches(last.time_ns, time_ns)) return;
  const solvers::Pose2D m = Between(last.pose, pose);
  const solvers::Pose2D o = Between(OdometryPoseAt(last.time_ns), OdometryPoseAt(time_ns));
  const double distance = std::hypot(o.x, o.y);
  if (!std::isfinite(distance) || distance <= 0.0) return;
  const double fade = std::exp(-distance / kScaleMemoryMetres);
  scale_mo_ = fade * scale_mo_ + (m.x * o.x + m.y * o.y);
  scale_oo_ = fade * scale_oo_ + (o.x * o.x + o.y * o.y);
  scale_metres_ = fade * scale_metres_ + distance;
  if (scale_metres_ >= kScaleMinMetres && scale_oo_ > 0.0) {
    odometry_scale_ = std::clamp(scale_mo_ / scale_oo_, kMinOdometryScale, kMaxOdometryScale);
  }
}

bool PoseExtrapolator2D::OdometryReaches(int64_t from_ns, int64_t to_ns) const {
  return num_odometry_ >= 2 && from_ns >= odom_at(0).time_ns &&
         to_ns - odom_at(num_odometry_ - 1).time_ns <= kMaxCorrectedExtrapolationNs;
}

void PoseExtrapolator2D::TrimPoses() {
  const int64_t newest = last_pose_time_ns();
  while (num_poses_ > 2 && pose_at(1).time_ns <= newest - pose_queue_duration_ns_) {
    pose_head_ = (pose_head_ + 1) % kMaxQueuedPoses;
    --num_poses_;
  }
}

void PoseExtrapolator2D::UpdatePoseVelocity() {
  if (num_poses_ < 2) return;
  const TimedPose& oldest = pose_at(0);
  const TimedPose& newest = pose_at(num_poses_ - 1);
  const int64_t dt_ns = newest.time_ns - oldest.time_ns;
  if (dt_ns <= 0 || dt_ns < pose_queue_duration_ns_) return;
  const double dt = static_cast<double>(dt_ns) * kNsToS;
  pose_linear_velocity_ =
      Eigen::Vector2d((newest.pose.x - oldest.pose.x) / dt, (newest.pose.y - oldest.pose.y) / dt);
  pose_angular_velocity_ = NormalizeAngle(newest.pose.theta - oldest.pose.theta) / dt;
}

void PoseExtrapolator2D::TrimOdometry() {
  if (num_poses_ == 0) return;
  const int64_t last_pose = last_pose_time_ns();
  while (num_odometry_ > 2 && odom_at(1).time_ns <= last_pose) {
    odom_head_ = (odom_head_ + 1) % kMaxQueuedOdometry;
    --num_odometry_;
  }
}

void PoseExtrapolator2D::AddOdometry(const OdometrySample& sample) {
  if (num_odometry_ > 0 && sample.time_ns < odom_at(num_odometry_ - 1).time_ns) {
    ++rejected_samples_;
    return;
  }
  if (!std::isfinite(sample.x_m) || !std::isfinite(sample.y_m) ||
      !std::isfinite(sample.heading_rad)) {
    ++rejected_samples_;
    return;
  }
  if (num_odometry_ == kMaxQueuedOdometry) {
    odom_head_ = (odom_head_ + 1) % kMaxQueuedOdometry;
    --num_odometry_;
  }
  odometry_[(odom_head_ + num_odometry_) % kMaxQueuedOdometry] = sample;
  ++num_odometry_;
  TrimOdometry();
  if (num_odometry_ < 2) return;
  // Cartographer's AddOdometryData: velocities from the oldest and newest kept samples.
  const OdometrySample& oldest = odom_at(0);
  const OdometrySample& newest = odom_at(num_odometry_ - 1);
  const int64_t dt_ns = oldest.time_ns - newest.time_ns;
  if (dt_ns == 0) return;
  const double dt = static_cast<double>(dt_ns) * kNsToS;
  const solvers::Pose2D delta = Between(FromSample(newest), FromSample(oldest));
  odometry_angular_velocity_ = NormalizeAngle(delta.theta) / dt;
  have_odometry_velocity_ = true;
  const Eigen::Vector2d velocity_in_tracking(delta.x / dt, delta.y / dt);
  if (num_poses_ == 0) {
    odometry_linear_velocity_ = velocity_in_tracking;
    return;
  }
  const TimedPose& last = pose_at(num_poses_ - 1);
  const double ahead_s =
      std::max<double>(0.0, static_cast<double>(newest.time_ns - last.time_ns) * kNsToS);
  const double heading = last.pose.theta + ahead_s * YawRate();
  const double c = std::cos(heading);
  const double s = std::sin(heading);
  odometry_linear_velocity_ =
      Eigen::Vector2d(c * velocity_in_tracking.x() - s * velocity_in_tracking.y(),
                      s * velocity_in_tracking.x() + c * velocity_in_tracking.y());
}

void PoseExtrapolator2D::AddImu(const ImuSample& sample) {
  if (!std::isfinite(sample.angular_velocity_radps[2])) {
    ++rejected_samples_;
    return;
  }
  imu_yaw_rate_ = sample.angular_velocity_radps[2];
}

double PoseExtrapolator2D::YawRate() const {
  if (imu_yaw_rate_.has_value()) return *imu_yaw_rate_;
  if (have_odometry_velocity_) return odometry_angular_velocity_;
  return pose_angular_velocity_;
}

solvers::Pose2D PoseExtrapolator2D::OdometryPoseAt(int64_t time_ns) const {
  LIMO_CHECK(num_odometry_ >= 2);
  int hi = 1;
  while (hi < num_odometry_ - 1 && odom_at(hi).time_ns < time_ns) ++hi;
  int lo = hi - 1;
  if (time_ns > odom_at(hi).time_ns) {
    // Beyond the newest: along the last kMinExtrapolationBaselineNs (or all that is kept).
    while (lo > 0 && odom_at(hi).time_ns - odom_at(lo).time_ns < kMinExtrapolationBaselineNs) {
      --lo;
    }
  } else if (time_ns < odom_at(lo).time_ns) {
    // Before the oldest: along the first kMinExtrapolationBaselineNs.
    while (hi < num_odometry_ - 1 &&
           odom_at(hi).time_ns - odom_at(lo).time_ns < kMinExtrapolationBaselineNs) {
      ++hi;
    }
  }
  const OdometrySample& a = odom_at(lo);
  const OdometrySample& b = odom_at(hi);
  const solvers::Pose2D pa = FromSample(a);
  if (b.time_ns == a.time_ns) return FromSample(b);
  const double f =
      static_cast<double>(time_ns - a.time_ns) / static_cast<double>(b.time_ns - a.time_ns);
  const solvers::Pose2D delta = Between(pa, FromSample(b));
  // Interpolates (0 <= f <= 1) or extrapolates along the motion between a and b, in a's frame.
  const solvers::Pose2D step{f * delta.x, f * delta.y, f * NormalizeAngle(delta.theta)};
  return Compose(pa, step);
}

bool PoseExtrapolator2D::InterpolateOdometry(int64_t time_ns, solvers::Pose2D* pose) const {
  if (num_odometry_ < 2 || time_ns < odom_at(0).time_ns ||
      time_ns > odom_at(num_odometry_ - 1).time_ns) {
    return false;
  }
  *pose = OdometryPoseAt(time_ns);
  return true;
}

bool PoseExtrapolator2D::CorrectedOdometry(solvers::Pose2D* pose) const {
  if (num_poses_ == 0) return false;
  if (!EstimatesScale()) return InterpolateOdometry(last_pose_time_ns(), pose);
  if (!corrected_valid_) return false;
  *pose = corrected_odometry_;
  return true;
}

solvers::Pose2D PoseExtrapolator2D::ExtrapolatePose(int64_t time_ns) const {
  LIMO_CHECK(num_poses_ > 0);
  const TimedPose& last = pose_at(num_poses_ - 1);
  const int64_t t = std::max(time_ns, last.time_ns);
  if (options_.integrate_odometry && num_odometry_ >= 2) {
    solvers::Pose2D delta = Between(OdometryPoseAt(last.time_ns), OdometryPoseAt(t));
    delta.x *= odometry_scale_;
    delta.y *= odometry_scale_;
    solvers::Pose2D pose = Compose(last.pose, delta);
    if (imu_yaw_rate_.has_value()) {
      pose.theta =
          last.pose.theta + static_cast<double>(t - last.time_ns) * kNsToS * *imu_yaw_rate_;
    }
    return pose;
  }
  const double dt = static_cast<double>(t - last.time_ns) * kNsToS;
  const Eigen::Vector2d& v =
      have_odometry_velocity_ ? odometry_linear_velocity_ : pose_linear_velocity_;
  return {last.pose.x + dt * v.x(), last.pose.y + dt * v.y(), last.pose.theta + dt * YawRate()};
}

}  // namespace core
