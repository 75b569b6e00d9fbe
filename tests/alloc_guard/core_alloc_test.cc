// core/'s run-phase pieces on the shared allocation guard (which counts operator new and the
// malloc family): inserting range data into a probability grid, both voxel filters and the
// real-time correlative scan matcher make no heap allocation once their objects exist.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <memory>
#include <random>
#include <vector>

#include "core/probability_grid_2d.h"
#include "core/range_data_2d.h"
#include "core/range_data_inserter_2d.h"
#include "core/real_time_correlative_scan_matcher_2d.h"
#include "core/voxel_filter_2d.h"
#include "tests/alloc_guard/alloc_guard.h"

namespace {

namespace guard = tests::alloc_guard;

// A volatile sink, so that the compiler cannot elide the probe's new/delete pair.
int* volatile g_sink = nullptr;

TEST(CoreAllocTest, GuardIsLive) {
  guard::Arm();
  g_sink = new int(1);
  guard::Disarm();
  delete g_sink;
  EXPECT_GE(guard::Count(), 1);
}

// 20 inserts of a 400-beam 360-degree scan of a 6.05 m x 4.05 m room from nearby origins.
TEST(CoreAllocTest, InsertDoesNotAllocate) {
  core::ProbabilityGrid2DOptions grid_options;
  grid_options.num_x_cells = 200;
  grid_options.num_y_cells = 200;
  core::ProbabilityGrid2D grid(core::CenteredMapLimits(Eigen::Vector2f(0.f, 0.f), grid_options));
  core::RangeDataInserter2D inserter{core::RangeDataInserter2DOptions{}};
  auto range_data = std::make_unique<core::RangeData2D>();
  const float half_x = 3.025f, half_y = 2.025f;
  std::int64_t allocations = 0;
  std::uint64_t hits = 0;
  for (int scan = 0; scan < 20; ++scan) {
    range_data->returns.clear();
    range_data->misses.clear();
    range_data->origin = Eigen::Vector2f(0.02f * scan - 0.2f, 0.01f * scan - 0.1f);
    for (int beam = 0; beam < 400; ++beam) {
      const float angle = static_cast<float>(2.0 * M_PI * beam / 400 + 0.001 * scan);
      const Eigen::Vector2f d(std::cos(angle), std::sin(angle));
      const Eigen::Vector2f o = range_data->origin;
      float t = 1e9f;
      if (d.x() > 0) t = std::min(t, (half_x - o.x()) / d.x());
      if (d.x() < 0) t = std::min(t, (-half_x - o.x()) / d.x());
      if (d.y() > 0) t = std::min(t, (half_y - o.y()) / d.y());
      if (d.y() < 0) t = std::min(t, (-half_y - o.y()) / d.y());
      range_data->returns.push_back(o + t * d);
    }
    guard::Arm();
    const core::RangeDataInsertCounts counts = inserter.Insert(*range_data, &grid);
    guard::Disarm();
    allocations += guard::Count();
    hits += counts.hits_inserted;
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(hits, 20u * 400u);
}

TEST(CoreAllocTest, VoxelFiltersDoNotAllocate) {
  std::mt19937 rng(11);
  std::normal_distribution<float> coordinate(0.f, 2.f);
  std::vector<Eigen::Vector2f> points;
  for (int i = 0; i < 2000; ++i) points.emplace_back(coordinate(rng), coordinate(rng));
  core::VoxelFilter2D voxel_filter;
  core::AdaptiveVoxelFilter2D adaptive_filter{core::AdaptiveVoxelFilterOptions{}};
  auto out = std::make_unique<core::PointSet2D>();
  auto filtered = std::make_unique<core::PointSet2D>();
  guard::Arm();
  const core::VoxelFilterStatus first = voxel_filter.Filter(points, 0.025f, out.get());
  const core::VoxelFilterStatus second = adaptive_filter.Filter(core::AsSpan(*out), filtered.get());
  guard::Disarm();
  EXPECT_EQ(guard::Count(), 0);
  EXPECT_EQ(first, core::VoxelFilterStatus::kOk);
  EXPECT_EQ(second, core::VoxelFilterStatus::kOk);
  EXPECT_GE(filtered->size(), 200u);
  EXPECT_LT(filtered->size(), out->size());
}

// Matches of a 400-beam room scan against a grid built from it, from several initial poses,
// with a window of several blocks too (0.45 m: 19 x 19 offsets).
TEST(CoreAllocTest, RealTimeCorrelativeMatchDoesNotAllocate) {
  core::ProbabilityGrid2DOptions grid_options;
  grid_options.num_x_cells = 200;
  grid_options.num_y_cells = 200;
  core::ProbabilityGrid2D grid(core::CenteredMapLimits(Eigen::Vector2f(0.f, 0.f), grid_options));
  core::RangeDataInserter2D inserter{core::RangeDataInserter2DOptions{}};
  auto range_data = std::make_unique<core::RangeData2D>();
  std::vector<Eigen::Vector2f> scan;
  const float half_x = 3.025f, half_y = 2.025f;
  for (int beam = 0; beam < 400; ++beam) {
    const float angle = static_cast<float>(2.0 * M_PI * beam / 400);
    const Eigen::Vector2f d(std::cos(angle), std::sin(angle));
    float t = 1e9f;
    if (d.x() != 0.f) t = std::min(t, (d.x() > 0 ? half_x : -half_x) / d.x());
    if (d.y() != 0.f) t = std::min(t, (d.y() > 0 ? half_y : -half_y) / d.y());
    range_data->returns.push_back(t * d);
    scan.push_back(t * d);
  }
  (void)inserter.Insert(*range_data, &grid);
  core::RealTimeCorrelativeScanMatcher2D matcher(core::RealTimeCorrelativeScanMatcherOptions2D{},
                                                 400);
  core::RealTimeCorrelativeScanMatcherOptions2D wide_options;
  wide_options.linear_search_window = 0.45;
  core::RealTimeCorrelativeScanMatcher2D wide(wide_options, 400);
  solvers::Pose2D result;
  (void)matcher.Match(solvers::Pose2D{}, scan, grid, &result);  // warm-up (CPU dispatch)
  double score_sum = 0.0;
  double x_sum = 0.0;
  guard::Arm();
  for (int k = 0; k < 4; ++k) {
    const solvers::Pose2D initial{0.02 * k, -0.03 * k, 0.05 * k};
    score_sum += matcher.Match(initial, scan, grid, &result);
    x_sum += result.x;
  }
  score_sum += wide.Match(solvers::Pose2D{0.3, 0.0, 0.0}, scan, grid, &result);
  guard::Disarm();
  EXPECT_EQ(guard::Count(), 0);
  EXPECT_GT(score_sum, 5 * 0.3);  // the matches ran and found the walls
  EXPECT_NEAR(result.x, 0.0, 0.05 + 1e-9);
  EXPECT_TRUE(std::isfinite(x_sum));
}

}  // namespace
