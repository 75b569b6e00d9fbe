// CeresScanMatcher2D against Cartographer's own CeresScanMatcher2D::Match on the dumped
// workloads (../shared/data/cartographer-scan-matcher/): on every case of workload A (the
// paper's 20 five-point problems) and workload B (1000 realistic 450-point matches), the
// final pose agrees within 1e-9, the iteration counts and step counts are equal, and so are
// the costs and the termination type.

#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <filesystem>
#include <string>

#include "core/internal/shared_data_test_support.h"
#include "solvers/ceres/ceres_scan_matcher_2d.h"
#include "tests/support/cartographer_workload.h"

namespace {

// Under the Debug + ASan/UBSan preset (LIMO_SANITIZE defines LIMO_SANITIZED_BUILD for this
// test) one workload-B case takes about half a second, so the sanitizer build checks every
// 50th case (all 20 of workload A, 20 of workload B); the Release build checks every case.
#ifdef LIMO_SANITIZED_BUILD
constexpr std::size_t kCaseStride = 50;
#else
constexpr std::size_t kCaseStride = 1;
#endif

class CeresWorkloadTest : public ::testing::TestWithParam<const char*> {};

TEST_P(CeresWorkloadTest, ReproducesCartographerOnEveryCase) {
  const std::string cases = std::string(LIMO_SHARED_DATA_DIR) +
                            "/cartographer-scan-matcher/workload_" + GetParam() + "_cases.txt.bz2";
  // The dumped workloads live in ../shared/data beside the checkout, not in the repository;
  // without them there is nothing to compare against, so the test says so and skips
  // (or fails, where LIMO_REQUIRE_SHARED_DATA is set, as in CI).
  if (!std::filesystem::exists(cases)) {
    LIMO_SKIP_WITHOUT_SHARED_DATA("Cartographer workload '" << GetParam() << "' not found at "
                                                            << cases);
  }
  // Present but unreadable is a failure, never a skip.
  std::string error;
  const auto workload = tests::LoadCartographerWorkload(LIMO_SHARED_DATA_DIR, GetParam(), &error);
  ASSERT_TRUE(workload.has_value()) << error;
  ASSERT_FALSE(workload->cases.empty());
  const solvers::CeresScanMatcher2D matcher(solvers::CeresScanMatcher2D::Options{});
  int pose_mismatches = 0;
  int iteration_mismatches = 0;
  const std::size_t stride = workload->cases.size() > 100 ? kCaseStride : 1;
  for (std::size_t k = 0; k < workload->cases.size(); k += stride) {
    const tests::CartographerCase& c = workload->cases[k];
    solvers::Pose2D pose;
    solvers::CeresScanMatcher2D::Summary summary;
    ASSERT_EQ(matcher.Solve(workload->Problem(k), &pose, &summary),
              solvers::CeresScanMatcher2D::Status::kOk)
        << "case " << c.id;
    const tests::CartographerResult& want = c.result;
    const bool pose_ok = std::abs(pose.x - want.pose.x) <= 1e-9 &&
                         std::abs(pose.y - want.pose.y) <= 1e-9 &&
                         std::abs(pose.theta - want.pose.theta) <= 1e-9;
    pose_mismatches += pose_ok ? 0 : 1;
    iteration_mismatches += summary.iterations == want.iterations ? 0 : 1;
    EXPECT_TRUE(pose_ok) << "case " << c.id << ": (" << pose.x << ", " << pose.y << ", "
                         << pose.theta << ") vs Cartographer (" << want.pose.x << ", "
                         << want.pose.y << ", " << want.pose.theta << ")";
    EXPECT_EQ(summary.iterations, want.iterations) << "case " << c.id;
    EXPECT_EQ(summary.successful_steps, want.successful) << "case " << c.id;
    EXPECT_EQ(summary.unsuccessful_steps, want.unsuccessful) << "case " << c.id;
    EXPECT_NEAR(summary.initial_cost, want.initial_cost, 1e-12 + 1e-9 * want.initial_cost)
        << "case " << c.id;
    EXPECT_NEAR(summary.final_cost, want.final_cost, 1e-12 + 1e-9 * want.final_cost)
        << "case " << c.id;
    const int termination =
        summary.termination == solvers::CeresScanMatcher2D::Termination::kConvergence ? 0 : 1;
    EXPECT_EQ(termination, want.termination) << "case " << c.id;
  }
  RecordProperty("cases", static_cast<int>(workload->cases.size()));
  RecordProperty("pose_mismatches", pose_mismatches);
  RecordProperty("iteration_mismatches", iteration_mismatches);
}

INSTANTIATE_TEST_SUITE_P(Workloads, CeresWorkloadTest, ::testing::Values("a", "b"),
                         [](const ::testing::TestParamInfo<const char*>& info) {
                           return std::string("Workload") +
                                  static_cast<char>(std::toupper(info.param[0]));
                         });

}  // namespace
