#ifndef LIMO_CORE_MOTION_FILTER_2D_H_
#define LIMO_CORE_MOTION_FILTER_2D_H_

// core::MotionFilter2D: Cartographer's MotionFilter (mapping/internal/motion_filter.cc;
// reference cartographer_2d.md section 4.5). IsSimilar() is true when the pose moved at most
// max_distance_meters, turned at most max_angle_radians (the full 3D rotation angle of
// pose^-1 * last_pose, in [0, pi]) and at most max_time_seconds passed since the last pose
// that was not similar; otherwise the pose becomes the new reference. The first call is
// never similar. Local SLAM inserts only the scans that are not similar.
//
// Units: nanoseconds of the monotonic clock, metres, radians. Not thread safe.
// Allocates: never.

#include <Eigen/Geometry>
#include <cstdint>
#include <string_view>

#include "solvers/scan_match_problem.h"

namespace core {

// trajectory_builder_2d.motion_filter.*
struct MotionFilterOptions {
  double max_time_seconds = 5.0;
  double max_distance_meters = 0.2;
  double max_angle_radians = 0.017453292519943295;  // 1 degree
};

// Empty when the options are valid, otherwise a message naming the bad value.
[[nodiscard]] std::string_view ValidateMotionFilterOptions(const MotionFilterOptions& options);

class MotionFilter2D {
 public:
  // The options must be valid.
  explicit MotionFilter2D(const MotionFilterOptions& options);

  // The 3D form Cartographer uses (the 2D builder passes the embedded 2D pose).
  bool IsSimilar(int64_t time_ns, const Eigen::Vector3d& translation,
                 const Eigen::Quaterniond& rotation);
  // A planar pose, embedded with z = 0 and a rotation about z.
  bool IsSimilar(int64_t time_ns, const solvers::Pose2D& pose);

  uint64_t num_total() const { return num_total_; }
  uint64_t num_different() const { return num_different_; }

 private:
  const MotionFilterOptions options_;
  const int64_t max_time_ns_;
  uint64_t num_total_ = 0;
  uint64_t num_different_ = 0;
  int64_t last_time_ns_ = 0;
  Eigen::Vector3d last_translation_ = Eigen::Vector3d::Zero();
  Eigen::Quaterniond last_rotation_ = Eigen::Quaterniond::Identity();
};

}  // namespace core

#endif  // LIMO_CORE_MOTION_FILTER_2D_H_
