#include "solvers/static_lm/static_lm_scan_matcher_2d.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <array>
#include <cmath>

#include "solvers/static_lm/internal/cartographer_test_grid_2d.h"

namespace solvers::static_lm {
namespace {

class CartographerTestGridTest : public ::testing::Test {
 protected:
  ScanMatchProblem Problem(double x, double y, const ScanMatchWeights& weights) const {
    ScanMatchProblem problem;
    problem.points = points_;
    problem.grid = grid_.View();
    problem.target_translation = Eigen::Vector2d(x, y);
    problem.initial_pose = Pose2D{x, y, 0.0};
    problem.weights = weights;
    return problem;
  }

  internal::CartographerTestGrid2D grid_;
  std::array<Eigen::Vector2f, 1> points_ = {Eigen::Vector2f(-3.f, 2.f)};
};

struct SolveRow {
  double x0, y0;
  double x, y, theta;
  double initial_cost, final_cost;
  int lm_iterations;
};

// Reference cartographer_2d.md section 1.8, local defaults (1 / 10 / 40, monotonic, 20).
TEST_F(CartographerTestGridTest, LocalDefaultsReproduceCeres) {
  const std::array<SolveRow, 2> rows = {{
      {-0.3, 0.5, -0.301111733, 0.5, 1.38967e-4, 1.451808868e-2, 1.444087568e-2, 1},
      {-0.3, 0.3, -0.301393151, 0.301393151, -8.7072e-5, 2.751972319e-2, 2.731894520e-2, 1},
  }};
  StaticLmScanMatcher2D matcher;
  for (const SolveRow& row : rows) {
    const auto result = matcher.Solve(Problem(row.x0, row.y0, ScanMatchWeights{}));
    EXPECT_EQ(result.summary.termination, TerminationType::kConvergence);
    EXPECT_NEAR(result.pose.x, row.x, 1e-9);
    EXPECT_NEAR(result.pose.y, row.y, 1e-9);
    EXPECT_NEAR(result.pose.theta, row.theta, 1e-9);
    EXPECT_NEAR(result.summary.initial_cost, row.initial_cost, 1e-11);
    EXPECT_NEAR(result.summary.final_cost, row.final_cost, 1e-11);
    // The table counts LM iterations; summary.iterations also holds iteration 0.
    EXPECT_EQ(result.summary.iterations, row.lm_iterations + 1);
  }
}

// Cartographer's IsNearly for Rigid2: relative Frobenius distance of the 3x3 matrices.
bool IsNearly(const Pose2D& pose, double x, double y, double theta, double epsilon) {
  auto matrix = [](double px, double py, double t) {
    Eigen::Matrix3d m;
    m << std::cos(t), -std::sin(t), px, std::sin(t), std::cos(t), py, 0.0, 0.0, 1.0;
    return m;
  };
  const Eigen::Matrix3d a = matrix(pose.x, pose.y, pose.theta);
  const Eigen::Matrix3d b = matrix(x, y, theta);
  return (a - b).norm() <= epsilon * std::min(a.norm(), b.norm());
}

// Cartographer's ceres_scan_matcher_2d_test (section 6.1): its options and tolerances.
TEST_F(CartographerTestGridTest, CartographerUnitTests) {
  LevenbergMarquardtOptions options;
  options.use_nonmonotonic_steps = true;
  options.max_num_iterations = 50;
  StaticLmScanMatcher2D matcher(options);
  const ScanMatchWeights weights{1.0, 0.1, 1.5};
  const std::array<std::array<double, 2>, 4> starts = {
      {{-0.5, 0.5}, {-0.3, 0.5}, {-0.45, 0.3}, {-0.3, 0.3}}};
  for (const auto& start : starts) {
    const auto result = matcher.Solve(Problem(start[0], start[1], weights));
    EXPECT_TRUE(result.summary.IsSolutionUsable());
    EXPECT_NEAR(result.summary.final_cost, 0.0, 1e-2);
    EXPECT_TRUE(IsNearly(result.pose, -0.5, 0.5, 0.0, 1e-2))
        << start[0] << " " << start[1] << " -> " << result.pose.x << " " << result.pose.y << " "
        << result.pose.theta;
  }
  // PerfectEstimate: zero gradient at iteration 0.
  const auto perfect = matcher.Solve(Problem(-0.5, 0.5, weights));
  EXPECT_EQ(perfect.summary.status, LevenbergMarquardtStatus::kGradientTolerance);
  EXPECT_EQ(perfect.summary.iterations, 1);
  EXPECT_NEAR(perfect.summary.final_cost, 5.000002384e-3, 1e-12);
}

// The section 1.8 rows with the test options (non-monotonic steps). Their paths are sensitive
// to last-bit arithmetic, so they are compared loosely.
TEST_F(CartographerTestGridTest, NonmonotonicRowsLandWhereCeresLands) {
  LevenbergMarquardtOptions options;
  options.use_nonmonotonic_steps = true;
  options.max_num_iterations = 50;
  StaticLmScanMatcher2D matcher(options);
  const ScanMatchWeights weights{1.0, 0.1, 1.5};
  const auto along_x = matcher.Solve(Problem(-0.3, 0.5, weights));
  EXPECT_NEAR(along_x.summary.initial_cost, 1.451808868e-2, 1e-11);
  EXPECT_NEAR(along_x.summary.final_cost, 5.192004218e-3, 1e-4);
  EXPECT_NEAR(along_x.pose.x, -0.491546759, 1e-2);
  EXPECT_NEAR(along_x.pose.y, 0.505218651, 1e-2);
  const auto along_xy = matcher.Solve(Problem(-0.3, 0.3, weights));
  EXPECT_NEAR(along_xy.summary.initial_cost, 2.751972319e-2, 1e-11);
  EXPECT_NEAR(along_xy.summary.final_cost, 5.389459343e-3, 1e-3);
}

TEST_F(CartographerTestGridTest, PoseGraphOptionsRow) {
  LevenbergMarquardtOptions options;
  options.use_nonmonotonic_steps = true;
  options.max_num_iterations = 10;
  StaticLmScanMatcher2D matcher(options);
  const auto result = matcher.Solve(Problem(-0.3, 0.3, ScanMatchWeights{20.0, 10.0, 1.0}));
  EXPECT_NEAR(result.summary.initial_cost, 1.100788928e1, 1e-8);
  EXPECT_NEAR(result.summary.final_cost, 9.124017356, 1e-6);
  EXPECT_NEAR(result.pose.x, -0.316347702, 1e-6);
  EXPECT_NEAR(result.pose.y, 0.316114921, 1e-6);
  EXPECT_NEAR(result.pose.theta, -2.24429e-2, 1e-6);
  EXPECT_EQ(result.summary.iterations, 11);
  EXPECT_EQ(result.summary.num_successful_steps, 5);
  EXPECT_EQ(result.summary.num_unsuccessful_steps, 6);
  EXPECT_EQ(result.summary.status, LevenbergMarquardtStatus::kMaxIterations);
}

// The matcher keeps per-point working storage between evaluations; a new solve on a new grid
// must not see the old grid through it.
TEST_F(CartographerTestGridTest, ANewGridIsNotSeenThroughStaleWorkingStorage) {
  std::array<float, 400> first;
  std::array<float, 400> second;
  first.fill(kMaxCorrespondenceCost);
  second.fill(kMaxCorrespondenceCost);
  for (int k = 0; k < 400; ++k) {
    first[k] = 0.1f + 0.8f * static_cast<float>((k * 37) % 101) / 100.f;
    second[k] = 0.1f + 0.8f * static_cast<float>((k * 53) % 97) / 96.f;
  }
  std::array<Eigen::Vector2f, 40> points;
  for (int k = 0; k < 40; ++k) {
    points[k] = Eigen::Vector2f(-6.f + 0.3f * k, 4.f - 0.2f * k);
  }
  ScanMatchProblem problem = Problem(0.1, -0.2, ScanMatchWeights{});
  problem.points = points;
  problem.grid.correspondence_cost = first.data();
  StaticLmScanMatcher2D reused;
  (void)reused.Solve(problem);
  problem.grid.correspondence_cost = second.data();
  const auto again = reused.Solve(problem);
  StaticLmScanMatcher2D fresh;
  const auto reference = fresh.Solve(problem);
  EXPECT_EQ(again.pose.x, reference.pose.x);
  EXPECT_EQ(again.pose.y, reference.pose.y);
  EXPECT_EQ(again.pose.theta, reference.pose.theta);
  EXPECT_EQ(again.summary.final_cost, reference.summary.final_cost);
  EXPECT_EQ(again.summary.iterations, reference.summary.iterations);
  EXPECT_GT(reference.summary.iterations, 1);
}

TEST_F(CartographerTestGridTest, RefusesInvalidProblems) {
  StaticLmScanMatcher2D matcher;
  ScanMatchProblem problem = Problem(-0.3, 0.3, ScanMatchWeights{});
  problem.weights.translation_weight = 0.0;
  EXPECT_EQ(matcher.Solve(problem).summary.status, LevenbergMarquardtStatus::kInvalidProblem);
  problem = Problem(-0.3, 0.3, ScanMatchWeights{});
  problem.grid.correspondence_cost = nullptr;
  EXPECT_EQ(matcher.Solve(problem).summary.status, LevenbergMarquardtStatus::kInvalidProblem);
  problem = Problem(NAN, 0.3, ScanMatchWeights{});
  const auto result = matcher.Solve(problem);
  EXPECT_EQ(result.summary.status, LevenbergMarquardtStatus::kInvalidProblem);
  EXPECT_FALSE(result.summary.IsSolutionUsable());
}

}  // namespace
}  // namespace solvers::static_lm
