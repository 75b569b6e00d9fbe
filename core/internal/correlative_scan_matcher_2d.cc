#include "core/internal/correlative_scan_matcher_2d.h"

#include <algorithm>
#include <cmath>

#include "core/check.h"

namespace core::internal {

SearchParameters2D::SearchParameters2D(double linear_search_window, double angular_search_window,
                                       std::span<const Eigen::Vector2f> point_cloud,
                                       double resolution)
    : resolution(resolution) {
  // As in Cartographer: r_max is a float, at least 3 res so that the acos is defined.
  float max_scan_range = static_cast<float>(3.f * resolution);
  for (const Eigen::Vector2f& point : point_cloud) {
    const float range = point.norm();
    max_scan_range = std::max(range, max_scan_range);
  }
  constexpr double kSafetyMargin = 1. - 1e-3;
  const float max_scan_range_squared = max_scan_range * max_scan_range;  // float, as Pow2
  angular_perturbation_step_size =
      kSafetyMargin * std::acos(1. - resolution * resolution / (2. * max_scan_range_squared));
  const double num_angular = std::ceil(angular_search_window / angular_perturbation_step_size);
  const double num_linear = std::ceil(linear_search_window / resolution);
  // NaN fails both tests, and so does a zero step (infinite or NaN quotient).
  if (!(num_angular >= 0.0 && num_angular <= kMaxNumAngularPerturbations) ||
      !(num_linear >= 0.0 && num_linear <= kMaxNumLinearPerturbations)) {
    within_limits = false;
    return;
  }
  num_angular_perturbations = static_cast<int>(num_angular);
  num_scans = 2 * num_angular_perturbations + 1;
  const int n = static_cast<int>(num_linear);
  linear_bounds = LinearBounds2D{-n, n, -n, n};
}

SearchParameters2D::SearchParameters2D(int num_linear_perturbations, int num_angular_perturbations,
                                       double angular_perturbation_step_size, double resolution)
    : num_angular_perturbations(num_angular_perturbations),
      angular_perturbation_step_size(angular_perturbation_step_size),
      resolution(resolution),
      num_scans(2 * num_angular_perturbations + 1),
      linear_bounds{-num_linear_perturbations, num_linear_perturbations, -num_linear_perturbations,
                    num_linear_perturbations} {
  LIMO_CHECK(num_linear_perturbations >= 0 &&
             num_linear_perturbations <= kMaxNumLinearPerturbations);
  LIMO_CHECK(num_angular_perturbations >= 0 &&
             num_angular_perturbations <= kMaxNumAngularPerturbations);
}

void DiscretizeRotatedScan(const MapLimits2D& limits, std::span<const Eigen::Vector2f> points,
                           const Eigen::Quaternionf& rotation, const Eigen::Vector2f& translation,
                           std::span<Eigen::Array2i> cells) {
  LIMO_CHECK(cells.size() >= points.size());
  for (std::size_t k = 0; k < points.size(); ++k) {
    // Cartographer applies Affine2f(translation), whose linear part is the identity: the
    // result is exactly the float sum.
    cells[k] = limits.GetCellIndex(RotatePoint(rotation, points[k]) + translation);
  }
}

std::vector<std::vector<Eigen::Vector2f>> GenerateRotatedScans(
    std::span<const Eigen::Vector2f> point_cloud, const SearchParameters2D& search_parameters) {
  std::vector<std::vector<Eigen::Vector2f>> rotated_scans;
  rotated_scans.reserve(search_parameters.num_scans);
  double delta_theta = -search_parameters.num_angular_perturbations *
                       search_parameters.angular_perturbation_step_size;
  for (int scan_index = 0; scan_index < search_parameters.num_scans;
       ++scan_index, delta_theta += search_parameters.angular_perturbation_step_size) {
    const Eigen::Quaternionf rotation = ScanRotation(static_cast<float>(delta_theta));
    std::vector<Eigen::Vector2f>& scan = rotated_scans.emplace_back();
    scan.reserve(point_cloud.size());
    for (const Eigen::Vector2f& point : point_cloud) scan.push_back(RotatePoint(rotation, point));
  }
  return rotated_scans;
}

std::vector<DiscreteScan2D> DiscretizeScans(const MapLimits2D& limits,
                                            const std::vector<std::vector<Eigen::Vector2f>>& scans,
                                            const Eigen::Vector2f& initial_translation) {
  std::vector<DiscreteScan2D> discrete_scans;
  discrete_scans.reserve(scans.size());
  for (const std::vector<Eigen::Vector2f>& scan : scans) {
    DiscreteScan2D& discrete_scan = discrete_scans.emplace_back();
    discrete_scan.reserve(scan.size());
    for (const Eigen::Vector2f& point : scan) {
      discrete_scan.push_back(limits.GetCellIndex(point + initial_translation));
    }
  }
  return discrete_scans;
}

std::vector<Candidate2D> GenerateExhaustiveSearchCandidates(
    const SearchParameters2D& search_parameters) {
  const LinearBounds2D& bounds = search_parameters.linear_bounds;
  std::vector<Candidate2D> candidates;
  candidates.reserve(static_cast<std::size_t>(search_parameters.num_scans) *
                     (bounds.max_x - bounds.min_x + 1) * (bounds.max_y - bounds.min_y + 1));
  for (int scan_index = 0; scan_index != search_parameters.num_scans; ++scan_index) {
    for (int x = bounds.min_x; x <= bounds.max_x; ++x) {
      for (int y = bounds.min_y; y <= bounds.max_y; ++y) {
        candidates.emplace_back(scan_index, x, y, search_parameters);
      }
    }
  }
  return candidates;
}

float ComputeCandidateScore(const ProbabilityGrid2D& grid, const DiscreteScan2D& discrete_scan,
                            int x_index_offset, int y_index_offset) {
  LIMO_CHECK(!discrete_scan.empty());
  float candidate_score = 0.f;
  for (const Eigen::Array2i& xy_index : discrete_scan) {
    candidate_score += grid.GetProbability(
        Eigen::Array2i(xy_index.x() + x_index_offset, xy_index.y() + y_index_offset));
  }
  candidate_score /= static_cast<float>(discrete_scan.size());
  return candidate_score;
}

void ScoreCandidates(const ProbabilityGrid2D& grid,
                     const std::vector<DiscreteScan2D>& discrete_scans,
                     double translation_delta_cost_weight, double rotation_delta_cost_weight,
                     std::span<Candidate2D> candidates) {
  for (Candidate2D& candidate : candidates) {
    candidate.score = ComputeCandidateScore(grid, discrete_scans[candidate.scan_index],
                                            candidate.x_index_offset, candidate.y_index_offset);
    candidate.score =
        ApplyDeltaCost(candidate.score, candidate.x, candidate.y, candidate.orientation,
                       translation_delta_cost_weight, rotation_delta_cost_weight);
  }
}

}  // namespace core::internal
