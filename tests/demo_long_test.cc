// The simulated demo over a whole long path: the office floor driven twice round with the
// robot's SLAM. About 5 s in the Release build and 14 s under the sanitizers (-O1); the label
// `long` says so (ctest -LE long leaves it out).

#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "app/demo_sim.h"

namespace app {
namespace {

// The office floor (config/worlds/office_ring.world): the whole path, twice round a 60 m x
// 24 m ring corridor (311 m, about 814 s simulated: no fixed cap on the driving time), with
// loop closure, put down exactly at the world's start. Measured: ATE RMS 0.053 m (max
// 0.102 m) against the odometry's 2.61 m, 606 loop closures, 98.5 % of the walls within
// 10 cm (docs/benchmarks.md, "Demo"; 0.136 m and 63.1 % before a young submap's unknown cells
// were read as its freest free space). The bounds are issue 17's target for this floor, which
// holds at this start (not yet at every placement: "Where the robot is put down"): the path
// ends, loops are closed, ATE at most 0.10 m and a tenth of the odometry's, at least 90 % of
// the walls within 10 cm.
TEST(DemoTest, TheOfficeRingIsDrivenToTheEndWithLoopClosure) {
  DemoOptions o =
      DefaultDemoOptions(std::string(LIMO_SOURCE_DIR) + "/config/worlds/office_ring.world");
  DemoResult r;
  std::string error;
  ASSERT_TRUE(RunDemoSimulation(o, &r, &error)) << error;
  std::printf(
      "office ring: %zu scans, %.1f s simulated, %.1f m; ATE rms %.3f m (max %.3f), "
      "odometry %.3f m; rotation rms %.2f deg (odometry %.2f)\n",
      r.scans.size(), r.sim_seconds, r.path_length_m, r.slam_error.translation_rms_m,
      r.slam_error.translation_max_m, r.odometry_error.translation_rms_m,
      r.slam_error.rotation_rms_deg, r.odometry_error.rotation_rms_deg);
  EXPECT_TRUE(r.path_completed);
  EXPECT_FALSE(r.stopped_by_limit);
  EXPECT_EQ(r.waypoints_reached, 9);
  EXPECT_GT(r.sim_seconds, 700.0);
  EXPECT_GT(r.path_length_m, 300.0);
  ASSERT_NE(r.pose_graph, nullptr);
  EXPECT_GT(r.pose_graph->counters().loop_constraints, 100u);
  EXPECT_LE(r.slam_error.translation_rms_m, 0.10);
  EXPECT_LT(r.slam_error.translation_rms_m, 0.1 * r.odometry_error.translation_rms_m);
  EXPECT_GE(r.wall_match.fraction_within, 0.90);
  EXPECT_LT(r.slam_error.rotation_rms_deg, 0.25 * r.odometry_error.rotation_rms_deg);
  // The corridors leave most scans unconstrained along them (measured: 51 % of the matched
  // scans below a translation information ratio of 0.05, the apartment none).
  EXPECT_GT(WeakConstraintShare(r), 0.3);
}

}  // namespace
}  // namespace app
