#include "tests/alloc_guard/alloc_guard.h"

#include <gtest/gtest.h>
#include <malloc.h>

#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <new>

#include "core/internal/shared_data_test_support.h"
#include "solvers/static_lm/static_lm_scan_matcher_2d.h"
#include "tests/alloc_guard/room_problem_2d.h"
#include "tests/support/cartographer_workload.h"

namespace tests {
namespace {

// Stores keep the compiler from removing an allocation and its free.
void* volatile sink = nullptr;

template <typename Allocate>
std::int64_t CountOne(Allocate allocate) {
  alloc_guard::Arm();
  allocate();
  alloc_guard::Disarm();
  return alloc_guard::Count();
}

TEST(AllocGuardTest, CountsEveryAllocatorWhileArmed) {
  EXPECT_EQ(CountOne([] { sink = std::malloc(64); }), 1);
  std::free(sink);
  EXPECT_EQ(CountOne([] { sink = std::calloc(4, 16); }), 1);
  void* p = sink;
  EXPECT_EQ(CountOne([&] { sink = std::realloc(p, 4096); }), 1);
  std::free(sink);
  EXPECT_EQ(CountOne([] { sink = aligned_alloc(64, 128); }), 1);
  std::free(sink);
  EXPECT_EQ(CountOne([] { sink = memalign(64, 128); }), 1);
  std::free(sink);
  EXPECT_EQ(CountOne([] {
              void* q = nullptr;
              if (posix_memalign(&q, 64, 128) == 0) sink = q;
            }),
            1);
  std::free(sink);
  EXPECT_EQ(CountOne([] { sink = new int(7); }), 1);
  delete static_cast<int*>(sink);
  EXPECT_EQ(CountOne([] { sink = new int[9]; }), 1);
  delete[] static_cast<int*>(sink);
  EXPECT_EQ(CountOne([] { sink = new (std::nothrow) double(1.0); }), 1);
  delete static_cast<double*>(sink);
  struct alignas(64) Wide {
    double v[8];
  };
  EXPECT_EQ(CountOne([] { sink = new Wide(); }), 1);
  delete static_cast<Wide*>(sink);
}

TEST(AllocGuardTest, CountsFreesAndNothingWhileDisarmed) {
  sink = std::malloc(32);
  alloc_guard::Arm();
  std::free(sink);
  alloc_guard::Disarm();
  EXPECT_EQ(alloc_guard::FreeCount(), 1);
  EXPECT_EQ(alloc_guard::Count(), 0);
  sink = std::malloc(32);  // disarmed: not counted
  std::free(sink);
  EXPECT_EQ(alloc_guard::Count(), 0);
  EXPECT_FALSE(alloc_guard::IsArmed());
}

TEST(AllocGuardTest, StaticLmSolveOfWorkloadBSizeDoesNotAllocate) {
  const RoomProblem2D room;
  const solvers::ScanMatchProblem problem = room.Problem();
  ASSERT_EQ(problem.points.size(), 450u);
  solvers::static_lm::StaticLmScanMatcher2D matcher;
  std::array<solvers::static_lm::StaticLmScanMatchResult, 10> results;
  alloc_guard::Arm();
  for (auto& result : results) result = matcher.Solve(problem);
  alloc_guard::Disarm();
  EXPECT_EQ(alloc_guard::Count(), 0);
  EXPECT_EQ(alloc_guard::FreeCount(), 0);
  for (const auto& result : results) {
    ASSERT_TRUE(result.summary.IsSolutionUsable());
    EXPECT_GT(result.summary.iterations, 1);
    EXPECT_LT(result.summary.final_cost, result.summary.initial_cost);
    EXPECT_EQ(result.pose.x, results[0].pose.x);  // deterministic
  }
  // Cartographer's priors (weights 10 and 40) hold the pose near the start; the walls pull
  // it towards the truth.
  EXPECT_LT(std::abs(results[0].pose.y - room.truth().y),
            std::abs(problem.initial_pose.y - room.truth().y));
  EXPECT_LT(std::abs(results[0].pose.theta - room.truth().theta),
            std::abs(problem.initial_pose.theta - room.truth().theta));
}

TEST(AllocGuardTest, StaticLmOnCartographerWorkloadBDoesNotAllocate) {
  const std::string dir = LIMO_SHARED_DATA_DIR;
  // The dumped workloads live in ../shared/data beside the checkout, not in the repository;
  // without them there is nothing to compare against, so the test says so and skips
  // (or fails, where LIMO_REQUIRE_SHARED_DATA is set, as in CI).
  if (!std::filesystem::exists(dir + "/cartographer-scan-matcher/workload_b_cases.txt.bz2")) {
    LIMO_SKIP_WITHOUT_SHARED_DATA("no Cartographer workload B in " << dir
                                                                   << " (LIMO_SHARED_DATA_DIR)");
  }
  std::string error;
  const auto workload = LoadCartographerWorkload(dir, "b", &error);
  ASSERT_TRUE(workload.has_value()) << error;
  constexpr std::size_t kCases = 200;
  std::vector<solvers::ScanMatchProblem> problems;
  for (std::size_t k = 0; k < kCases; ++k) problems.push_back(workload->Problem(k));
  std::vector<solvers::static_lm::StaticLmScanMatchResult> results(kCases);
  solvers::static_lm::StaticLmScanMatcher2D matcher;
  alloc_guard::Arm();
  for (std::size_t k = 0; k < kCases; ++k) results[k] = matcher.Solve(problems[k]);
  alloc_guard::Disarm();
  EXPECT_EQ(alloc_guard::Count(), 0);
  for (std::size_t k = 0; k < kCases; ++k) {
    EXPECT_NEAR(results[k].pose.x, workload->cases[k].result.pose.x, 1e-6) << "case " << k;
  }
}

}  // namespace
}  // namespace tests
