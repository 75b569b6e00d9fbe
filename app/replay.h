#ifndef LIMO_APP_REPLAY_H_
#define LIMO_APP_REPLAY_H_

// app::RunReplay: runs local SLAM (core::LocalSlam2D) over a recorded CARMEN log in file
// order, feeding its odometry and laser records, and collects the trajectory, per-scan
// timings and the submaps. `limo-mapper replay` and `limo-mapper demo` call it.
//
// The lidar's mounting is taken from the log (the laser offset its first laser line gives)
// unless the options say otherwise. Each trajectory entry carries the scan's own log time
// (ipc_timestamp), which relations files name, while the pipeline sees monotonic time.
//
// Threads: runs on the caller's thread. Allocates: freely before and after the scan loop;
// in the loop only the result vectors grow (reserved ahead for the log's size estimate).

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "app/trajectory_file.h"
#include "core/local_slam_2d.h"
#include "core/pose_graph_2d.h"
#include "sim_hal/raw_log.h"

namespace app {

struct ReplayOptions {
  std::string log_path;
  core::LocalSlamOptions2D slam;
  // Global SLAM behind local SLAM (pose_graph.enabled false: local SLAM only).
  core::PoseGraphOptions2D pose_graph;
  bool mounting_from_log = true;  // use the log's laser offset as slam.laser_mounting
  // Odometry source: the ODOM lines, and the odometry pose each laser line carries.
  // The ODOM lines' time stamps do not always agree with the laser lines' (Intel has ODOM
  // lines up to 0.3 s ahead), while every laser line carries the odometry pose at its own
  // time, so by default only the latter is used.
  bool use_odom_lines = false;
  bool use_laser_line_odometry = true;
  // Called now and then with the fraction of the log read (0..1, or -1 if unknown), scans.
  std::function<void(double fraction, uint64_t scans)> progress;
  // Called now and then while global SLAM finishes, with nodes processed and added.
  std::function<void(int processed, int added)> global_progress;
};

struct ReplayResult {
  uint64_t scans = 0;               // laser records given to the pipeline
  uint64_t odometry = 0;            // odometry samples given to the pipeline
  uint64_t odometry_skipped = 0;    // ODOM lines behind the laser clock
  uint64_t out_of_order_lines = 0;  // lines whose time stamp went back within their stream
  double data_seconds = 0.0;        // span of the log's monotonic time
  double wall_seconds = 0.0;        // the whole replay, reading included
  double slam_seconds = 0.0;        // inside LocalSlam2D only
  double mean_scan_us = 0.0;
  double p99_scan_us = 0.0;
  double max_scan_us = 0.0;
  double mean_solver_iterations = 0.0;
  core::SensorMounting2D mounting;
  std::vector<TrajectoryEntry> trajectory;  // one per scan with a pose, in file order
  // app::PoseDigest over the scans with a pose (their pipeline time and pose), and how many.
  uint64_t pose_digest = 0;
  uint64_t pose_count = 0;
  core::LocalSlam2D::Counters counters;
  std::string log_summary;  // the reader's statistics
  // A raw recording's session: the files not replayed (missing, or not of the session),
  // each with its message. Replay goes on past a gap; `limo-mapper replay` warns on stderr
  // and lists them in --json. Filled also when the replay fails after opening the recording.
  std::vector<sim::RawLogGap> gaps;
  std::unique_ptr<core::LocalSlam2D> slam;  // the pipeline after the last scan (submaps)
  // Global SLAM (null when off): after the replay, every trajectory entry holds its global
  // pose (the local pose corrected by the optimized graph) and these say how it went.
  std::unique_ptr<core::PoseGraph2D> pose_graph;
  std::vector<int64_t> trajectory_time_ns;  // pipeline time of each trajectory entry
  // Per trajectory entry: the scan's translation information ratio (core::LocalSlam2D::
  // ScanResult; -1 when it was not matched).
  std::vector<float> constraint_ratios;
  double global_wait_seconds = 0.0;  // after the last scan, until the final optimization ended
  uint64_t global_digest = 0;        // PoseDigest-style hash of the global trajectory
  // For the map verdict: each scan inserted into the submaps, as the index of its trajectory
  // entry (whose pose is global after FinishPoseGraph) and its matched points (tracking
  // frame) at verdict_point_offsets[k] .. verdict_point_offsets[k + 1].
  std::vector<int> verdict_entries;
  std::vector<uint32_t> verdict_point_offsets{0};
  std::vector<Eigen::Vector2f> verdict_points;
  // Per verdict entry: the first submap it was inserted into (for the verdict against the
  // other passes, JudgeAgainstOtherPasses).
  std::vector<int> verdict_submaps;
};

// How well local SLAM's matched scans held their translation (ScanResult's
// translation_information_ratio over the matched scans): the median, the 5th percentile and
// the share below core::kWeakConstraintRatio (corridor-like scans).
using core::kWeakConstraintRatio;
struct ConstraintSummary {
  uint64_t matched = 0;
  double median = 0.0;
  double p5 = 0.0;
  double weak_share = 0.0;
};
ConstraintSummary SummarizeConstraints(std::span<const float> ratios);

// Starts result->pose_graph when options.enabled (call once the pipeline exists).
void StartPoseGraph(const core::PoseGraphOptions2D& options, ReplayResult* result);
// After each scan with a trajectory entry: keeps its time and, for an inserted scan, hands
// the node to the pose graph (waiting for room rather than losing a submap, so a replay is
// deterministic). Returns the seconds AddNode took when it did not wait, else 0.
double FeedPoseGraph(const core::LocalSlam2D::ScanResult& scan, ReplayResult* result);
// After the last scan: waits for global SLAM and its final optimization, then replaces the
// trajectory's poses by the global ones and sets global_wait_seconds and global_digest.
void FinishPoseGraph(ReplayResult* result,
                     const std::function<void(int processed, int added)>& progress = {});

// False with *error (naming the file and the problem) when the log cannot be read or the
// options are invalid; a log that ends early (truncated) is an error too.
[[nodiscard]] bool RunReplay(const ReplayOptions& options, ReplayResult* result,
                             std::string* error);

// Sets mean_scan_us, p99_scan_us and max_scan_us from the per-scan times (microseconds).
void SetScanTimes(const std::vector<double>& scan_us, ReplayResult* result);

// Every submap the pipeline holds, as grids the map renderer takes (finished ones copied).
std::vector<std::unique_ptr<core::ProbabilityGrid2D>> CopySubmapGrids(
    const core::ActiveSubmaps2D& submaps);

}  // namespace app

#endif  // LIMO_APP_REPLAY_H_
