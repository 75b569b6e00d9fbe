#ifndef LIMO_SOLVERS_CERES_CERES_SCAN_MATCHER_2D_H_
#define LIMO_SOLVERS_CERES_CERES_SCAN_MATCHER_2D_H_

// solvers::CeresScanMatcher2D: the reference backend. Solves a ScanMatchProblem through
// Ceres 2.1 exactly as Cartographer's CeresScanMatcher2D::Match does per scan (reference
// cartographer_2d.md section 1): a fresh ceres::Problem with one [x, y, theta] block, three
// autodiff residual blocks (occupied space with a dynamic residual count over the padded
// bicubic grid, translation delta, rotation delta), no loss, DENSE_QR, every other solver
// option at its Ceres default.
//
// Units: metres, radians; costs are Ceres costs (1/2 sum r^2). Owns nothing of the problem.
// Threads: Solve() is const and keeps no state, so one instance may serve several threads.
// Allocates: on every Solve() (Ceres builds its problem and workspace on the heap); this
// backend is the yardstick, not the steady-state solver.

#include "solvers/scan_match_problem.h"

namespace solvers {

class CeresScanMatcher2D {
 public:
  // Cartographer's ceres_solver_options (trajectory_builder_2d.ceres_scan_matcher.*).
  struct Options {
    bool use_nonmonotonic_steps = false;
    int max_num_iterations = 20;
    int num_threads = 1;
  };

  enum class Termination {
    kConvergence,    // a function, gradient or parameter tolerance was reached
    kNoConvergence,  // max_num_iterations (or the time limit) ran out
    kFailure,        // Ceres gave up (for instance 5 consecutive invalid steps)
  };

  struct Summary {
    int iterations = 0;        // ceres summary.iterations.size(): iteration 0 plus each step taken
    int successful_steps = 0;  // num_successful_steps (counts iteration 0)
    int unsuccessful_steps = 0;  // num_unsuccessful_steps
    double initial_cost = 0.0;
    double final_cost = 0.0;
    Termination termination = Termination::kFailure;
  };

  enum class Status {
    kOk,
    kInvalidProblem,  // no points, a non-finite value, a weight <= 0 or an empty grid
    kInvalidOptions,  // max_num_iterations or num_threads < 1
  };

  explicit CeresScanMatcher2D(const Options& options) : options_(options) {}

  // Solves `problem` from problem.initial_pose. On kOk writes the final pose and the
  // summary; otherwise leaves both untouched.
  [[nodiscard]] Status Solve(const ScanMatchProblem& problem, Pose2D* pose, Summary* summary) const;

  const Options& options() const { return options_; }

 private:
  const Options options_;
};

}  // namespace solvers

#endif  // LIMO_SOLVERS_CERES_CERES_SCAN_MATCHER_2D_H_
