#ifndef LIMO_CORE_REAL_TIME_CORRELATIVE_SCAN_MATCHER_2D_H_
#define LIMO_CORE_REAL_TIME_CORRELATIVE_SCAN_MATCHER_2D_H_

// core::RealTimeCorrelativeScanMatcher2D: Cartographer's RealTimeCorrelativeScanMatcher2D
// (reference cartographer_2d.md section 4.7): an exhaustive search over a window of
// translations and rotations around the initial pose, each candidate scored by the mean
// probability of the cells its points fall in, times exp(-(|t| w_t + |theta| w_r)^2). The
// best candidate (the first maximum in scan, x offset, y offset order) is the result. Local
// SLAM uses it, when use_online_correlative_scan_matching is on, to give the Ceres-style
// matcher a better start.
//
// Units: metres, radians. Owns its working storage (the cloud rotated by the initial angle,
// and one rotated and discretised scan).
// Not thread safe (one matcher per thread). Allocates: constructor only.

#include <Eigen/Core>
#include <span>
#include <string_view>
#include <vector>

#include "core/probability_grid_2d.h"
#include "solvers/scan_match_problem.h"

namespace core {

// trajectory_builder_2d.real_time_correlative_scan_matcher.*
struct RealTimeCorrelativeScanMatcherOptions2D {
  double linear_search_window = 0.1;                  // metres
  double angular_search_window = 0.3490658503988659;  // radians (20 degrees)
  double translation_delta_cost_weight = 0.1;
  double rotation_delta_cost_weight = 0.1;
};

// Empty when the options are valid, otherwise a message naming the bad value.
[[nodiscard]] std::string_view ValidateRealTimeCorrelativeScanMatcherOptions2D(
    const RealTimeCorrelativeScanMatcherOptions2D& options);

class RealTimeCorrelativeScanMatcher2D {
 public:
  // The options must be valid. `max_num_points` bounds the points per match.
  RealTimeCorrelativeScanMatcher2D(const RealTimeCorrelativeScanMatcherOptions2D& options,
                                   int max_num_points);

  // Cartographer's Match(initial_pose_estimate, point_cloud, grid, pose_estimate): writes
  // the best pose to *pose_estimate and returns its score. With no points, or more than
  // max_num_points, writes the initial pose and returns 0. So it does for bad input: a
  // non-finite point, an initial pose beyond 1e9 m or rad (or not finite), or a search too
  // large to run (more than internal::kMaxNumAngularPerturbations angular or
  // kMaxNumLinearPerturbations linear steps, e.g. from points absurdly far away). Any real
  // score is positive.
  double Match(const solvers::Pose2D& initial_pose_estimate,
               std::span<const Eigen::Vector2f> point_cloud, const ProbabilityGrid2D& grid,
               solvers::Pose2D* pose_estimate);

  const RealTimeCorrelativeScanMatcherOptions2D& options() const { return options_; }

 private:
  const RealTimeCorrelativeScanMatcherOptions2D options_;
  const int max_num_points_;
  std::vector<Eigen::Array2i> cells_;           // one rotated scan, discretised
  std::vector<Eigen::Vector2f> rotated_cloud_;  // the cloud rotated by the initial angle
};

}  // namespace core

#endif  // LIMO_CORE_REAL_TIME_CORRELATIVE_SCAN_MATCHER_2D_H_
