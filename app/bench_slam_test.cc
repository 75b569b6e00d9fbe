// app::JudgeClosureAgainstTruth: how bench slam counts a loop closure against the truth
// (right, wrong, wrong but satisfied by the final graph, and kept: the graph follows it away
// from the truth), at the bounds of Hess et al.'s satisfied constraint (0.2 m, 1 degree).

#include "app/bench_slam.h"

#include <gtest/gtest.h>

#include <cmath>

namespace app {
namespace {

constexpr double kDegree = M_PI / 180.0;

// Two nodes 4 m apart, the second turned by 30 degrees.
const solvers::Pose2D kTruth{4.0, 1.0, 30.0 * kDegree};

solvers::Pose2D Offset(const solvers::Pose2D& base, double dx, double dy, double dtheta) {
  return core::Compose2D(base, solvers::Pose2D{dx, dy, dtheta});
}

TEST(JudgeClosureAgainstTruthTest, AClosureWithinTheBoundsIsRightWhateverTheGraph) {
  const solvers::Pose2D measured = Offset(kTruth, 0.15, -0.1, 0.5 * kDegree);
  EXPECT_EQ(JudgeClosureAgainstTruth(measured, kTruth, kTruth), ClosureAgainstTruth::kRight);
  EXPECT_EQ(JudgeClosureAgainstTruth(measured, Offset(kTruth, 3.0, 0.0, 0.0), kTruth),
            ClosureAgainstTruth::kRight);
}

TEST(JudgeClosureAgainstTruthTest, AWrongClosureTheGraphLetGoIsWrongOnly) {
  const solvers::Pose2D measured = Offset(kTruth, 1.5, 0.0, 0.0);
  EXPECT_EQ(JudgeClosureAgainstTruth(measured, kTruth, kTruth), ClosureAgainstTruth::kWrong);
  // Rotation alone: 1.5 degrees off is wrong.
  EXPECT_EQ(JudgeClosureAgainstTruth(Offset(kTruth, 0.0, 0.0, 1.5 * kDegree), kTruth, kTruth),
            ClosureAgainstTruth::kWrong);
}

// 0.25 m off the truth; a graph 0.12 m from each satisfies both: the closure did not bend the
// map, so it is satisfied but not kept.
TEST(JudgeClosureAgainstTruthTest, AClosureJustBeyondTheBoundsIsSatisfiedNotKept) {
  const solvers::Pose2D measured = Offset(kTruth, 0.25, 0.0, 0.0);
  const solvers::Pose2D graph = Offset(kTruth, 0.125, 0.0, 0.0);
  EXPECT_EQ(JudgeClosureAgainstTruth(measured, graph, kTruth),
            ClosureAgainstTruth::kWrongSatisfied);
}

// The graph follows a closure 1 m (or 3 degrees) off: kept.
TEST(JudgeClosureAgainstTruthTest, AClosureTheGraphFollowsAwayFromTheTruthIsKept) {
  const solvers::Pose2D measured = Offset(kTruth, 1.0, 0.0, 0.0);
  EXPECT_EQ(JudgeClosureAgainstTruth(measured, Offset(measured, -0.1, 0.05, 0.0), kTruth),
            ClosureAgainstTruth::kWrongKept);
  const solvers::Pose2D turned = Offset(kTruth, 0.0, 0.0, 3.0 * kDegree);
  EXPECT_EQ(JudgeClosureAgainstTruth(turned, turned, kTruth), ClosureAgainstTruth::kWrongKept);
}

// The angles compare modulo a turn.
TEST(JudgeClosureAgainstTruthTest, AnglesCompareModuloATurn) {
  const solvers::Pose2D measured{kTruth.x, kTruth.y, kTruth.theta + 2.0 * M_PI};
  EXPECT_EQ(JudgeClosureAgainstTruth(measured, measured, kTruth), ClosureAgainstTruth::kRight);
}

}  // namespace
}  // namespace app
