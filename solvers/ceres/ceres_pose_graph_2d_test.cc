// SolveWithCeres (Cartographer's optimisation problem through Ceres) against
// SparsePoseAdjustment2D: the autodiff SPA cost equals the analytic residual and Jacobians,
// and on noisy synthetic graphs (a ring of laps with loop closures, Huber and outliers; a
// grid; several fixed poses) both reach the same final cost (relative 1e-6) and poses
// (1e-6 m / rad).

#include "solvers/ceres/ceres_pose_graph_2d.h"

#include <gtest/gtest.h>

#include <ceres/autodiff_cost_function.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "solvers/ceres/internal/spa_cost_functor_2d.h"
#include "solvers/pose_graph/internal/synthetic_graph_2d.h"
#include "solvers/pose_graph/sparse_pose_adjustment_2d.h"

namespace solvers {
namespace {

using pose_graph::Constraint2D;
using pose_graph::SpaOptions;
using pose_graph::SparsePoseAdjustment2D;
using pose_graph::SpaStatus;
using pose_graph::SpaSummary;
using pose_graph::internal::MakeSyntheticGraph2D;
using pose_graph::internal::SyntheticGraph2D;
using pose_graph::internal::SyntheticGraphOptions;

double MaxPoseDifference(const std::vector<Pose2D>& a, const std::vector<Pose2D>& b) {
  double m = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    m = std::max({m, std::abs(a[i].x - b[i].x), std::abs(a[i].y - b[i].y),
                  std::abs(a[i].theta - b[i].theta)});
  }
  return m;
}

TEST(CeresPoseGraph2DTest, AutoDiffCostEqualsAnalyticResidualAndJacobians) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-4.0, 4.0);
  for (int trial = 0; trial < 50; ++trial) {
    Constraint2D c;
    c.relative = Pose2D{u(rng), u(rng), u(rng)};
    c.translation_weight = 1.0 + std::abs(u(rng));
    c.rotation_weight = 1.0 + std::abs(u(rng)) * 10;
    if (trial % 2 == 1) {  // a closure's shape (symmetric; any values are valid)
      c.shape_xx = 0.25 * u(rng);
      c.shape_xy = 0.25 * u(rng);
      c.shape_yy = 0.25 * u(rng);
    }
    double start[3] = {u(rng), u(rng), 30 * u(rng)};
    double end[3] = {u(rng), u(rng), 30 * u(rng)};
    if (trial == 0) {  // the spa_cost_function_2d_test case
      c.relative = Pose2D{1.0, 1.0, std::atan2(-4.0, -3.0)};
      c.translation_weight = 1.0;
      c.rotation_weight = 10.0;
      start[0] = start[1] = start[2] = 1.0;
      end[0] = 10.0;
      end[1] = 1.0;
      end[2] = 100.0;
    }
    ceres::AutoDiffCostFunction<ceres_internal::SpaCostFunctor2D, 3, 3, 3> cost(
        new ceres_internal::SpaCostFunctor2D(c));
    const double* parameters[2] = {start, end};
    double r[3];
    double js[9];
    double je[9];
    double* jacobians[2] = {js, je};
    ASSERT_TRUE(cost.Evaluate(parameters, r, jacobians));
    double ar[3];
    double ajs[9];
    double aje[9];
    pose_graph::EvaluateSpaResidual2D(c, Pose2D{start[0], start[1], start[2]},
                                      Pose2D{end[0], end[1], end[2]}, ar, ajs, aje);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(r[i], ar[i], 1e-9) << trial;
    for (int i = 0; i < 9; ++i) {
      EXPECT_NEAR(js[i], ajs[i], 1e-9) << trial << " " << i;
      EXPECT_NEAR(je[i], aje[i], 1e-9) << trial << " " << i;
    }
    if (trial == 0) {
      EXPECT_NEAR(r[0], -3.86272, 1e-5);
      EXPECT_NEAR(r[1], 8.57324, 1e-5);
      EXPECT_NEAR(r[2], -6.83333, 1e-5);
      EXPECT_NEAR(js[2], 7.57324, 1e-5);
      EXPECT_NEAR(js[5], 4.86272, 1e-5);
    }
  }
}

// Both solvers on one problem: same final cost and poses.
void ExpectSameSolution(const std::vector<Pose2D>& initial, const std::vector<uint8_t>& fixed,
                        const std::vector<Constraint2D>& constraints, const SpaOptions& options,
                        const char* what) {
  std::vector<Pose2D> ours = initial;
  std::vector<Pose2D> reference = initial;
  SparsePoseAdjustment2D spa(static_cast<int>(initial.size()),
                             static_cast<int>(constraints.size()));
  SpaSummary ours_summary;
  SpaSummary ceres_summary;
  const SpaStatus ours_status = spa.Solve(ours, fixed, constraints, options, &ours_summary);
  const SpaStatus ceres_status =
      SolveWithCeres(reference, fixed, constraints, options, &ceres_summary);
  EXPECT_EQ(ours_status, ceres_status) << what;
  EXPECT_EQ(ours_summary.iterations, ceres_summary.iterations) << what;
  EXPECT_NEAR(ours_summary.initial_cost, ceres_summary.initial_cost,
              1e-9 * ceres_summary.initial_cost)
      << what;
  EXPECT_NEAR(ours_summary.final_cost, ceres_summary.final_cost, 1e-6 * ceres_summary.final_cost)
      << what;
  EXPECT_LT(MaxPoseDifference(ours, reference), 1e-6) << what;
  EXPECT_LT(ceres_summary.final_cost, ceres_summary.initial_cost) << what;
  EXPECT_GT(MaxPoseDifference(reference, initial), 1e-3) << what;  // the solve did something
  std::printf(
      "%s: ours %d iterations %.9g -> %.9g (%.2f ms), ceres %d iterations %.9g -> %.9g (%.2f ms), "
      "max pose difference %.3g\n",
      what, ours_summary.iterations, ours_summary.initial_cost, ours_summary.final_cost,
      1e3 * ours_summary.seconds, ceres_summary.iterations, ceres_summary.initial_cost,
      ceres_summary.final_cost, 1e3 * ceres_summary.seconds, MaxPoseDifference(ours, reference));
}

SyntheticGraphOptions RingOptions() {
  SyntheticGraphOptions o;
  o.num_nodes = 600;
  o.nodes_per_submap = 12;
  o.step_length = 0.25;
  o.circle_radius = 5.0;
  o.num_loop_constraints = 200;
  o.num_outliers = 5;
  return o;
}

TEST(CeresPoseGraph2DTest, RingGraphWithHuberAndOutliersMatchesCeres) {
  const SyntheticGraph2D g = MakeSyntheticGraph2D(RingOptions());
  ExpectSameSolution(g.initial, g.fixed, g.constraints, SpaOptions(), "ring, defaults");
  SpaOptions tight;
  tight.max_num_iterations = 200;
  tight.function_tolerance = 1e-12;
  ExpectSameSolution(g.initial, g.fixed, g.constraints, tight, "ring, tight tolerance");
}

TEST(CeresPoseGraph2DTest, RingGraphWithDcsAndOutliersMatchesCeres) {
  const SyntheticGraph2D g = MakeSyntheticGraph2D(RingOptions());
  SpaOptions dcs;
  dcs.robust_kernel = pose_graph::RobustKernel2D::kDcs;
  dcs.dcs_phi = 3e5;
  ExpectSameSolution(g.initial, g.fixed, g.constraints, dcs, "ring, DCS");
}

// The ring's loop closures shaped as matches in corridors shape them (eigenvalue 1 in one
// direction, 0.05 to 1 across it, at random headings): both solvers agree.
TEST(CeresPoseGraph2DTest, ShapedLoopClosuresMatchCeres) {
  SyntheticGraph2D g = MakeSyntheticGraph2D(RingOptions());
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> angle(-3.14, 3.14);
  std::uniform_real_distribution<double> weak(0.05, 1.0);
  int shaped = 0;
  for (Constraint2D& c : g.constraints) {
    if (!c.use_huber) continue;
    const double a = angle(rng);
    const double w = weak(rng);
    const double cs = std::cos(a);
    const double sn = std::sin(a);
    c.shape_xx = cs * cs + w * sn * sn;
    c.shape_xy = (1.0 - w) * cs * sn;
    c.shape_yy = sn * sn + w * cs * cs;
    ++shaped;
  }
  ASSERT_GT(shaped, 100);
  ExpectSameSolution(g.initial, g.fixed, g.constraints, SpaOptions(), "ring, shaped closures");
}

TEST(CeresPoseGraph2DTest, IterationLimitMatchesCeres) {
  const SyntheticGraph2D g = MakeSyntheticGraph2D(RingOptions());
  SpaOptions options;
  options.max_num_iterations = 3;
  ExpectSameSolution(g.initial, g.fixed, g.constraints, options, "ring, 3 iterations");
}

TEST(CeresPoseGraph2DTest, SeveralFixedPosesMatchCeres) {
  const SyntheticGraph2D g = MakeSyntheticGraph2D(RingOptions());
  std::vector<uint8_t> fixed = g.fixed;
  for (size_t i = 0; i < fixed.size(); i += 29) fixed[i] = 1;
  fixed[1] = 1;  // the constraint between poses 0 and 1 is now between fixed poses
  ExpectSameSolution(g.initial, fixed, g.constraints, SpaOptions(), "ring, fixed poses");
}

TEST(CeresPoseGraph2DTest, NoisyGridMatchesCeres) {
  // A 15 x 15 grid: each pose linked to its right and upper neighbours, a few long links
  // with Huber, noise on every measurement, a perturbed start.
  constexpr int kSide = 15;
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.05);
  std::vector<Pose2D> truth;
  for (int i = 0; i < kSide; ++i) {
    for (int j = 0; j < kSide; ++j) truth.push_back(Pose2D{1.0 * i, 1.0 * j, 0.1 * (i - j)});
  }
  std::vector<Constraint2D> constraints;
  const auto link = [&](int a, int b, bool huber) {
    Constraint2D c;
    c.start = a;
    c.end = b;
    c.relative = pose_graph::internal::Between(truth[a], truth[b]);
    c.relative.x += noise(rng);
    c.relative.y += noise(rng);
    c.relative.theta += 0.2 * noise(rng);
    c.translation_weight = 10.0;
    c.rotation_weight = 30.0;
    c.use_huber = huber;
    constraints.push_back(c);
  };
  for (int i = 0; i < kSide; ++i) {
    for (int j = 0; j < kSide; ++j) {
      const int p = i * kSide + j;
      if (i + 1 < kSide) link(p, p + kSide, false);
      if (j + 1 < kSide) link(p, p + 1, false);
      if (i + 3 < kSide && j + 2 < kSide && (p % 4) == 0) link(p, p + 3 * kSide + 2, true);
    }
  }
  std::vector<Pose2D> initial = truth;
  for (size_t i = 1; i < initial.size(); ++i) {
    initial[i].x += 3 * noise(rng);
    initial[i].y += 3 * noise(rng);
    initial[i].theta += noise(rng);
  }
  std::vector<uint8_t> fixed(truth.size(), 0);
  fixed[0] = 1;
  ExpectSameSolution(initial, fixed, constraints, SpaOptions(), "grid");
}

TEST(CeresPoseGraph2DTest, BadInputIsInvalid) {
  const SyntheticGraph2D g = MakeSyntheticGraph2D(RingOptions());
  std::vector<Constraint2D> constraints = g.constraints;
  constraints[4].end = constraints[4].start;
  std::vector<Pose2D> poses = g.initial;
  EXPECT_EQ(SolveWithCeres(poses, g.fixed, constraints, SpaOptions(), nullptr),
            SpaStatus::kInvalidProblem);
  EXPECT_EQ(MaxPoseDifference(poses, g.initial), 0.0);
}

}  // namespace
}  // namespace solvers
