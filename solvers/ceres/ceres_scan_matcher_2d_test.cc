// Cartographer's own scan-matcher tests (reference cartographer_2d.md sections 6.1, 6.2) and
// the Ceres 2.1 reference rows of section 1.8, run through CeresScanMatcher2D; and sanity
// checks of TinySolverScanMatcher2D on the same fixture.

#include "solvers/ceres/ceres_scan_matcher_2d.h"

#include <gtest/gtest.h>

#include <ceres/jet.h>
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <limits>
#include <ostream>
#include <vector>

#include "solvers/ceres/internal/scan_match_cost_functors_2d.h"
#include "solvers/ceres/tiny_solver_scan_matcher_2d.h"

namespace solvers {

// Test listings name a pose parameter by its values rather than its bytes.
void PrintTo(const Pose2D& pose, std::ostream* os) {
  *os << "(" << pose.x << ", " << pose.y << ", " << pose.theta << ")";
}

namespace {

// Cartographer's kMaxProbability and the correspondence cost of a cell set to it.
constexpr float kMaxProbability = 0.9f;
constexpr float kOccupiedCost = 1.f - kMaxProbability;  // 0.100000024f

// The fixture of ceres_scan_matcher_2d_test.cc: resolution 1 m, max (10, 10), 20 x 20 cells,
// cell (7, 13) (centre (-3.5, 2.5)) at kMaxProbability, one point at (-3, 2).
class CartographerFixture : public ::testing::Test {
 protected:
  CartographerFixture() : cells_(20 * 20, kMaxCorrespondenceCost) {
    cells_[13 * 20 + 7] = kOccupiedCost;
    grid_ = GridView2D{cells_.data(), 20, 20, 1.0, 10.0, 10.0};
  }

  ScanMatchProblem Problem(const Pose2D& initial, const ScanMatchWeights& weights) const {
    ScanMatchProblem problem;
    problem.points = points_;
    problem.grid = grid_;
    problem.target_translation = Eigen::Vector2d(initial.x, initial.y);
    problem.initial_pose = initial;
    problem.weights = weights;
    return problem;
  }

  std::vector<float> cells_;
  GridView2D grid_;
  std::array<Eigen::Vector2f, 1> points_ = {Eigen::Vector2f(-3.f, 2.f)};
};

// transform::IsNearly for Rigid2d: the 3x3 affine matrices agree with Eigen isApprox(eps).
bool IsNearly(const Pose2D& a, const Pose2D& b, double eps) {
  const auto matrix = [](const Pose2D& p) {
    Eigen::Matrix3d m = Eigen::Matrix3d::Identity();
    m.topLeftCorner<2, 2>() = Eigen::Rotation2Dd(p.theta).toRotationMatrix();
    m(0, 2) = p.x;
    m(1, 2) = p.y;
    return m;
  };
  return matrix(a).isApprox(matrix(b), eps);
}

TEST(OccupiedSpaceCostFunctor2DTest, SmokeTestUnknownGridReadsMaxCorrespondenceCost) {
  // occupied_space_cost_function_2d_test.cc: MapLimits(1, (1, 1), 2 x 2), all unknown.
  const std::vector<float> cells(4, kMaxCorrespondenceCost);
  const GridView2D grid{cells.data(), 2, 2, 1.0, 1.0, 1.0};
  const std::array<Eigen::Vector2f, 1> points = {Eigen::Vector2f(0.f, 0.f)};
  const ceres_internal::OccupiedSpaceCostFunctor2D functor(1.0, points, grid);
  const double pose[3] = {0.0, 0.0, 0.0};
  double residual = 0.0;
  ASSERT_TRUE(functor(pose, &residual));
  EXPECT_DOUBLE_EQ(residual, static_cast<double>(kMaxCorrespondenceCost));
}

// With the view's unknown_cost set, unknown cells and the outside read as it; known cells as
// they are.
TEST(OccupiedSpaceCostFunctor2DTest, UnknownCellsAndTheOutsideReadTheViewsUnknownCost) {
  std::vector<float> cells(16, kMaxCorrespondenceCost);
  cells[5] = 0.3f;  // cell (1, 1): centre (2.5, 2.5) with max (4, 4) and 1 m cells
  GridView2D grid{cells.data(), 4, 4, 1.0, 4.0, 4.0};
  grid.unknown_cost = 0.6f;
  const auto read = [&](float x, float y) {
    const std::array<Eigen::Vector2f, 1> points = {Eigen::Vector2f(x, y)};
    const ceres_internal::OccupiedSpaceCostFunctor2D functor(1.0, points, grid);
    const double pose[3] = {0.0, 0.0, 0.0};
    double residual = 0.0;
    EXPECT_TRUE(functor(pose, &residual));
    return residual;
  };
  EXPECT_NEAR(read(2.5f, 2.5f), 0.3, 1e-6);    // the known cell, at its centre
  EXPECT_NEAR(read(0.5f, 0.5f), 0.6, 1e-6);    // an unknown cell with unknown neighbours
  EXPECT_NEAR(read(-50.f, 20.f), 0.6, 1e-6);   // far outside the grid
  grid.unknown_cost = kMaxCorrespondenceCost;  // Cartographer's
  EXPECT_NEAR(read(0.5f, 0.5f), static_cast<double>(kMaxCorrespondenceCost), 1e-6);
}

TEST_F(CartographerFixture, OccupiedResidualAndJacobianMatchCeresReference) {
  // Section 1.8: residual and Jacobian of the occupied block alone, scale 1.
  struct Row {
    Pose2D pose;
    double r, dx, dy, dtheta;
  };
  const Row rows[] = {
      {{-0.5, 0.5, 0.0}, 0.100000023842, 0.0, 0.0, 0.0},
      {{-0.3, 0.5, 0.0}, 0.170400050926, 0.656000082970, 0.0, -1.312000165939},
      {{-0.45, 0.3, 0.0}, 0.174823242167, 0.174191823854, -0.652023089935, 1.607685622096},
      {{-0.3, 0.3, 0.0}, 0.234604872874, 0.598272050018, -0.598272050018, 0.598272050018},
      {{-0.3, 0.3, 0.1}, 0.460713663007, 0.033206087889, -1.102830782422, 3.456027236404},
      {{0.0, 0.0, 0.0}, 0.646874991246, 0.618749963120, -0.618749963120, 0.618749963120},
  };
  const ceres_internal::OccupiedSpaceCostFunctor2D functor(1.0, points_, grid_);
  using Jet = ceres::Jet<double, 3>;
  for (const Row& row : rows) {
    const Jet pose[3] = {Jet(row.pose.x, 0), Jet(row.pose.y, 1), Jet(row.pose.theta, 2)};
    Jet residual;
    ASSERT_TRUE(functor(pose, &residual));
    SCOPED_TRACE(testing::Message()
                 << "pose " << row.pose.x << " " << row.pose.y << " " << row.pose.theta);
    EXPECT_NEAR(residual.a, row.r, 1e-11);
    EXPECT_NEAR(residual.v[0], row.dx, 1e-11);
    EXPECT_NEAR(residual.v[1], row.dy, 1e-11);
    EXPECT_NEAR(residual.v[2], row.dtheta, 1e-11);
  }
}

// Cartographer's test options: weights 1 / 0.1 / 1.5, non-monotonic steps, 50 iterations.
constexpr ScanMatchWeights kTestWeights{1.0, 0.1, 1.5};
constexpr CeresScanMatcher2D::Options kTestOptions{true, 50, 1};

class CartographerMatchTest : public CartographerFixture,
                              public ::testing::WithParamInterface<Pose2D> {};

TEST_P(CartographerMatchTest, ConvergesToTheOccupiedCell) {
  // ceres_scan_matcher_2d_test.cc TestFromInitialPose: final cost near 0 (1e-2) and the pose
  // IsNearly Translation(-0.5, 0.5) with eps 1e-2.
  const CeresScanMatcher2D matcher(kTestOptions);
  Pose2D pose;
  CeresScanMatcher2D::Summary summary;
  ASSERT_EQ(matcher.Solve(Problem(GetParam(), kTestWeights), &pose, &summary),
            CeresScanMatcher2D::Status::kOk);
  EXPECT_NEAR(summary.final_cost, 0.0, 1e-2);
  EXPECT_TRUE(IsNearly(pose, Pose2D{-0.5, 0.5, 0.0}, 1e-2))
      << pose.x << " " << pose.y << " " << pose.theta;
}

INSTANTIATE_TEST_SUITE_P(CartographerTests, CartographerMatchTest,
                         ::testing::Values(Pose2D{-0.5, 0.5, 0.0},    // testPerfectEstimate
                                           Pose2D{-0.3, 0.5, 0.0},    // testOptimizeAlongX
                                           Pose2D{-0.45, 0.3, 0.0},   // testOptimizeAlongY
                                           Pose2D{-0.3, 0.3, 0.0}));  // testOptimizeAlongXY

struct ReferenceSolve {
  const char* name;
  ScanMatchWeights weights;
  CeresScanMatcher2D::Options options;
  Pose2D start;
  Pose2D result;
  double theta_tolerance;  // the reference prints theta to 5 significant digits
  double initial_cost;
  double final_cost;
  int iterations;  // LM iterations, i.e. summary.iterations.size() - 1
  int successful;  // accepted steps including iteration 0 (-1: not given)
  int unsuccessful;
  CeresScanMatcher2D::Termination termination;
};

// gtest names the parameter in test listings; print its name rather than its bytes.
void PrintTo(const ReferenceSolve& solve, std::ostream* os) { *os << solve.name; }

class ReferenceSolveTest : public CartographerFixture,
                           public ::testing::WithParamInterface<ReferenceSolve> {};

TEST_P(ReferenceSolveTest, ReproducesCeres21Reference) {
  const ReferenceSolve& ref = GetParam();
  const CeresScanMatcher2D matcher(ref.options);
  Pose2D pose;
  CeresScanMatcher2D::Summary summary;
  ASSERT_EQ(matcher.Solve(Problem(ref.start, ref.weights), &pose, &summary),
            CeresScanMatcher2D::Status::kOk);
  EXPECT_NEAR(pose.x, ref.result.x, 1e-9);
  EXPECT_NEAR(pose.y, ref.result.y, 1e-9);
  EXPECT_NEAR(pose.theta, ref.result.theta, ref.theta_tolerance);
  EXPECT_NEAR(summary.initial_cost, ref.initial_cost, 1e-9 * ref.initial_cost);
  EXPECT_NEAR(summary.final_cost, ref.final_cost, 1e-9 * ref.final_cost);
  EXPECT_EQ(summary.iterations - 1, ref.iterations);
  if (ref.successful >= 0) {
    EXPECT_EQ(summary.successful_steps, ref.successful);
    EXPECT_EQ(summary.unsuccessful_steps, ref.unsuccessful);
  }
  EXPECT_EQ(summary.termination, ref.termination);
}

using T = CeresScanMatcher2D::Termination;
constexpr ScanMatchWeights kLocalWeights{1.0, 10.0, 40.0};
constexpr CeresScanMatcher2D::Options kLocalOptions{false, 20, 1};
constexpr ScanMatchWeights kPoseGraphWeights{20.0, 10.0, 1.0};
constexpr CeresScanMatcher2D::Options kPoseGraphOptions{true, 10, 1};

INSTANTIATE_TEST_SUITE_P(Section18, ReferenceSolveTest,
                         ::testing::Values(ReferenceSolve{"TestPerfectEstimate",
                                                          kTestWeights,
                                                          kTestOptions,
                                                          {-0.5, 0.5, 0.0},
                                                          {-0.5, 0.5, 0.0},
                                                          0.0,
                                                          5.000002384e-3,
                                                          5.000002384e-3,
                                                          0,
                                                          1,
                                                          0,
                                                          T::kConvergence},
                                           ReferenceSolve{"TestAlongX",
                                                          kTestWeights,
                                                          kTestOptions,
                                                          {-0.3, 0.5, 0.0},
                                                          {-0.491546759, 0.505218651, 1.8788e-3},
                                                          1e-7,
                                                          1.451808868e-2,
                                                          5.192004218e-3,
                                                          50,
                                                          46,
                                                          5,
                                                          T::kNoConvergence},
                                           ReferenceSolve{"TestAlongY",
                                                          kTestWeights,
                                                          kTestOptions,
                                                          {-0.45, 0.3, 0.0},
                                                          {-0.504226133, 0.486887574, -2.7879e-3},
                                                          1e-7,
                                                          1.528158300e-2,
                                                          5.202966935e-3,
                                                          50,
                                                          46,
                                                          5,
                                                          T::kNoConvergence},
                                           ReferenceSolve{"TestAlongXY",
                                                          kTestWeights,
                                                          kTestOptions,
                                                          {-0.3, 0.3, 0.0},
                                                          {-0.497064606, 0.492173100, -9.8494e-4},
                                                          1e-8,
                                                          2.751972319e-2,
                                                          5.389459343e-3,
                                                          49,
                                                          45,
                                                          5,
                                                          T::kConvergence},
                                           ReferenceSolve{"LocalAlongX",
                                                          kLocalWeights,
                                                          kLocalOptions,
                                                          {-0.3, 0.5, 0.0},
                                                          {-0.301111733, 0.5, 1.38967e-4},
                                                          1e-9,
                                                          1.451808868e-2,
                                                          1.444087568e-2,
                                                          1,
                                                          -1,
                                                          -1,
                                                          T::kConvergence},
                                           ReferenceSolve{"LocalAlongXY",
                                                          kLocalWeights,
                                                          kLocalOptions,
                                                          {-0.3, 0.3, 0.0},
                                                          {-0.301393151, 0.301393151, -8.7072e-5},
                                                          1e-9,
                                                          2.751972319e-2,
                                                          2.731894520e-2,
                                                          1,
                                                          -1,
                                                          -1,
                                                          T::kConvergence},
                                           ReferenceSolve{"PoseGraphAlongXY",
                                                          kPoseGraphWeights,
                                                          kPoseGraphOptions,
                                                          {-0.3, 0.3, 0.0},
                                                          {-0.316347702, 0.316114921, -2.24429e-2},
                                                          1e-7,
                                                          1.100788928e1,
                                                          9.124017356,
                                                          10,
                                                          5,
                                                          6,
                                                          T::kNoConvergence}),
                         [](const ::testing::TestParamInfo<ReferenceSolve>& info) {
                           return info.param.name;
                         });

TEST_F(CartographerFixture, RejectsProblemsCeresWouldCheckFailOn) {
  const CeresScanMatcher2D matcher(kLocalOptions);
  Pose2D pose{1.0, 2.0, 3.0};
  CeresScanMatcher2D::Summary summary;
  const ScanMatchProblem good = Problem({-0.3, 0.5, 0.0}, kLocalWeights);

  ScanMatchProblem p = good;
  p.points = {};
  EXPECT_EQ(matcher.Solve(p, &pose, &summary), CeresScanMatcher2D::Status::kInvalidProblem);
  p = good;
  p.weights.translation_weight = 0.0;
  EXPECT_EQ(matcher.Solve(p, &pose, &summary), CeresScanMatcher2D::Status::kInvalidProblem);
  p = good;
  p.grid.correspondence_cost = nullptr;
  EXPECT_EQ(matcher.Solve(p, &pose, &summary), CeresScanMatcher2D::Status::kInvalidProblem);
  p = good;
  p.grid.resolution = 0.0;
  EXPECT_EQ(matcher.Solve(p, &pose, &summary), CeresScanMatcher2D::Status::kInvalidProblem);
  p = good;
  p.initial_pose.theta = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(matcher.Solve(p, &pose, &summary), CeresScanMatcher2D::Status::kInvalidProblem);
  const std::array<Eigen::Vector2f, 1> inf_point = {
      Eigen::Vector2f(std::numeric_limits<float>::infinity(), 0.f)};
  p = good;
  p.points = inf_point;
  EXPECT_EQ(matcher.Solve(p, &pose, &summary), CeresScanMatcher2D::Status::kInvalidProblem);
  EXPECT_EQ(CeresScanMatcher2D({false, 0, 1}).Solve(good, &pose, &summary),
            CeresScanMatcher2D::Status::kInvalidOptions);
  // Untouched on failure.
  EXPECT_EQ(pose.x, 1.0);
  EXPECT_EQ(pose.theta, 3.0);
}

TEST_F(CartographerFixture, TinySolverReachesTheCeresOptimumOnLocalDefaults) {
  const CeresScanMatcher2D ceres_matcher(kLocalOptions);
  const TinySolverScanMatcher2D tiny_matcher({});
  for (const Pose2D& start : {Pose2D{-0.3, 0.5, 0.0}, Pose2D{-0.3, 0.3, 0.0}}) {
    const ScanMatchProblem problem = Problem(start, kLocalWeights);
    Pose2D ceres_pose, tiny_pose;
    CeresScanMatcher2D::Summary ceres_summary;
    TinySolverScanMatcher2D::Summary tiny_summary;
    ASSERT_EQ(ceres_matcher.Solve(problem, &ceres_pose, &ceres_summary),
              CeresScanMatcher2D::Status::kOk);
    ASSERT_EQ(tiny_matcher.Solve(problem, &tiny_pose, &tiny_summary),
              TinySolverScanMatcher2D::Status::kOk);
    EXPECT_NEAR(tiny_summary.initial_cost, ceres_summary.initial_cost, 1e-12);
    EXPECT_LT(tiny_summary.final_cost, tiny_summary.initial_cost);
    EXPECT_NEAR(tiny_summary.final_cost, ceres_summary.final_cost, 1e-4);
    EXPECT_NEAR(tiny_pose.x, ceres_pose.x, 1e-3);
    EXPECT_NEAR(tiny_pose.y, ceres_pose.y, 1e-3);
    EXPECT_NEAR(tiny_pose.theta, ceres_pose.theta, 1e-3);
    EXPECT_GE(tiny_summary.iterations, 1);
  }
  ScanMatchProblem bad = Problem({-0.3, 0.5, 0.0}, kLocalWeights);
  bad.weights.rotation_weight = -1.0;
  Pose2D pose;
  TinySolverScanMatcher2D::Summary summary;
  EXPECT_EQ(tiny_matcher.Solve(bad, &pose, &summary),
            TinySolverScanMatcher2D::Status::kInvalidProblem);
}

}  // namespace
}  // namespace solvers
