// SparsePoseAdjustment2D: Cartographer's spa_cost_function_2d_test figures (reference
// cartographer_2d.md section 6.11), the Jacobians against central differences, the solver on
// synthetic graphs (a noise-free graph reaches its truth; Huber; DCS against injected wrong
// loop closures; fixed poses; the reuse of
// the symbolic analysis gives the same answer as a fresh solver) and the bad-input statuses.
// The comparison with Ceres is in solvers/ceres/ceres_pose_graph_2d_test.cc.

#include "solvers/pose_graph/sparse_pose_adjustment_2d.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <numbers>
#include <random>
#include <utility>
#include <vector>

#include "solvers/pose_graph/internal/synthetic_graph_2d.h"

namespace solvers::pose_graph {
namespace {

using internal::MakeSyntheticGraph2D;
using internal::SyntheticGraph2D;
using internal::SyntheticGraphOptions;

SyntheticGraphOptions SmallOptions() {
  SyntheticGraphOptions o;
  o.num_nodes = 400;
  o.nodes_per_submap = 10;
  o.step_length = 0.25;
  o.circle_radius = 4.0;  // a lap of about 100 nodes
  o.num_loop_constraints = 120;
  return o;
}

double MaxPoseDifference(const std::vector<Pose2D>& a, const std::vector<Pose2D>& b) {
  double m = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    m = std::max({m, std::abs(a[i].x - b[i].x), std::abs(a[i].y - b[i].y),
                  std::abs(NormalizeAngleDifference(a[i].theta - b[i].theta))});
  }
  return m;
}

TEST(SpaResidual2DTest, CartographerSpaCostFunctionFigures) {
  // Rigid3d(t = (1, 1, 1), q = (w 1, x 1, y -1, z -1), unnormalised), Project2D.
  const Eigen::Vector3d direction =
      Eigen::Quaterniond(1.0, 1.0, -1.0, -1.0) * Eigen::Vector3d::UnitX();
  EXPECT_NEAR(direction.x(), -3.0, 1e-12);
  EXPECT_NEAR(direction.y(), -4.0, 1e-12);
  Constraint2D c;
  c.relative = Pose2D{1.0, 1.0, std::atan2(direction.y(), direction.x())};
  EXPECT_NEAR(c.relative.theta, -2.2143, 1e-4);
  c.translation_weight = 1.0;
  c.rotation_weight = 10.0;
  double r[3];
  double js[9];
  double je[9];
  EvaluateSpaResidual2D(c, Pose2D{1.0, 1.0, 1.0}, Pose2D{10.0, 1.0, 100.0}, r, js, je);
  const double expected_r[3] = {-3.86272, 8.57324, -6.83333};
  const double expected_js[9] = {0.540302, 0.841471, 7.57324, -0.841471, 0.540302,
                                 4.86272,  0.0,      0.0,     10.0};
  const double expected_je[9] = {-0.540302, -0.841471, 0.0, 0.841471, -0.540302,
                                 0.0,       0.0,       0.0, -10.0};
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(r[i], expected_r[i], 1e-5) << i;
  for (int i = 0; i < 9; ++i) {
    EXPECT_NEAR(js[i], expected_js[i], 1e-5) << i;
    EXPECT_NEAR(je[i], expected_je[i], 1e-5) << i;
  }
}

TEST(SpaResidual2DTest, JacobiansMatchCentralDifferences) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int trial = 0; trial < 50; ++trial) {
    Constraint2D c;
    c.relative = Pose2D{u(rng), u(rng), u(rng)};
    c.translation_weight = 1.0 + std::abs(u(rng));
    c.rotation_weight = 1.0 + std::abs(u(rng));
    if (trial % 2 == 1) {  // a closure's shape
      c.shape_xx = 0.3 * u(rng);
      c.shape_xy = 0.3 * u(rng);
      c.shape_yy = 0.3 * u(rng);
    }
    Pose2D poses[2] = {{u(rng), u(rng), u(rng)}, {u(rng), u(rng), u(rng)}};
    double r[3];
    double j[2][9];
    EvaluateSpaResidual2D(c, poses[0], poses[1], r, j[0], j[1]);
    for (int which = 0; which < 2; ++which) {
      for (int k = 0; k < 3; ++k) {
        constexpr double kH = 1e-6;
        Pose2D plus[2] = {poses[0], poses[1]};
        Pose2D minus[2] = {poses[0], poses[1]};
        double* pp = k == 0 ? &plus[which].x : k == 1 ? &plus[which].y : &plus[which].theta;
        double* pm = k == 0 ? &minus[which].x : k == 1 ? &minus[which].y : &minus[which].theta;
        *pp += kH;
        *pm -= kH;
        double rp[3];
        double rm[3];
        EvaluateSpaResidual2D(c, plus[0], plus[1], rp, nullptr, nullptr);
        EvaluateSpaResidual2D(c, minus[0], minus[1], rm, nullptr, nullptr);
        for (int i = 0; i < 3; ++i) {
          double d = rp[i] - rm[i];
          if (i == 2) d = c.rotation_weight * NormalizeAngleDifference(d / c.rotation_weight);
          EXPECT_NEAR(j[which][3 * i + k], d / (2 * kH), 1e-6)
              << "trial " << trial << " pose " << which << " row " << i << " col " << k;
        }
      }
    }
  }
}

TEST(SpaResidual2DTest, AngleNormalisation) {
  constexpr double kPi = std::numbers::pi;
  EXPECT_DOUBLE_EQ(NormalizeAngleDifference(0.5), 0.5);
  EXPECT_NEAR(NormalizeAngleDifference(-101.2143), -101.2143 + 32 * kPi, 1e-12);
  EXPECT_NEAR(NormalizeAngleDifference(3 * kPi / 2), -kPi / 2, 1e-12);
  for (double d : {1e3, -1e7, 1e15, 1e300, -1e300}) {
    const double n = NormalizeAngleDifference(d);
    EXPECT_LE(std::abs(n), kPi) << d;
  }
}

TEST(SparsePoseAdjustment2DTest, NoiseFreeGraphReachesTruth) {
  SyntheticGraphOptions o = SmallOptions();
  o.sequential_translation_noise = o.sequential_rotation_noise = 0.0;
  o.intra_translation_noise = o.intra_rotation_noise = 0.0;
  o.loop_translation_noise = o.loop_rotation_noise = 0.0;
  SyntheticGraph2D g = MakeSyntheticGraph2D(o);
  // Perturb the start well away from the truth.
  std::vector<Pose2D> poses = g.truth;
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 0.05);
  for (size_t i = 1; i < poses.size(); ++i) {
    poses[i].x += n(rng);
    poses[i].y += n(rng);
    poses[i].theta += n(rng);
  }
  SparsePoseAdjustment2D spa(1000, 2000);
  SpaOptions options;
  options.max_num_iterations = 100;
  options.function_tolerance = 1e-14;
  SpaSummary summary;
  ASSERT_NE(spa.Solve(poses, g.fixed, g.constraints, options, &summary),
            SpaStatus::kInvalidProblem);
  EXPECT_GT(summary.initial_cost, 1e3);
  EXPECT_LT(summary.final_cost, 1e-10 * summary.initial_cost);
  EXPECT_LT(MaxPoseDifference(poses, g.truth), 1e-6);
}

TEST(SparsePoseAdjustment2DTest, NoisyGraphConvergesNearTruth) {
  SyntheticGraph2D g = MakeSyntheticGraph2D(SmallOptions());
  std::vector<Pose2D> poses = g.initial;
  const double drift = MaxPoseDifference(poses, g.truth);
  SparsePoseAdjustment2D spa(1000, 2000);
  SpaSummary summary;
  const SpaStatus status = spa.Solve(poses, g.fixed, g.constraints, SpaOptions(), &summary);
  EXPECT_EQ(status, SpaStatus::kConverged);
  EXPECT_EQ(summary.status, status);
  EXPECT_GT(summary.iterations, 1);
  EXPECT_LT(summary.final_cost, 0.7 * summary.initial_cost);
  EXPECT_LT(MaxPoseDifference(poses, g.truth), 0.5 * drift);
  EXPECT_LT(MaxPoseDifference(poses, g.truth), 0.05);
}

TEST(SparsePoseAdjustment2DTest, HuberDownWeightsAWrongLoopConstraint) {
  SyntheticGraph2D g = MakeSyntheticGraph2D(SmallOptions());
  SparsePoseAdjustment2D spa(1000, 2000);
  SpaOptions options;
  options.max_num_iterations = 200;
  std::vector<Pose2D> reference = g.initial;
  ASSERT_EQ(spa.Solve(reference, g.fixed, g.constraints, options, nullptr), SpaStatus::kConverged);

  // One constraint 2 m and 1 rad wrong, from the first submap to a node half a lap on.
  std::vector<Constraint2D> with_bad = g.constraints;
  Constraint2D bad;
  bad.start = 0;
  bad.end = g.node_pose[50];
  bad.relative = internal::Between(g.truth[bad.start], g.truth[bad.end]);
  bad.relative.x += 2.0;
  bad.relative.theta += 1.0;
  bad.translation_weight = 1.1e4;
  bad.rotation_weight = 1e5;
  with_bad.push_back(bad);
  double moved[2];
  for (int huber = 0; huber < 2; ++huber) {
    with_bad.back().use_huber = huber == 1;
    std::vector<Pose2D> poses = g.initial;
    ASSERT_NE(spa.Solve(poses, g.fixed, with_bad, options, nullptr), SpaStatus::kInvalidProblem);
    moved[huber] = MaxPoseDifference(poses, reference);
  }
  EXPECT_GT(moved[0], 0.05);
  EXPECT_LT(moved[1], 0.1 * moved[0]);
}

// A closure shaped to hold only across x (shape_xx 0): along x the pose follows the other
// constraint (an odometry-like link to 1 m), across it the closure (0.3 m); unshaped, the
// closure's weight wins in both. The residual is the shape times the error.
TEST(SparsePoseAdjustment2DTest, AShapedClosurePullsOnlyWhereItsShapeHolds) {
  const std::vector<uint8_t> fixed = {1, 0};
  Constraint2D odometry;
  odometry.start = 0;
  odometry.end = 1;
  odometry.relative = Pose2D{1.0, 0.0, 0.0};
  odometry.translation_weight = 1.0;
  odometry.rotation_weight = 1.0;
  Constraint2D closure = odometry;
  closure.relative = Pose2D{1.5, 0.3, 0.0};
  closure.translation_weight = 100.0;
  closure.rotation_weight = 100.0;
  closure.use_huber = true;
  SpaOptions options;
  options.huber_scale = 1e3;  // inside the square: the plain least squares
  options.max_num_iterations = 100;
  SparsePoseAdjustment2D spa(2, 2);
  for (int shaped = 0; shaped < 2; ++shaped) {
    closure.shape_xx = shaped == 1 ? 0.0 : 1.0;
    std::vector<Pose2D> poses = {Pose2D{}, Pose2D{0.8, -0.2, 0.1}};
    const std::vector<Constraint2D> constraints = {odometry, closure};
    ASSERT_EQ(spa.Solve(poses, fixed, constraints, options, nullptr), SpaStatus::kConverged);
    const double along = shaped == 1 ? 1.0 : (1.0 + 1e4 * 1.5) / (1.0 + 1e4);
    EXPECT_NEAR(poses[1].x, along, 1e-6) << shaped;
    EXPECT_NEAR(poses[1].y, (1e4 * 0.3) / (1.0 + 1e4), 1e-6) << shaped;
    EXPECT_NEAR(poses[1].theta, 0.0, 1e-9) << shaped;
  }
  double r[3];
  closure.shape_xx = 0.5;
  closure.shape_xy = 0.25;
  closure.shape_yy = 2.0;
  EvaluateSpaResidual2D(closure, Pose2D{}, Pose2D{1.0, 0.1, 0.0}, r, nullptr, nullptr);
  EXPECT_NEAR(r[0], 100.0 * (0.5 * 0.5 + 0.25 * 0.2), 1e-9);
  EXPECT_NEAR(r[1], 100.0 * (0.25 * 0.5 + 2.0 * 0.2), 1e-9);
}

// The kernels' rho and rho' through the cost: below the scale both are the plain square;
// DCS's cost is bounded by 3 phi / 2 per constraint, Huber's grows with |r|.
TEST(SparsePoseAdjustment2DTest, DcsCostIsBoundedAndHuberIsNot) {
  std::vector<Pose2D> poses = {Pose2D{0.0, 0.0, 0.0}, Pose2D{0.0, 0.0, 0.0}};
  const std::vector<uint8_t> fixed = {1, 1};
  Constraint2D c;
  c.start = 0;
  c.end = 1;
  c.use_huber = true;
  SparsePoseAdjustment2D spa(2, 1);
  SpaOptions options;
  options.huber_scale = 2.0;
  options.dcs_phi = 4.0;
  SpaSummary summary;
  for (const double x : {0.5, 1.9, 3.0, 30.0, 3000.0}) {
    c.relative = Pose2D{x, 0.0, 0.0};
    const std::vector<Constraint2D> cs = {c};
    options.robust_kernel = RobustKernel2D::kHuber;
    ASSERT_EQ(spa.Solve(poses, fixed, cs, options, &summary), SpaStatus::kConverged);
    const double huber = x <= 2.0 ? 0.5 * x * x : 0.5 * (4.0 * x - 4.0);
    EXPECT_NEAR(summary.final_cost, huber, 1e-9 * huber) << x;
    EXPECT_EQ(summary.robust_constraints, 1);
    EXPECT_EQ(summary.robust_downweighted, x > 2.0 ? 1 : 0) << x;
    options.robust_kernel = RobustKernel2D::kDcs;
    ASSERT_EQ(spa.Solve(poses, fixed, cs, options, &summary), SpaStatus::kConverged);
    const double s = x * x;
    const double dcs = s <= 4.0 ? 0.5 * s : 0.5 * (12.0 - 64.0 / (4.0 + s));
    EXPECT_NEAR(summary.final_cost, dcs, 1e-9 * dcs) << x;
    EXPECT_LT(summary.final_cost, 6.0);
    // rho' = (2 phi / (phi + s))^2 < 0.01 once s > 76.
    EXPECT_EQ(summary.robust_rejected, s > 76.0 ? 1 : 0) << x;
  }
  options.dcs_phi = 0.0;
  EXPECT_EQ(spa.Solve(poses, fixed, {}, options, &summary), SpaStatus::kInvalidProblem);
}

// Wrong loop closures (10, 30 and 50 % of the true ones, each 1 to 10 m off in a random
// direction with a random angle, between a node and a submap of the graph picked at random;
// fixed seed), added to the synthetic graph: with DCS the optimised poses stay within 5 cm
// and 0.5 degrees of the outlier-free DCS solution (measured: under 0.1 mm) and every wrong
// closure counts as rejected; with Huber the same graph moves by more than 4 cm (measured:
// 4.5, 13 and 14 cm) and by more than 100 times what DCS moves. Both solves start from the
// same drifting initial guess.
TEST(SparsePoseAdjustment2DTest, DcsKeepsTheTrajectoryUnderWrongLoopClosures) {
  const SyntheticGraph2D g = MakeSyntheticGraph2D(SmallOptions());
  int num_loops = 0;
  for (const Constraint2D& c : g.constraints) num_loops += c.use_huber ? 1 : 0;
  std::vector<int> submaps;
  for (size_t p = 0; p < g.submap_first.size(); ++p) {
    if (g.submap_first[p] >= 0) submaps.push_back(static_cast<int>(p));
  }
  SparsePoseAdjustment2D spa(1000, 2000);
  SpaOptions huber;
  huber.max_num_iterations = 200;
  SpaOptions dcs = huber;
  dcs.robust_kernel = RobustKernel2D::kDcs;
  dcs.dcs_phi = 3e5;  // a closure one 5 cm cell off with the 1.1e4 translation weight
  const auto solve = [&](const std::vector<Constraint2D>& cs, const SpaOptions& options,
                         SpaSummary* summary) {
    std::vector<Pose2D> poses = g.initial;
    EXPECT_NE(spa.Solve(poses, g.fixed, cs, options, summary), SpaStatus::kInvalidProblem);
    return poses;
  };
  const auto translation = [](const std::vector<Pose2D>& a, const std::vector<Pose2D>& b) {
    double m = 0.0;
    for (size_t i = 0; i < a.size(); ++i)
      m = std::max(m, std::hypot(a[i].x - b[i].x, a[i].y - b[i].y));
    return m;
  };
  const auto rotation = [](const std::vector<Pose2D>& a, const std::vector<Pose2D>& b) {
    double m = 0.0;
    for (size_t i = 0; i < a.size(); ++i) {
      m = std::max(m, std::abs(NormalizeAngleDifference(a[i].theta - b[i].theta)));
    }
    return m;
  };
  SpaSummary summary;
  const std::vector<Pose2D> clean_huber = solve(g.constraints, huber, &summary);
  const std::vector<Pose2D> clean_dcs = solve(g.constraints, dcs, &summary);
  EXPECT_EQ(summary.robust_rejected, 0);
  std::printf("clean: DCS %.4f m from the truth, Huber %.4f m, DCS-Huber %.4f m\n",
              translation(clean_dcs, g.truth), translation(clean_huber, g.truth),
              translation(clean_dcs, clean_huber));
  // Quadratic up to phi, DCS trusts the closures more than Huber (linear beyond |r| = 10,
  // about 1 mm here), whose noise the synthetic graph makes larger than their weights say.
  EXPECT_LT(translation(clean_dcs, g.truth), 0.1);

  constexpr double kDeg = std::numbers::pi / 180.0;
  std::mt19937 rng(2026);
  std::uniform_int_distribution<size_t> pick_submap(0, submaps.size() - 1);
  std::uniform_int_distribution<size_t> pick_node(0, g.node_pose.size() - 1);
  std::uniform_real_distribution<double> distance(1.0, 10.0);
  std::uniform_real_distribution<double> angle(-std::numbers::pi, std::numbers::pi);
  for (const int percent : {10, 30, 50}) {
    std::vector<Constraint2D> cs = g.constraints;
    const int num_wrong = num_loops * percent / 100;
    for (int k = 0; k < num_wrong; ++k) {
      Constraint2D bad;
      bad.start = submaps[pick_submap(rng)];
      do {
        bad.end = g.node_pose[pick_node(rng)];
      } while (bad.end == bad.start + 1);
      bad.relative = internal::Between(g.truth[bad.start], g.truth[bad.end]);
      const double d = distance(rng);
      const double direction = angle(rng);
      bad.relative.x += d * std::cos(direction);
      bad.relative.y += d * std::sin(direction);
      bad.relative.theta = NormalizeAngleDifference(bad.relative.theta + angle(rng));
      bad.translation_weight = 1.1e4;
      bad.rotation_weight = 1e5;
      bad.use_huber = true;
      cs.push_back(bad);
    }
    const std::vector<Pose2D> with_huber = solve(cs, huber, &summary);
    const std::vector<Pose2D> with_dcs = solve(cs, dcs, &summary);
    const double dcs_t = translation(with_dcs, clean_dcs);
    const double dcs_r = rotation(with_dcs, clean_dcs);
    const double huber_t = translation(with_huber, clean_huber);
    std::printf("%d %% wrong (%d): DCS max %.6f m %.4f deg, rejected %d of %d; Huber max %.3f m\n",
                percent, num_wrong, dcs_t, dcs_r / kDeg, summary.robust_rejected,
                summary.robust_constraints, huber_t);
    EXPECT_LT(dcs_t, 0.05) << percent;
    EXPECT_LT(dcs_r, 0.5 * kDeg) << percent;
    EXPECT_GE(summary.robust_rejected, num_wrong) << percent;
    EXPECT_GT(huber_t, 0.04) << percent;
    EXPECT_GT(huber_t, 100.0 * dcs_t) << percent;
  }
}

TEST(SparsePoseAdjustment2DTest, FixedPosesDoNotMove) {
  SyntheticGraph2D g = MakeSyntheticGraph2D(SmallOptions());
  std::vector<uint8_t> fixed = g.fixed;
  for (size_t i = 0; i < fixed.size(); i += 37) fixed[i] = 1;
  std::vector<Pose2D> poses = g.initial;
  SparsePoseAdjustment2D spa(1000, 2000);
  ASSERT_EQ(spa.Solve(poses, fixed, g.constraints, SpaOptions(), nullptr), SpaStatus::kConverged);
  int moved = 0;
  for (size_t i = 0; i < poses.size(); ++i) {
    if (fixed[i] != 0) {
      EXPECT_EQ(poses[i].x, g.initial[i].x) << i;
      EXPECT_EQ(poses[i].y, g.initial[i].y) << i;
      EXPECT_EQ(poses[i].theta, g.initial[i].theta) << i;
    } else if (std::abs(poses[i].x - g.initial[i].x) > 1e-6) {
      ++moved;
    }
  }
  EXPECT_GT(moved, static_cast<int>(poses.size()) / 2);
}

TEST(SparsePoseAdjustment2DTest, AllFixedCountsTheCostAndConverges) {
  SyntheticGraph2D g = MakeSyntheticGraph2D(SmallOptions());
  std::vector<uint8_t> fixed(g.fixed.size(), 1);
  std::vector<Pose2D> poses = g.initial;
  SparsePoseAdjustment2D spa(1000, 2000);
  SpaSummary summary;
  ASSERT_EQ(spa.Solve(poses, fixed, g.constraints, SpaOptions(), &summary), SpaStatus::kConverged);
  EXPECT_GT(summary.initial_cost, 0.0);
  EXPECT_EQ(summary.final_cost, summary.initial_cost);
  EXPECT_EQ(MaxPoseDifference(poses, g.initial), 0.0);
}

TEST(SparsePoseAdjustment2DTest, ReusedAnalysisGivesTheFreshAnswer) {
  const SyntheticGraph2D full = MakeSyntheticGraph2D(SmallOptions());
  const SyntheticGraph2D part = internal::PrefixGraph2D(full, 300);
  SparsePoseAdjustment2D reused(1000, 2000);
  SpaSummary summary;
  std::vector<Pose2D> first = part.initial;
  ASSERT_EQ(reused.Solve(first, part.fixed, part.constraints, SpaOptions(), &summary),
            SpaStatus::kConverged);
  EXPECT_FALSE(summary.reused_symbolic);

  // The same pattern, other values: the kept analysis serves and gives a fresh solver's result.
  std::vector<Pose2D> again = part.initial;
  for (Pose2D& p : again) p.x += 0.01;
  std::vector<Pose2D> fresh_again = again;
  ASSERT_EQ(reused.Solve(again, part.fixed, part.constraints, SpaOptions(), &summary),
            SpaStatus::kConverged);
  EXPECT_TRUE(summary.reused_symbolic);
  SparsePoseAdjustment2D fresh(1000, 2000);
  SpaSummary fresh_summary;
  ASSERT_EQ(fresh.Solve(fresh_again, part.fixed, part.constraints, SpaOptions(), &fresh_summary),
            SpaStatus::kConverged);
  EXPECT_EQ(MaxPoseDifference(again, fresh_again), 0.0);
  EXPECT_EQ(summary.iterations, fresh_summary.iterations);

  // The grown graph, warm-started: a new analysis, and a fresh solver's answer.
  std::vector<Pose2D> grown = full.initial;
  std::copy(first.begin(), first.end(), grown.begin());
  internal::ChainInitialGuess(full, static_cast<int>(first.size()), grown);
  std::vector<Pose2D> fresh_grown = grown;
  ASSERT_EQ(reused.Solve(grown, full.fixed, full.constraints, SpaOptions(), &summary),
            SpaStatus::kConverged);
  EXPECT_FALSE(summary.reused_symbolic);
  SparsePoseAdjustment2D fresh2(1000, 2000);
  ASSERT_EQ(fresh2.Solve(fresh_grown, full.fixed, full.constraints, SpaOptions(), nullptr),
            SpaStatus::kConverged);
  EXPECT_EQ(MaxPoseDifference(grown, fresh_grown), 0.0);
  // Changing a fixed flag changes the pattern too.
  std::vector<uint8_t> fixed = full.fixed;
  fixed[5] = 1;
  ASSERT_EQ(reused.Solve(grown, fixed, full.constraints, SpaOptions(), &summary),
            SpaStatus::kConverged);
  EXPECT_FALSE(summary.reused_symbolic);
}

TEST(SparsePoseAdjustment2DTest, CapacityExceededLeavesPosesUntouched) {
  SyntheticGraph2D g = MakeSyntheticGraph2D(SmallOptions());
  std::vector<Pose2D> poses = g.initial;
  SpaSummary summary;
  SparsePoseAdjustment2D too_few_poses(static_cast<int>(poses.size()) - 1, 2000);
  EXPECT_EQ(too_few_poses.Solve(poses, g.fixed, g.constraints, SpaOptions(), &summary),
            SpaStatus::kCapacityExceeded);
  EXPECT_EQ(summary.status, SpaStatus::kCapacityExceeded);
  SparsePoseAdjustment2D too_few_constraints(1000, static_cast<int>(g.constraints.size()) - 1);
  EXPECT_EQ(too_few_constraints.Solve(poses, g.fixed, g.constraints, SpaOptions(), &summary),
            SpaStatus::kCapacityExceeded);
  EXPECT_EQ(MaxPoseDifference(poses, g.initial), 0.0);
  // Exactly at capacity is accepted.
  SparsePoseAdjustment2D exact(static_cast<int>(poses.size()),
                               static_cast<int>(g.constraints.size()));
  EXPECT_EQ(exact.Solve(poses, g.fixed, g.constraints, SpaOptions(), &summary),
            SpaStatus::kConverged);
}

TEST(SparsePoseAdjustment2DTest, BadInputIsInvalidAndLeavesPosesUntouched) {
  const SyntheticGraph2D g = MakeSyntheticGraph2D(SmallOptions());
  SparsePoseAdjustment2D spa(1000, 2000);
  const auto expect_invalid = [&](std::vector<Pose2D> poses, std::vector<uint8_t> fixed,
                                  std::vector<Constraint2D> constraints, SpaOptions options,
                                  const char* what) {
    const std::vector<Pose2D> before = poses;
    SpaSummary summary;
    EXPECT_EQ(spa.Solve(poses, fixed, constraints, options, &summary), SpaStatus::kInvalidProblem)
        << what;
    EXPECT_EQ(summary.status, SpaStatus::kInvalidProblem) << what;
    for (size_t i = 0; i < poses.size(); ++i) {
      EXPECT_EQ(std::memcmp(&poses[i], &before[i], sizeof(Pose2D)), 0) << what << " pose " << i;
    }
  };
  constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
  constexpr double kInf = std::numeric_limits<double>::infinity();
  {
    auto poses = g.initial;
    poses[7].theta = kNan;
    expect_invalid(poses, g.fixed, g.constraints, SpaOptions(), "NaN pose");
    poses[7].theta = 0.0;
    poses[9].x = kInf;
    expect_invalid(poses, g.fixed, g.constraints, SpaOptions(), "infinite pose");
  }
  for (const auto& [start, end] :
       std::vector<std::pair<int, int>>{{-1, 3}, {3, static_cast<int>(g.initial.size())}, {4, 4}}) {
    auto constraints = g.constraints;
    constraints[10].start = start;
    constraints[10].end = end;
    expect_invalid(g.initial, g.fixed, constraints, SpaOptions(), "bad indices");
  }
  {
    auto constraints = g.constraints;
    constraints[3].relative.y = kNan;
    expect_invalid(g.initial, g.fixed, constraints, SpaOptions(), "NaN measurement");
    constraints[3].relative.y = 0.0;
    constraints[3].rotation_weight = kNan;
    expect_invalid(g.initial, g.fixed, constraints, SpaOptions(), "NaN weight");
    constraints[3].rotation_weight = -1.0;
    expect_invalid(g.initial, g.fixed, constraints, SpaOptions(), "negative weight");
    constraints[3].rotation_weight = 1.0;
    constraints[3].shape_xy = std::numeric_limits<double>::infinity();
    expect_invalid(g.initial, g.fixed, constraints, SpaOptions(), "infinite shape");
  }
  {
    auto fixed = g.fixed;
    fixed.pop_back();
    expect_invalid(g.initial, fixed, g.constraints, SpaOptions(), "size mismatch");
  }
  {
    SpaOptions options;
    options.huber_scale = 0.0;
    expect_invalid(g.initial, g.fixed, g.constraints, options, "huber scale 0");
    options = SpaOptions();
    options.max_num_iterations = -1;
    expect_invalid(g.initial, g.fixed, g.constraints, options, "negative iterations");
    options = SpaOptions();
    options.function_tolerance = kNan;
    expect_invalid(g.initial, g.fixed, g.constraints, options, "NaN tolerance");
  }
  // After all that the solver still solves.
  auto poses = g.initial;
  EXPECT_EQ(spa.Solve(poses, g.fixed, g.constraints, SpaOptions(), nullptr), SpaStatus::kConverged);
}

TEST(SparsePoseAdjustment2DTest, OverflowingCostIsInvalidAndLeavesPosesUntouched) {
  SyntheticGraph2D g = MakeSyntheticGraph2D(SmallOptions());
  g.constraints[20].translation_weight = 1e200;  // |r|^2 overflows to infinity
  std::vector<Pose2D> poses = g.initial;
  SparsePoseAdjustment2D spa(1000, 2000);
  EXPECT_EQ(spa.Solve(poses, g.fixed, g.constraints, SpaOptions(), nullptr),
            SpaStatus::kInvalidProblem);
  EXPECT_EQ(MaxPoseDifference(poses, g.initial), 0.0);
}

TEST(SparsePoseAdjustment2DTest, RandomGarbageNeverCrashesOrHangs) {
  std::mt19937 rng(99);
  std::uniform_int_distribution<int> count(0, 12);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const auto value = [&]() {
    const double r = unit(rng);
    if (r < 0.05) return std::numeric_limits<double>::quiet_NaN();
    if (r < 0.1) return 1e300 * (unit(rng) - 0.5);
    if (r < 0.15) return 1e-300;
    return 20.0 * (unit(rng) - 0.5);
  };
  SparsePoseAdjustment2D spa(10, 20);
  int solved = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    std::vector<Pose2D> poses(count(rng));
    std::vector<uint8_t> fixed(poses.size());
    for (size_t i = 0; i < poses.size(); ++i) {
      poses[i] = Pose2D{value(), value(), value()};
      fixed[i] = unit(rng) < 0.2 ? 1 : 0;
    }
    std::vector<Constraint2D> constraints(2 * count(rng));
    for (Constraint2D& c : constraints) {
      c.start = static_cast<int>(unit(rng) * (poses.size() + 1)) - (unit(rng) < 0.05 ? 1 : 0);
      c.end = static_cast<int>(unit(rng) * (poses.size() + 1));
      c.relative = Pose2D{value(), value(), value()};
      c.translation_weight = std::abs(value());
      c.rotation_weight = std::abs(value());
      c.use_huber = unit(rng) < 0.5;
    }
    const std::vector<Pose2D> before = poses;
    SpaSummary summary;
    const SpaStatus status = spa.Solve(poses, fixed, constraints, SpaOptions(), &summary);
    EXPECT_EQ(summary.status, status);
    if (status == SpaStatus::kInvalidProblem || status == SpaStatus::kCapacityExceeded) {
      for (size_t i = 0; i < poses.size(); ++i) {
        EXPECT_EQ(std::memcmp(&poses[i], &before[i], sizeof(Pose2D)), 0);
      }
    } else {
      ++solved;
      for (const Pose2D& p : poses) {
        EXPECT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.theta));
      }
      EXPECT_LE(summary.final_cost, summary.initial_cost);
    }
  }
  EXPECT_GT(solved, 30);  // the garbage reached the minimiser often enough
}

}  // namespace
}  // namespace solvers::pose_graph
