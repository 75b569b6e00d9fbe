#include "core/scan_matcher_2d.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <vector>

namespace core {
namespace {

// Cartographer's ceres_scan_matcher_2d_test fixture: 20 x 20 cells of 1 m, max (10, 10), the
// cell centred on (-3.5, 2.5) at kMaxProbability, one point at (-3, 2).
class ScanMatcher2DTest : public ::testing::TestWithParam<ScanMatchSolver> {
 protected:
  ScanMatcher2DTest() : cells_(400, solvers::kMaxCorrespondenceCost) {
    cells_[13 * 20 + 7] = 1.f - 0.9f;
    grid_ = solvers::GridView2D{cells_.data(), 20, 20, 1.0, 10.0, 10.0};
  }

  CeresScanMatcherOptions2D Options() const {
    CeresScanMatcherOptions2D options;
    options.solver = GetParam();
    return options;
  }

  std::vector<float> cells_;
  solvers::GridView2D grid_;
  std::array<Eigen::Vector2f, 1> points_ = {Eigen::Vector2f(-3.f, 2.f)};
};

TEST_P(ScanMatcher2DTest, LocalDefaultsReproduceTheCeresReference) {
  // Reference cartographer_2d.md section 1.8, "local defaults" rows (weights 1 / 10 / 40).
  ScanMatcher2D matcher(Options(), 100);
  struct Row {
    solvers::Pose2D start;
    solvers::Pose2D result;
    double initial_cost, final_cost;
  };
  const Row rows[] = {
      {{-0.3, 0.5, 0.0}, {-0.301111733, 0.5, 1.38967e-4}, 1.451808868e-2, 1.444087568e-2},
      {{-0.3, 0.3, 0.0}, {-0.301393151, 0.301393151, -8.7072e-5}, 2.751972319e-2, 2.731894520e-2},
  };
  for (const Row& row : rows) {
    solvers::Pose2D pose;
    ScanMatcher2D::Summary summary;
    ASSERT_EQ(matcher.Match(Eigen::Vector2d(row.start.x, row.start.y), row.start, points_, grid_,
                            &pose, &summary),
              ScanMatcher2D::Status::kOk);
    EXPECT_NEAR(pose.x, row.result.x, 1e-9);
    EXPECT_NEAR(pose.y, row.result.y, 1e-9);
    EXPECT_NEAR(pose.theta, row.result.theta, 1e-9);
    EXPECT_NEAR(summary.initial_cost, row.initial_cost, 1e-11);
    EXPECT_NEAR(summary.final_cost, row.final_cost, 1e-11);
    EXPECT_EQ(summary.iterations, 2);  // iteration 0 and one step
    EXPECT_TRUE(summary.converged);
  }
}

TEST_P(ScanMatcher2DTest, UsesTheOptionWeights) {
  // Cartographer's test weights (1 / 0.1 / 1.5) let the pose move to the cell, the defaults
  // hold it near the start.
  CeresScanMatcherOptions2D options = Options();
  options.translation_weight = 0.1;
  options.rotation_weight = 1.5;
  options.ceres_solver_options.use_nonmonotonic_steps = true;
  options.ceres_solver_options.max_num_iterations = 50;
  ScanMatcher2D matcher(options, 100);
  solvers::Pose2D pose;
  ScanMatcher2D::Summary summary;
  ASSERT_EQ(
      matcher.Match(Eigen::Vector2d(-0.3, 0.3), {-0.3, 0.3, 0.0}, points_, grid_, &pose, &summary),
      ScanMatcher2D::Status::kOk);
  EXPECT_NEAR(pose.x, -0.5, 1e-2);
  EXPECT_NEAR(pose.y, 0.5, 1e-2);
  EXPECT_LT(summary.final_cost, 1e-2);
}

TEST_P(ScanMatcher2DTest, RefusesBadProblemsWithoutTouchingThePose) {
  ScanMatcher2D matcher(Options(), 2);
  solvers::Pose2D pose{7.0, 8.0, 9.0};
  ScanMatcher2D::Summary summary;
  const std::array<Eigen::Vector2f, 3> three = {
      Eigen::Vector2f(1.f, 0.f), Eigen::Vector2f(0.f, 1.f), Eigen::Vector2f(1.f, 1.f)};
  EXPECT_EQ(matcher.Match(Eigen::Vector2d::Zero(), {}, three, grid_, &pose, &summary),
            ScanMatcher2D::Status::kInvalidProblem);  // more than max_num_points
  EXPECT_EQ(matcher.Match(Eigen::Vector2d::Zero(), {}, {}, grid_, &pose, &summary),
            ScanMatcher2D::Status::kInvalidProblem);  // no points
  solvers::GridView2D empty = grid_;
  empty.correspondence_cost = nullptr;
  EXPECT_EQ(matcher.Match(Eigen::Vector2d::Zero(), {}, points_, empty, &pose, &summary),
            ScanMatcher2D::Status::kInvalidProblem);
  EXPECT_EQ(matcher.Match(Eigen::Vector2d(std::numeric_limits<double>::quiet_NaN(), 0.0), {},
                          points_, grid_, &pose, &summary),
            ScanMatcher2D::Status::kInvalidProblem);
  EXPECT_EQ(pose.x, 7.0);
  EXPECT_EQ(pose.theta, 9.0);
}

INSTANTIATE_TEST_SUITE_P(Backends, ScanMatcher2DTest,
                         ::testing::Values(ScanMatchSolver::kStaticLm, ScanMatchSolver::kCeres),
                         [](const ::testing::TestParamInfo<ScanMatchSolver>& info) {
                           return std::string(ScanMatchSolverName(info.param));
                         });

TEST(ScanMatcher2DOptionsTest, ParsesSolverNames) {
  EXPECT_EQ(ParseScanMatchSolver("static_lm"), ScanMatchSolver::kStaticLm);
  EXPECT_EQ(ParseScanMatchSolver("ceres"), ScanMatchSolver::kCeres);
  EXPECT_FALSE(ParseScanMatchSolver("g2o").has_value());
  EXPECT_FALSE(ParseScanMatchSolver("").has_value());
  EXPECT_EQ(ScanMatchSolverName(ScanMatchSolver::kCeres), "ceres");
  EXPECT_EQ(ScanMatchSolverName(ScanMatchSolver::kStaticLm), "static_lm");
}

TEST(ScanMatcher2DOptionsTest, DefaultsAreCartographers) {
  const CeresScanMatcherOptions2D options;
  EXPECT_EQ(options.occupied_space_weight, 1.0);
  EXPECT_EQ(options.translation_weight, 10.0);
  EXPECT_EQ(options.rotation_weight, 40.0);
  EXPECT_FALSE(options.ceres_solver_options.use_nonmonotonic_steps);
  EXPECT_EQ(options.ceres_solver_options.max_num_iterations, 20);
  EXPECT_EQ(options.ceres_solver_options.num_threads, 1);
  EXPECT_TRUE(ValidateCeresScanMatcherOptions2D(options).empty());
}

TEST(ScanMatcher2DOptionsTest, ValidationNamesTheBadValue) {
  CeresScanMatcherOptions2D options;
  options.translation_weight = 0.0;
  EXPECT_NE(ValidateCeresScanMatcherOptions2D(options).find("translation_weight"),
            std::string_view::npos);
  options = {};
  options.occupied_space_weight = std::numeric_limits<double>::infinity();
  EXPECT_NE(ValidateCeresScanMatcherOptions2D(options).find("occupied_space_weight"),
            std::string_view::npos);
  options = {};
  options.ceres_solver_options.max_num_iterations = 0;
  EXPECT_NE(ValidateCeresScanMatcherOptions2D(options).find("max_num_iterations"),
            std::string_view::npos);
  options = {};
  options.ceres_solver_options.num_threads = 0;
  EXPECT_NE(ValidateCeresScanMatcherOptions2D(options).find("num_threads"), std::string_view::npos);
}

}  // namespace
}  // namespace core
