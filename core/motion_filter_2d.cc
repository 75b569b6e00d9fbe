#include "core/motion_filter_2d.h"

#include <cmath>

#include "core/check.h"

namespace core {
namespace {

// Cartographer's transform::GetAngle: 2 atan2(|q.vec|, |q.w|), in [0, pi].
double RotationAngle(const Eigen::Quaterniond& q) {
  return 2.0 * std::atan2(q.vec().norm(), std::abs(q.w()));
}

}  // namespace

std::string_view ValidateMotionFilterOptions(const MotionFilterOptions& options) {
  if (!(options.max_time_seconds >= 0.0 && options.max_time_seconds < 1e9)) {
    return "motion_filter max_time_seconds must be in [0, 1e9)";
  }
  if (!(options.max_distance_meters >= 0.0 && std::isfinite(options.max_distance_meters))) {
    return "motion_filter max_distance_meters must be a non-negative number";
  }
  if (!(options.max_angle_radians >= 0.0 && std::isfinite(options.max_angle_radians))) {
    return "motion_filter max_angle_radians must be a non-negative number";
  }
  return {};
}

MotionFilter2D::MotionFilter2D(const MotionFilterOptions& options)
    : options_(options), max_time_ns_(static_cast<int64_t>(options.max_time_seconds * 1e9)) {
  LIMO_CHECK(ValidateMotionFilterOptions(options).empty());
}

bool MotionFilter2D::IsSimilar(int64_t time_ns, const Eigen::Vector3d& translation,
                               const Eigen::Quaterniond& rotation) {
  ++num_total_;
  if (num_total_ > 1 && time_ns - last_time_ns_ <= max_time_ns_ &&
      (translation - last_translation_).norm() <= options_.max_distance_meters &&
      RotationAngle(rotation.conjugate() * last_rotation_) <= options_.max_angle_radians) {
    return true;
  }
  last_time_ns_ = time_ns;
  last_translation_ = translation;
  last_rotation_ = rotation;
  ++num_different_;
  return false;
}

bool MotionFilter2D::IsSimilar(int64_t time_ns, const solvers::Pose2D& pose) {
  return IsSimilar(time_ns, Eigen::Vector3d(pose.x, pose.y, 0.0),
                   Eigen::Quaterniond(Eigen::AngleAxisd(pose.theta, Eigen::Vector3d::UnitZ())));
}

}  // namespace core
