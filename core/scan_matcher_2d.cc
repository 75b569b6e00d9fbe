#include "core/scan_matcher_2d.h"

#include <algorithm>
#include <cmath>

#include "core/check.h"
#include "solvers/ceres/ceres_scan_matcher_2d.h"
#include "solvers/static_lm/edge_occupied_space_2d.h"
#include "solvers/static_lm/static_lm_scan_matcher_2d.h"
#include "solvers/static_lm/vertex_pose_2d.h"

namespace core {

std::optional<ScanMatchSolver> ParseScanMatchSolver(std::string_view name) {
  if (name == "static_lm") return ScanMatchSolver::kStaticLm;
  if (name == "ceres") return ScanMatchSolver::kCeres;
  return std::nullopt;
}

std::string_view ScanMatchSolverName(const ScanMatchSolver solver) {
  return solver == ScanMatchSolver::kCeres ? "ceres" : "static_lm";
}

std::string_view ValidateCeresScanMatcherOptions2D(const CeresScanMatcherOptions2D& options) {
  const auto positive = [](double v) { return v > 0.0 && std::isfinite(v); };
  if (!positive(options.occupied_space_weight)) {
    return "ceres_scan_matcher.occupied_space_weight must be a positive number";
  }
  if (!positive(options.translation_weight)) {
    return "ceres_scan_matcher.translation_weight must be a positive number";
  }
  if (!positive(options.rotation_weight)) {
    return "ceres_scan_matcher.rotation_weight must be a positive number";
  }
  if (options.ceres_solver_options.max_num_iterations < 1 ||
      options.ceres_solver_options.max_num_iterations > 1000) {
    return "ceres_scan_matcher.ceres_solver_options.max_num_iterations must be in [1, 1000]";
  }
  if (options.ceres_solver_options.num_threads < 1) {
    return "ceres_scan_matcher.ceres_solver_options.num_threads must be at least 1";
  }
  if (options.solver != ScanMatchSolver::kStaticLm && options.solver != ScanMatchSolver::kCeres) {
    return "ceres_scan_matcher.solver must be \"static_lm\" or \"ceres\"";
  }
  return {};
}

struct ScanMatcher2D::Backends {
  explicit Backends(const CeresScanMatcherOptions2D& options)
      : ceres(solvers::CeresScanMatcher2D::Options{
            options.ceres_solver_options.use_nonmonotonic_steps,
            options.ceres_solver_options.max_num_iterations,
            options.ceres_solver_options.num_threads}),
        static_lm(StaticLmOptions(options)) {}

  static solvers::static_lm::StaticLmScanMatcher2D::Options StaticLmOptions(
      const CeresScanMatcherOptions2D& options) {
    solvers::static_lm::StaticLmScanMatcher2D::Options lm;  // Ceres' defaults otherwise
    lm.use_nonmonotonic_steps = options.ceres_solver_options.use_nonmonotonic_steps;
    lm.max_num_iterations = options.ceres_solver_options.max_num_iterations;
    return lm;
  }

  solvers::CeresScanMatcher2D ceres;
  solvers::static_lm::StaticLmScanMatcher2D static_lm;
};

ScanMatcher2D::ScanMatcher2D(const CeresScanMatcherOptions2D& options, const int max_num_points)
    : options_(options), max_num_points_(max_num_points) {
  LIMO_CHECK(ValidateCeresScanMatcherOptions2D(options).empty());
  LIMO_CHECK(max_num_points > 0 &&
             max_num_points <= solvers::static_lm::ScanMatchLmProblem::kMaxNumPoints);
  backends_ = std::make_unique<Backends>(options_);
}

ScanMatcher2D::~ScanMatcher2D() = default;

ScanMatcher2D::Status ScanMatcher2D::Match(const Eigen::Vector2d& target_translation,
                                           const solvers::Pose2D& initial_pose_estimate,
                                           const std::span<const Eigen::Vector2f> point_cloud,
                                           const solvers::GridView2D& grid,
                                           solvers::Pose2D* pose_estimate, Summary* summary) {
  solvers::ScanMatchProblem problem;
  problem.points = point_cloud;
  problem.grid = grid;
  problem.target_translation = target_translation;
  problem.initial_pose = initial_pose_estimate;
  problem.weights = solvers::ScanMatchWeights{
      options_.occupied_space_weight, options_.translation_weight, options_.rotation_weight};
  return Solve(problem, pose_estimate, summary);
}

ScanMatcher2D::Status ScanMatcher2D::Solve(const solvers::ScanMatchProblem& problem,
                                           solvers::Pose2D* pose_estimate, Summary* summary) {
  // An empty cloud is refused for both backends (Cartographer's 1/sqrt(N) scaling is
  // undefined for it and Ceres refuses a block without residuals).
  if (problem.points.empty() || problem.points.size() > static_cast<std::size_t>(max_num_points_)) {
    return Status::kInvalidProblem;
  }
  if (options_.solver == ScanMatchSolver::kStaticLm) {
    const solvers::static_lm::StaticLmScanMatchResult result = backends_->static_lm.Solve(problem);
    if (result.summary.status == solvers::static_lm::LevenbergMarquardtStatus::kInvalidProblem ||
        result.summary.status == solvers::static_lm::LevenbergMarquardtStatus::kTooManyResiduals) {
      return Status::kInvalidProblem;
    }
    if (!result.summary.IsSolutionUsable()) return Status::kSolverFailed;
    *pose_estimate = result.pose;
    summary->iterations = result.summary.iterations;
    summary->successful_steps = result.summary.num_successful_steps;
    summary->unsuccessful_steps = result.summary.num_unsuccessful_steps;
    summary->initial_cost = result.summary.initial_cost;
    summary->final_cost = result.summary.final_cost;
    summary->converged =
        result.summary.termination == solvers::static_lm::TerminationType::kConvergence;
    return Status::kOk;
  }
  solvers::CeresScanMatcher2D::Summary ceres_summary;
  solvers::Pose2D pose;
  switch (backends_->ceres.Solve(problem, &pose, &ceres_summary)) {
    case solvers::CeresScanMatcher2D::Status::kOk:
      break;
    case solvers::CeresScanMatcher2D::Status::kInvalidProblem:
      return Status::kInvalidProblem;
    default:
      return Status::kSolverFailed;
  }
  if (ceres_summary.termination == solvers::CeresScanMatcher2D::Termination::kFailure) {
    return Status::kSolverFailed;
  }
  *pose_estimate = pose;
  summary->iterations = ceres_summary.iterations;
  summary->successful_steps = ceres_summary.successful_steps;
  summary->unsuccessful_steps = ceres_summary.unsuccessful_steps;
  summary->initial_cost = ceres_summary.initial_cost;
  summary->final_cost = ceres_summary.final_cost;
  summary->converged =
      ceres_summary.termination == solvers::CeresScanMatcher2D::Termination::kConvergence;
  return Status::kOk;
}

Eigen::Matrix2d TranslationInformation2D(std::span<const Eigen::Vector2f> points,
                                         const solvers::GridView2D& grid,
                                         const solvers::Pose2D& pose) {
  const solvers::static_lm::EdgeOccupiedSpace edge(1.0, points, grid);
  const solvers::static_lm::VertexPose2D vertex(pose);
  double xx = 0.0;
  double xy = 0.0;
  double yy = 0.0;
  for (int i = 0; i < edge.num_residuals(); ++i) {
    double residual = 0.0;
    Eigen::Matrix<double, 1, 3> jacobian;
    if (!edge.EvaluatePoint(vertex, i, &residual, &jacobian)) continue;
    xx += jacobian[0] * jacobian[0];
    xy += jacobian[0] * jacobian[1];
    yy += jacobian[1] * jacobian[1];
  }
  Eigen::Matrix2d information;
  information << xx, xy, xy, yy;
  return information;
}

namespace {

// The eigenvalues of the symmetric [[xx, xy], [xy, yy]] of an information, smaller first.
void Eigenvalues2D(const Eigen::Matrix2d& information, double* smaller, double* larger) {
  const double xx = information(0, 0);
  const double xy = information(0, 1);
  const double yy = information(1, 1);
  const double mean = 0.5 * (xx + yy);
  const double spread = std::hypot(0.5 * (xx - yy), xy);
  *smaller = mean - spread;
  *larger = mean + spread;
}

}  // namespace

double InformationRatio2D(const Eigen::Matrix2d& information) {
  double smaller = 0.0;
  double largest = 0.0;
  Eigenvalues2D(information, &smaller, &largest);
  if (!(largest > 0.0) || !std::isfinite(largest)) return 0.0;
  return std::max(0.0, smaller) / largest;
}

double TranslationInformationRatio2D(std::span<const Eigen::Vector2f> points,
                                     const solvers::GridView2D& grid, const solvers::Pose2D& pose) {
  return InformationRatio2D(TranslationInformation2D(points, grid, pose));
}

bool InformationShape2D(const Eigen::Matrix2d& information, double frame_theta, double* xx,
                        double* xy, double* yy) {
  double smaller = 0.0;
  double largest = 0.0;
  Eigenvalues2D(information, &smaller, &largest);
  if (!(largest > 0.0) || !std::isfinite(largest) || !std::isfinite(frame_theta)) return false;
  // The eigenvector of the larger eigenvalue, at angle phi in the grid's frame; in the frame
  // turned by frame_theta it lies at phi - frame_theta.
  const double phi =
      0.5 * std::atan2(2.0 * information(0, 1), information(0, 0) - information(1, 1)) -
      frame_theta;
  const double weak = std::sqrt(std::max(0.0, smaller) / largest);
  const double c = std::cos(phi);
  const double s = std::sin(phi);
  // S = V diag(1, weak) V^T, V = [[c, -s], [s, c]]: 1 along phi, weak across.
  *xx = c * c + weak * s * s;
  *xy = (1.0 - weak) * c * s;
  *yy = s * s + weak * c * c;
  return true;
}

}  // namespace core
