// The daemon's SLAM loop (app::SlamLoop: its thread, the scan queue, the odometry hold, the
// trajectory buffer, the statistics) makes no heap allocation once it has warmed up: scans
// and odometry are made ahead, a feeder thread hands them over as the lidar and chassis
// threads do, and the guard counts every allocation in the process while armed.

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <thread>
#include <vector>

#include <boost/lockfree/spsc_queue.hpp>

#include "app/slam_loop.h"
#include "hal/clock.h"
#include "sim_scans.h"
#include "tests/alloc_guard/alloc_guard.h"

namespace {

namespace guard = tests::alloc_guard;

class QueueOdometry final : public app::OdometrySource {
 public:
  bool Pop(core::OdometrySample* sample) override { return queue_.pop(*sample); }
  bool Push(const core::OdometrySample& sample) { return queue_.push(sample); }

 private:
  boost::lockfree::spsc_queue<core::OdometrySample, boost::lockfree::capacity<4096>> queue_;
};

struct ArmState {
  std::atomic<uint64_t> arm_at{0};
  std::atomic<uint64_t> disarm_at{0};
  std::atomic<bool> armed{false};
  std::atomic<bool> done{false};
  std::atomic<int64_t> loop_thread_allocations{-1};
};

void AfterScan(void* context, uint64_t scans) {
  auto* state = static_cast<ArmState*>(context);
  if (scans == state->arm_at.load()) {
    guard::ResetThreadCount();
    guard::Arm();
    state->armed.store(true);
  }
  if (scans == state->disarm_at.load()) {
    state->loop_thread_allocations.store(guard::ThreadCount());
    guard::Disarm();
    state->done.store(true);
  }
}

struct LoopRun {
  int64_t process_allocations = 0;
  int64_t loop_thread_allocations = 0;
  app::SlamLoopStatus status;
  bool armed = false;
};

// 400 scans of a room through app::SlamLoop, counting allocations from scan 120 on.
LoopRun RunLoop(bool global_slam) {
  constexpr int kScans = 400;
  constexpr int kWarmUp = 120;
  const sim::World2D world = tests::slam::MakeRoom();
  const tests::slam::Motion motion;
  const tests::slam::LidarSpec lidar;
  hal::MonotonicClock clock;
  const int64_t base = clock.NowNs() + tests::slam::kSecond;
  std::vector<core::LaserScan> scans(kScans);
  std::vector<core::OdometrySample> odometry;
  for (int i = 0; i < kScans; ++i) {
    const int64_t end = (i + 1) * tests::slam::kSecond / 10;
    tests::slam::MakeScan(world, motion, lidar, end, static_cast<uint32_t>(i), &scans[i]);
    for (core::LaserBeam& beam : scans[i].beams) beam.time_ns += base;
    scans[i].start_time_ns += base;
    scans[i].end_time_ns += base;
  }
  for (int64_t t = 0; t <= (kScans + 1) * tests::slam::kSecond / 10; t += 20'000'000) {
    core::OdometrySample s = tests::slam::MakeOdometry(motion, t, 0.03, 0.02);
    s.time_ns += base;
    odometry.push_back(s);
  }

  app::SlamLoopOptions options;
  options.slam.max_range = 12.0;
  options.slam.submaps.num_range_data = 10;
  options.slam.use_online_correlative_scan_matching = true;
  options.max_trajectory_poses = kScans;  // exactly enough: the last pose fills it
  options.pose_graph.enabled = global_slam;
  options.pose_graph.optimize_every_n_nodes = 20;
  options.pose_graph.max_num_nodes = 1000;
  options.pose_graph.max_num_submaps = 100;
  ArmState state;
  state.arm_at = kWarmUp;
  state.disarm_at = kScans;
  options.after_scan = &AfterScan;
  options.after_scan_context = &state;
  QueueOdometry source;
  app::SlamLoop loop(options, clock);
  std::string error;
  LoopRun run;
  EXPECT_TRUE(loop.Start(&source, nullptr, &error)) << error;
  if (!error.empty()) return run;

  std::thread feeder([&] {
    std::size_t next_odometry = 0;
    for (const core::LaserScan& scan : scans) {
      // The chassis is a little ahead of the lidar, as on the robot.
      while (next_odometry < odometry.size() &&
             odometry[next_odometry].time_ns <= scan.end_time_ns + 20'000'000) {
        while (!source.Push(odometry[next_odometry])) std::this_thread::yield();
        ++next_odometry;
      }
      while (!loop.PushScan(scan)) std::this_thread::yield();
      loop.Wake();
    }
  });
  feeder.join();
  for (int i = 0; i < 3000 && !state.done.load(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_TRUE(state.done.load()) << "the loop did not process every scan";
  run.process_allocations = guard::Count();
  run.loop_thread_allocations = state.loop_thread_allocations.load();
  run.armed = state.armed.load();
  loop.Stop();
  loop.FinishGlobalSlam();
  run.status = loop.status();
  return run;
}

void ExpectMapped(const app::SlamLoopStatus& status) {
  constexpr int kScans = 400;
  EXPECT_EQ(status.scans, static_cast<uint64_t>(kScans));
  EXPECT_EQ(status.scans_with_pose, static_cast<uint64_t>(kScans));
  EXPECT_GT(status.odometry, 1000u);
  EXPECT_EQ(status.odometry_late, 0u);
  EXPECT_EQ(status.trajectory_full, 0u);
  EXPECT_GT(status.counters.matched, static_cast<uint64_t>(kScans - 5));
}

TEST(DaemonAllocTest, SlamLoopAfterWarmUp) {
  const LoopRun run = RunLoop(/*global_slam=*/false);
  ExpectMapped(run.status);
  EXPECT_TRUE(run.armed);
  EXPECT_FALSE(run.status.global_slam);
  EXPECT_EQ(run.process_allocations, 0) << "heap allocations in the process after warm-up";
}

// With global SLAM its worker allocates (finished submaps' grids, the optimizer), the SLAM
// loop's thread still never does.
TEST(DaemonAllocTest, SlamLoopThreadWithGlobalSlam) {
  const LoopRun run = RunLoop(/*global_slam=*/true);
  ExpectMapped(run.status);
  EXPECT_TRUE(run.armed);
  ASSERT_TRUE(run.status.global_slam);
  EXPECT_GT(run.status.global.nodes, 100u);
  EXPECT_GT(run.status.global.optimizations, 3u);
  EXPECT_EQ(run.status.global.nodes_processed, run.status.global.nodes);
  EXPECT_GT(run.process_allocations, 0) << "the worker was expected to allocate";
  EXPECT_EQ(run.loop_thread_allocations, 0) << "heap allocations in the SLAM loop's thread";
}

}  // namespace
