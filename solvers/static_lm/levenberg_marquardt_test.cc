#include "solvers/static_lm/levenberg_marquardt.h"

#include <gtest/gtest.h>

#include <cmath>

namespace solvers::static_lm {
namespace {

using Vector2 = Eigen::Matrix<double, 2, 1>;

// y = exp(m x + c) sampled exactly at m = 0.3, c = 0.1: the optimum is known.
struct ExponentialFit {
  static constexpr int kNumParameters = 2;
  static constexpr int kMaxNumResiduals = 16;
  int NumResiduals() const { return 10; }
  bool Evaluate(const Vector2& p, NormalEquations<2>* out) const {
    for (int i = 0; i < 10; ++i) {
      const double x = 0.5 * i;
      const double model = std::exp(p[0] * x + p[1]);
      const double r = model - std::exp(0.3 * x + 0.1);
      const Eigen::Vector2d j(x * model, model);
      out->jtj += j * j.transpose();
      out->jtf += j * r;
      out->cost += 0.5 * r * r;
    }
    return true;
  }
};

TEST(LevenbergMarquardtTest, FitsAnExponential) {
  LevenbergMarquardt<ExponentialFit> solver;
  Vector2 p(0.0, 0.0);
  const auto& summary = solver.Solve(ExponentialFit(), &p);
  EXPECT_EQ(summary.termination, TerminationType::kConvergence) << ToString(summary.status);
  EXPECT_NEAR(p[0], 0.3, 1e-6);
  EXPECT_NEAR(p[1], 0.1, 1e-6);
  EXPECT_LT(summary.final_cost, 1e-10);
  EXPECT_GT(summary.initial_cost, summary.final_cost);
  EXPECT_EQ(summary.iterations, summary.num_successful_steps + summary.num_unsuccessful_steps);
}

// Claims a descent direction, but every step makes the cost worse: all steps are rejected.
struct Liar {
  static constexpr int kNumParameters = 2;
  static constexpr int kMaxNumResiduals = 2;
  int NumResiduals() const { return 2; }
  bool Evaluate(const Vector2& p, NormalEquations<2>* out) const {
    out->jtj.setIdentity();
    out->jtf = Vector2(1.0, 1.0);
    out->cost = 1.0 + 100.0 * p.squaredNorm();
    return true;
  }
};

TEST(LevenbergMarquardtTest, RejectedStepsDivideTheRadiusByTwoFourEight) {
  LevenbergMarquardtOptions options;
  options.max_num_iterations = 3;
  LevenbergMarquardt<Liar> solver(options);
  Vector2 p(0.0, 0.0);
  const auto& summary = solver.Solve(Liar(), &p);
  EXPECT_EQ(summary.status, LevenbergMarquardtStatus::kMaxIterations);
  EXPECT_EQ(summary.termination, TerminationType::kNoConvergence);
  EXPECT_EQ(summary.iterations, 4);
  EXPECT_EQ(summary.num_successful_steps, 1);
  EXPECT_EQ(summary.num_unsuccessful_steps, 3);
  EXPECT_DOUBLE_EQ(summary.trust_region_radius, 1e4 / 2.0 / 4.0 / 8.0);
  EXPECT_EQ(p, Vector2(0.0, 0.0));  // never moved
  EXPECT_EQ(summary.final_cost, 1.0);
}

// J^T J negative definite: the LDL^T refuses every step.
struct Indefinite {
  static constexpr int kNumParameters = 2;
  static constexpr int kMaxNumResiduals = 2;
  int NumResiduals() const { return 2; }
  bool Evaluate(const Vector2&, NormalEquations<2>* out) const {
    out->jtj = -Eigen::Matrix2d::Identity();
    out->jtf = Vector2(1.0, 1.0);
    out->cost = 1.0;
    return true;
  }
};

TEST(LevenbergMarquardtTest, FailedLinearSolvesEndTheSolve) {
  LevenbergMarquardt<Indefinite> solver;
  Vector2 p(0.5, 0.5);
  const auto& summary = solver.Solve(Indefinite(), &p);
  EXPECT_EQ(summary.status, LevenbergMarquardtStatus::kLinearSolveFailed);
  EXPECT_EQ(summary.termination, TerminationType::kFailure);
  // Iteration 0 and four recorded invalid steps; the fifth ends the solve.
  EXPECT_EQ(summary.iterations, 5);
  EXPECT_EQ(summary.num_unsuccessful_steps, 4);
}

struct NonFinite {
  static constexpr int kNumParameters = 2;
  static constexpr int kMaxNumResiduals = 2;
  int NumResiduals() const { return 2; }
  bool Evaluate(const Vector2&, NormalEquations<2>* out) const {
    out->cost = NAN;
    return true;
  }
};

TEST(LevenbergMarquardtTest, NonFiniteInitialCostIsAFailure) {
  LevenbergMarquardt<NonFinite> solver;
  Vector2 p(0.0, 0.0);
  const auto& summary = solver.Solve(NonFinite(), &p);
  EXPECT_EQ(summary.status, LevenbergMarquardtStatus::kNonFiniteInitialCost);
  EXPECT_FALSE(summary.IsSolutionUsable());
  EXPECT_EQ(summary.iterations, 0);
}

struct TooBig : ExponentialFit {
  static constexpr int kMaxNumResiduals = 5;
};

TEST(LevenbergMarquardtTest, RefusesMoreResidualsThanTheBound) {
  LevenbergMarquardt<TooBig> solver;
  Vector2 p(0.0, 0.0);
  EXPECT_EQ(solver.Solve(TooBig(), &p).status, LevenbergMarquardtStatus::kTooManyResiduals);
}

TEST(LevenbergMarquardtTest, RefusesInvalidOptions) {
  LevenbergMarquardtOptions options;
  options.initial_trust_region_radius = -1.0;
  LevenbergMarquardt<ExponentialFit> solver(options);
  Vector2 p(0.0, 0.0);
  EXPECT_EQ(solver.Solve(ExponentialFit(), &p).status, LevenbergMarquardtStatus::kInvalidOptions);
}

TEST(LevenbergMarquardtTest, ZeroGradientConvergesAtIterationZero) {
  LevenbergMarquardt<ExponentialFit> solver;
  Vector2 p(0.3, 0.1);
  const auto& summary = solver.Solve(ExponentialFit(), &p);
  EXPECT_EQ(summary.status, LevenbergMarquardtStatus::kGradientTolerance);
  EXPECT_EQ(summary.iterations, 1);
  EXPECT_EQ(summary.num_successful_steps, 1);
}

}  // namespace
}  // namespace solvers::static_lm
