#include "core/real_time_correlative_scan_matcher_2d.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>

#include "core/check.h"
#include "core/internal/correlative_scan_matcher_2d.h"

namespace core {
namespace {

// Candidates are scored in blocks of up to kLanes x offsets (contiguous cells of a grid row)
// by up to kMaxBlockRows y offsets (rows), so the accumulators stay in registers and any
// window size works with fixed storage.
constexpr int kLanes = 8;
constexpr int kMaxBlockRows = 8;

using BlockAccumulator = float[kMaxBlockRows][kLanes];

// Sums, in point order, the probability (1 - mirror cost, 0.1 outside the grid) of cell
// (i + x_first + lane, j + y_first + row) for every point cell (i, j): acc[row][lane] is then
// the float sum ComputeCandidateScore forms for that offset, bit for bit. Lanes past the
// block's width hold sums of neighbouring cells, which the caller ignores.
template <int kRows>
void AccumulateBlock(const solvers::GridView2D& grid, std::span<const Eigen::Array2i> cells,
                     int x_first, int y_first, BlockAccumulator& out) {
  float acc[kRows][kLanes] = {};
  const float* const cost = grid.correspondence_cost;
  const int nx = grid.num_x_cells;
  const int ny = grid.num_y_cells;
  for (const Eigen::Array2i& cell : cells) {
    // No overflow: indices are within +-2^30 and offsets within +-kMaxNumLinearPerturbations.
    const int i0 = cell.x() + x_first;
    const int j0 = cell.y() + y_first;
    if (i0 >= 0 && i0 <= nx - kLanes && j0 >= 0 && j0 <= ny - kRows) [[likely]] {
      const float* base = cost + static_cast<std::ptrdiff_t>(j0) * nx + i0;
      for (int row = 0; row < kRows; ++row, base += nx) {
        for (int lane = 0; lane < kLanes; ++lane) acc[row][lane] += 1.f - base[lane];
      }
    } else {
      for (int row = 0; row < kRows; ++row) {
        const int j = j0 + row;
        for (int lane = 0; lane < kLanes; ++lane) {
          const int i = i0 + lane;
          const bool inside = i >= 0 && i < nx && j >= 0 && j < ny;
          acc[row][lane] +=
              inside ? 1.f - cost[static_cast<std::ptrdiff_t>(j) * nx + i] : kMinProbability;
        }
      }
    }
  }
  for (int row = 0; row < kRows; ++row) {
    for (int lane = 0; lane < kLanes; ++lane) out[row][lane] = acc[row][lane];
  }
}

void AccumulateBlockRows(int rows, const solvers::GridView2D& grid,
                         std::span<const Eigen::Array2i> cells, int x_first, int y_first,
                         BlockAccumulator& out) {
  switch (rows) {
    case 1:
      return AccumulateBlock<1>(grid, cells, x_first, y_first, out);
    case 2:
      return AccumulateBlock<2>(grid, cells, x_first, y_first, out);
    case 3:
      return AccumulateBlock<3>(grid, cells, x_first, y_first, out);
    case 4:
      return AccumulateBlock<4>(grid, cells, x_first, y_first, out);
    case 5:
      return AccumulateBlock<5>(grid, cells, x_first, y_first, out);
    case 6:
      return AccumulateBlock<6>(grid, cells, x_first, y_first, out);
    case 7:
      return AccumulateBlock<7>(grid, cells, x_first, y_first, out);
    default:
      return AccumulateBlock<8>(grid, cells, x_first, y_first, out);
  }
}

bool PoseIsFinite(const solvers::Pose2D& pose) {
  return std::isfinite(pose.x) && std::isfinite(pose.y) && std::isfinite(pose.theta);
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
      !PoseIsFinite(initial_pose_estimate)) {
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
    internal::DiscretizeRotatedScan(limits, rotated,
                                    internal::ScanRotation(static_cast<float>(delta_theta)),
                                    translation, cells);
    const double orientation =
        (scan_index - search.num_angular_perturbations) * search.angular_perturbation_step_size;
    for (int x_first = bounds.min_x; x_first <= bounds.max_x; x_first += kLanes) {
      const int width = std::min(kLanes, bounds.max_x - x_first + 1);
      for (int y_first = bounds.min_y; y_first <= bounds.max_y; y_first += kMaxBlockRows) {
        const int rows = std::min(kMaxBlockRows, bounds.max_y - y_first + 1);
        BlockAccumulator sums;
        AccumulateBlockRows(rows, view, cells, x_first, y_first, sums);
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
