// The simulated demo end to end: the LIMO base and T-mini Pro models, the real chassis and
// lidar drivers and core::LocalSlam2D (with core::PoseGraph2D behind it, as the demo runs by
// default) on the shipped worlds, and the metrics it reports.
//
// Bounds of local SLAM alone (measured on the shortened path below, 7 waypoints: the living room
// and the kitchen, 12.9 m in about 48 s simulated): ATE RMS 0.5 cm (max 0.9 cm), rotation RMS 0.08
// deg; the odometry 9.7 cm (max 15 cm) and 0.9 deg. While core/ was changing the same run measured
// up to 1.2 cm. So: ATE RMS below 2 cm and below a quarter of the odometry's, max below 4 cm (less
// than a 5 cm cell), rotation RMS below 0.5 deg and below the odometry's; more than 98% of the
// occupied cells within 10 cm of a wall (measured 100%), p95 below 8 cm (measured 5 cm), coverage
// above 0.85 (measured 0.90; the rest are wall ends and grazing returns that never build up to p >
// 0.65).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

#include "app/demo_sim.h"

namespace app {
namespace {

std::string WorldPath() { return std::string(LIMO_SOURCE_DIR) + "/config/worlds/apartment.world"; }

// The first `waypoints` of the apartment's path, local SLAM alone (the bounds above).
DemoOptions PathOf(int waypoints) {
  DemoOptions o = DefaultDemoOptions(WorldPath());
  o.max_waypoints = waypoints;
  o.pose_graph.enabled = false;
  return o;
}

void Print(const char* name, const DemoResult& r) {
  std::printf(
      "%s: %zu scans, %.1f s simulated, %.1f m, %d/%d waypoints, wall %.2f s\n"
      "  slam ATE rms %.4f max %.4f final %.4f m, rot rms %.3f deg\n"
      "  odom ATE rms %.4f max %.4f final %.4f m, rot rms %.3f deg\n"
      "  walls: %d occupied, %.4f within 10 cm, mean %.4f p95 %.4f m, coverage %.4f of %d\n",
      name, r.scans.size(), r.sim_seconds, r.path_length_m, r.waypoints_reached, r.waypoints_total,
      r.wall_seconds, r.slam_error.translation_rms_m, r.slam_error.translation_max_m,
      r.slam_error.translation_final_m, r.slam_error.rotation_rms_deg,
      r.odometry_error.translation_rms_m, r.odometry_error.translation_max_m,
      r.odometry_error.translation_final_m, r.odometry_error.rotation_rms_deg,
      r.wall_match.occupied_cells, r.wall_match.fraction_within, r.wall_match.mean_distance_m,
      r.wall_match.p95_distance_m, r.wall_match.coverage, r.wall_match.samples_seen);
}

// WeakConstraintShare, with every matched scan's ratio checked to be in [0, 1].
double WeakShare(const DemoResult& r) {
  for (const DemoScanRecord& s : r.scans) {
    if (s.status != core::LocalSlam2D::ScanStatus::kMatched) continue;
    EXPECT_GE(s.translation_information_ratio, 0.0);
    EXPECT_LE(s.translation_information_ratio, 1.0);
  }
  return WeakConstraintShare(r);
}

TEST(DemoTest, ShortRunMapsTheFlatAccurately) {
  DemoResult r;
  std::string error;
  ASSERT_TRUE(RunDemoSimulation(PathOf(7), &r, &error)) << error;
  Print("short run", r);
  EXPECT_TRUE(r.path_completed);
  EXPECT_EQ(r.waypoints_reached, 7);
  EXPECT_GT(r.path_length_m, 12.0);
  EXPECT_GT(r.sim_seconds, 40.0);
  EXPECT_GT(r.scans.size(), 400u);  // 10 Hz
  EXPECT_EQ(r.lidar_checksum_errors, 0u);
  EXPECT_GT(r.odometry_samples, 2000u);  // 0x221/0x311/0x322 at 50..100 Hz
  EXPECT_GT(r.chassis_commands, 2000u);  // 50 Hz
  // Every scan after the first was matched.
  EXPECT_EQ(r.scans.front().status, core::LocalSlam2D::ScanStatus::kFirstScan);
  for (std::size_t i = 1; i < r.scans.size(); ++i) {
    ASSERT_EQ(r.scans[i].status, core::LocalSlam2D::ScanStatus::kMatched) << i;
  }
  // The truth is expressed from the first scan: it starts at the identity.
  EXPECT_NEAR(r.scans.front().truth.x, 0.0, 1e-12);
  EXPECT_NEAR(r.scans.front().truth.y, 0.0, 1e-12);
  EXPECT_NEAR(r.scans.front().truth.theta, 0.0, 1e-12);

  EXPECT_LT(r.slam_error.translation_rms_m, 0.02);
  EXPECT_LT(r.slam_error.translation_max_m, 0.04);
  EXPECT_LT(r.slam_error.rotation_rms_deg, 0.5);
  EXPECT_LT(r.slam_error.translation_rms_m, 0.25 * r.odometry_error.translation_rms_m);
  EXPECT_LT(r.slam_error.rotation_rms_deg, r.odometry_error.rotation_rms_deg);
  // The odometry does drift (the base slips, the gyro has a bias): the comparison means
  // something.
  EXPECT_GT(r.odometry_error.translation_max_m, 0.05);

  EXPECT_GT(r.wall_match.occupied_cells, 800);
  EXPECT_GT(r.wall_match.fraction_within, 0.98);
  EXPECT_LT(r.wall_match.p95_distance_m, 0.08);
  EXPECT_GT(r.wall_match.samples_seen, 800);
  EXPECT_GT(r.wall_match.coverage, 0.85);
  // Not every wall was seen: the bedroom and the office are still to come.
  EXPECT_LT(r.wall_match.samples_seen, 0.6 * r.wall_match.samples_total);
  EXPECT_EQ(WeakShare(r), 0.0);  // rooms hold every scan
}

// One thread, one manual clock, seeded noise: two runs give the same bits.
// With global SLAM too: nodes wait for room in the graph, so its worker thread changes
// nothing.
TEST(DemoTest, RunsAreBitIdentical) {
  DemoResult a;
  DemoResult b;
  std::string error;
  DemoOptions global = PathOf(3);
  global.pose_graph.enabled = true;
  ASSERT_TRUE(RunDemoSimulation(global, &a, &error)) << error;
  ASSERT_TRUE(RunDemoSimulation(global, &b, &error)) << error;
  ASSERT_NE(a.pose_graph, nullptr);
  ASSERT_EQ(a.scans.size(), b.scans.size());
  ASSERT_GT(a.scans.size(), 100u);
  for (std::size_t i = 0; i < a.scans.size(); ++i) {
    ASSERT_EQ(a.scans[i].time_ns, b.scans[i].time_ns) << i;
    ASSERT_EQ(std::memcmp(&a.scans[i].slam, &b.scans[i].slam, sizeof(sim::Pose2D)), 0) << i;
    ASSERT_EQ(std::memcmp(&a.scans[i].truth, &b.scans[i].truth, sizeof(sim::Pose2D)), 0) << i;
  }
  EXPECT_EQ(a.map.probability, b.map.probability);
  // Another seed for the lidar noise gives another trajectory (the comparison can fail).
  DemoOptions other = global;
  other.lidar.seed = 12345;
  DemoResult c;
  ASSERT_TRUE(RunDemoSimulation(other, &c, &error)) << error;
  bool differs = c.scans.size() != a.scans.size();
  for (std::size_t i = 0; !differs && i < a.scans.size(); ++i) {
    differs = std::memcmp(&a.scans[i].slam, &c.scans[i].slam, sizeof(sim::Pose2D)) != 0;
  }
  EXPECT_TRUE(differs);
}

// The heading error (rms, degrees) of local SLAM from 10 s to 60 s of driving along a corridor
// 3 m wide whose walls lie 1.5 m, a whole number of 5 cm cells, either side of the world's
// start, parallel to its heading; a young submap's unknown cells read as its freest free space
// or as Cartographer's 0.9.
double CorridorHeadingErrorDeg(bool exact_start, bool unknown_follows_free) {
  DemoOptions o = DefaultDemoOptions("corridor.world");
  o.world_text =
      "reflectivity 0.8\n"
      "wall 0 0 60 0\nwall 0 3 60 3\nwall 0 0 0 3\nwall 60 0 60 3\n"
      "start 6 1.5 0\nwaypoint 40 1.5\n";
  o.pose_graph.enabled = false;
  o.placement_seed = exact_start ? 0 : 1;
  o.slam.unknown_cost_follows_free_space = unknown_follows_free;
  DemoResult r;
  std::string error;
  EXPECT_TRUE(RunDemoSimulation(o, &r, &error)) << error;
  EXPECT_TRUE(r.path_completed);
  if (r.scans.empty()) return 1e9;
  double sum = 0.0;
  int n = 0;
  const int64_t from_ns = r.scans.front().time_ns + 10'000'000'000;
  const int64_t to_ns = r.scans.front().time_ns + 60'000'000'000;
  for (const DemoScanRecord& s : r.scans) {
    if (s.time_ns < from_ns || s.time_ns > to_ns) continue;
    const double d = s.slam.theta - s.truth.theta;
    const double deg = std::atan2(std::sin(d), std::cos(d)) * 180.0 / M_PI;
    sum += deg * deg;
    ++n;
  }
  EXPECT_GT(n, 450);
  const double rms_deg = std::sqrt(sum / std::max(n, 1));
  std::printf(
      "corridor, %s, unknown %s: heading error from 10 s to 60 s, rms %.4f deg over %d "
      "scans\n",
      exact_start ? "exact start" : "put down by hand",
      unknown_follows_free ? "as free space" : "at 0.9", rms_deg, n);
  return rms_deg;
}

// Put down exactly at such a start (placement_seed 0), both walls lie exactly on cell
// boundaries of the map's grid (its lattice passes through the first pose): their hits split
// evenly between two rows and the matching cost is flat across a two-cell band. With
// Cartographer's unknown cost the first scan's frontier pulls the heading inside that slack
// and it keeps it (measured 0.32 deg rms); with a young submap's unknown cells as its freest
// free space it holds (0.008 deg). Put down as by hand (placement_seed 1: 0.4 cm, 1.5 cm and
// 2.83 deg off the start) the walls are at an angle to the grid (measured 0.03 deg at 0.9,
// 0.07 deg as free space); docs/benchmarks.md, "Where the robot is put down".
TEST(DemoTest, ExactlyOnTheGridsCellBoundariesTheFrontierTurnsTheHeading) {
  EXPECT_GT(CorridorHeadingErrorDeg(true, false), 0.15);
  EXPECT_LT(CorridorHeadingErrorDeg(true, true), 0.05);
  EXPECT_LT(CorridorHeadingErrorDeg(false, false), 0.08);
  EXPECT_LT(CorridorHeadingErrorDeg(false, true), 0.12);
  // The placement: within its bounds, from its seed, exactly the start with seed 0.
  DemoOptions o = DefaultDemoOptions("any.world");
  const sim::Pose2D start{6.0, 1.5, 0.0};
  bool differs = false;
  for (uint64_t seed = 1; seed <= 50; ++seed) {
    o.placement_seed = seed;
    const sim::Pose2D p = PlacedStart(start, o);
    EXPECT_LE(std::abs(p.x - start.x), o.placement_offset_m);
    EXPECT_LE(std::abs(p.y - start.y), o.placement_offset_m);
    EXPECT_LE(std::abs(p.theta - start.theta), o.placement_heading_rad);
    o.placement_seed = seed + 1;
    const sim::Pose2D q = PlacedStart(start, o);
    differs = differs || p.x != q.x || p.theta != q.theta;
  }
  EXPECT_TRUE(differs);
  o.placement_seed = 0;
  const sim::Pose2D exact = PlacedStart(start, o);
  EXPECT_EQ(exact.x, start.x);
  EXPECT_EQ(exact.y, start.y);
  EXPECT_EQ(exact.theta, start.theta);
}

// The heading error (degrees) of local SLAM at the last scan of the first `seconds` of the office
// ring, put down as by placement `seed`, with a young submap's unknown cells read as its freest
// free space or as Cartographer's 0.9.
double FirstSecondsHeadingErrorDeg(uint64_t seed, double seconds, bool unknown_follows_free) {
  DemoOptions o =
      DefaultDemoOptions(std::string(LIMO_SOURCE_DIR) + "/config/worlds/office_ring.world");
  o.pose_graph.enabled = false;
  o.placement_seed = seed;
  o.max_sim_seconds = seconds;
  o.slam.unknown_cost_follows_free_space = unknown_follows_free;
  DemoResult r;
  std::string error;
  EXPECT_TRUE(RunDemoSimulation(o, &r, &error)) << error;
  if (r.scans.empty()) return 1e9;
  const double d = r.scans.back().slam.theta - r.scans.back().truth.theta;
  const double deg = std::atan2(std::sin(d), std::cos(d)) * 180.0 / M_PI;
  std::printf("office ring, placement %llu, unknown %s: heading error after %.0f s %+.4f deg\n",
              static_cast<unsigned long long>(seed),
              unknown_follows_free ? "as free space" : "at 0.9", seconds, deg);
  return deg;
}

// A young submap (the first, while it holds one scan or a few) costs its unknown cells 0.9 in
// Cartographer, far more than its free space (0.51 after one scan) or its walls (0.45): the
// frontier of the first scan pulls the matched points inward and the gradient matcher holds
// back part of the turn the robot makes as it drives off, and the heading keeps that error.
// Read as no costlier than its freest free space, it does not (docs/benchmarks.md, "A young
// submap's unknown cells": after 40 s, -0.58 to +0.12 deg at 0.9 over the exact start and
// placements 1 to 10, 8 of the 11 beyond 0.1 deg; -0.08 to +0.14 deg as free space).
TEST(DemoTest, AYoungSubmapsFrontierDoesNotHoldBackTheFirstTurn) {
  int beyond = 0;
  double worst_at_09 = 0.0;
  for (uint64_t seed = 0; seed <= 10; ++seed) {
    const double at_09 = std::abs(FirstSecondsHeadingErrorDeg(seed, 40.0, false));
    if (at_09 > 0.1) ++beyond;
    worst_at_09 = std::max(worst_at_09, at_09);
    EXPECT_LT(std::abs(FirstSecondsHeadingErrorDeg(seed, 40.0, true)), 0.2) << seed;
  }
  EXPECT_GE(beyond, 6);
  EXPECT_GT(worst_at_09, 0.4);
}

// A driving limit ends the path where it is, and says so.
TEST(DemoTest, ADrivingLimitEndsThePath) {
  DemoOptions o = PathOf(0);
  o.max_sim_seconds = 15.0;
  DemoResult r;
  std::string error;
  ASSERT_TRUE(RunDemoSimulation(o, &r, &error)) << error;
  EXPECT_TRUE(r.stopped_by_limit);
  EXPECT_FALSE(r.path_completed);
  EXPECT_LT(r.waypoints_reached, r.waypoints_total);
  EXPECT_LT(r.sim_seconds, 15.0 + 2 * o.settle_seconds + 1.0);
  // The limit from the world file: three times the path at full speed, and more.
  sim::WorldFile world;
  world.start = {0.0, 0.0, 0.0};
  world.waypoints = {{3.0, 4.0}, {3.0, 0.0}};
  EXPECT_NEAR(DrivingLimitSeconds(world, 2, o),
              3.0 * 9.0 / o.max_linear_mps + 3.0 * 2.0 * M_PI / o.max_angular_radps + 60.0, 1e-9);
}

// The chassis on a SimCanBus instead of the UART bridge.
TEST(DemoTest, CanTransportWorksToo) {
  DemoOptions o = PathOf(3);
  o.uart_bridge = false;
  DemoResult r;
  std::string error;
  ASSERT_TRUE(RunDemoSimulation(o, &r, &error)) << error;
  Print("can", r);
  EXPECT_TRUE(r.path_completed);
  EXPECT_LT(r.slam_error.translation_rms_m, 0.02);
  EXPECT_GT(r.odometry_samples, 500u);
}

TEST(DemoTest, BadWorldsAreRefusedWithTheirName) {
  DemoResult r;
  std::string error;
  DemoOptions o = DefaultDemoOptions("/nonexistent/flat.world");
  EXPECT_FALSE(RunDemoSimulation(o, &r, &error));
  EXPECT_EQ(error, "/nonexistent/flat.world: No such file or directory");
  o.world_path = "inline.world";
  o.world_text = "wall 0 0 4 0\nwall 4 0 4 4\n";
  EXPECT_FALSE(RunDemoSimulation(o, &r, &error));
  EXPECT_NE(error.find("inline.world: no waypoints"), std::string::npos) << error;
  o.world_text = "waypoint 1 1\nbox 1 1 2\n";
  EXPECT_FALSE(RunDemoSimulation(o, &r, &error));
  EXPECT_EQ(error, "inline.world:2: 'box' takes 5 numbers, found 3");
  o.world_text = "waypoint 1 1\n";
  EXPECT_FALSE(RunDemoSimulation(o, &r, &error));
  EXPECT_NE(error.find("no walls"), std::string::npos) << error;
  o = PathOf(1);
  o.slam.max_range = -1.0;
  EXPECT_FALSE(RunDemoSimulation(o, &r, &error));
  EXPECT_NE(error.find("invalid SLAM options"), std::string::npos) << error;
}

// The wall metrics on a hand-made map: a wall along world y = 1 seen as a row of occupied
// cells, then the same map placed 0.3 m off.
TEST(DemoTest, WallMatchMeasuresDistancesAndCoverage) {
  sim::World2D world;
  world.AddSegment({{0.0, 1.0}, {2.0, 1.0}});
  WallSamples samples = MakeWallSamples(world);
  ASSERT_EQ(samples.points.size(), 41u);  // every 5 cm, both ends
  ASSERT_EQ(samples.first.size(), 2u);
  for (std::size_t k = 0; k < 20; ++k) samples.seen[k] = 1;  // the first metre was seen

  core::OccupancyGrid2D map;
  const double res = 0.05;
  // 3 m x 3 m from (0, 0) to (3, 3): max corner (3, 3).
  map.limits = core::MapLimits2D(res, Eigen::Vector2d(3.0, 3.0), core::CellLimits2D{60, 60});
  map.probability.assign(map.limits.num_cells(), 0.2f);
  // Occupied: the cells whose centres are at y = 1.025, x in [0, 1.5).
  for (int k = 0; k < 30; ++k) {
    const Eigen::Array2i index =
        map.limits.GetCellIndex(Eigen::Vector2f(0.025f + k * 0.05f, 1.025f));
    map.probability[map.limits.ToFlatIndex(index)] = 0.9f;
  }
  WallMatch m = ComputeWallMatch(map, world, {0.0, 0.0, 0.0}, samples);
  EXPECT_EQ(m.occupied_cells, 30);
  EXPECT_DOUBLE_EQ(m.fraction_within, 1.0);
  EXPECT_NEAR(m.mean_distance_m, 0.025, 1e-6);
  EXPECT_NEAR(m.p95_distance_m, 0.025, 1e-6);
  EXPECT_EQ(m.samples_seen, 20);
  EXPECT_EQ(m.samples_total, 41);
  EXPECT_DOUBLE_EQ(m.coverage, 1.0);
  // Seen samples beyond the occupied cells are not covered.
  for (std::size_t k = 20; k < 41; ++k) samples.seen[k] = 1;
  m = ComputeWallMatch(map, world, {0.0, 0.0, 0.0}, samples);
  EXPECT_EQ(m.samples_seen, 41);
  EXPECT_NEAR(m.coverage, 32.0 / 41.0, 1e-12);  // up to x = 1.55 (within 10 cm of 1.475)
  // The map placed 0.3 m off the wall: nothing matches.
  m = ComputeWallMatch(map, world, {0.0, 0.3, 0.0}, samples);
  EXPECT_DOUBLE_EQ(m.fraction_within, 0.0);
  EXPECT_NEAR(m.mean_distance_m, 0.325, 1e-6);
  EXPECT_DOUBLE_EQ(m.coverage, 0.0);
  // A quarter turn about the origin puts the cells on x = -1.025: far from the wall.
  m = ComputeWallMatch(map, world, {0.0, 0.0, M_PI / 2}, samples);
  EXPECT_DOUBLE_EQ(m.fraction_within, 0.0);
}

}  // namespace
}  // namespace app
