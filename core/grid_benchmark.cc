// Benchmarks of the grid path of local SLAM: inserting a room scan into a submap grid, the
// two voxel filters on a T-mini-Pro-sized revolution, and the real-time correlative matcher.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "core/internal/correlative_scan_matcher_2d.h"
#include "core/range_data_inserter_2d.h"
#include "core/real_time_correlative_scan_matcher_2d.h"
#include "core/voxel_filter_2d.h"

namespace core {
namespace {

// A 360-degree scan of `beams` beams from `origin` in a 8 m x 6 m room with a 1 m box.
void RoomScan(const Eigen::Vector2f& origin, int beams, float phase, PointSet2D* points) {
  points->clear();
  for (int beam = 0; beam < beams; ++beam) {
    const float angle = static_cast<float>(2.0 * M_PI * beam / beams) + phase;
    const Eigen::Vector2f d(std::cos(angle), std::sin(angle));
    float t = 1e9f;
    if (d.x() > 0) t = std::min(t, (4.f - origin.x()) / d.x());
    if (d.x() < 0) t = std::min(t, (-4.f - origin.x()) / d.x());
    if (d.y() > 0) t = std::min(t, (3.f - origin.y()) / d.y());
    if (d.y() < 0) t = std::min(t, (-3.f - origin.y()) / d.y());
    // The box [1.5, 2.5] x [0.5, 1.5]: its near faces.
    if (d.x() > 0) {
      const float tb = (1.5f - origin.x()) / d.x();
      const float y = origin.y() + tb * d.y();
      if (tb > 0 && y >= 0.5f && y <= 1.5f) t = std::min(t, tb);
    }
    if (d.y() > 0) {
      const float tb = (0.5f - origin.y()) / d.y();
      const float x = origin.x() + tb * d.x();
      if (tb > 0 && x >= 1.5f && x <= 2.5f) t = std::min(t, tb);
    }
    points->push_back(origin + t * d);
  }
}

void BM_InsertRoomScan(benchmark::State& state) {
  const int beams = static_cast<int>(state.range(0));
  ProbabilityGrid2D grid(CenteredMapLimits(Eigen::Vector2f::Zero(), ProbabilityGrid2DOptions{}));
  RangeDataInserter2D inserter{RangeDataInserter2DOptions{}};
  auto range_data = std::make_unique<RangeData2D>();
  range_data->origin = Eigen::Vector2f(0.1f, -0.2f);
  RoomScan(range_data->origin, beams, 0.f, &range_data->returns);
  for (auto _ : state) {
    const RangeDataInsertCounts counts = inserter.Insert(*range_data, &grid);
    benchmark::DoNotOptimize(counts);
  }
  state.SetItemsProcessed(state.iterations() * beams);
}
BENCHMARK(BM_InsertRoomScan)->Arg(400)->Arg(667);

void BM_VoxelFilter(benchmark::State& state) {
  auto points = std::make_unique<PointSet2D>();
  RoomScan(Eigen::Vector2f(0.1f, -0.2f), 667, 0.f, points.get());
  auto out = std::make_unique<PointSet2D>();
  VoxelFilter2D filter;
  for (auto _ : state) {
    const VoxelFilterStatus status = filter.Filter(AsSpan(*points), 0.025f, out.get());
    benchmark::DoNotOptimize(status);
  }
  state.counters["kept"] = static_cast<double>(out->size());
}
BENCHMARK(BM_VoxelFilter);

void BM_AdaptiveVoxelFilter(benchmark::State& state) {
  auto points = std::make_unique<PointSet2D>();
  RoomScan(Eigen::Vector2f(0.1f, -0.2f), 667, 0.f, points.get());
  auto out = std::make_unique<PointSet2D>();
  AdaptiveVoxelFilter2D filter{AdaptiveVoxelFilterOptions{}};
  for (auto _ : state) {
    const VoxelFilterStatus status = filter.Filter(AsSpan(*points), out.get());
    benchmark::DoNotOptimize(status);
  }
  state.counters["kept"] = static_cast<double>(out->size());
}
BENCHMARK(BM_AdaptiveVoxelFilter);

// A 360-degree scan of `beams` beams from `origin` in a hall of half sizes (hx, hy) metres
// with a 1 m x 2 m pillar at (2, 1) to (3, 3), in the local frame.
void HallScan(const Eigen::Vector2f& origin, int beams, float hx, float hy, PointSet2D* points) {
  points->clear();
  for (int beam = 0; beam < beams; ++beam) {
    const float angle = static_cast<float>(2.0 * M_PI * beam / beams);
    const Eigen::Vector2f d(std::cos(angle), std::sin(angle));
    float t = 1e9f;
    if (d.x() > 0) t = std::min(t, (hx - origin.x()) / d.x());
    if (d.x() < 0) t = std::min(t, (-hx - origin.x()) / d.x());
    if (d.y() > 0) t = std::min(t, (hy - origin.y()) / d.y());
    if (d.y() < 0) t = std::min(t, (-hy - origin.y()) / d.y());
    if (d.x() > 0) {
      const float tb = (2.f - origin.x()) / d.x();
      const float y = origin.y() + tb * d.y();
      if (tb > 0 && y >= 1.f && y <= 3.f) t = std::min(t, tb);
    }
    if (d.y() > 0) {
      const float tb = (1.f - origin.y()) / d.y();
      const float x = origin.x() + tb * d.x();
      if (tb > 0 && x >= 2.f && x <= 3.f) t = std::min(t, tb);
    }
    points->push_back(origin + t * d);
  }
}

// A submap of a hall (5 scans from near `truth` inserted into a 640 x 640 grid at 5 cm) and
// the scan from `truth` in the robot frame (heading 0). Arguments: beams, hall half sizes in
// decimetres.
struct HallMatch {
  explicit HallMatch(const benchmark::State& state)
      : grid(CenteredMapLimits(Eigen::Vector2f::Zero(), ProbabilityGrid2DOptions{})),
        scan(std::make_unique<PointSet2D>()) {
    const int beams = static_cast<int>(state.range(0));
    const float hx = 0.1f * static_cast<float>(state.range(1));
    const float hy = 0.1f * static_cast<float>(state.range(2));
    RangeDataInserter2D inserter{RangeDataInserter2DOptions{}};
    auto range_data = std::make_unique<RangeData2D>();
    for (int k = 0; k < 5; ++k) {
      range_data->origin = truth + Eigen::Vector2f(0.04f * k, 0.03f * k);
      HallScan(range_data->origin, beams, hx, hy, &range_data->returns);
      (void)inserter.Insert(*range_data, &grid);
    }
    HallScan(truth, beams, hx, hy, scan.get());
    for (Eigen::Vector2f& point : *scan) {
      point -= truth;
      r_max = std::max(r_max, point.norm());
    }
  }

  void Report(benchmark::State& state, const solvers::Pose2D& result) const {
    state.counters["r_max_m"] = r_max;
    state.counters["error_cm"] = 100.0 * std::hypot(result.x - truth.x(), result.y - truth.y());
    state.counters["error_deg"] = result.theta * 180.0 / M_PI;
  }

  const Eigen::Vector2f truth{0.1f, -0.2f};
  // The matcher's start: 7 cm, 4 cm and 0.1 rad off.
  const solvers::Pose2D initial{truth.x() + 0.07, truth.y() - 0.04, 0.1};
  ProbabilityGrid2D grid;
  std::unique_ptr<PointSet2D> scan;
  float r_max = 0.f;
};

// Cartographer's default RTCSM window (0.1 m, 20 degrees, weights 0.1).
void BM_RealTimeCorrelativeMatch(benchmark::State& state) {
  const HallMatch setup(state);
  RealTimeCorrelativeScanMatcher2D matcher(RealTimeCorrelativeScanMatcherOptions2D{},
                                           static_cast<int>(setup.scan->size()));
  solvers::Pose2D result;
  for (auto _ : state) {
    const double score = matcher.Match(setup.initial, AsSpan(*setup.scan), setup.grid, &result);
    benchmark::DoNotOptimize(score);
  }
  setup.Report(state, result);
}
BENCHMARK(BM_RealTimeCorrelativeMatch)
    ->Args({360, 60, 50})
    ->Args({360, 100, 80})
    ->Args({400, 150, 110})
    ->Unit(benchmark::kMicrosecond);

// The same search written as Cartographer writes it (every rotated scan and every candidate
// stored, scored through GetProbability, std::max_element), for comparison. Same result.
void BM_RealTimeCorrelativeMatchStoreEverything(benchmark::State& state) {
  const HallMatch setup(state);
  const RealTimeCorrelativeScanMatcherOptions2D options;
  solvers::Pose2D result;
  for (auto _ : state) {
    const Eigen::Quaternionf rotation =
        internal::ScanRotation(static_cast<float>(setup.initial.theta));
    std::vector<Eigen::Vector2f> rotated;
    for (const Eigen::Vector2f& point : *setup.scan) {
      rotated.push_back(internal::RotatePoint(rotation, point));
    }
    const internal::SearchParameters2D search(options.linear_search_window,
                                              options.angular_search_window, rotated,
                                              setup.grid.limits().resolution());
    const auto discrete_scans = internal::DiscretizeScans(
        setup.grid.limits(), internal::GenerateRotatedScans(rotated, search),
        Eigen::Vector2f(static_cast<float>(setup.initial.x), static_cast<float>(setup.initial.y)));
    std::vector<internal::Candidate2D> candidates =
        internal::GenerateExhaustiveSearchCandidates(search);
    internal::ScoreCandidates(setup.grid, discrete_scans, options.translation_delta_cost_weight,
                              options.rotation_delta_cost_weight, candidates);
    const internal::Candidate2D& best = *std::max_element(candidates.begin(), candidates.end());
    result = {setup.initial.x + best.x, setup.initial.y + best.y,
              setup.initial.theta + best.orientation};
    benchmark::DoNotOptimize(result);
  }
  setup.Report(state, result);
}
BENCHMARK(BM_RealTimeCorrelativeMatchStoreEverything)
    ->Args({360, 60, 50})
    ->Args({400, 150, 110})
    ->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace core

BENCHMARK_MAIN();
