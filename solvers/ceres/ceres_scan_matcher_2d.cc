#include "solvers/ceres/ceres_scan_matcher_2d.h"

#include <ceres/autodiff_cost_function.h>
#include <ceres/problem.h>
#include <ceres/solver.h>
#include <cmath>

#include "solvers/ceres/internal/problem_check_2d.h"
#include "solvers/ceres/internal/scan_match_cost_functors_2d.h"

namespace solvers {

CeresScanMatcher2D::Status CeresScanMatcher2D::Solve(const ScanMatchProblem& problem, Pose2D* pose,
                                                     Summary* summary) const {
  if (options_.max_num_iterations < 1 || options_.num_threads < 1) {
    return Status::kInvalidOptions;
  }
  if (!ceres_internal::IsSolvableProblem(problem)) {
    return Status::kInvalidProblem;
  }
  using ceres_internal::OccupiedSpaceCostFunctor2D;
  using ceres_internal::RotationDeltaCostFunctor2D;
  using ceres_internal::TranslationDeltaCostFunctor2D;

  double ceres_pose[3] = {problem.initial_pose.x, problem.initial_pose.y,
                          problem.initial_pose.theta};
  ceres::Problem ceres_problem;
  const int num_points = static_cast<int>(problem.points.size());
  ceres_problem.AddResidualBlock(
      new ceres::AutoDiffCostFunction<OccupiedSpaceCostFunctor2D, ceres::DYNAMIC, 3>(
          new OccupiedSpaceCostFunctor2D(
              problem.weights.occupied_space_weight / std::sqrt(static_cast<double>(num_points)),
              problem.points, problem.grid),
          num_points),
      nullptr, ceres_pose);
  ceres_problem.AddResidualBlock(
      new ceres::AutoDiffCostFunction<TranslationDeltaCostFunctor2D, 2, 3>(
          new TranslationDeltaCostFunctor2D(problem.weights.translation_weight,
                                            problem.target_translation)),
      nullptr, ceres_pose);
  // The rotation target is the initial angle as stored (Cartographer passes ceres_pose[2]).
  ceres_problem.AddResidualBlock(
      new ceres::AutoDiffCostFunction<RotationDeltaCostFunctor2D, 1, 3>(
          new RotationDeltaCostFunctor2D(problem.weights.rotation_weight, ceres_pose[2])),
      nullptr, ceres_pose);

  ceres::Solver::Options solver_options;
  solver_options.use_nonmonotonic_steps = options_.use_nonmonotonic_steps;
  solver_options.max_num_iterations = options_.max_num_iterations;
  solver_options.num_threads = options_.num_threads;
  solver_options.linear_solver_type = ceres::DENSE_QR;

  ceres::Solver::Summary ceres_summary;
  ceres::Solve(solver_options, &ceres_problem, &ceres_summary);

  *pose = Pose2D{ceres_pose[0], ceres_pose[1], ceres_pose[2]};
  summary->iterations = static_cast<int>(ceres_summary.iterations.size());
  summary->successful_steps = ceres_summary.num_successful_steps;
  summary->unsuccessful_steps = ceres_summary.num_unsuccessful_steps;
  summary->initial_cost = ceres_summary.initial_cost;
  summary->final_cost = ceres_summary.final_cost;
  switch (ceres_summary.termination_type) {
    case ceres::CONVERGENCE:
    case ceres::USER_SUCCESS:
      summary->termination = Termination::kConvergence;
      break;
    case ceres::NO_CONVERGENCE:
      summary->termination = Termination::kNoConvergence;
      break;
    default:
      summary->termination = Termination::kFailure;
      break;
  }
  return Status::kOk;
}

}  // namespace solvers
