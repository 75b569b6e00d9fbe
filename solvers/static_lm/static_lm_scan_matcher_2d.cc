#include "solvers/static_lm/static_lm_scan_matcher_2d.h"

#include <cmath>

namespace solvers::static_lm {
namespace {

bool ProblemValid(const ScanMatchProblem& p) {
  const GridView2D& g = p.grid;
  return g.correspondence_cost != nullptr && g.num_x_cells > 0 && g.num_y_cells > 0 &&
         std::isfinite(g.resolution) && g.resolution > 0.0 && std::isfinite(g.max_x) &&
         std::isfinite(g.max_y) && UnknownCostValid(g.unknown_cost) &&
         p.weights.occupied_space_weight > 0.0 && p.weights.translation_weight > 0.0 &&
         p.weights.rotation_weight > 0.0 && std::isfinite(p.weights.occupied_space_weight) &&
         std::isfinite(p.weights.translation_weight) && std::isfinite(p.weights.rotation_weight) &&
         p.target_translation.allFinite() && std::isfinite(p.initial_pose.x) &&
         std::isfinite(p.initial_pose.y) && std::isfinite(p.initial_pose.theta) &&
         p.points.size() <= static_cast<std::size_t>(ScanMatchLmProblem::kMaxNumPoints);
}

}  // namespace

StaticLmScanMatchResult StaticLmScanMatcher2D::Solve(const ScanMatchProblem& problem) {
  StaticLmScanMatchResult result;
  result.pose = problem.initial_pose;
  if (!ProblemValid(problem)) {
    result.summary.status = LevenbergMarquardtStatus::kInvalidProblem;
    result.summary.termination = TerminationType::kFailure;
    return result;
  }
  const ScanMatchLmProblem lm_problem(problem, &cache_);
  Eigen::Vector3d x(problem.initial_pose.x, problem.initial_pose.y, problem.initial_pose.theta);
  result.summary = solver_.Solve(lm_problem, &x);
  if (result.summary.IsSolutionUsable()) result.pose = Pose2D{x[0], x[1], x[2]};
  return result;
}

}  // namespace solvers::static_lm
