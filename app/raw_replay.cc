#include "app/raw_replay.h"

#include "app/preflight.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <deque>
#include <vector>

#include "app/slam_config.h"
#include "app/slam_stream.h"
#include "sim_hal/raw_log.h"
#include "sim_hal/raw_log_player.h"
#include "sim_hal/sim_clock.h"

namespace app {
namespace {

using SteadyClock = std::chrono::steady_clock;

double Seconds(SteadyClock::duration d) { return std::chrono::duration<double>(d).count(); }

std::string DriverSummary(const tmini::DriverCounters& l, const limo::ChassisCounters& c,
                          const sim::RawLogPlayerCounters& p, uint64_t odometry) {
  char text[512];
  std::snprintf(
      text, sizeof(text),
      "  lidar decoder: %llu packets, %llu checksum errors, %llu resyncs, %llu "
      "revolutions (%llu short), %llu resets\n  chassis: %llu frames, %llu decoded, "
      "%llu unknown ids, %llu error frames; %llu odometry samples; %llu records "
      "behind their clock\n",
      static_cast<unsigned long long>(l.packets_ok),
      static_cast<unsigned long long>(l.checksum_errors),
      static_cast<unsigned long long>(l.resyncs), static_cast<unsigned long long>(l.revolutions),
      static_cast<unsigned long long>(l.short_revolutions),
      static_cast<unsigned long long>(p.lidar_resets), static_cast<unsigned long long>(c.rx_frames),
      static_cast<unsigned long long>(c.decoded), static_cast<unsigned long long>(c.unknown_ids),
      static_cast<unsigned long long>(c.error_frames), static_cast<unsigned long long>(odometry),
      static_cast<unsigned long long>(p.time_backsteps));
  return text;
}

}  // namespace

bool RunRawReplay(const RawReplayOptions& options, ReplayResult* result, std::string* error) {
  const SteadyClock::time_point start = SteadyClock::now();
  *result = ReplayResult{};
  sim::RawLogReader reader;
  if (reader.Open(options.log_path) != sim::RawLogStatus::kOk) {
    *error = std::string(reader.error_message());
    return false;
  }
  result->gaps = reader.gaps();  // the missing files; those skipped are added at the end
  core::LocalSlamOptions2D slam_options;
  core::PoseGraphOptions2D pose_graph_options;
  if (!options.slam.has_value() || !options.pose_graph.has_value()) {
    SlamOptions recorded;
    if (!ParseSlamOptions(reader.header().config, options.log_path + " (the recorded config)",
                          &recorded, error, kDaemonTables)) {
      *error += "\n(give the options with --config)";
      return false;
    }
    slam_options = recorded.local;
    pose_graph_options = recorded.pose_graph;
  }
  if (options.slam.has_value()) slam_options = *options.slam;
  if (options.pose_graph.has_value()) pose_graph_options = *options.pose_graph;
  if (options.solver.has_value()) slam_options.ceres_scan_matcher.solver = *options.solver;
  if (const std::string_view bad = core::ValidatePoseGraphOptions2D(pose_graph_options);
      !bad.empty()) {
    *error = "invalid pose graph options: " + std::string(bad);
    return false;
  }
  if (const std::string_view bad = core::ValidateLocalSlamOptions2D(slam_options); !bad.empty()) {
    *error = "invalid options: " + std::string(bad);
    return false;
  }
  core::PoseGraphOptions2D checked_graph = pose_graph_options;
  checked_graph.enabled = checked_graph.enabled && !options.no_loop_closure;
  if (!CheckSlamMemory(slam_options, checked_graph, error)) {
    *error = options.log_path + ": the options cannot run here: " + *error;
    return false;
  }
  if (const std::string_view bad = tmini::Validate(options.lidar); !bad.empty()) {
    *error = "invalid lidar driver options: " + std::string(bad);
    return false;
  }
  if (const std::string_view bad = limo::Validate(options.chassis); !bad.empty()) {
    *error = "invalid chassis options: " + std::string(bad);
    return false;
  }

  sim::SimClock lidar_clock;
  sim::SimClock can_clock;
  sim::RawLogPlayer player(reader, lidar_clock, &can_clock);
  tmini::Driver lidar(player.lidar_port(), lidar_clock, options.lidar);
  lidar.BeginDecoding();
  limo::Chassis chassis(player.can_bus(), options.chassis);
  result->mounting = slam_options.laser_mounting;
  result->slam = std::make_unique<core::LocalSlam2D>(slam_options);
  core::LocalSlam2D& slam = *result->slam;
  pose_graph_options.enabled = pose_graph_options.enabled && !options.no_loop_closure;
  StartPoseGraph(pose_graph_options, result);

  std::deque<core::LaserScan> scans;
  std::deque<core::OdometrySample> odometry;
  PoseDigest digest;
  std::vector<double> scan_us;
  double slam_seconds = 0.0;
  uint64_t iterations = 0;
  uint64_t matched = 0;
  int64_t horizon_ns = INT64_MIN;  // the latest record time so far
  int64_t first_ns = INT64_MAX;

  auto feed_odometry = [&] {
    const SteadyClock::time_point t0 = SteadyClock::now();
    slam.AddOdometry(odometry.front());
    slam_seconds += Seconds(SteadyClock::now() - t0);
    odometry.pop_front();
    ++result->odometry;
  };
  auto feed_scan = [&] {
    const SteadyClock::time_point t0 = SteadyClock::now();
    const core::LocalSlam2D::ScanResult r = slam.AddRangeScan(scans.front());
    double s = Seconds(SteadyClock::now() - t0);
    slam_seconds += s;
    scans.pop_front();
    ++result->scans;
    if (HasPose(r.status)) {
      result->trajectory.push_back(MakeTrajectoryEntry(r));
      digest.Add(r);
      s += FeedPoseGraph(r, result);
    }
    scan_us.push_back(s * 1e6);
    if (r.status == core::LocalSlam2D::ScanStatus::kMatched) {
      iterations += static_cast<uint64_t>(r.solver_iterations);
      ++matched;
    }
  };
  // Gives the pipeline what the rule of app/slam_stream.h lets go now.
  auto release = [&](bool final) {
    for (;;) {
      if (!odometry.empty() && !scans.empty()) {
        if (OdometryFirst(odometry.front().time_ns, scans.front().end_time_ns)) {
          feed_odometry();
        } else {
          feed_scan();
        }
      } else if (!odometry.empty() &&
                 (final || odometry.front().time_ns <= horizon_ns - kMergeHoldNs)) {
        feed_odometry();
      } else if (!scans.empty() &&
                 (final || scans.front().end_time_ns <= horizon_ns - kMergeHoldNs)) {
        feed_scan();
      } else {
        return;
      }
    }
  };

  core::LaserScan scan;
  for (uint64_t records = 0;; ++records) {
    const sim::RawLogPlayer::Event event = player.Advance();
    if (event == sim::RawLogPlayer::Event::kEnd) break;
    const int64_t t = player.record().time_ns;
    // Past a gap the lidar bytes do not continue the ones before it: decode from a fresh state.
    if (player.record().after_gap) lidar.ResetDecoder();
    horizon_ns = std::max(horizon_ns, t);
    first_ns = std::min(first_ns, t);
    switch (event) {
      case sim::RawLogPlayer::Event::kLidarBytes:
        while (lidar.Poll(&scan, 0) == tmini::PollStatus::kScan) scans.push_back(scan);
        break;
      case sim::RawLogPlayer::Event::kLidarReset:
        lidar.ResetDecoder();
        break;
      case sim::RawLogPlayer::Event::kCanReceived: {
        hal::CanFrame frame;
        if (player.can_bus().Receive(&frame, 0) == hal::CanStatus::kOk) {
          chassis.HandleFrame(frame);
        }
        core::OdometrySample sample;
        while (chassis.PopOdometry(&sample)) odometry.push_back(sample);
        break;
      }
      default:
        break;
    }
    release(false);
    if (options.progress && (records & 4095) == 0) {
      options.progress(reader.fraction_read(), result->scans);
    }
  }
  result->gaps = reader.gaps();
  if (player.status() != sim::RawLogStatus::kEndOfLog) {
    *error = std::string(reader.error_message());
    return false;
  }
  release(true);
  if (result->scans == 0) {
    *error = options.log_path + ": no lidar scan in the recording";
    return false;
  }
  FinishPoseGraph(result, options.global_progress);
  result->pose_digest = digest.value();
  result->pose_count = digest.count();
  result->counters = slam.counters();
  result->data_seconds =
      horizon_ns > first_ns ? static_cast<double>(horizon_ns - first_ns) * 1e-9 : 0.0;
  result->slam_seconds = slam_seconds;
  SetScanTimes(scan_us, result);
  result->mean_solver_iterations =
      matched > 0 ? static_cast<double>(iterations) / static_cast<double>(matched) : 0.0;
  result->log_summary =
      sim::FormatRawLogStats(reader.stats()) +
      DriverSummary(lidar.counters(), chassis.counters(), player.counters(), result->odometry);
  result->wall_seconds = Seconds(SteadyClock::now() - start);
  return true;
}

}  // namespace app
