// Benchmarks of the grid path of local SLAM: inserting a room scan into a submap grid, and
// the two voxel filters on a T-mini-Pro-sized revolution.

#include <benchmark/benchmark.h>

#include <cmath>
#include <memory>

#include "core/range_data_inserter_2d.h"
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

}  // namespace
}  // namespace core

BENCHMARK_MAIN();
