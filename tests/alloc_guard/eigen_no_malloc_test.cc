// The static LM under Eigen's own allocation check: EIGEN_RUNTIME_NO_MALLOC with assertions
// on (this target is compiled with -UNDEBUG). The solver template is instantiated in this
// translation unit, so every Eigen operation of a solve is checked.

#ifndef EIGEN_RUNTIME_NO_MALLOC
#error "build this test with EIGEN_RUNTIME_NO_MALLOC"
#endif
#ifdef NDEBUG
#error "build this test with assertions on"
#endif

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>

#include "solvers/static_lm/levenberg_marquardt.h"
#include "solvers/static_lm/static_lm_scan_matcher_2d.h"
#include "tests/alloc_guard/room_problem_2d.h"

namespace tests {
namespace {

using solvers::static_lm::LevenbergMarquardt;
using solvers::static_lm::ScanMatchLmProblem;

TEST(EigenNoMallocDeathTest, TheCheckIsLive) {
  EXPECT_DEATH(
      {
        Eigen::internal::set_is_malloc_allowed(false);
        Eigen::VectorXd v(1000);
        v.setZero();
      },
      "malloc");
}

TEST(EigenNoMallocTest, StaticLmSolveMakesNoEigenAllocation) {
  const RoomProblem2D room;
  const ScanMatchLmProblem problem(room.Problem());
  LevenbergMarquardt<ScanMatchLmProblem> solver;
  const solvers::Pose2D start = room.Problem().initial_pose;
  Eigen::Vector3d x(start.x, start.y, start.theta);
  Eigen::internal::set_is_malloc_allowed(false);
  const auto summary = solver.Solve(problem, &x);
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_TRUE(summary.IsSolutionUsable());
  EXPECT_GT(summary.iterations, 1);
  EXPECT_LT(summary.final_cost, summary.initial_cost);
  EXPECT_LT(std::abs(x[2] - room.truth().theta), std::abs(start.theta - room.truth().theta));
}

}  // namespace
}  // namespace tests
