#ifndef LIMO_APP_SLAM_LOOP_H_
#define LIMO_APP_SLAM_LOOP_H_

// app::SlamLoop: the daemon's SLAM thread. The lidar thread hands it revolutions through a
// fixed-capacity single-producer single-consumer queue (PushScan; overflow policy: the new
// scan is refused and counted in scans_dropped); it pulls odometry from the chassis driver's
// own queue (an OdometrySource). It gives both to core::LocalSlam2D in the order of
// app/slam_stream.h (time order, odometry first on equal times), which needs a scan to wait
// until odometry newer than its last beam has arrived: a scan is held for at most
// `odometry_hold_ns` (300 ms), and not at all while the chassis is silent (no odometry for
// `odometry_silence_ns`) or absent. Held odometry waits in a fixed ring; when it fills (the
// lidar is silent), the oldest sample is given to the pipeline.
//
// Every pose goes into a trajectory buffer of fixed capacity (trajectory_full counts what
// did not fit) that the map writer reads through Snapshot(). Per scan it measures the time
// inside LocalSlam2D and the latency from the scan's last beam to its pose.
//
// Memory: Start() sizes everything (the pipeline, the queue, the buffers); the loop itself
// never allocates (tests/alloc_guard/daemon_alloc_test proves it). Snapshot() and
// NewMap() allocate on the caller's thread. Threads: PushScan() from one producer; the
// loop on its own thread; Snapshot(), NewMap(), status() and counters from any thread
// (they take the pipeline's mutex, which the loop holds per scan only).
// Units: nanoseconds of the hal::Clock, metres, radians.

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <boost/lockfree/spsc_queue.hpp>

#include "app/slam_stream.h"
#include "app/trajectory_file.h"
#include "core/laser_scan.h"
#include "core/local_slam_2d.h"
#include "core/odometry_sample.h"
#include "core/pose_graph_2d.h"
#include "core/probability_grid_2d.h"
#include "hal/clock.h"

namespace app {

// Where the loop takes odometry from (limo::Chassis::PopOdometry, or a test's queue).
class OdometrySource {
 public:
  virtual ~OdometrySource() = default;
  // Takes the oldest waiting sample; false when none is waiting. Called on the loop's thread.
  virtual bool Pop(core::OdometrySample* sample) = 0;
};

// Gives the true pose of the base at a time (the simulated robot); used to write truth.txt.
class TruthSource {
 public:
  virtual ~TruthSource() = default;
  virtual bool TruePoseAt(int64_t time_ns, double* x, double* y, double* theta) = 0;
};

struct SlamLoopOptions {
  core::LocalSlamOptions2D slam;
  // Global SLAM behind the loop (pose_graph.enabled false: local SLAM only). Its worker
  // thread allocates (bounded by the capacities); the loop's thread never does.
  core::PoseGraphOptions2D pose_graph;
  int scan_queue_capacity = 8;
  int max_trajectory_poses = 1'000'000;
  int64_t odometry_hold_ns = 300'000'000;
  int64_t odometry_silence_ns = 500'000'000;
  int64_t idle_wake_ns = 20'000'000;  // the loop wakes at least this often (heartbeat)
  bool expect_odometry = true;        // false: never hold a scan (no chassis)
  int realtime_priority = 0;          // SCHED_FIFO priority of the loop's thread, 0: normal
  // Test hook, called on the loop's thread after every scan with the scans processed so far.
  void (*after_scan)(void* context, uint64_t scans) = nullptr;
  void* after_scan_context = nullptr;
};

// What the map writer takes from the loop.
struct SlamSnapshot {
  // Grids of every submap (finished ones are copied once and kept by index).
  struct Grid {
    int index = 0;
    bool finished = false;
    std::unique_ptr<core::ProbabilityGrid2D> grid;
  };
  std::vector<Grid> grids;
  std::vector<TrajectoryEntry> trajectory;  // local poses; grows by what is new since the last
                                            // snapshot
  std::vector<int64_t> trajectory_time_ns;  // the pipeline time of each entry above
  // With global SLAM: the whole trajectory in the map frame (corrected by the latest
  // optimization) and each grid's local-to-global correction (grids order); else empty.
  std::vector<TrajectoryEntry> global_trajectory;
  std::vector<solvers::Pose2D> grid_corrections;
  // With global SLAM, for the map verdict: the graph's nodes (grows by what is new), each
  // with its time, local pose and points (tracking frame, at
  // node_point_offsets[k] .. [k + 1]), and node_global_poses (the latest correction).
  std::vector<int64_t> node_times_ns;
  std::vector<solvers::Pose2D> node_local_poses;
  std::vector<uint32_t> node_point_offsets;
  std::vector<Eigen::Vector2f> node_points;
  std::vector<solvers::Pose2D> node_global_poses;
  std::vector<TrajectoryEntry> truth;  // world frame; empty without a TruthSource
  uint64_t map_generation = 0;         // NewMap() count; a change clears the above
  uint64_t pose_digest = 0;
  uint64_t pose_count = 0;
};

struct SlamLoopStatus {
  uint64_t scans = 0;  // given to the pipeline
  uint64_t scans_with_pose = 0;
  uint64_t scans_dropped = 0;    // refused: the queue was full
  uint64_t odometry = 0;         // given to the pipeline
  uint64_t odometry_late = 0;    // arrived after a newer scan had been processed
  uint64_t odometry_forced = 0;  // given early because the hold ring was full
  uint64_t scans_not_held = 0;   // processed without newer odometry (silent chassis, timeout)
  uint64_t trajectory_full = 0;  // poses that did not fit into the trajectory buffer
  bool odometry_silent = false;
  int submaps = 0;
  double x = 0.0, y = 0.0, theta = 0.0;  // the latest pose (map frame: corrected by global SLAM)
  int64_t last_scan_time_ns = 0;
  uint64_t map_generation = 0;
  uint64_t pose_digest = 0;
  bool realtime = false;  // the thread runs with the requested SCHED_FIFO priority
  core::LocalSlam2D::Counters counters;
  // The wheel odometry's scale in use (pose_extrapolator.estimate_odometry_scale; 1 until
  // learnt) and the informative travel it rests on, metres.
  double odometry_scale = 1.0;
  double odometry_scale_metres = 0.0;
  bool global_slam = false;
  core::PoseGraph2D::Counters global;  // when global_slam
  std::string global_warnings;
  // Over the last up to kLatencyWindow scans, milliseconds.
  double slam_ms_p50 = 0.0, slam_ms_p99 = 0.0, slam_ms_max = 0.0;
  double latency_ms_p50 = 0.0, latency_ms_p99 = 0.0, latency_ms_max = 0.0;
};

class SlamLoop {
 public:
  static constexpr int kLatencyWindow = 1024;
  static constexpr int kOdometryRing = 1024;

  SlamLoop(const SlamLoopOptions& options, hal::Clock& clock);
  ~SlamLoop();
  SlamLoop(const SlamLoop&) = delete;
  SlamLoop& operator=(const SlamLoop&) = delete;

  // Sizes everything and starts the thread (`odometry` and `truth` may be null; borrowed).
  [[nodiscard]] bool Start(OdometrySource* odometry, TruthSource* truth, std::string* error);
  // Processes what is queued (waiting at most the hold time for odometry), then ends the
  // thread.
  void Stop();

  // Lidar thread: false (and counted) when the queue is full.
  bool PushScan(const core::LaserScan& scan);
  // Wakes the loop (after PushScan, or when odometry is expected).
  void Wake();

  // Copies what changed since `snapshot` was last filled (or everything after a NewMap()).
  void Snapshot(SlamSnapshot* snapshot);
  // Starts a new map: a fresh pipeline and an empty trajectory (the caller has saved the old).
  void NewMap();
  // Waits for global SLAM to take every node and runs its final optimization (at shutdown,
  // after Stop(), before the last map is written). No effect without global SLAM.
  void FinishGlobalSlam();

  [[nodiscard]] SlamLoopStatus status() const;
  // Why the requested real-time priority could not be set ("" when it was, or none was asked).
  [[nodiscard]] std::string priority_warning() const;
  // Bumped by every loop iteration (the watchdog's heartbeat), and the time of the last one.
  [[nodiscard]] uint64_t heartbeat() const { return heartbeat_.load(std::memory_order_relaxed); }
  [[nodiscard]] int64_t heartbeat_ns() const {
    return heartbeat_ns_.load(std::memory_order_relaxed);
  }

 private:
  void Run();
  void DrainOdometry(int64_t now_ns);
  void FeedOdometryUpTo(int64_t time_ns);
  void ProcessScan(const core::LaserScan& scan);
  void ResetLocked();

  const SlamLoopOptions options_;
  hal::Clock& clock_;
  OdometrySource* odometry_source_ = nullptr;
  TruthSource* truth_source_ = nullptr;

  std::unique_ptr<boost::lockfree::spsc_queue<core::LaserScan>> scans_;

  mutable std::mutex mutex_;  // the pipeline, the buffers below, the status
  std::unique_ptr<core::LocalSlam2D> slam_;
  // Null without global SLAM; shared so that Snapshot() can correct poses outside mutex_.
  std::shared_ptr<core::PoseGraph2D> pose_graph_;
  std::vector<TrajectoryEntry> trajectory_;  // capacity fixed at Start()
  std::vector<int64_t> trajectory_ns_;       // the same capacity
  std::vector<TrajectoryEntry> truth_;
  PoseDigest digest_;
  uint64_t map_generation_ = 0;
  SlamLoopStatus status_;
  std::array<float, kLatencyWindow> slam_ms_{};
  std::array<float, kLatencyWindow> latency_ms_{};
  uint64_t latency_count_ = 0;

  // Loop thread only.
  std::array<core::OdometrySample, kOdometryRing> ring_{};
  int ring_head_ = 0;
  int ring_size_ = 0;
  int64_t newest_odometry_ns_ = INT64_MIN;
  int64_t newest_odometry_arrival_ns_ = INT64_MIN;
  int64_t last_fed_ns_ = INT64_MIN;

  std::string priority_warning_;  // under mutex_
  std::mutex wake_mutex_;
  std::condition_variable wake_cv_;
  bool wake_ = false;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> heartbeat_{0};
  std::atomic<int64_t> heartbeat_ns_{0};
  std::thread thread_;
};

}  // namespace app

#endif  // LIMO_APP_SLAM_LOOP_H_
