#include "solvers/ceres/tiny_solver_scan_matcher_2d.h"

#include <ceres/tiny_solver.h>
#include <ceres/tiny_solver_autodiff_function.h>

#include "solvers/ceres/internal/problem_check_2d.h"
#include "solvers/ceres/internal/scan_match_cost_functors_2d.h"

namespace solvers {

TinySolverScanMatcher2D::Status TinySolverScanMatcher2D::Solve(const ScanMatchProblem& problem,
                                                               Pose2D* pose,
                                                               Summary* summary) const {
  if (options_.max_num_iterations < 1 || !(options_.gradient_tolerance > 0.0) ||
      !(options_.parameter_tolerance > 0.0) || !(options_.function_tolerance > 0.0) ||
      !(options_.initial_trust_region_radius > 0.0)) {
    return Status::kInvalidOptions;
  }
  if (!ceres_internal::IsSolvableProblem(problem)) {
    return Status::kInvalidProblem;
  }
  using Functor = ceres_internal::AllScanMatchResidualsFunctor2D;
  using AutoDiff = ceres::TinySolverAutoDiffFunction<Functor, Eigen::Dynamic, 3>;
  const Functor functor(problem);
  const AutoDiff function(functor);

  ceres::TinySolver<AutoDiff> solver;
  solver.options.max_num_iterations = options_.max_num_iterations;
  solver.options.gradient_tolerance = options_.gradient_tolerance;
  solver.options.parameter_tolerance = options_.parameter_tolerance;
  solver.options.function_tolerance = options_.function_tolerance;
  solver.options.initial_trust_region_radius = options_.initial_trust_region_radius;

  Eigen::Vector3d x(problem.initial_pose.x, problem.initial_pose.y, problem.initial_pose.theta);
  const auto& tiny_summary = solver.Solve(function, &x);

  *pose = Pose2D{x[0], x[1], x[2]};
  summary->iterations = tiny_summary.iterations;
  summary->initial_cost = tiny_summary.initial_cost;
  summary->final_cost = tiny_summary.final_cost;
  switch (tiny_summary.status) {
    case ceres::TinySolver<AutoDiff>::GRADIENT_TOO_SMALL:
      summary->termination = Termination::kGradientTooSmall;
      break;
    case ceres::TinySolver<AutoDiff>::RELATIVE_STEP_SIZE_TOO_SMALL:
      summary->termination = Termination::kRelativeStepSizeTooSmall;
      break;
    case ceres::TinySolver<AutoDiff>::COST_TOO_SMALL:
      summary->termination = Termination::kCostTooSmall;
      break;
    case ceres::TinySolver<AutoDiff>::COST_CHANGE_TOO_SMALL:
      summary->termination = Termination::kCostChangeTooSmall;
      break;
    default:
      summary->termination = Termination::kHitMaxIterations;
      break;
  }
  return Status::kOk;
}

}  // namespace solvers
