// core::LocalSlam2D end to end on simulated scans of a furnished room (sim_scans.h): it
// tracks better than its odometry, undoes the motion within a revolution, honours the
// lidar mounting, turns no-returns into misses, gives bit-identical results run to run, and
// the static LM and Ceres backends agree.

#include "core/local_slam_2d.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <vector>

#include "sim_scans.h"

namespace tests::slam {
namespace {

struct Errors {
  double rms = 0.0;
  double max = 0.0;
  double final = 0.0;
  double heading_rms = 0.0;
};

struct SimRun {
  std::vector<solvers::Pose2D> poses;
  std::vector<sim::Pose2D> truth;     // in the local frame
  std::vector<sim::Pose2D> odometry;  // odometry's view of the same, in the local frame
  core::LocalSlam2D::Counters counters;
  int submaps = 0;
  int finished_events = 0;     // inserted scans that finished a submap
  int bad_insertion_info = 0;  // inserted scans whose insertion submaps broke a rule
  int finished_kept = 0;
};

sim::Pose2D Between(const sim::Pose2D& a, const sim::Pose2D& b) {
  const double c = std::cos(a.theta);
  const double s = std::sin(a.theta);
  return {c * (b.x - a.x) + s * (b.y - a.y), -s * (b.x - a.x) + c * (b.y - a.y), b.theta - a.theta};
}

struct Scenario {
  Motion motion;
  LidarSpec lidar;
  double seconds = 30.0;
  double scan_hz = 10.0;
  double odom_scale_error = 0.05;
  double odom_turn_error = 0.04;
  bool per_beam_times = true;  // false: every beam stamped with the scan's time
};

SimRun Simulate(const core::LocalSlamOptions2D& options, const Scenario& scenario) {
  const sim::World2D world = MakeRoom();
  core::LocalSlam2D slam(options);
  auto scan = std::make_unique<core::LaserScan>();
  SimRun run;
  const int64_t scan_period = static_cast<int64_t>(kSecond / scenario.scan_hz);
  const int64_t odom_period = kSecond / 50;
  int64_t next_odom = 0;
  std::optional<sim::Pose2D> origin;
  std::optional<sim::Pose2D> odom_origin;
  const int num_scans = static_cast<int>(scenario.seconds * scenario.scan_hz);
  for (int i = 1; i <= num_scans; ++i) {
    const int64_t end = i * scan_period;
    while (next_odom <= end) {
      slam.AddOdometry(MakeOdometry(scenario.motion, next_odom, scenario.odom_scale_error,
                                    scenario.odom_turn_error));
      next_odom += odom_period;
    }
    MakeScan(world, scenario.motion, scenario.lidar, end, static_cast<uint32_t>(i), scan.get());
    if (!scenario.per_beam_times) {
      for (core::LaserBeam& beam : scan->beams) beam.time_ns = end;
      scan->start_time_ns = end;
    }
    if (!origin.has_value()) {
      origin = scenario.motion.PoseAt(scan->beams.front().time_ns);
      const core::OdometrySample o =
          MakeOdometry(scenario.motion, scan->beams.front().time_ns, scenario.odom_scale_error,
                       scenario.odom_turn_error);
      odom_origin = sim::Pose2D{o.x_m, o.y_m, o.heading_rad};
    }
    const core::LocalSlam2D::ScanResult result = slam.AddRangeScan(*scan);
    if (result.inserted) {
      // One or two consecutive active submaps, the newest the newest created; a finished
      // submap is the older one, now the newest in the pool; the points are the matched ones.
      const int n = result.num_insertion_submaps;
      const bool ok =
          (n == 1 || (n == 2 && result.insertion_submaps[1] == result.insertion_submaps[0] + 1)) &&
          result.insertion_submaps[n - 1] == slam.submaps().num_submaps_created() - 1 &&
          static_cast<int>(slam.last_matched_points().size()) == result.num_filtered_points &&
          (result.finished_submap < 0 ||
           (result.finished_submap == result.insertion_submaps[0] &&
            slam.submaps().view(slam.submaps().num_finished_kept() - 1).index ==
                result.finished_submap));
      if (!ok) ++run.bad_insertion_info;
      if (result.finished_submap >= 0) ++run.finished_events;
    }
    if (result.status != core::LocalSlam2D::ScanStatus::kMatched &&
        result.status != core::LocalSlam2D::ScanStatus::kFirstScan) {
      continue;
    }
    run.poses.push_back(result.pose);
    run.truth.push_back(Between(*origin, scenario.motion.PoseAt(end)));
    const core::OdometrySample o =
        MakeOdometry(scenario.motion, end, scenario.odom_scale_error, scenario.odom_turn_error);
    run.odometry.push_back(Between(*odom_origin, {o.x_m, o.y_m, o.heading_rad}));
  }
  run.counters = slam.counters();
  run.submaps = slam.submaps().num_submaps_created();
  run.finished_kept = slam.submaps().num_finished_kept();
  return run;
}

template <typename Pose>
Errors ErrorsOf(const std::vector<Pose>& poses, const std::vector<sim::Pose2D>& truth) {
  Errors errors;
  double sum = 0.0;
  double heading_sum = 0.0;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const double e = std::hypot(poses[i].x - truth[i].x, poses[i].y - truth[i].y);
    const double h = std::remainder(poses[i].theta - truth[i].theta, 2.0 * M_PI);
    sum += e * e;
    heading_sum += h * h;
    errors.max = std::max(errors.max, e);
    errors.final = e;
  }
  errors.rms = std::sqrt(sum / static_cast<double>(poses.size()));
  errors.heading_rms = std::sqrt(heading_sum / static_cast<double>(poses.size()));
  return errors;
}

// Cartographer's defaults with the weights and submap size of the former local-only Freiburg
// tuning (config/freiburg.toml before it took the loop-closure tuning, whose correlative
// window is 7 degrees and rotation weight 10), for a 12 m lidar.
core::LocalSlamOptions2D TestOptions() {
  core::LocalSlamOptions2D options;
  options.max_range = 12.0;
  options.submaps.num_range_data = 35;
  options.ceres_scan_matcher.translation_weight = 3.0;
  options.ceres_scan_matcher.rotation_weight = 20.0;
  options.submaps.range_data_inserter.hit_probability = 0.65;
  options.submaps.range_data_inserter.miss_probability = 0.45;
  options.use_online_correlative_scan_matching = true;
  options.real_time_correlative_scan_matcher.linear_search_window = 0.05;
  options.real_time_correlative_scan_matcher.angular_search_window = 0.052;
  options.real_time_correlative_scan_matcher.translation_delta_cost_weight = 10.0;
  return options;
}

TEST(LocalSlam2DTest, TracksTheRobotFarBetterThanItsOdometry) {
  const Scenario scenario;
  const SimRun run = Simulate(TestOptions(), scenario);
  ASSERT_GT(run.poses.size(), 250u);
  const Errors slam = ErrorsOf(run.poses, run.truth);
  const Errors odom = ErrorsOf(run.odometry, run.truth);
  // Measured: 0.048 m rms, 0.069 m max, 0.015 rad rms, almost all of it the heading offset
  // the first second (a young map, odometry turning 4% fast) leaves; odometry: 0.27 m rms.
  EXPECT_LT(slam.rms, 0.06) << "odometry rms " << odom.rms;
  EXPECT_LT(slam.max, 0.09);
  EXPECT_LT(slam.heading_rms, 0.02);
  EXPECT_GT(odom.rms, 4 * slam.rms);
  EXPECT_GE(run.submaps, 8);
  EXPECT_EQ(run.counters.match_failures, 0u);
  EXPECT_GT(run.counters.inserted, 250u);
  // What global SLAM is told about each insertion.
  EXPECT_EQ(run.bad_insertion_info, 0);
  EXPECT_GT(run.finished_events, 2);
  EXPECT_EQ(run.finished_events, run.finished_kept);
}

// Turning on the spot at 3 rad/s, a 0.1 s revolution is 17 degrees of rotation: without the
// per-beam poses the walls bend and the heading errs.
TEST(LocalSlam2DTest, UnwarpsEachBeamWithItsOwnPose) {
  Scenario scenario;
  scenario.motion.radius = 0.0;
  scenario.motion.spin_radps = 3.0;
  scenario.seconds = 6.0;
  scenario.odom_turn_error = 0.03;
  const Errors unwarped = [&] {
    const SimRun run = Simulate(TestOptions(), scenario);
    return ErrorsOf(run.poses, run.truth);
  }();
  scenario.per_beam_times = false;
  const Errors warped = [&] {
    const SimRun run = Simulate(TestOptions(), scenario);
    return ErrorsOf(run.poses, run.truth);
  }();
  // Measured: unwarped 0.006 m and 0.021 rad rms (the heading offset the first scans carry,
  // while the map is young); stamped at the scan's end, 0.46 rad.
  EXPECT_LT(unwarped.heading_rms, 0.04);
  EXPECT_LT(unwarped.rms, 0.02);
  EXPECT_GT(warped.heading_rms, 10 * unwarped.heading_rms);
}

// A lidar mounted 0.25 m behind the centre and turned around: with the mounting given, the
// tracking frame's poses are right; without it they are not.
TEST(LocalSlam2DTest, AppliesTheLidarMounting) {
  Scenario scenario;
  scenario.seconds = 15.0;
  scenario.lidar.mounting = {-0.25, 0.05, M_PI};
  core::LocalSlamOptions2D options = TestOptions();
  options.laser_mounting = {-0.25, 0.05, M_PI};
  const SimRun mounted = Simulate(options, scenario);
  EXPECT_LT(ErrorsOf(mounted.poses, mounted.truth).rms, 0.03);
  options.laser_mounting = {};
  const SimRun ignored = Simulate(options, scenario);
  EXPECT_GT(ErrorsOf(ignored.poses, ignored.truth).rms, 0.1);
}

TEST(LocalSlam2DTest, SameInputGivesBitIdenticalPoses) {
  Scenario scenario;
  scenario.seconds = 10.0;
  const SimRun a = Simulate(TestOptions(), scenario);
  const SimRun b = Simulate(TestOptions(), scenario);
  ASSERT_EQ(a.poses.size(), b.poses.size());
  EXPECT_EQ(std::memcmp(a.poses.data(), b.poses.data(), a.poses.size() * sizeof(a.poses[0])), 0);
}

TEST(LocalSlam2DTest, StaticLmAndCeresBackendsAgree) {
  Scenario scenario;
#ifdef LIMO_SANITIZED_BUILD
  scenario.seconds = 3.0;
#else
  scenario.seconds = 8.0;
#endif
  core::LocalSlamOptions2D options = TestOptions();
  const SimRun lm = Simulate(options, scenario);
  options.ceres_scan_matcher.solver = core::ScanMatchSolver::kCeres;
  const SimRun ceres = Simulate(options, scenario);
  ASSERT_EQ(lm.poses.size(), ceres.poses.size());
  double worst = 0.0;
  for (std::size_t i = 0; i < lm.poses.size(); ++i) {
    worst = std::max(
        worst, std::hypot(lm.poses[i].x - ceres.poses[i].x, lm.poses[i].y - ceres.poses[i].y));
    worst = std::max(worst, std::abs(lm.poses[i].theta - ceres.poses[i].theta));
  }
  EXPECT_LT(worst, 1e-6);
}

// A sudden 0.15 rad odometry heading error at one scan: the correlative matcher's search
// finds the right heading; the gradient matcher alone cannot leave the wrong basin.
TEST(LocalSlam2DTest, CorrelativeMatcherRecoversALargePredictionError) {
  const sim::World2D world = MakeRoom();
  for (const bool correlative : {false, true}) {
    core::LocalSlamOptions2D options = TestOptions();
    options.use_online_correlative_scan_matching = correlative;
    options.real_time_correlative_scan_matcher.angular_search_window = 0.349;
    core::LocalSlam2D slam(options);
    const Motion motion;
    LidarSpec lidar;
    auto scan = std::make_unique<core::LaserScan>();
    double heading_error = 0.0;
    for (int i = 1; i <= 60; ++i) {
      const int64_t end = i * kSecond / 10;
      core::OdometrySample odom = MakeOdometry(motion, end, 0.0, 0.0);
      if (i >= 50) odom.heading_rad += 0.15;  // a jump the odometry reports at scan 50
      slam.AddOdometry(odom);
      MakeScan(world, motion, lidar, end, static_cast<uint32_t>(i), scan.get());
      for (core::LaserBeam& beam : scan->beams) beam.time_ns = end;  // no unwarping here
      const core::LocalSlam2D::ScanResult result = slam.AddRangeScan(*scan);
      if (i == 50) heading_error = std::abs(result.pose.theta - motion.PoseAt(end).theta);
    }
    // Measured: 0.012 rad with the correlative matcher, 0.139 rad without.
    if (correlative) {
      EXPECT_LT(heading_error, 0.03);
    } else {
      EXPECT_GT(heading_error, 0.1);
    }
  }
}

TEST(LocalSlam2DTest, NoReturnsBecomeMissesAndShortReadingsAreDropped) {
  core::LocalSlamOptions2D options = TestOptions();
  options.min_range = 0.5;
  options.max_range = 4.0;
  options.missing_data_ray_length = 2.0;
  core::LocalSlam2D slam(options);
  core::LaserScan scan;
  auto beam = [&](float angle, float range) {
    core::LaserBeam b;
    b.angle_rad = angle;
    b.range_m = range;
    b.time_ns = kSecond;
    scan.beams.push_back(b);
  };
  for (int k = 0; k < 60; ++k) beam(-0.3f + 0.01f * k, 3.0f);  // a wall ahead, 3 m
  beam(static_cast<float>(M_PI / 2), 0.0f);                    // no return to the left
  beam(static_cast<float>(-M_PI / 2), 9.0f);                   // beyond max_range, right
  beam(static_cast<float>(M_PI), 0.3f);                        // below min_range, behind
  const core::LocalSlam2D::ScanResult result = slam.AddRangeScan(scan);
  ASSERT_EQ(result.status, core::LocalSlam2D::ScanStatus::kFirstScan);
  ASSERT_TRUE(result.inserted);
  const core::ProbabilityGrid2D& grid = slam.submaps().matching_grid();
  auto p = [&](float x, float y) {
    return grid.GetProbability(grid.limits().GetCellIndex(Eigen::Vector2f(x, y)));
  };
  auto known = [&](float x, float y) {
    return grid.IsKnown(grid.limits().GetCellIndex(Eigen::Vector2f(x, y)));
  };
  EXPECT_GT(p(3.0f, 0.0f), 0.5f);    // the wall is a hit
  EXPECT_LT(p(0.0f, 1.5f), 0.5f);    // free along the no-return ray
  EXPECT_FALSE(known(0.0f, 2.5f));   // ... only up to 2 m
  EXPECT_LT(p(0.0f, -1.5f), 0.5f);   // the long reading is a miss too
  EXPECT_FALSE(known(0.0f, -2.5f));  // ... shortened to 2 m, no hit at 9
  EXPECT_FALSE(known(-0.3f, 0.0f));  // the short reading left no trace
}

TEST(LocalSlam2DTest, DropsScansItCannotUse) {
  core::LocalSlam2D slam(TestOptions());
  core::LaserScan empty;
  EXPECT_EQ(slam.AddRangeScan(empty).status, core::LocalSlam2D::ScanStatus::kDroppedEmpty);
  core::LaserScan nothing_back;
  for (int k = 0; k < 10; ++k) {
    core::LaserBeam b;
    b.angle_rad = 0.1f * k;
    b.range_m = 0.0f;
    b.time_ns = 2 * kSecond;
    nothing_back.beams.push_back(b);
  }
  EXPECT_EQ(slam.AddRangeScan(nothing_back).status, core::LocalSlam2D::ScanStatus::kDroppedEmpty);
  core::LaserScan garbage = nothing_back;
  garbage.beams[0].range_m = std::nanf("");
  garbage.beams[1].range_m = -1.0f;
  garbage.beams[2].range_m = 2.0f;
  EXPECT_EQ(slam.AddRangeScan(garbage).status, core::LocalSlam2D::ScanStatus::kFirstScan);
  core::LaserScan late = garbage;
  for (core::LaserBeam& b : late.beams) b.time_ns = kSecond;  // before the last pose
  EXPECT_EQ(slam.AddRangeScan(late).status, core::LocalSlam2D::ScanStatus::kDroppedEarly);
  EXPECT_EQ(slam.counters().dropped_empty, 2u);
  EXPECT_EQ(slam.counters().dropped_early, 1u);
  EXPECT_EQ(slam.counters().invalid_beams, 2u);  // the NaN and the negative reading
}

TEST(LocalSlam2DTest, WaitsForTheImuWhenToldToUseIt) {
  core::LocalSlamOptions2D options = TestOptions();
  options.use_imu_data = true;
  core::LocalSlam2D slam(options);
  core::LaserScan scan;
  core::LaserBeam b;
  b.range_m = 2.0f;
  b.time_ns = kSecond;
  scan.beams.push_back(b);
  EXPECT_EQ(slam.AddRangeScan(scan).status, core::LocalSlam2D::ScanStatus::kDroppedNoImu);
  slam.AddImu(core::ImuSample{});
  EXPECT_EQ(slam.AddRangeScan(scan).status, core::LocalSlam2D::ScanStatus::kFirstScan);
}

TEST(LocalSlam2DTest, ValidationNamesTheBadOption) {
  core::LocalSlamOptions2D options;
  options.max_range = -1.0;
  EXPECT_NE(core::ValidateLocalSlamOptions2D(options).find("max_range"), std::string_view::npos);
  options = {};
  options.voxel_filter_size = 0.0;
  EXPECT_NE(core::ValidateLocalSlamOptions2D(options).find("voxel_filter_size"),
            std::string_view::npos);
  options = {};
  options.submaps.num_range_data = 0;
  EXPECT_NE(core::ValidateLocalSlamOptions2D(options).find("num_range_data"),
            std::string_view::npos);
  options = {};
  options.laser_mounting.yaw = std::nan("");
  EXPECT_NE(core::ValidateLocalSlamOptions2D(options).find("laser_mounting"),
            std::string_view::npos);
  EXPECT_TRUE(core::ValidateLocalSlamOptions2D({}).empty());
}

}  // namespace
}  // namespace tests::slam
