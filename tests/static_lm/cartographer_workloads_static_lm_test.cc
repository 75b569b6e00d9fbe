// The static LM on Cartographer's own inputs (../shared/data/cartographer-scan-matcher/):
// every case must reach Cartographer's pose within 1e-6 m and 1e-6 rad, or a final cost no
// higher than Cartographer's. Prints how many agree and the iteration counts.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "core/internal/shared_data_test_support.h"
#include "solvers/static_lm/static_lm_scan_matcher_2d.h"
#include "tests/support/cartographer_workload.h"

namespace {

using solvers::static_lm::StaticLmScanMatcher2D;

void CheckWorkload(const std::string& name) {
  const std::string dir = LIMO_SHARED_DATA_DIR;
  // The dumped workloads live in ../shared/data beside the checkout, not in the repository;
  // without them there is nothing to compare against, so the test says so and skips
  // (or fails, where LIMO_REQUIRE_SHARED_DATA is set, as in CI).
  if (!std::filesystem::exists(dir + "/cartographer-scan-matcher/workload_" + name +
                               "_cases.txt.bz2")) {
    LIMO_SKIP_WITHOUT_SHARED_DATA("no Cartographer workload in "
                                  << dir << "/cartographer-scan-matcher (LIMO_SHARED_DATA_DIR)");
  }
  std::string error;
  const auto workload = tests::LoadCartographerWorkload(dir, name, &error);
  ASSERT_TRUE(workload.has_value()) << error;

  StaticLmScanMatcher2D matcher;
  int num_pose_agree = 0;
  int num_cost_ok = 0;
  int num_same_iterations = 0;
  int num_same_termination = 0;
  long ours_iterations = 0;
  long theirs_iterations = 0;
  double worst_translation = 0.0;
  double worst_rotation = 0.0;
  for (std::size_t k = 0; k < workload->cases.size(); ++k) {
    const tests::CartographerCase& c = workload->cases[k];
    const auto result = matcher.Solve(workload->Problem(k));
    ASSERT_TRUE(result.summary.IsSolutionUsable()) << "case " << c.id;
    const double dt = std::max(std::abs(result.pose.x - c.result.pose.x),
                               std::abs(result.pose.y - c.result.pose.y));
    const double dr = std::abs(result.pose.theta - c.result.pose.theta);
    worst_translation = std::max(worst_translation, dt);
    worst_rotation = std::max(worst_rotation, dr);
    const bool pose_agrees = dt <= 1e-6 && dr <= 1e-6;
    const bool cost_ok = result.summary.final_cost <= c.result.final_cost * (1.0 + 1e-12);
    num_pose_agree += pose_agrees;
    num_cost_ok += cost_ok;
    EXPECT_TRUE(pose_agrees || cost_ok)
        << "case " << c.id << ": pose (" << result.pose.x << ", " << result.pose.y << ", "
        << result.pose.theta << ") vs (" << c.result.pose.x << ", " << c.result.pose.y << ", "
        << c.result.pose.theta << "), cost " << result.summary.final_cost << " vs "
        << c.result.final_cost;
    EXPECT_NEAR(result.summary.initial_cost, c.result.initial_cost, 1e-12 * c.result.initial_cost)
        << "case " << c.id;
    num_same_iterations += result.summary.iterations == c.result.iterations;
    const int termination =
        result.summary.termination == solvers::static_lm::TerminationType::kConvergence ? 0 : 1;
    num_same_termination += termination == c.result.termination;
    ours_iterations += result.summary.iterations;
    theirs_iterations += c.result.iterations;
  }
  const double n = static_cast<double>(workload->cases.size());
  std::printf(
      "workload %s: %zu cases; pose within 1e-6 of Cartographer: %d; final cost <= "
      "Cartographer's: %d; same iteration count: %d; same termination: %d; mean iterations "
      "%.3f (Cartographer %.3f); worst |d translation| %.3g m, |d theta| %.3g rad\n",
      name.c_str(), workload->cases.size(), num_pose_agree, num_cost_ok, num_same_iterations,
      num_same_termination, ours_iterations / n, theirs_iterations / n, worst_translation,
      worst_rotation);
  EXPECT_LE(ours_iterations, theirs_iterations);
}

TEST(CartographerWorkloadsStaticLmTest, WorkloadA) { CheckWorkload("a"); }
TEST(CartographerWorkloadsStaticLmTest, WorkloadB) { CheckWorkload("b"); }

}  // namespace
