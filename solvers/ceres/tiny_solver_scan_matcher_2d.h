#ifndef LIMO_SOLVERS_CERES_TINY_SOLVER_SCAN_MATCHER_2D_H_
#define LIMO_SOLVERS_CERES_TINY_SOLVER_SCAN_MATCHER_2D_H_

// solvers::TinySolverScanMatcher2D: the same ScanMatchProblem through Ceres' header-only
// ceres::TinySolver (LM on the normal equations, Cholesky) with
// ceres::TinySolverAutoDiffFunction over one functor computing all N + 3 residuals (the
// same functors as CeresScanMatcher2D). A second yardstick for the benchmark: TinySolver's
// own stopping rules (its function tolerance is absolute) differ from Ceres' trust-region
// minimizer, so its iterates are not Cartographer's.
//
// Units: metres, radians; costs are 1/2 sum r^2. Owns nothing of the problem.
// Threads: Solve() is const and keeps no state. Allocates: on every Solve() (TinySolver
// sizes its dynamic Eigen workspace for N + 3 residuals).

#include "solvers/scan_match_problem.h"

namespace solvers {

class TinySolverScanMatcher2D {
 public:
  // ceres::TinySolver's options; max_num_iterations defaults to Cartographer's 20 rather
  // than TinySolver's 50, the others to TinySolver's defaults.
  struct Options {
    int max_num_iterations = 20;
    double gradient_tolerance = 1e-10;
    double parameter_tolerance = 1e-8;
    double function_tolerance = 1e-6;
    double initial_trust_region_radius = 1e4;
  };

  enum class Termination {
    kGradientTooSmall,
    kRelativeStepSizeTooSmall,
    kCostTooSmall,
    kHitMaxIterations,
    kCostChangeTooSmall,
  };

  struct Summary {
    int iterations = 0;  // TinySolver's summary.iterations
    double initial_cost = 0.0;
    double final_cost = 0.0;
    Termination termination = Termination::kHitMaxIterations;
  };

  enum class Status {
    kOk,
    kInvalidProblem,  // no points, a non-finite value, a weight <= 0 or an empty grid
    kInvalidOptions,  // max_num_iterations < 1 or a tolerance/radius not positive
  };

  explicit TinySolverScanMatcher2D(const Options& options) : options_(options) {}

  // Solves `problem` from problem.initial_pose. On kOk writes the final pose and the
  // summary; otherwise leaves both untouched.
  [[nodiscard]] Status Solve(const ScanMatchProblem& problem, Pose2D* pose, Summary* summary) const;

  const Options& options() const { return options_; }

 private:
  const Options options_;
};

}  // namespace solvers

#endif  // LIMO_SOLVERS_CERES_TINY_SOLVER_SCAN_MATCHER_2D_H_
