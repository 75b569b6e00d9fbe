#ifndef LIMO_SOLVERS_CERES_INTERNAL_PROBLEM_CHECK_2D_H_
#define LIMO_SOLVERS_CERES_INTERNAL_PROBLEM_CHECK_2D_H_

// solvers::ceres_internal::IsSolvableProblem: whether a ScanMatchProblem can be handed to
// Ceres without tripping one of its CHECKs or producing non-finite residuals: at least one
// point, every number finite, positive weights (Cartographer CHECK_GT's them), a grid with
// cells, a positive resolution and an unknown cost within the cost bounds.
//
// Threads: pure function. Allocates: never.

#include <cmath>
#include <limits>

#include "solvers/scan_match_problem.h"

namespace solvers::ceres_internal {

inline bool IsSolvableProblem(const ScanMatchProblem& problem) {
  const auto finite = [](double v) { return std::isfinite(v); };
  const GridView2D& grid = problem.grid;
  const ScanMatchWeights& w = problem.weights;
  if (problem.points.empty() ||
      problem.points.size() > static_cast<std::size_t>(std::numeric_limits<int>::max() / 2)) {
    return false;
  }
  if (grid.correspondence_cost == nullptr || grid.num_x_cells <= 0 || grid.num_y_cells <= 0 ||
      !(grid.resolution > 0.0) || !finite(grid.resolution) || !finite(grid.max_x) ||
      !finite(grid.max_y) || !UnknownCostValid(grid.unknown_cost)) {
    return false;
  }
  if (!(w.occupied_space_weight > 0.0) || !(w.translation_weight > 0.0) ||
      !(w.rotation_weight > 0.0) || !finite(w.occupied_space_weight) ||
      !finite(w.translation_weight) || !finite(w.rotation_weight)) {
    return false;
  }
  if (!finite(problem.initial_pose.x) || !finite(problem.initial_pose.y) ||
      !finite(problem.initial_pose.theta) || !problem.target_translation.allFinite()) {
    return false;
  }
  for (const Eigen::Vector2f& p : problem.points) {
    if (!p.allFinite()) return false;
  }
  return true;
}

}  // namespace solvers::ceres_internal

#endif  // LIMO_SOLVERS_CERES_INTERNAL_PROBLEM_CHECK_2D_H_
