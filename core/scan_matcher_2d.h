#ifndef LIMO_CORE_SCAN_MATCHER_2D_H_
#define LIMO_CORE_SCAN_MATCHER_2D_H_

// core::ScanMatcher2D: the scan-matcher front of local SLAM, Cartographer's
// CeresScanMatcher2D::Match (reference cartographer_2d.md section 1) with the backend chosen
// by an option: "static_lm" (solvers/static_lm/, allocation-free) or "ceres"
// (solvers/ceres/, Ceres 2.1 exactly as Cartographer calls it; allocates per match).
//
// Options carry Cartographer's names (trajectory_builder_2d.ceres_scan_matcher.*) and its 2D
// defaults. Match() builds the ScanMatchProblem (target translation, initial pose whose angle
// is the rotation target, points, grid view, the option weights) and hands it to the backend.
//
// Units: metres, radians; costs are Ceres costs (1/2 sum r^2). Owns its backend; the points
// and grid of a match belong to the caller. Threads: one thread at a time (the static LM
// keeps its working storage in members). Allocates: constructor only with "static_lm"; on
// every Match() with "ceres".

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <span>
#include <string_view>

#include "solvers/scan_match_problem.h"

namespace core {

enum class ScanMatchSolver { kStaticLm, kCeres };

// "static_lm" or "ceres"; std::nullopt for anything else.
[[nodiscard]] std::optional<ScanMatchSolver> ParseScanMatchSolver(std::string_view name);
std::string_view ScanMatchSolverName(ScanMatchSolver solver);

// trajectory_builder_2d.ceres_scan_matcher, with Cartographer's 2D defaults.
struct CeresScanMatcherOptions2D {
  double occupied_space_weight = 1.0;
  double translation_weight = 10.0;
  double rotation_weight = 40.0;
  struct CeresSolverOptions {
    bool use_nonmonotonic_steps = false;
    int max_num_iterations = 20;
    int num_threads = 1;
  } ceres_solver_options;
  // Our addition: which backend solves the problem.
  ScanMatchSolver solver = ScanMatchSolver::kStaticLm;
};

// Empty when the options are valid, otherwise a message naming the bad value.
[[nodiscard]] std::string_view ValidateCeresScanMatcherOptions2D(
    const CeresScanMatcherOptions2D& options);

// The smaller over the larger eigenvalue of the translation block of J^T J, J the Jacobian
// of the occupied-space residuals of `points` (tracking frame) placed at `pose` on `grid`:
// near 0 where the scan slides along the grid's walls (a corridor), near 1 where it is held
// in every direction; 0 when nothing constrains it. Allocates: never.
// Below this ratio a scan is corridor-like (the corridor of the pose graph's test gives
// below 0.02, a closed room above 0.2): the prediction decides its pose along the walls.
inline constexpr double kWeakConstraintRatio = 0.05;
[[nodiscard]] double TranslationInformationRatio2D(std::span<const Eigen::Vector2f> points,
                                                   const solvers::GridView2D& grid,
                                                   const solvers::Pose2D& pose);
// The translation block of that J^T J itself, [[xx, xy], [xy, yy]] in the grid's frame
// (per square metre of pose error, summed over the points). Allocates: never.
[[nodiscard]] Eigen::Matrix2d TranslationInformation2D(std::span<const Eigen::Vector2f> points,
                                                       const solvers::GridView2D& grid,
                                                       const solvers::Pose2D& pose);
// The smaller over the larger eigenvalue of a symmetric 2 x 2 information; 0 if its larger
// one is not positive and finite.
[[nodiscard]] double InformationRatio2D(const Eigen::Matrix2d& information);
// The symmetric square root S of the information divided by its larger eigenvalue, expressed
// in a frame turned by frame_theta from the information's: S has eigenvalue 1 along the best
// held direction and sqrt(ratio) across it, so a constraint's residual r = w S e keeps its
// weight w where the match is held and pulls less where it slides. False (outputs untouched)
// if the information has no positive, finite eigenvalue or frame_theta is not finite.
[[nodiscard]] bool InformationShape2D(const Eigen::Matrix2d& information, double frame_theta,
                                      double* xx, double* xy, double* yy);

class ScanMatcher2D {
 public:
  struct Summary {
    int iterations = 0;  // iteration 0 plus each LM step (Ceres' summary.iterations.size())
    int successful_steps = 0;
    int unsuccessful_steps = 0;
    double initial_cost = 0.0;
    double final_cost = 0.0;
    bool converged = false;  // a tolerance was reached (false: iterations ran out or failure)
  };

  enum class Status {
    kOk,
    kInvalidProblem,  // no points, too many points, non-finite values or an empty grid
    kSolverFailed,    // the backend could not produce a pose
  };

  // The options must be valid (ValidateCeresScanMatcherOptions2D). `max_num_points` bounds
  // the points per match (the static LM sizes its residual storage with it).
  ScanMatcher2D(const CeresScanMatcherOptions2D& options, int max_num_points);
  ~ScanMatcher2D();
  ScanMatcher2D(const ScanMatcher2D&) = delete;
  ScanMatcher2D& operator=(const ScanMatcher2D&) = delete;

  // Cartographer's Match(target_translation, initial_pose_estimate, point_cloud, grid).
  [[nodiscard]] Status Match(const Eigen::Vector2d& target_translation,
                             const solvers::Pose2D& initial_pose_estimate,
                             std::span<const Eigen::Vector2f> point_cloud,
                             const solvers::GridView2D& grid, solvers::Pose2D* pose_estimate,
                             Summary* summary);

  // Solves `problem` as given (its own weights), with this matcher's backend and iteration
  // options.
  [[nodiscard]] Status Solve(const solvers::ScanMatchProblem& problem,
                             solvers::Pose2D* pose_estimate, Summary* summary);

  const CeresScanMatcherOptions2D& options() const { return options_; }

 private:
  struct Backends;

  const CeresScanMatcherOptions2D options_;
  const int max_num_points_;
  std::unique_ptr<Backends> backends_;
};

}  // namespace core

#endif  // LIMO_CORE_SCAN_MATCHER_2D_H_
