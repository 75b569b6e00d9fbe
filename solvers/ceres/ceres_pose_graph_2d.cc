#include "solvers/ceres/ceres_pose_graph_2d.h"

#include <ceres/autodiff_cost_function.h>
#include <ceres/loss_function.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include <array>
#include <chrono>
#include <vector>

#include "solvers/ceres/internal/spa_cost_functor_2d.h"

namespace solvers {
namespace {

// Dynamic covariance scaling as a ceres::LossFunction (see pose_graph::RobustKernel2D):
// rho = s up to phi, then 3 phi - 4 phi^2 / (phi + s); rho' = (2 phi / (phi + s))^2.
class DcsLoss final : public ceres::LossFunction {
 public:
  explicit DcsLoss(double phi) : phi_(phi) {}
  void Evaluate(double s, double rho[3]) const override {
    if (s <= phi_) {
      rho[0] = s;
      rho[1] = 1.0;
      rho[2] = 0.0;
      return;
    }
    const double d = phi_ + s;
    rho[0] = 3.0 * phi_ - 4.0 * phi_ * phi_ / d;
    rho[1] = 4.0 * phi_ * phi_ / (d * d);
    rho[2] = -8.0 * phi_ * phi_ / (d * d * d);
  }

 private:
  const double phi_;
};

ceres::LossFunction* MakeLoss(const pose_graph::SpaOptions& options) {
  if (options.robust_kernel == pose_graph::RobustKernel2D::kDcs)
    return new DcsLoss(options.dcs_phi);
  return new ceres::HuberLoss(options.huber_scale);
}

}  // namespace

pose_graph::SpaStatus SolveWithCeres(std::span<Pose2D> poses, std::span<const uint8_t> fixed,
                                     std::span<const pose_graph::Constraint2D> constraints,
                                     const pose_graph::SpaOptions& options,
                                     pose_graph::SpaSummary* summary) {
  using pose_graph::SpaStatus;
  const auto t0 = std::chrono::steady_clock::now();
  pose_graph::SpaSummary local;
  pose_graph::SpaSummary& out = summary != nullptr ? *summary : local;
  out = pose_graph::SpaSummary();
  const auto finish = [&](SpaStatus status) {
    out.status = status;
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return status;
  };
  if (!pose_graph::IsValidSpaProblem2D(poses, fixed, constraints, options)) {
    return finish(SpaStatus::kInvalidProblem);
  }

  // Cartographer's C_submaps / C_nodes: one [x, y, theta] array per pose.
  std::vector<std::array<double, 3>> blocks(poses.size());
  for (size_t i = 0; i < poses.size(); ++i) blocks[i] = {poses[i].x, poses[i].y, poses[i].theta};

  ceres::Problem::Options problem_options;
  ceres::Problem problem(problem_options);
  for (size_t i = 0; i < blocks.size(); ++i) {
    problem.AddParameterBlock(blocks[i].data(), 3);
    if (fixed[i] != 0) problem.SetParameterBlockConstant(blocks[i].data());
  }
  for (const pose_graph::Constraint2D& c : constraints) {
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<ceres_internal::SpaCostFunctor2D, 3, 3, 3>(
            new ceres_internal::SpaCostFunctor2D(c)),
        c.use_huber ? MakeLoss(options) : nullptr, blocks[c.start].data(), blocks[c.end].data());
  }

  ceres::Solver::Options solver_options;
  solver_options.use_nonmonotonic_steps = false;
  solver_options.max_num_iterations = options.max_num_iterations;
  solver_options.num_threads = 1;
  solver_options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  solver_options.function_tolerance = options.function_tolerance;
  solver_options.gradient_tolerance = options.gradient_tolerance;
  solver_options.parameter_tolerance = options.parameter_tolerance;
  solver_options.minimizer_progress_to_stdout = false;
  solver_options.logging_type = ceres::SILENT;

  ceres::Solver::Summary ceres_summary;
  ceres::Solve(solver_options, &problem, &ceres_summary);

  for (size_t i = 0; i < poses.size(); ++i) {
    poses[i] = Pose2D{blocks[i][0], blocks[i][1], blocks[i][2]};
  }
  out.iterations = static_cast<int>(ceres_summary.iterations.size());
  out.initial_cost = ceres_summary.initial_cost;
  out.final_cost = ceres_summary.final_cost;
  switch (ceres_summary.termination_type) {
    case ceres::CONVERGENCE:
    case ceres::USER_SUCCESS:
      return finish(SpaStatus::kConverged);
    case ceres::NO_CONVERGENCE:
      return finish(SpaStatus::kMaxIterations);
    default:
      return finish(SpaStatus::kLinearSolveFailed);
  }
}

}  // namespace solvers
