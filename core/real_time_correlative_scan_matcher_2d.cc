#include "core/real_time_correlative_scan_matcher_2d.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>

#include "core/check.h"
#include "core/internal/correlative_scan_matcher_2d.h"

namespace core {
namespace {

// Finite, and small enough for float (the cloud is rotated and translated in float): a
// metre or radian count beyond 1e9 is no pose.
bool PoseIsUsable(const solvers::Pose2D& pose) {
  constexpr double kMaxMagnitude = 1e9;
  return std::abs(pose.x) <= kMaxMagnitude && std::abs(pose.y) <= kMaxMagnitude &&
         std::abs(pose.theta) <= kMaxMagnitude;
}

}  // namespace

std::string_view ValidateRealTimeCorrelativeScanMatcherOptions2D(
    const RealTimeCorrelativeScanMatcherOptions2D& options) {
  if (!(options.linear_search_window >= 0.0 && options.linear_search_window <= 10.0)) {
    return "real_time_correlative_scan_matcher.linear_search_window must be in [0, 10] metres";
  }
  if (!(options.angular_search_window >= 0.0 && options.angular_search_window <= M_PI)) {
    return "real_time_correlative_scan_matcher.angular_search_window must be in [0, pi] radians";
  }
  if (!(options.translation_delta_cost_weight >= 0.0 &&
        std::isfinite(options.translation_delta_cost_weight))) {
    return "real_time_correlative_scan_matcher.translation_delta_cost_weight must be a "
           "non-negative number";
  }
  if (!(options.rotation_delta_cost_weight >= 0.0 &&
        std::isfinite(options.rotation_delta_cost_weight))) {
    return "real_time_correlative_scan_matcher.rotation_delta_cost_weight must be a "
           "non-negative number";
  }
  return {};
}

RealTimeCorrelativeScanMatcher2D::RealTimeCorrelativeScanMatcher2D(
    const RealTimeCorrelativeScanMatcherOptions2D& options, int max_num_points)
    : options_(options), max_num_points_(max_num_points) {
  LIMO_CHECK(ValidateRealTimeCorrelativeScanMatcherOptions2D(options).empty());
  LIMO_CHECK(max_num_points >= 0);
  cells_.resize(static_cast<std::size_t>(max_num_points));
  rotated_cloud_.resize(static_cast<std::size_t>(max_num_points));
}

double RealTimeCorrelativeScanMatcher2D::Match(const solvers::Pose2D& initial_pose_estimate,
                                               std::span<const Eigen::Vector2f> point_cloud,
                                               const ProbabilityGrid2D& grid,
                                               solvers::Pose2D* pose_estimate) {
  LIMO_CHECK(pose_estimate != nullptr);
  *pose_estimate = initial_pose_estimate;
  const std::size_t num_points = point_cloud.size();
  if (num_points == 0 || num_points > static_cast<std::size_t>(max_num_points_) ||
      !PoseIsUsable(initial_pose_estimate)) {
    return 0.0;
  }

  // 1. The cloud rotated by the initial angle (float), as Cartographer does.
  const Eigen::Quaternionf initial_rotation =
      internal::ScanRotation(static_cast<float>(initial_pose_estimate.theta));
  for (std::size_t k = 0; k < num_points; ++k) {
    if (!point_cloud[k].allFinite()) return 0.0;
    rotated_cloud_[k] = internal::RotatePoint(initial_rotation, point_cloud[k]);
  }
  const std::span<const Eigen::Vector2f> rotated(rotated_cloud_.data(), num_points);
  const std::span<Eigen::Array2i> cells(cells_.data(), num_points);

  // 2. The search parameters.
  const MapLimits2D& limits = grid.limits();
  const internal::SearchParameters2D search(
      options_.linear_search_window, options_.angular_search_window, rotated, limits.resolution());
  if (!search.within_limits) return 0.0;
  const internal::LinearBounds2D& bounds = search.linear_bounds;
  const Eigen::Vector2f translation(static_cast<float>(initial_pose_estimate.x),
                                    static_cast<float>(initial_pose_estimate.y));
  const solvers::GridView2D view = grid.view();
  const float num_points_float = static_cast<float>(num_points);
  const internal::SimdLevel simd = internal::BestSimdLevel();

  // The best so far; a later candidate replaces it only with a strictly greater score, or
  // an equal one earlier in Cartographer's order (scan, x offset, y offset), which blocks
  // can visit out of order within a scan.
  float best_score = -std::numeric_limits<float>::infinity();
  int best_scan = 0;
  int best_x = 0;
  int best_y = 0;

  // 3-6. One rotated scan at a time: rotate and discretise it into cells_, then score all of
  // its offsets, block by block.
  double delta_theta = -search.num_angular_perturbations * search.angular_perturbation_step_size;
  for (int scan_index = 0; scan_index < search.num_scans;
       ++scan_index, delta_theta += search.angular_perturbation_step_size) {
    internal::DiscretizeRotatedScan(simd, limits, rotated,
                                    internal::MakeZRotation(static_cast<float>(delta_theta)),
                                    translation, cells);
    const double orientation =
        (scan_index - search.num_angular_perturbations) * search.angular_perturbation_step_size;
    for (int x_first = bounds.min_x; x_first <= bounds.max_x; x_first += internal::kBlockLanes) {
      const int width = std::min(internal::kBlockLanes, bounds.max_x - x_first + 1);
      for (int y_first = bounds.min_y; y_first <= bounds.max_y;
           y_first += internal::kMaxBlockRows) {
        const int rows = std::min(internal::kMaxBlockRows, bounds.max_y - y_first + 1);
        internal::BlockSums sums;
        internal::AccumulateBlock(simd, view, cells, x_first, y_first, rows, sums);
        for (int lane = 0; lane < width; ++lane) {
          for (int row = 0; row < rows; ++row) {
            const float mean = sums[row][lane] / num_points_float;
            // The delta cost factor is at most 1, so a mean below the best cannot win.
            if (mean < best_score) continue;
            const int x_offset = x_first + lane;
            const int y_offset = y_first + row;
            const float score = internal::ApplyDeltaCost(
                mean, -y_offset * search.resolution, -x_offset * search.resolution, orientation,
                options_.translation_delta_cost_weight, options_.rotation_delta_cost_weight);
            const bool earlier = scan_index == best_scan &&
                                 (x_offset < best_x || (x_offset == best_x && y_offset < best_y));
            if (score > best_score || (score == best_score && earlier)) {
              best_score = score;
              best_scan = scan_index;
              best_x = x_offset;
              best_y = y_offset;
            }
          }
        }
      }
    }
  }

  // 7-8. The pose of the best candidate.
  const internal::Candidate2D best(best_scan, best_x, best_y, search);
  pose_estimate->x = initial_pose_estimate.x + best.x;
  pose_estimate->y = initial_pose_estimate.y + best.y;
  pose_estimate->theta = initial_pose_estimate.theta + best.orientation;
  return best_score;
}

}  // namespace core
