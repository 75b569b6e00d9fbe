#ifndef LIMO_SOLVERS_POSE_GRAPH_SPARSE_POSE_ADJUSTMENT_2D_H_
#define LIMO_SOLVERS_POSE_GRAPH_SPARSE_POSE_ADJUSTMENT_2D_H_

// solvers::pose_graph::SparsePoseAdjustment2D: the 2D pose-graph optimiser, Cartographer's
// OptimizationProblem2D without Ceres (reference cartographer_2d.md section 5.5; Konolige et
// al., "Efficient Sparse Pose Adjustment for 2D Mapping", IROS 2010). One [x, y, theta]
// block per pose (no manifold), one SPA residual per constraint, ceres::HuberLoss on the
// constraints that ask for it (or, as an option, dynamic covariance scaling: see
// RobustKernel2D), and the Ceres 2.1 trust-region Levenberg-Marquardt loop that
// solvers/static_lm/levenberg_marquardt.h reproduces (Jacobi scaling fixed at iteration 0,
// the clamped LM diagonal, the radius schedule, the three tolerances), here on the sparse
// normal equations: J^T J assembled in 3x3 blocks straight into a compressed upper triangle
// and factorised by Eigen's SimplicialLDLT in an AMD order of the pose graph (the ordering
// is computed on the blocks and expanded, so a pose's three variables stay together). The
// ordering, the matrix structure and the symbolic factorisation are kept and reused while
// the problem's pattern (pose count, fixed flags, constraint end points) stays the same.
//
// Like Ceres' preprocessor, the constraints between two fixed poses leave the minimiser
// (their cost still counts in the summary's costs), and so do free poses that no remaining
// constraint touches; the tolerances see only the rest, as in Ceres.
//
// Units: metres, radians; costs are Ceres costs (1/2 sum rho(|r|^2)). Owns its working
// storage; the poses and constraints belong to the caller. Threads: one Solve at a time per
// object (it runs on the optimisation thread). Allocates: in the constructor (storage for
// the capacities) and inside Solve (Eigen's sparse matrix and factor, whose sizes the
// capacities bound), never more than the capacities imply.

#include <Eigen/Core>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <cstdint>
#include <span>
#include <vector>

#include "solvers/scan_match_problem.h"

namespace solvers::pose_graph {

struct Constraint2D {
  int start = 0;                    // index into poses (a submap or an earlier node)
  int end = 0;                      // index into poses
  solvers::Pose2D relative;         // z = start^-1 * end, as measured
  double translation_weight = 1.0;  // multiplies the residual (not its square root)
  double rotation_weight = 1.0;
  // Ours: the translation residual is shaped by the symmetric S = [[shape_xx, shape_xy],
  // [shape_xy, shape_yy]] in the start frame, r_xy = translation_weight * S * e_xy, so that
  // the constraint's translation information is translation_weight^2 * S^2 (a loop closure's
  // match, weak along a corridor, pulls less along it). The identity is Cartographer's.
  double shape_xx = 1.0;
  double shape_xy = 0.0;
  double shape_yy = 1.0;
  // Loop-closure constraints: the robust kernel of SpaOptions (by default
  // ceres::HuberLoss(huber_scale)).
  bool use_huber = false;
};

// The loss on the constraints with use_huber, a function rho of s = |r|^2:
//   kHuber: ceres::HuberLoss(huber_scale), rho = s up to huber_scale^2, then linear in |r|
//           (a wrong closure still pulls with a constant force, however far off it is);
//   kDcs:   dynamic covariance scaling (Agarwal, Tipaldi, Spinello, Stachniss and Burgard,
//           "Robust Map Optimization using Dynamic Covariance Scaling", ICRA 2013): the
//           constraint's information is scaled by w = min(1, 2 phi / (phi + s))^2, s its
//           current squared error. As a loss, rho' = w: rho = s up to phi, then
//           3 phi - 4 phi^2 / (phi + s), bounded by 3 phi (a closure far off pulls with a
//           force that falls as s^-3/2). rho'' < 0 there, so Ceres' corrector would scale
//           residual and Jacobian by sqrt(rho'), as here: each linearisation is an IRLS step
//           with the weights w at the current poses, inside the same trust-region loop.
enum class RobustKernel2D { kHuber, kDcs };

// A robust constraint whose weight rho' at the final poses is below this pulls with less
// than 1 % of its information: SpaSummary counts it as rejected.
inline constexpr double kRejectedRobustWeight = 0.01;

struct SpaOptions {
  int max_num_iterations = 50;
  RobustKernel2D robust_kernel = RobustKernel2D::kHuber;
  double huber_scale = 10.0;         // kHuber: |r| where the loss turns linear
  double dcs_phi = 1.0;              // kDcs: the s = |r|^2 where the scaling starts, > 0
  double function_tolerance = 1e-6;  // Ceres defaults for the rest
  double gradient_tolerance = 1e-10;
  double parameter_tolerance = 1e-8;
};

enum class SpaStatus {
  kConverged,          // a function, gradient or parameter tolerance was met
  kMaxIterations,      // max_num_iterations ran out (the poses are the best found)
  kInvalidProblem,     // bad input (poses untouched): sizes, indices, start == end, NaN, options
  kCapacityExceeded,   // more poses or constraints than the constructor allowed (untouched)
  kLinearSolveFailed,  // 5 consecutive failed or invalid steps (the poses are the best found)
};

constexpr const char* ToString(SpaStatus status) {
  switch (status) {
    case SpaStatus::kConverged:
      return "converged";
    case SpaStatus::kMaxIterations:
      return "maximum iterations";
    case SpaStatus::kInvalidProblem:
      return "invalid problem";
    case SpaStatus::kCapacityExceeded:
      return "capacity exceeded";
    case SpaStatus::kLinearSolveFailed:
      return "linear solve failed";
  }
  return "unknown";
}

struct SpaSummary {
  SpaStatus status = SpaStatus::kInvalidProblem;
  int iterations = 0;         // as Ceres counts them
  double initial_cost = 0.0;  // 1/2 sum rho(|r|^2)
  double final_cost = 0.0;
  double seconds = 0.0;
  bool reused_symbolic = false;  // the previous Solve's ordering and symbolic analysis served
  // The constraints with use_huber, at the final poses: how many, how many the kernel
  // down-weights (rho' < 1) and how many it rejects (rho' < kRejectedRobustWeight).
  int robust_constraints = 0;
  int robust_downweighted = 0;
  int robust_rejected = 0;
};

class SparsePoseAdjustment2D {
 public:
  // Capacities: the largest problem Solve accepts (larger: kCapacityExceeded, poses untouched).
  SparsePoseAdjustment2D(int max_num_poses, int max_num_constraints);

  // Minimises the cost over the poses whose fixed[i] == 0, in place. poses.size() == fixed.size().
  // Residual per constraint exactly as section 5.5 (e_x, e_y in the start frame, e_theta
  // normalised to [-pi, pi], times the weights), options.robust_kernel on |r|^2 where
  // use_huber.
  // summary may be null.
  [[nodiscard]] SpaStatus Solve(std::span<solvers::Pose2D> poses, std::span<const uint8_t> fixed,
                                std::span<const Constraint2D> constraints,
                                const SpaOptions& options, SpaSummary* summary);

  int max_num_poses() const { return max_num_poses_; }
  int max_num_constraints() const { return max_num_constraints_; }

 private:
  using SparseMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;
  using Factor = Eigen::SimplicialLDLT<SparseMatrix, Eigen::Upper, Eigen::NaturalOrdering<int>>;

  // Where one constraint's blocks sit in the compressed upper triangle (-1: a fixed end).
  struct ConstraintSlots {
    int start_block = -1;  // permuted block index of the start pose
    int end_block = -1;
    int offdiagonal = -1;  // value index of entry (0, 0) of the off-diagonal block
  };

  bool SamePattern(std::span<const uint8_t> fixed, std::span<const Constraint2D> constraints) const;
  void Analyze(std::span<const uint8_t> fixed, std::span<const Constraint2D> constraints);
  // 1/2 sum rho over the minimiser's constraints at x (permuted variables); false if not finite.
  bool EvaluateCost(const Eigen::VectorXd& x, double* cost) const;
  // The cost, the gradient J^T f into gradient_ and J^T J into hessian_ at x.
  bool Linearize(const Eigen::VectorXd& x, double* cost);
  double FixedCost(std::span<const solvers::Pose2D> poses) const;
  double ConstraintCost(const Constraint2D& c, const solvers::Pose2D& start,
                        const solvers::Pose2D& end) const;
  // rho(s) and rho'(s) of the robust kernel.
  void Robust(double s, double* rho, double* rho1) const;
  // Fills the summary's robust_* counts at the poses.
  void CountRobust(std::span<const solvers::Pose2D> poses, SpaSummary* out) const;

  const int max_num_poses_;
  const int max_num_constraints_;
  RobustKernel2D robust_kernel_ = RobustKernel2D::kHuber;
  double huber_scale_ = 10.0;
  double dcs_phi_ = 1.0;

  // The pattern of the last analysis.
  bool analyzed_ = false;
  std::vector<uint8_t> pattern_fixed_;
  std::vector<int> pattern_ends_;  // start, end of every constraint
  bool pattern_factor_ok_ = false;

  // From the analysis.
  int num_blocks_ = 0;              // free poses the minimiser sees
  std::vector<int> block_of_pose_;  // permuted block index, or -1
  std::vector<int> pose_of_block_;
  std::vector<int> active_;             // constraints the minimiser sees
  std::vector<int> fixed_only_;         // constraints between two fixed poses
  std::vector<ConstraintSlots> slots_;  // per active constraint
  std::vector<int> diagonal_slot_;      // per block: value index of its diagonal block's (0, 0)
  std::vector<int> scalar_diagonal_;    // per scalar variable: value index of its diagonal entry
  SparseMatrix hessian_;
  SparseMatrix augmented_;
  Factor factor_;

  // Per Solve.
  std::span<const Constraint2D> constraints_;
  std::span<const solvers::Pose2D> poses_;  // the fixed poses are read from here
  Eigen::VectorXd x_;
  Eigen::VectorXd candidate_x_;
  Eigen::VectorXd gradient_;
  Eigen::VectorXd scaled_gradient_;
  Eigen::VectorXd scale_;
  Eigen::VectorXd diagonal_;
  Eigen::VectorXd step_;
  Eigen::VectorXd delta_;
  Eigen::VectorXd product_;
};

// The input checks of Solve (besides capacities): equal sizes, finite poses, measurements,
// weights and shapes, weights >= 0, indices in range, start != end, options in range.
[[nodiscard]] bool IsValidSpaProblem2D(std::span<const solvers::Pose2D> poses,
                                       std::span<const uint8_t> fixed,
                                       std::span<const Constraint2D> constraints,
                                       const SpaOptions& options);

// Residual (3) and Jacobians (3x3 row-major each) of one constraint, for tests and Ceres checks.
void EvaluateSpaResidual2D(const Constraint2D& c, const solvers::Pose2D& start,
                           const solvers::Pose2D& end, double residual[3], double jacobian_start[9],
                           double jacobian_end[9]);

// Cartographer's NormalizeAngleDifference (repeated +-2 pi into [-pi, pi]); beyond 16 pi the
// bulk is removed first by std::remainder, so no input makes the loop long.
double NormalizeAngleDifference(double difference);

}  // namespace solvers::pose_graph

#endif  // LIMO_SOLVERS_POSE_GRAPH_SPARSE_POSE_ADJUSTMENT_2D_H_
