// Benchmarks of the fast correlative scan matcher (loop closure): building the
// precomputation grids of a 300 x 300-cell submap, and Match with the loop-closure defaults
// (7 m, 30 degrees, depth 7) for a 180-point scan, once where it matches (start 0.5 m and
// 5 degrees off) and once where it cannot (a scan of another room, min_score 0.55).

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "core/fast_correlative_scan_matcher_2d.h"
#include "core/range_data_inserter_2d.h"

namespace core {
namespace {

struct Segment {
  Eigen::Vector2f a;
  Eigen::Vector2f b;
};

// Walls of a 12 m x 10 m room centred on (0, 0), with two boxes and a partition.
std::vector<Segment> OfficeRoom() {
  std::vector<Segment> walls = {
      {{-6.f, -5.f}, {6.f, -5.f}}, {{6.f, -5.f}, {6.f, 5.f}},   {{6.f, 5.f}, {-6.f, 5.f}},
      {{-6.f, 5.f}, {-6.f, -5.f}}, {{-2.f, 5.f}, {-2.f, 1.5f}},  // partition
  };
  const auto box = [&walls](float x0, float y0, float x1, float y1) {
    walls.push_back({{x0, y0}, {x1, y0}});
    walls.push_back({{x1, y0}, {x1, y1}});
    walls.push_back({{x1, y1}, {x0, y1}});
    walls.push_back({{x0, y1}, {x0, y0}});
  };
  box(2.f, 1.f, 3.5f, 2.f);
  box(-4.5f, -3.5f, -3.f, -2.5f);
  box(3.f, -3.5f, 3.6f, -2.9f);
  return walls;
}

// A 9 m x 4 m corridor with alcoves: another room.
std::vector<Segment> Corridor() {
  return {{{-4.5f, -2.f}, {4.5f, -2.f}}, {{4.5f, -2.f}, {4.5f, 2.f}},  {{4.5f, 2.f}, {1.f, 2.f}},
          {{1.f, 2.f}, {1.f, 3.f}},      {{1.f, 3.f}, {-1.f, 3.f}},    {{-1.f, 3.f}, {-1.f, 2.f}},
          {{-1.f, 2.f}, {-4.5f, 2.f}},   {{-4.5f, 2.f}, {-4.5f, -2.f}}};
}

// The first wall hit by a ray from `origin` at `angle` (world frame), or nothing.
bool CastRay(const std::vector<Segment>& walls, const Eigen::Vector2f& origin, float angle,
             Eigen::Vector2f* hit) {
  const Eigen::Vector2f d(std::cos(angle), std::sin(angle));
  float best = 1e9f;
  for (const Segment& wall : walls) {
    const Eigen::Vector2f e = wall.b - wall.a;
    const float denominator = d.x() * e.y() - d.y() * e.x();
    if (std::abs(denominator) < 1e-9f) continue;
    const Eigen::Vector2f w = wall.a - origin;
    const float t = (w.x() * e.y() - w.y() * e.x()) / denominator;
    const float u = (w.x() * d.y() - w.y() * d.x()) / denominator;
    if (t > 0.f && u >= 0.f && u <= 1.f) best = std::min(best, t);
  }
  if (best > 30.f) return false;
  *hit = origin + best * d;
  return true;
}

// A scan of `beams` beams from pose (x, y, theta) in the world, in the sensor frame.
std::vector<Eigen::Vector2f> Scan(const std::vector<Segment>& walls, float x, float y, float theta,
                                  int beams) {
  std::vector<Eigen::Vector2f> points;
  const Eigen::Vector2f origin(x, y);
  const Eigen::Rotation2Df to_sensor(-theta);
  for (int beam = 0; beam < beams; ++beam) {
    const float angle = static_cast<float>(2.0 * M_PI * beam / beams);
    Eigen::Vector2f hit;
    if (CastRay(walls, origin, angle + theta, &hit)) points.push_back(to_sensor * (hit - origin));
  }
  return points;
}

// A finished 300 x 300-cell (15 m) submap of the office room from five scans.
std::unique_ptr<ProbabilityGrid2D> OfficeSubmap() {
  auto grid = std::make_unique<ProbabilityGrid2D>(
      MapLimits2D(0.05, Eigen::Vector2d(7.5, 7.5), CellLimits2D{300, 300}));
  RangeDataInserter2D inserter{RangeDataInserter2DOptions{}};
  const std::vector<Segment> walls = OfficeRoom();
  const float origins[][2] = {{0.f, 0.f}, {-3.f, -1.f}, {3.f, -1.5f}, {-4.f, 3.f}, {1.f, 3.5f}};
  auto range_data = std::make_unique<RangeData2D>();
  for (int repeat = 0; repeat < 3; ++repeat) {
    for (const auto& o : origins) {
      range_data->origin = Eigen::Vector2f(o[0], o[1]);
      range_data->returns.clear();
      for (const Eigen::Vector2f& p : Scan(walls, o[0], o[1], 0.f, 720)) {
        range_data->returns.push_back(p + range_data->origin);
      }
      (void)inserter.Insert(*range_data, grid.get());
    }
  }
  return grid;
}

void BM_Precomputation300x300(benchmark::State& state) {
  const std::unique_ptr<ProbabilityGrid2D> grid = OfficeSubmap();
  std::size_t bytes = 0;
  for (auto _ : state) {
    const FastCorrelativeScanMatcher2D matcher(*grid, FastCorrelativeScanMatcherOptions2D{});
    bytes = matcher.memory_bytes();
    benchmark::DoNotOptimize(bytes);
  }
  state.counters["bytes"] = static_cast<double>(bytes);
}
BENCHMARK(BM_Precomputation300x300)->Unit(benchmark::kMillisecond);

// The true pose of the scan is (-0.5, 0.8, 0.3) in the submap; the start is 0.5 m and 5
// degrees off.
void BM_MatchSuccess(benchmark::State& state) {
  const std::unique_ptr<ProbabilityGrid2D> grid = OfficeSubmap();
  const FastCorrelativeScanMatcher2D matcher(*grid, FastCorrelativeScanMatcherOptions2D{});
  const std::vector<Eigen::Vector2f> cloud = Scan(OfficeRoom(), -0.5f, 0.8f, 0.3f, 180);
  const solvers::Pose2D start{-0.5 + 0.3, 0.8 - 0.4, 0.3 + 5.0 * M_PI / 180.0};
  float score = 0.f;
  solvers::Pose2D pose;
  bool ok = false;
  for (auto _ : state) {
    ok = matcher.Match(start, cloud, 0.55f, &score, &pose);
    benchmark::DoNotOptimize(ok);
  }
  if (!ok || std::hypot(pose.x + 0.5, pose.y - 0.8) > 0.1 || std::abs(pose.theta - 0.3) > 0.05) {
    state.SkipWithError("the match failed or is wrong");
  }
  state.counters["points"] = static_cast<double>(cloud.size());
  state.counters["score"] = score;
}
BENCHMARK(BM_MatchSuccess)->Unit(benchmark::kMillisecond);

void BM_MatchFailure(benchmark::State& state) {
  const std::unique_ptr<ProbabilityGrid2D> grid = OfficeSubmap();
  const FastCorrelativeScanMatcher2D matcher(*grid, FastCorrelativeScanMatcherOptions2D{});
  const std::vector<Eigen::Vector2f> cloud = Scan(Corridor(), 0.5f, 0.2f, 0.f, 180);
  const solvers::Pose2D start{0.0, 0.0, 0.2};
  float score = 0.f;
  solvers::Pose2D pose;
  bool ok = true;
  for (auto _ : state) {
    ok = matcher.Match(start, cloud, 0.55f, &score, &pose);
    benchmark::DoNotOptimize(ok);
  }
  if (ok) state.SkipWithError("the scan of another room matched");
  state.counters["points"] = static_cast<double>(cloud.size());
}
BENCHMARK(BM_MatchFailure)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace core

BENCHMARK_MAIN();
