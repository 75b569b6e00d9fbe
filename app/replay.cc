#include "app/replay.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <mutex>
#include <thread>

#include "app/slam_stream.h"
#include "sim_hal/carmen_log.h"

namespace app {
namespace {

using SteadyClock = std::chrono::steady_clock;

double Seconds(SteadyClock::duration d) { return std::chrono::duration<double>(d).count(); }

// Reads the log on its own thread (decompressing bzip2 costs about as much as local SLAM on
// the Freiburg logs) into a ring of records that the SLAM loop takes in file order.
class RecordPipe {
 public:
  explicit RecordPipe(sim::CarmenLogReader* reader) : reader_(reader) {
    for (auto& slot : slots_) slot = std::make_unique<sim::CarmenRecord>();
    thread_ = std::thread([this] { Produce(); });
  }
  ~RecordPipe() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    changed_.notify_all();
    thread_.join();
  }

  // The next record, or nullptr at the end of the log or on an error (then *status says
  // which). The record stays valid until Release().
  sim::CarmenRecord* Take(sim::CarmenStatus* status) {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [this] { return count_ > 0 || done_; });
    if (count_ == 0) {
      *status = final_status_;
      return nullptr;
    }
    *status = sim::CarmenStatus::kOk;
    return slots_[head_].get();
  }
  // The part of the file the reader has consumed so far (-1 when unknown).
  double fraction_read() const { return fraction_read_.load(std::memory_order_relaxed); }

  void Release() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      head_ = (head_ + 1) % kSlots;
      --count_;
    }
    changed_.notify_all();
  }

 private:
  static constexpr std::size_t kSlots = 64;

  void Produce() {
    for (;;) {
      std::size_t slot = 0;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        changed_.wait(lock, [this] { return count_ < kSlots || stop_; });
        if (stop_) return;
        slot = (head_ + count_) % kSlots;
      }
      // Only this thread writes a free slot; the consumer reads only filled ones.
      const sim::CarmenStatus status = reader_->Next(slots_[slot].get());
      fraction_read_.store(reader_->fraction_read(), std::memory_order_relaxed);
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (status == sim::CarmenStatus::kOk) {
          ++count_;
        } else {
          final_status_ = status;
          done_ = true;
        }
      }
      changed_.notify_all();
      if (status != sim::CarmenStatus::kOk) return;
    }
  }

  sim::CarmenLogReader* reader_;
  std::array<std::unique_ptr<sim::CarmenRecord>, kSlots> slots_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::size_t head_ = 0;
  std::size_t count_ = 0;
  bool done_ = false;
  bool stop_ = false;
  sim::CarmenStatus final_status_ = sim::CarmenStatus::kEndOfLog;
  std::atomic<double> fraction_read_{-1.0};
  std::thread thread_;
};

}  // namespace

bool RunReplay(const ReplayOptions& options, ReplayResult* result, std::string* error) {
  const SteadyClock::time_point start = SteadyClock::now();
  *result = ReplayResult{};
  auto reader = std::make_unique<sim::CarmenLogReader>();
  if (reader->Open(options.log_path) != sim::CarmenStatus::kOk) {
    *error = std::string(reader->error_message());
    return false;
  }
  core::LocalSlamOptions2D slam_options = options.slam;
  std::vector<double> scan_us;
  scan_us.reserve(1 << 16);
  result->trajectory.reserve(1 << 16);
  double slam_seconds = 0.0;
  uint64_t iterations = 0;
  uint64_t matched = 0;
  int64_t first_time_ns = -1;
  int64_t last_time_ns = 0;
  double first_label_s = 0.0;
  bool have_first_label = false;
  int64_t laser_clock_ns = INT64_MIN;
  int64_t odom_clock_ns = INT64_MIN;
  PoseDigest digest;
  RecordPipe pipe(reader.get());
  for (;;) {
    sim::CarmenStatus status = sim::CarmenStatus::kOk;
    sim::CarmenRecord* const record = pipe.Take(&status);
    if (record == nullptr) {
      if (status == sim::CarmenStatus::kEndOfLog) break;
      *error = std::string(reader->error_message());
      return false;
    }
    // Handing the slot back when this iteration ends, whichever way it ends.
    struct ReleaseAtEnd {
      RecordPipe* pipe;
      ~ReleaseAtEnd() { pipe->Release(); }
    } release_at_end{&pipe};
    core::LaserScan& scan_in = record->laser.scan;
    // The pipeline's clock: each line's own time stamp, held strictly increasing per stream
    // (laser, odometry). A stream's out-of-order line gets its predecessor's time plus 1 us,
    // so that it keeps its place in the file without moving the clock of the other stream.
    if (!have_first_label) {
      first_label_s = record->label_time_s;
      have_first_label = true;
    }
    const int64_t raw_ns =
        static_cast<int64_t>(std::llround((record->label_time_s - first_label_s) * 1e9));
    const bool is_laser = record->type == sim::CarmenRecordType::kLaser;
    int64_t& stream_ns = is_laser ? laser_clock_ns : odom_clock_ns;
    const int64_t time_ns = stream_ns == INT64_MIN ? raw_ns : std::max(raw_ns, stream_ns + 1000);
    if (time_ns != raw_ns) ++result->out_of_order_lines;
    stream_ns = time_ns;
    if (first_time_ns < 0) first_time_ns = time_ns;
    last_time_ns = std::max(last_time_ns, time_ns);
    if (!is_laser) {
      // Before the first scan there is no pipeline (its mounting comes from a laser line).
      if (!options.use_odom_lines || result->slam == nullptr) continue;
      // An odometry line behind the scans already matched would be refused anyway.
      if (time_ns <= laser_clock_ns) {
        ++result->odometry_skipped;
        continue;
      }
      core::OdometrySample odom = record->odometry;
      odom.time_ns = time_ns;
      const SteadyClock::time_point t0 = SteadyClock::now();
      result->slam->AddOdometry(odom);
      slam_seconds += Seconds(SteadyClock::now() - t0);
      ++result->odometry;
      continue;
    }
    const sim::CarmenLaserRecord& laser = record->laser;
    if (result->slam == nullptr) {
      if (options.mounting_from_log) {
        slam_options.laser_mounting = {laser.laser_offset.x, laser.laser_offset.y,
                                       laser.laser_offset.theta};
      }
      if (const std::string_view bad = core::ValidateLocalSlamOptions2D(slam_options);
          !bad.empty()) {
        *error = "invalid options: " + std::string(bad);
        return false;
      }
      result->mounting = slam_options.laser_mounting;
      result->slam = std::make_unique<core::LocalSlam2D>(slam_options);
      StartPoseGraph(options.pose_graph, result);
    }
    const SteadyClock::time_point t0 = SteadyClock::now();
    if (options.use_laser_line_odometry) {
      core::OdometrySample odom;
      odom.time_ns = time_ns;
      odom.x_m = laser.robot_pose.x;
      odom.y_m = laser.robot_pose.y;
      odom.heading_rad = laser.robot_pose.theta;
      result->slam->AddOdometry(odom);
    }
    scan_in.start_time_ns = time_ns;
    scan_in.end_time_ns = time_ns;
    for (core::LaserBeam& beam : scan_in.beams) beam.time_ns = time_ns;
    const core::LocalSlam2D::ScanResult scan = result->slam->AddRangeScan(scan_in);
    double us = Seconds(SteadyClock::now() - t0) * 1e6;
    slam_seconds += us * 1e-6;
    ++result->scans;
    if (HasPose(scan.status)) {
      result->trajectory.push_back(
          TrajectoryEntry{record->label_time_s, scan.pose.x, scan.pose.y, scan.pose.theta});
      digest.Add(scan);
      us += FeedPoseGraph(scan, result) * 1e6;
    }
    scan_us.push_back(us);
    using Status = core::LocalSlam2D::ScanStatus;
    if (scan.status == Status::kMatched) {
      iterations += static_cast<uint64_t>(scan.solver_iterations);
      ++matched;
    }
    if (options.progress && (result->scans & 255) == 0) {
      options.progress(pipe.fraction_read(), result->scans);
    }
  }
  if (result->slam == nullptr) {
    *error = options.log_path + ": no laser records";
    return false;
  }
  result->counters = result->slam->counters();
  FinishPoseGraph(result, options.global_progress);
  result->pose_digest = digest.value();
  result->pose_count = digest.count();
  result->data_seconds = static_cast<double>(last_time_ns - first_time_ns) * 1e-9;
  result->slam_seconds = slam_seconds;
  SetScanTimes(scan_us, result);
  result->mean_solver_iterations =
      matched > 0 ? static_cast<double>(iterations) / static_cast<double>(matched) : 0.0;
  result->log_summary = sim::FormatCarmenLogStats(reader->stats());
  result->wall_seconds = Seconds(SteadyClock::now() - start);
  return true;
}

void SetScanTimes(const std::vector<double>& scan_us, ReplayResult* result) {
  if (scan_us.empty()) return;
  double sum = 0.0;
  for (const double us : scan_us) sum += us;
  result->mean_scan_us = sum / static_cast<double>(scan_us.size());
  std::vector<double> sorted = scan_us;
  const std::size_t k = std::min(sorted.size() - 1, sorted.size() * 99 / 100);
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(k), sorted.end());
  result->p99_scan_us = sorted[k];
  result->max_scan_us = *std::max_element(scan_us.begin(), scan_us.end());
}

void StartPoseGraph(const core::PoseGraphOptions2D& options, ReplayResult* result) {
  if (!options.enabled) return;
  result->pose_graph =
      std::make_unique<core::PoseGraph2D>(options, result->slam->options().submaps);
}

ConstraintSummary SummarizeConstraints(std::span<const float> ratios) {
  std::vector<float> matched;
  matched.reserve(ratios.size());
  for (const float r : ratios) {
    if (r >= 0.f) matched.push_back(r);
  }
  ConstraintSummary summary;
  summary.matched = matched.size();
  if (matched.empty()) return summary;
  std::sort(matched.begin(), matched.end());
  summary.median = matched[matched.size() / 2];
  summary.p5 = matched[matched.size() * 5 / 100];
  const auto weak =
      std::lower_bound(matched.begin(), matched.end(), static_cast<float>(kWeakConstraintRatio));
  summary.weak_share =
      static_cast<double>(weak - matched.begin()) / static_cast<double>(matched.size());
  return summary;
}

double FeedPoseGraph(const core::LocalSlam2D::ScanResult& scan, ReplayResult* result) {
  result->trajectory_time_ns.push_back(scan.time_ns);
  result->constraint_ratios.push_back(scan.status == core::LocalSlam2D::ScanStatus::kMatched
                                          ? static_cast<float>(scan.translation_information_ratio)
                                          : -1.f);
  if (!scan.inserted) return 0.0;
  const std::span<const Eigen::Vector2f> points = result->slam->last_matched_points();
  result->verdict_entries.push_back(static_cast<int>(result->trajectory_time_ns.size()) - 1);
  result->verdict_points.insert(result->verdict_points.end(), points.begin(), points.end());
  result->verdict_point_offsets.push_back(static_cast<uint32_t>(result->verdict_points.size()));
  result->verdict_submaps.push_back(scan.num_insertion_submaps > 0 ? scan.insertion_submaps[0]
                                                                   : -1);
  if (result->pose_graph == nullptr) return 0.0;
  const uint64_t waits_before = result->pose_graph->counters().wait_for_room;
  const SteadyClock::time_point t0 = SteadyClock::now();
  core::PoseGraph2D::AddNodeOptions add;
  add.wait_for_room = true;
  // A refused node (a capacity, counted and reported by the graph) keeps its corrected pose.
  (void)result->pose_graph->AddNode(core::MakeNodeInput2D(*result->slam, scan), add);
  const double seconds = Seconds(SteadyClock::now() - t0);
  return result->pose_graph->counters().wait_for_room == waits_before ? seconds : 0.0;
}

void FinishPoseGraph(ReplayResult* result,
                     const std::function<void(int processed, int added)>& progress) {
  if (result->pose_graph == nullptr) return;
  const SteadyClock::time_point t0 = SteadyClock::now();
  result->pose_graph->Finish(progress);
  result->global_wait_seconds = Seconds(SteadyClock::now() - t0);
  std::vector<solvers::Pose2D> poses;
  poses.reserve(result->trajectory.size());
  for (const TrajectoryEntry& e : result->trajectory) poses.push_back({e.x_m, e.y_m, e.theta_rad});
  result->pose_graph->CorrectPoses(result->trajectory_time_ns, poses);
  PoseDigest digest;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    TrajectoryEntry& e = result->trajectory[i];
    e.x_m = poses[i].x;
    e.y_m = poses[i].y;
    e.theta_rad = poses[i].theta;
    core::LocalSlam2D::ScanResult r;
    r.time_ns = result->trajectory_time_ns[i];
    r.pose = poses[i];
    digest.Add(r);
  }
  result->global_digest = digest.value();
}

std::vector<std::unique_ptr<core::ProbabilityGrid2D>> CopySubmapGrids(
    const core::ActiveSubmaps2D& submaps) {
  std::vector<std::unique_ptr<core::ProbabilityGrid2D>> grids;
  for (int i = 0; i < submaps.num_views(); ++i) {
    const core::SubmapView2D view = submaps.view(i);
    grids.push_back(std::make_unique<core::ProbabilityGrid2D>(view.limits, view.cells));
  }
  return grids;
}

}  // namespace app
