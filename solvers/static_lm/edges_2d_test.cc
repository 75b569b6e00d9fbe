#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/QR>
#include <array>
#include <cmath>
#include <random>
#include <utility>
#include <vector>

#include "solvers/static_lm/bicubic_grid_2d.h"
#include "solvers/static_lm/edge_occupied_space_2d.h"
#include "solvers/static_lm/edge_rotation_delta_2d.h"
#include "solvers/static_lm/edge_translation_delta_2d.h"
#include "solvers/static_lm/internal/cartographer_test_grid_2d.h"
#include "solvers/static_lm/levenberg_marquardt.h"
#include "solvers/static_lm/static_lm_scan_matcher_2d.h"
#include "solvers/static_lm/vertex_pose_2d.h"

namespace solvers::static_lm {
namespace {

struct TableRow {
  Eigen::Vector3d pose;
  double r;
  Eigen::Vector3d jacobian;
};

// Reference cartographer_2d.md section 1.8: the occupied block alone, s = 1, point (-3, 2).
const std::array<TableRow, 6> kTable = {{
    {{-0.5, 0.5, 0.0}, 0.100000023842, {0.0, 0.0, 0.0}},
    {{-0.3, 0.5, 0.0}, 0.170400050926, {0.656000082970, 0.0, -1.312000165939}},
    {{-0.45, 0.3, 0.0}, 0.174823242167, {0.174191823854, -0.652023089935, 1.607685622096}},
    {{-0.3, 0.3, 0.0}, 0.234604872874, {0.598272050018, -0.598272050018, 0.598272050018}},
    {{-0.3, 0.3, 0.1}, 0.460713663007, {0.033206087889, -1.102830782422, 3.456027236404}},
    {{0.0, 0.0, 0.0}, 0.646874991246, {0.618749963120, -0.618749963120, 0.618749963120}},
}};

// The table gives 12 decimals.
constexpr double kTableTolerance = 1e-11;

TEST(EdgeOccupiedSpaceTest, ReproducesTheReferenceTable) {
  const internal::CartographerTestGrid2D grid;
  const std::array<Eigen::Vector2f, 1> points = {Eigen::Vector2f(-3.f, 2.f)};
  const EdgeOccupiedSpace edge(1.0, points, grid.View());
  for (const TableRow& row : kTable) {
    const VertexPose2D vertex(row.pose);
    double r = 0.0;
    Eigen::Matrix<double, 1, 3> jacobian;
    ASSERT_TRUE(edge.EvaluatePoint(vertex, 0, &r, &jacobian));
    EXPECT_NEAR(r, row.r, kTableTolerance) << row.pose.transpose();
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(jacobian[k], row.jacobian[k], kTableTolerance) << row.pose.transpose();
    }
    const Jet3 jet = edge.EvaluatePointJet(vertex, 0);
    EXPECT_NEAR(jet.a, row.r, kTableTolerance);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(jet.v[k], row.jacobian[k], kTableTolerance);
  }
}

TEST(EdgeOccupiedSpaceTest, UnknownGridReadsExactlyMaxCorrespondenceCost) {
  // Cartographer's occupied_space_cost_function_2d_test SmokeTest (section 6.2).
  const std::array<float, 4> cells = {kMaxCorrespondenceCost, kMaxCorrespondenceCost,
                                      kMaxCorrespondenceCost, kMaxCorrespondenceCost};
  GridView2D view;
  view.correspondence_cost = cells.data();
  view.num_x_cells = 2;
  view.num_y_cells = 2;
  view.resolution = 1.0;
  view.max_x = 1.0;
  view.max_y = 1.0;
  const std::array<Eigen::Vector2f, 1> points = {Eigen::Vector2f(0.f, 0.f)};
  const EdgeOccupiedSpace edge(1.0, points, view);
  double r = 0.0;
  ASSERT_TRUE(edge.EvaluatePoint(VertexPose2D(Eigen::Vector3d::Zero()), 0, &r, nullptr));
  EXPECT_EQ(r, static_cast<double>(kMaxCorrespondenceCost));
}

// A 30 x 40 grid of random costs in [0.1, 0.9] with random points around and beyond it, so
// that interior, border and outside neighbourhoods are all exercised.
class RandomGridTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> cost(0.1f, 0.9f);
    cells_.resize(kNumX * kNumY);
    for (float& c : cells_) c = cost(rng);
    view_.correspondence_cost = cells_.data();
    view_.num_x_cells = kNumX;
    view_.num_y_cells = kNumY;
    view_.resolution = 0.05;
    view_.max_x = 1.3;
    view_.max_y = 0.9;
    std::uniform_real_distribution<float> px(-1.2f, 1.4f);
    std::uniform_real_distribution<float> py(-1.1f, 1.0f);
    for (int i = 0; i < 200; ++i) points_.emplace_back(px(rng), py(rng));
  }

  // The (row, col) cell a point falls in at pose x.
  std::pair<long, long> CellOf(const Eigen::Vector3d& x, const Eigen::Vector2f& p) const {
    const double wx = std::cos(x[2]) * p.x() - std::sin(x[2]) * p.y() + x[0];
    const double wy = std::sin(x[2]) * p.x() + std::cos(x[2]) * p.y() + x[1];
    return {static_cast<long>(std::floor((view_.max_x - wx) / view_.resolution - 0.5)),
            static_cast<long>(std::floor((view_.max_y - wy) / view_.resolution - 0.5))};
  }

  static constexpr int kNumX = 30;  // along world -y
  static constexpr int kNumY = 40;  // along world -x
  std::vector<float> cells_;
  std::vector<Eigen::Vector2f> points_;
  GridView2D view_;
};

TEST_F(RandomGridTest, ChainRuleMatchesCartographerJetsAndFiniteDifferences) {
  const EdgeOccupiedSpace edge(1.7, points_, view_);
  const VertexPose2D vertex(Eigen::Vector3d(0.013, -0.021, 0.3));
  int num_checked = 0;
  for (int i = 0; i < edge.num_residuals(); ++i) {
    double r = 0.0;
    Eigen::Matrix<double, 1, 3> jacobian;
    ASSERT_TRUE(edge.EvaluatePoint(vertex, i, &r, &jacobian));
    const Jet3 jet = edge.EvaluatePointJet(vertex, i);
    EXPECT_EQ(r, jet.a) << "point " << i;  // the same operations: bit-identical values
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(jacobian[k], jet.v[k], 1e-12 * (1.0 + std::abs(jet.v[k]))) << "point " << i;
      // Central differences. The padded coordinate quantises the fraction to 2^-23 cells,
      // so h is 1/100 of a cell; the residual is only C1 across cell borders, so samples
      // whose interval crosses one are skipped.
      constexpr double kH = 5e-4;
      Eigen::Vector3d lo = vertex.estimate();
      Eigen::Vector3d hi = vertex.estimate();
      lo[k] -= kH;
      hi[k] += kH;
      if (CellOf(lo, points_[i]) != CellOf(hi, points_[i])) continue;
      ++num_checked;
      double r_lo = 0.0;
      double r_hi = 0.0;
      ASSERT_TRUE(edge.EvaluatePoint(VertexPose2D(lo), i, &r_lo, nullptr));
      ASSERT_TRUE(edge.EvaluatePoint(VertexPose2D(hi), i, &r_hi, nullptr));
      EXPECT_NEAR(jacobian[k], (r_hi - r_lo) / (2.0 * kH), 2e-3 * (1.0 + std::abs(jacobian[k])))
          << "point " << i << " k " << k;
    }
  }
  EXPECT_GT(num_checked, 300);
}

TEST_F(RandomGridTest, InteriorFastPathEqualsPerSampleAdapter) {
  const BicubicGrid2D grid(view_);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> row(-3.0, kNumY + 3.0);
  std::uniform_real_distribution<double> col(-3.0, kNumX + 3.0);
  for (int n = 0; n < 2000; ++n) {
    const double r = row(rng) + BicubicGrid2D::kPadding;
    const double c = col(rng) + BicubicGrid2D::kPadding;
    double f = 0.0, dfdr = 0.0, dfdc = 0.0;
    ASSERT_TRUE(grid.Evaluate(r, c, &f, &dfdr, &dfdc));
    // The slow reference: every sample through GetValue.
    const int r0 = static_cast<int>(std::floor(r));
    const int c0 = static_cast<int>(std::floor(c));
    double fk[4], dfk[4];
    for (int k = 0; k < 4; ++k) {
      BicubicGrid2D::Spline(grid.GetValue(r0 - 1 + k, c0 - 1), grid.GetValue(r0 - 1 + k, c0),
                            grid.GetValue(r0 - 1 + k, c0 + 1), grid.GetValue(r0 - 1 + k, c0 + 2),
                            c - c0, &fk[k], &dfk[k]);
    }
    double f_ref = 0.0, dfdr_ref = 0.0, dfdc_ref = 0.0;
    BicubicGrid2D::Spline(fk[0], fk[1], fk[2], fk[3], r - r0, &f_ref, &dfdr_ref);
    BicubicGrid2D::Spline(dfk[0], dfk[1], dfk[2], dfk[3], r - r0, &dfdc_ref, nullptr);
    EXPECT_EQ(f, f_ref);
    EXPECT_EQ(dfdr, dfdr_ref);
    EXPECT_EQ(dfdc, dfdc_ref);
  }
}

TEST_F(RandomGridTest, FarOutsideIsPaddingAndNanIsRefused) {
  const BicubicGrid2D grid(view_);
  double f = 0.0, dfdr = 0.0, dfdc = 0.0;
  ASSERT_TRUE(grid.Evaluate(1e12, -1e12, &f, &dfdr, &dfdc));
  EXPECT_EQ(f, static_cast<double>(kMaxCorrespondenceCost));
  EXPECT_EQ(dfdr, 0.0);
  EXPECT_FALSE(grid.Evaluate(NAN, 0.0, &f, &dfdr, &dfdc));
  EXPECT_TRUE(std::isnan(f));
}

TEST_F(RandomGridTest, AccumulateEqualsTheStackedJacobian) {
  const EdgeOccupiedSpace edge(1.0, points_, view_);
  const VertexPose2D vertex(Eigen::Vector3d(-0.02, 0.01, -0.1));
  const int n = edge.num_residuals();
  Eigen::MatrixXd jacobian(n, 3);
  Eigen::VectorXd residuals(n);
  for (int i = 0; i < n; ++i) {
    Eigen::Matrix<double, 1, 3> row;
    ASSERT_TRUE(edge.EvaluatePoint(vertex, i, &residuals[i], &row));
    jacobian.row(i) = row;
  }
  NormalEquations<3> normal;
  ASSERT_TRUE(edge.Accumulate(vertex, &normal));
  const Eigen::Matrix3d jtj = jacobian.transpose() * jacobian;
  const Eigen::Vector3d jtf = jacobian.transpose() * residuals;
  EXPECT_LT((normal.jtj - jtj).norm(), 1e-12 * jtj.norm());
  EXPECT_LT((normal.jtf - jtf).norm(), 1e-12 * (1.0 + jtf.norm()));
  EXPECT_NEAR(normal.cost, 0.5 * residuals.squaredNorm(), 1e-14);

  // The LM step: (J_s^T J_s + D^2) y = J_s^T f by LDLT equals Ceres' DENSE_QR of
  // [J_s; D] y = [f; 0] (Eigen HouseholderQR, as Ceres uses).
  Eigen::Vector3d scale;
  for (int k = 0; k < 3; ++k) scale[k] = 1.0 / (1.0 + jacobian.col(k).norm());
  for (const double radius : {1e4, 1.0, 1e-3}) {
    const Eigen::MatrixXd js = jacobian * scale.asDiagonal();
    Eigen::Vector3d d;
    for (int k = 0; k < 3; ++k) {
      d[k] = std::sqrt(std::clamp(js.col(k).squaredNorm(), 1e-6, 1e32) / radius);
    }
    Eigen::MatrixXd augmented(n + 3, 3);
    augmented << js, Eigen::Matrix3d(d.asDiagonal());
    Eigen::VectorXd rhs(n + 3);
    rhs << residuals, Eigen::Vector3d::Zero();
    const Eigen::Vector3d y_qr = augmented.householderQr().solve(rhs);
    Eigen::Matrix3d h = scale.asDiagonal() * normal.jtj * scale.asDiagonal();
    h.diagonal() += d.cwiseProduct(d);  // D^2, as the solver forms it from diag / radius
    Eigen::Vector3d y_ldlt;
    ASSERT_TRUE(LevenbergMarquardt<ScanMatchLmProblem>::CholeskySolve(
        h, scale.cwiseProduct(normal.jtf), &y_ldlt));
    EXPECT_LT((y_ldlt - y_qr).norm(), 1e-12 * y_qr.norm()) << "radius " << radius;
  }
}

TEST_F(RandomGridTest, VectorisedAccumulateEqualsScalarBitForBit) {
  const EdgeOccupiedSpace edge(1.3, points_, view_);
  static OccupiedSpacePatchCache cache;  // large: not on the stack
  const EdgeOccupiedSpace cached_edge(1.3, points_, view_, &cache);
  // Small steps (most points keep their cell: cache hits) and large ones (misses).
  for (const double theta : {-2.0, -0.1, -0.1001, -0.1002, 0.0, 0.4, 0.4003, 3.0}) {
    const VertexPose2D vertex(Eigen::Vector3d(0.031, -0.017, theta));
    NormalEquations<3> fast;
    NormalEquations<3> cached;
    NormalEquations<3> scalar;
    ASSERT_TRUE(edge.Accumulate(vertex, &fast));
    ASSERT_TRUE(cached_edge.Accumulate(vertex, &cached));
    ASSERT_TRUE(edge.AccumulateScalar(vertex, &scalar));
    EXPECT_EQ(cached.cost, scalar.cost);
    EXPECT_EQ(cached.jtj, scalar.jtj);
    EXPECT_EQ(cached.jtf, scalar.jtf);
    EXPECT_EQ(fast.cost, scalar.cost);
    for (int a = 0; a < 3; ++a) {
      EXPECT_EQ(fast.jtf[a], scalar.jtf[a]);
      for (int b = 0; b < 3; ++b) EXPECT_EQ(fast.jtj(a, b), scalar.jtj(a, b));
    }
  }
}

TEST_F(RandomGridTest, NonFinitePointIsReported) {
  points_[17] = Eigen::Vector2f(NAN, 0.f);
  const EdgeOccupiedSpace edge(1.0, points_, view_);
  NormalEquations<3> normal;
  EXPECT_FALSE(edge.Accumulate(VertexPose2D(Eigen::Vector3d::Zero()), &normal));
}

TEST(EdgeDeltaTest, TranslationAndRotationResidualsAndJacobians) {
  const EdgeTranslationDelta translation(10.0, Eigen::Vector2d(0.25, -0.5));
  const EdgeRotationDelta rotation(40.0, 3.0);
  const VertexPose2D vertex(Eigen::Vector3d(0.3, -0.45, 3.1));
  Eigen::Vector2d t;
  Eigen::Matrix<double, 2, 3> jt;
  translation.Evaluate(vertex, &t, &jt);
  EXPECT_NEAR(t[0], 10.0 * 0.05, 1e-14);
  EXPECT_NEAR(t[1], 10.0 * 0.05, 1e-14);
  double r = 0.0;
  Eigen::Matrix<double, 1, 3> jr;
  rotation.Evaluate(vertex, &r, &jr);
  EXPECT_NEAR(r, 40.0 * 0.1, 1e-12);  // no angle wrapping
  // Central differences.
  for (int k = 0; k < 3; ++k) {
    constexpr double kH = 1e-6;
    Eigen::Vector3d lo = vertex.estimate();
    Eigen::Vector3d hi = vertex.estimate();
    lo[k] -= kH;
    hi[k] += kH;
    Eigen::Vector2d t_lo, t_hi;
    translation.Evaluate(VertexPose2D(lo), &t_lo, nullptr);
    translation.Evaluate(VertexPose2D(hi), &t_hi, nullptr);
    double r_lo = 0.0, r_hi = 0.0;
    rotation.Evaluate(VertexPose2D(lo), &r_lo, nullptr);
    rotation.Evaluate(VertexPose2D(hi), &r_hi, nullptr);
    EXPECT_NEAR(jt(0, k), (t_hi[0] - t_lo[0]) / (2 * kH), 1e-6);
    EXPECT_NEAR(jt(1, k), (t_hi[1] - t_lo[1]) / (2 * kH), 1e-6);
    EXPECT_NEAR(jr(0, k), (r_hi - r_lo) / (2 * kH), 1e-6);
  }
}

TEST(VertexPose2DTest, OplusAddsWithoutWrapping) {
  VertexPose2D vertex(Pose2D{1.0, 2.0, 3.0});
  vertex.Oplus(Eigen::Vector3d(0.5, -0.25, 0.5));
  EXPECT_EQ(vertex.pose().x, 1.5);
  EXPECT_EQ(vertex.pose().y, 1.75);
  EXPECT_EQ(vertex.pose().theta, 3.5);  // beyond pi: stored as is, like Cartographer
}

}  // namespace
}  // namespace solvers::static_lm
