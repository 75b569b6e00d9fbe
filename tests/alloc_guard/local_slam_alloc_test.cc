// Local SLAM's run phase makes no heap allocation: once the pipeline has warmed up (its
// first submaps exist, one is finished into the pool), every further scan and odometry
// sample is processed with the allocation guard armed and must allocate nothing. Run on the
// simulated room always, and on the whole Intel log (read with the CARMEN reader, which
// allocates only when opened) where ../shared/data has it.

#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "app/slam_config.h"
#include "core/internal/shared_data_test_support.h"
#include "core/local_slam_2d.h"
#include "sim_hal/carmen_log.h"
#include "sim_scans.h"
#include "tests/alloc_guard/alloc_guard.h"

namespace {

namespace guard = tests::alloc_guard;

bool WarmedUp(const core::LocalSlam2D& slam) {
  return slam.submaps().num_finished_kept() >= 1 && slam.submaps().num_active() == 2;
}

TEST(LocalSlamAllocTest, SimulatedRoomAfterWarmUp) {
  core::LocalSlamOptions2D options;
  options.max_range = 12.0;
  options.submaps.num_range_data = 10;
  options.use_online_correlative_scan_matching = true;
  core::LocalSlam2D slam(options);
  const sim::World2D world = tests::slam::MakeRoom();
  const tests::slam::Motion motion;
  const tests::slam::LidarSpec lidar;
  auto scan = std::make_unique<core::LaserScan>();
  int armed_scans = 0;
  int64_t allocations = 0;
  for (int i = 1; i <= 300; ++i) {
    const int64_t end = i * tests::slam::kSecond / 10;
    const core::OdometrySample odom = tests::slam::MakeOdometry(motion, end, 0.03, 0.02);
    tests::slam::MakeScan(world, motion, lidar, end, static_cast<uint32_t>(i), scan.get());
    const bool armed = WarmedUp(slam);
    if (armed) guard::Arm();
    slam.AddOdometry(odom);
    (void)slam.AddRangeScan(*scan);
    if (armed) {
      guard::Disarm();
      allocations += guard::Count();
      ++armed_scans;
    }
  }
  EXPECT_GT(armed_scans, 200);
  EXPECT_GT(slam.submaps().num_finished_kept(), 5);
  EXPECT_EQ(allocations, 0);
}

TEST(LocalSlamAllocTest, IntelLogAfterWarmUp) {
  const std::string log = std::string(LIMO_SHARED_DATA_DIR) + "/intel/intel.clf.bz2";
  sim::CarmenLogReader reader;
  if (reader.Open(log) != sim::CarmenStatus::kOk) {
    // The recorded logs are not part of the repository (../shared/data beside the checkout).
    LIMO_SKIP_WITHOUT_SHARED_DATA(log << " is not here (" << reader.error_message() << ")");
  }
  core::LocalSlamOptions2D options;
  std::string error;
  ASSERT_TRUE(app::LoadLocalSlamOptions(std::string(LIMO_SOURCE_DIR) + "/config/freiburg.toml",
                                        &options, &error))
      << error;
  core::LocalSlam2D slam(options);
  auto record = std::make_unique<sim::CarmenRecord>();
  uint64_t armed_scans = 0;
  int64_t allocations = 0;
  int64_t last_ns = -1;
  for (;;) {
    const bool armed = WarmedUp(slam);
    if (armed) guard::Arm();
    const sim::CarmenStatus status = reader.Next(record.get());
    if (status == sim::CarmenStatus::kOk && record->type == sim::CarmenRecordType::kLaser) {
      // The replay's clock rule: strictly increasing laser times.
      const int64_t t = std::max(record->time_ns, last_ns + 1000);
      last_ns = t;
      core::OdometrySample odom;
      odom.time_ns = t;
      odom.x_m = record->laser.robot_pose.x;
      odom.y_m = record->laser.robot_pose.y;
      odom.heading_rad = record->laser.robot_pose.theta;
      for (core::LaserBeam& beam : record->laser.scan.beams) beam.time_ns = t;
      slam.AddOdometry(odom);
      (void)slam.AddRangeScan(record->laser.scan);
      if (armed) ++armed_scans;
    }
    if (armed) {
      guard::Disarm();
      allocations += guard::Count();
    }
    if (status != sim::CarmenStatus::kOk) {
      ASSERT_EQ(status, sim::CarmenStatus::kEndOfLog) << reader.error_message();
      break;
    }
  }
  EXPECT_GT(armed_scans, 13000u);
  EXPECT_GT(slam.submaps().num_finished_kept(), 50);
  EXPECT_EQ(allocations, 0);
}

}  // namespace
