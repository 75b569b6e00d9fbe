#include "core/map_verdict_2d.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include "core/probability_grid_2d.h"
#include "core/range_data_inserter_2d.h"

namespace core {
namespace {

// A 12 m x 8 m room with a pillar and a wall stub, as segments (x0, y0, x1, y1).
const std::vector<Eigen::Vector4d>& World() {
  static const std::vector<Eigen::Vector4d> world = {
      {-6, -4, 6, -4},      {6, -4, 6, 4},        {6, 4, -6, 4},        {-6, 4, -6, -4},
      {1.7, 0.7, 2.3, 0.7}, {2.3, 0.7, 2.3, 1.3}, {2.3, 1.3, 1.7, 1.3}, {1.7, 1.3, 1.7, 0.7},
      {-2, 4, -2, 2.5},     {-3.5, -1, -2.5, -1},
  };
  return world;
}

// The returns of a 360-beam scan (1 degree) from `pose`, in the scan frame.
std::vector<Eigen::Vector2f> CastScan(const solvers::Pose2D& pose) {
  std::vector<Eigen::Vector2f> points;
  for (int b = 0; b < 360; ++b) {
    const double a = pose.theta + b * M_PI / 180.0;
    const Eigen::Vector2d d(std::cos(a), std::sin(a));
    double best = 12.0;
    for (const Eigen::Vector4d& s : World()) {
      const Eigen::Vector2d p(s[0], s[1]);
      const Eigen::Vector2d e(s[2] - s[0], s[3] - s[1]);
      const double den = d.x() * e.y() - d.y() * e.x();
      if (std::abs(den) < 1e-12) continue;
      const Eigen::Vector2d w = p - Eigen::Vector2d(pose.x, pose.y);
      const double t = (w.x() * e.y() - w.y() * e.x()) / den;
      const double u = (w.x() * d.y() - w.y() * d.x()) / den;
      if (t > 0.05 && u >= 0.0 && u <= 1.0 && t < best) best = t;
    }
    if (best >= 12.0) continue;
    const double lx = best * std::cos(b * M_PI / 180.0);
    const double ly = best * std::sin(b * M_PI / 180.0);
    points.emplace_back(static_cast<float>(lx), static_cast<float>(ly));
  }
  return points;
}

// 200 poses a lap around the room, heading along the path.
std::vector<solvers::Pose2D> Trajectory(int laps = 1) {
  std::vector<solvers::Pose2D> poses;
  for (int k = 0; k < 200 * laps; ++k) {
    const double a = 2.0 * M_PI * k / 200.0;
    poses.push_back({4.0 * std::cos(a), 2.6 * std::sin(a), a + M_PI / 2});
  }
  return poses;
}

solvers::Pose2D Moved(const solvers::Pose2D& p, double dx, double dy, double dtheta) {
  return {p.x + dx, p.y + dy, p.theta + dtheta};
}

// The map local SLAM would build: scans inserted at `map_poses` (their points cast at the
// true poses) into submaps of 50 scans that overlap by half (scan k into submaps k / 25 - 1
// and k / 25, as local SLAM's two active submaps), merged by MapRenderer2D.
OccupancyGrid2D BuildMap(const std::vector<solvers::Pose2D>& true_poses,
                         const std::vector<solvers::Pose2D>& map_poses) {
  ProbabilityGrid2DOptions grid_options;
  grid_options.resolution = 0.05;
  grid_options.num_x_cells = 360;
  grid_options.num_y_cells = 360;
  RangeDataInserter2D inserter(RangeDataInserter2DOptions{});
  const int num_submaps = static_cast<int>(true_poses.size()) / 25;
  std::vector<std::unique_ptr<ProbabilityGrid2D>> grids;
  for (int i = 0; i < num_submaps; ++i) {
    grids.push_back(
        std::make_unique<ProbabilityGrid2D>(CenteredMapLimits({0.f, 0.f}, grid_options)));
  }
  for (std::size_t k = 0; k < true_poses.size(); ++k) {
    const solvers::Pose2D& m = map_poses[k];
    RangeData2D range_data;
    range_data.origin = Eigen::Vector2f(static_cast<float>(m.x), static_cast<float>(m.y));
    const float c = static_cast<float>(std::cos(m.theta));
    const float s = static_cast<float>(std::sin(m.theta));
    for (const Eigen::Vector2f& p : CastScan(true_poses[k])) {
      range_data.returns.push_back(range_data.origin +
                                   Eigen::Vector2f(c * p.x() - s * p.y(), s * p.x() + c * p.y()));
    }
    const int first = std::max(0, static_cast<int>(k) / 25 - 1);
    for (int i = first; i <= static_cast<int>(k) / 25 && i < num_submaps; ++i) {
      (void)inserter.Insert(range_data, grids[i].get());
      grids[i]->FinishUpdate();
    }
  }
  std::vector<const ProbabilityGrid2D*> pointers;
  for (const auto& grid : grids) pointers.push_back(grid.get());
  OccupancyGrid2D map;
  MapRenderer2D renderer;
  EXPECT_EQ(renderer.Render(std::span<const ProbabilityGrid2D* const>(pointers), &map),
            RenderStatus::kRendered);
  return map;
}

struct Judged {
  MapVerdictStatus status;
  MapVerdict2D verdict;
};

// Judges `map` with every scan (cast at true_poses) at judged_poses.
Judged Judge(const OccupancyGrid2D& map, const std::vector<solvers::Pose2D>& true_poses,
             const std::vector<solvers::Pose2D>& judged_poses) {
  std::vector<std::vector<Eigen::Vector2f>> points;
  for (const solvers::Pose2D& p : true_poses) points.push_back(CastScan(p));
  std::vector<MapVerdictScan2D> scans;
  for (std::size_t k = 0; k < true_poses.size(); ++k) {
    scans.push_back({judged_poses[k], points[k]});
  }
  Judged j;
  j.status = ComputeMapVerdict2D(map, scans, MapVerdictOptions2D{}, &j.verdict);
  return j;
}

Eigen::Vector2d MeanPosition(const std::vector<solvers::Pose2D>& poses, int first, int last) {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  for (int k = first; k <= last; ++k) sum += Eigen::Vector2d(poses[k].x, poses[k].y);
  return sum / (last - first + 1);
}

TEST(MapVerdict2DTest, DefaultOptionsAreValid) {
  EXPECT_TRUE(ValidateMapVerdictOptions2D(MapVerdictOptions2D{}).empty());
  MapVerdictOptions2D bad;
  bad.min_scan_agreement = 1.5;
  EXPECT_FALSE(ValidateMapVerdictOptions2D(bad).empty());
  bad = MapVerdictOptions2D{};
  bad.place_radius_m = 0.0;
  EXPECT_FALSE(ValidateMapVerdictOptions2D(bad).empty());
}

TEST(MapVerdict2DTest, AgreeingScansAreConsistent) {
  const std::vector<solvers::Pose2D> poses = Trajectory();
  const OccupancyGrid2D map = BuildMap(poses, poses);
  const Judged j = Judge(map, poses, poses);
  ASSERT_EQ(j.status, MapVerdictStatus::kJudged);
  EXPECT_EQ(j.verdict.scans, 200);
  EXPECT_GT(j.verdict.mean_agreement, 0.95);
  EXPECT_EQ(j.verdict.disagreeing_scans, 0);
  EXPECT_TRUE(j.verdict.places.empty());
  EXPECT_TRUE(j.verdict.consistent);
  EXPECT_EQ(j.verdict.sentence.rfind("consistent: ", 0), 0u) << j.verdict.sentence;
  EXPECT_NE(j.verdict.sentence.find("% of scan points on walls"), std::string::npos);
}

// The map is right, but 20 scans' final poses are off: they disagree, in one place there.
void ExpectOnePlaceAt(const std::vector<solvers::Pose2D>& judged, const Judged& j) {
  ASSERT_EQ(j.status, MapVerdictStatus::kJudged);
  EXPECT_FALSE(j.verdict.consistent);
  EXPECT_GE(j.verdict.disagreeing_scans, 12);  // most of the 20
  EXPECT_LE(j.verdict.disagreeing_scans, 20);
  ASSERT_EQ(j.verdict.places.size(), 1u) << j.verdict.sentence;
  const MapVerdictPlace2D& place = j.verdict.places[0];
  EXPECT_GE(place.first_scan, 100);
  EXPECT_LE(place.last_scan, 119);
  const Eigen::Vector2d expected = MeanPosition(judged, 100, 119);
  EXPECT_LT((Eigen::Vector2d(place.x, place.y) - expected).norm(), 0.5);
  EXPECT_EQ(j.verdict.sentence, "1 place disagrees; drive through it again");
  for (int k = 0; k < 200; ++k) {
    if (k < 100 || k > 119) EXPECT_GT(j.verdict.scan_agreement[k], 0.9f) << k;
  }
}

TEST(MapVerdict2DTest, DisplacedScansAreFlaggedWhereTheyAre) {
  const std::vector<solvers::Pose2D> poses = Trajectory();
  const OccupancyGrid2D map = BuildMap(poses, poses);
  std::vector<solvers::Pose2D> judged = poses;
  for (int k = 100; k < 120; ++k) judged[k] = Moved(poses[k], 0.35, -0.35, 0.0);  // 0.5 m
  ExpectOnePlaceAt(judged, Judge(map, poses, judged));
}

TEST(MapVerdict2DTest, RotatedScansAreFlaggedWhereTheyAre) {
  const std::vector<solvers::Pose2D> poses = Trajectory();
  const OccupancyGrid2D map = BuildMap(poses, poses);
  std::vector<solvers::Pose2D> judged = poses;
  for (int k = 100; k < 120; ++k) judged[k] = Moved(poses[k], 0.0, 0.0, 10.0 * M_PI / 180.0);
  ExpectOnePlaceAt(judged, Judge(map, poses, judged));
}

// Doubled walls, and the limit of the measure. Two laps of the room, the second placed 5
// degrees and 0.2 m off (a loop that was never closed), so every wall is there twice: where
// one lap's copy lies in the other's free space the renderer's mean of log-odds erases both,
// but beyond the walls only one lap saw, and its copy stays. The scans lose about half of their
// agreement (1.0 with the laps in place) yet stay above min_scan_agreement: a clean rigid
// copy is not flagged. The broken real maps are (docs/benchmarks.md, "Map verdict"): their
// errors bend and overlap over many passes.
TEST(MapVerdict2DTest, DoubledWallsOfAnUnclosedLoopHalveTheAgreement) {
  const std::vector<solvers::Pose2D> poses = Trajectory(2);
  std::vector<solvers::Pose2D> placed = poses;
  const double a = 5.0 * M_PI / 180.0;
  for (int k = 200; k < 400; ++k) {
    const solvers::Pose2D& p = poses[k];
    placed[k] = {std::cos(a) * p.x - std::sin(a) * p.y + 0.2, std::sin(a) * p.x + std::cos(a) * p.y,
                 p.theta + a};
  }
  const Judged good = Judge(BuildMap(poses, poses), poses, poses);
  ASSERT_EQ(good.status, MapVerdictStatus::kJudged);
  EXPECT_TRUE(good.verdict.consistent) << good.verdict.sentence;
  EXPECT_GT(good.verdict.mean_agreement, 0.95);
  const Judged doubled = Judge(BuildMap(poses, placed), poses, placed);
  ASSERT_EQ(doubled.status, MapVerdictStatus::kJudged);
  EXPECT_LT(doubled.verdict.mean_agreement, 0.75);
  EXPECT_LT(doubled.verdict.mean_agreement, good.verdict.mean_agreement - 0.25);
}

TEST(MapVerdict2DTest, ScatteredDisagreementIsNotAPlace) {
  const std::vector<solvers::Pose2D> poses = Trajectory();
  const OccupancyGrid2D map = BuildMap(poses, poses);
  std::vector<solvers::Pose2D> judged = poses;
  // Two single scans far apart: no place, and 1 % of the scans: consistent.
  judged[20] = Moved(poses[20], 0.0, 0.0, 0.3);
  judged[120] = Moved(poses[120], 0.0, 0.0, 0.3);
  const Judged j = Judge(map, poses, judged);
  EXPECT_EQ(j.verdict.disagreeing_scans, 2);
  EXPECT_TRUE(j.verdict.places.empty());
  EXPECT_EQ(j.verdict.scattered_disagreeing_scans, 2);
  EXPECT_TRUE(j.verdict.consistent);
}

// free_probability: endpoints off the walls count as misses only on cells at most that
// likely to be occupied; on fainter knowledge (a wall seen from afar) they are not judged.
TEST(MapVerdict2DTest, OnlyCellsSeenFreeCountAsMissesWithAFreeProbability) {
  OccupancyGrid2D map;
  map.limits = MapLimits2D(0.1, Eigen::Vector2d(1.0, 1.0), CellLimits2D{20, 20});
  map.probability.assign(400, -1.f);
  // Row j (world x) 5 holds a faint band (0.5) and row 15 free space (0.1); no wall.
  const auto cell_of = [&](float x, float y) {
    return map.limits.ToFlatIndex(map.limits.GetCellIndex(Eigen::Vector2f(x, y)));
  };
  std::vector<Eigen::Vector2f> faint;
  std::vector<Eigen::Vector2f> free;
  for (int k = 0; k < 12; ++k) {
    const float y = -0.55f + 0.1f * static_cast<float>(k);
    faint.emplace_back(0.45f, y);
    free.emplace_back(-0.55f, y);
    map.probability[static_cast<std::size_t>(cell_of(0.45f, y))] = 0.5f;
    map.probability[static_cast<std::size_t>(cell_of(-0.55f, y))] = 0.1f;
  }
  const MapVerdictScan2D scans[] = {{solvers::Pose2D{}, faint, 0}, {solvers::Pose2D{}, free, 0}};
  MapVerdictOptions2D options;
  options.min_points = 10;
  MapVerdict2D every_known;
  ASSERT_EQ(ComputeMapVerdict2D(map, scans, options, &every_known), MapVerdictStatus::kJudged);
  EXPECT_EQ(every_known.scans, 2);
  EXPECT_EQ(every_known.scan_agreement[0], 0.f);
  EXPECT_EQ(every_known.scan_agreement[1], 0.f);
  options.free_probability = 0.196;
  MapVerdict2D seen_free;
  ASSERT_EQ(ComputeMapVerdict2D(map, scans, options, &seen_free), MapVerdictStatus::kJudged);
  EXPECT_EQ(seen_free.scans, 1);
  EXPECT_EQ(seen_free.scans_skipped, 1);
  EXPECT_EQ(seen_free.scan_agreement[0], -1.f);  // on the faint band: not judged
  EXPECT_EQ(seen_free.scan_agreement[1], 0.f);   // on free space: misses
  options.free_probability = 1.5;
  EXPECT_FALSE(ValidateMapVerdictOptions2D(options).empty());
}

TEST(MapVerdict2DTest, EmptyInputsGetNoVerdict) {
  MapVerdict2D verdict;
  EXPECT_EQ(ComputeMapVerdict2D(OccupancyGrid2D{}, {}, MapVerdictOptions2D{}, &verdict),
            MapVerdictStatus::kNoMap);
  EXPECT_FALSE(verdict.consistent);
  const std::vector<solvers::Pose2D> poses = Trajectory();
  const OccupancyGrid2D map = BuildMap(poses, poses);
  EXPECT_EQ(ComputeMapVerdict2D(map, {}, MapVerdictOptions2D{}, &verdict),
            MapVerdictStatus::kNoScans);
  EXPECT_FALSE(verdict.consistent);
  const std::vector<Eigen::Vector2f> points(20, Eigen::Vector2f::Zero());
  const MapVerdictScan2D bad{{NAN, 0.0, 0.0}, points};
  EXPECT_EQ(ComputeMapVerdict2D(map, std::span<const MapVerdictScan2D>(&bad, 1),
                                MapVerdictOptions2D{}, &verdict),
            MapVerdictStatus::kBadInput);
}

}  // namespace
}  // namespace core
