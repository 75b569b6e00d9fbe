#ifndef LIMO_SOLVERS_CERES_CERES_POSE_GRAPH_2D_H_
#define LIMO_SOLVERS_CERES_CERES_POSE_GRAPH_2D_H_

// solvers::SolveWithCeres: the reference backend of the pose-graph optimiser. Solves the
// problem of solvers::pose_graph::SparsePoseAdjustment2D through Ceres 2.1 exactly as
// Cartographer's OptimizationProblem2D::Solve does (reference cartographer_2d.md section
// 5.5): a fresh ceres::Problem with one [x, y, theta] block per pose, one autodiff SPA
// residual block per constraint, ceres::HuberLoss(huber_scale) (or, with kDcs, a
// ceres::LossFunction of dynamic covariance scaling) where use_huber, the fixed
// poses' blocks set constant, SPARSE_NORMAL_CHOLESKY, use_nonmonotonic_steps false,
// max_num_iterations and the three tolerances from SpaOptions, one thread, every other
// option at its Ceres default.
//
// Units: metres, radians; costs are Ceres costs. Owns nothing; writes the poses in place.
// Threads: keeps no state, any thread. Allocates: on every call (Ceres builds its problem
// and workspace on the heap); this backend is the yardstick, not the mapping solver.

#include <cstdint>
#include <span>

#include "solvers/pose_graph/sparse_pose_adjustment_2d.h"
#include "solvers/scan_match_problem.h"

namespace solvers {

// The same contract as SparsePoseAdjustment2D::Solve (without capacities): kInvalidProblem
// for bad input (poses untouched), kConverged / kMaxIterations / kLinearSolveFailed from
// Ceres' termination (CONVERGENCE / NO_CONVERGENCE / FAILURE). summary may be null.
[[nodiscard]] pose_graph::SpaStatus SolveWithCeres(
    std::span<Pose2D> poses, std::span<const uint8_t> fixed,
    std::span<const pose_graph::Constraint2D> constraints, const pose_graph::SpaOptions& options,
    pose_graph::SpaSummary* summary);

}  // namespace solvers

#endif  // LIMO_SOLVERS_CERES_CERES_POSE_GRAPH_2D_H_
