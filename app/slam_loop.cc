#include "app/slam_loop.h"

#include "core/rigid_2d.h"

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <string_view>

namespace app {
namespace {

// The q-quantile of the first n values (copied; sorts the copy).
double Quantile(const float* values, int n, double q) {
  if (n <= 0) return 0.0;
  std::vector<float> sorted(values, values + n);
  std::sort(sorted.begin(), sorted.end());
  const int index = std::min(n - 1, static_cast<int>(std::ceil(q * n)) - 1);
  return sorted[static_cast<std::size_t>(std::max(index, 0))];
}

}  // namespace

SlamLoop::SlamLoop(const SlamLoopOptions& options, hal::Clock& clock)
    : options_(options), clock_(clock) {}

SlamLoop::~SlamLoop() { Stop(); }

bool SlamLoop::Start(OdometrySource* odometry, TruthSource* truth, std::string* error) {
  if (thread_.joinable()) {
    *error = "the SLAM loop is already running";
    return false;
  }
  const std::string_view invalid = core::ValidateLocalSlamOptions2D(options_.slam);
  if (!invalid.empty()) {
    *error = "invalid SLAM options: " + std::string(invalid);
    return false;
  }
  if (const std::string_view bad = core::ValidatePoseGraphOptions2D(options_.pose_graph);
      !bad.empty()) {
    *error = "invalid pose graph options: " + std::string(bad);
    return false;
  }
  if (options_.scan_queue_capacity < 1 || options_.max_trajectory_poses < 1) {
    *error = "the scan queue and the trajectory need a capacity of at least 1";
    return false;
  }
  odometry_source_ = odometry;
  truth_source_ = truth;
  scans_ = std::make_unique<boost::lockfree::spsc_queue<core::LaserScan>>(
      static_cast<std::size_t>(options_.scan_queue_capacity));
  {
    std::lock_guard<std::mutex> lock(mutex_);
    slam_ = std::make_unique<core::LocalSlam2D>(options_.slam);
    if (options_.pose_graph.enabled) {
      pose_graph_ = std::make_shared<core::PoseGraph2D>(options_.pose_graph, options_.slam.submaps);
    }
    trajectory_.reserve(static_cast<std::size_t>(options_.max_trajectory_poses));
    trajectory_ns_.reserve(static_cast<std::size_t>(options_.max_trajectory_poses));
    if (truth_source_ != nullptr) {
      truth_.reserve(static_cast<std::size_t>(options_.max_trajectory_poses));
    }
  }
  stop_.store(false);
  thread_ = std::thread([this] { Run(); });
  return true;
}

void SlamLoop::Stop() {
  if (!thread_.joinable()) return;
  stop_.store(true);
  Wake();
  thread_.join();
}

bool SlamLoop::PushScan(const core::LaserScan& scan) {
  if (scans_ == nullptr || !scans_->push(scan)) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++status_.scans_dropped;
    return false;
  }
  return true;
}

void SlamLoop::Wake() {
  {
    std::lock_guard<std::mutex> lock(wake_mutex_);
    wake_ = true;
  }
  wake_cv_.notify_one();
}

void SlamLoop::DrainOdometry(int64_t now_ns) {
  if (odometry_source_ == nullptr) return;
  core::OdometrySample sample;
  while (odometry_source_->Pop(&sample)) {
    newest_odometry_arrival_ns_ = now_ns;
    if (sample.time_ns <= last_fed_ns_) {
      // Older than a scan already processed: too late for the time order; given anyway (the
      // extrapolator drops what is older than its last pose) and counted.
      std::lock_guard<std::mutex> lock(mutex_);
      ++status_.odometry_late;
      slam_->AddOdometry(sample);
      ++status_.odometry;
      continue;
    }
    if (ring_size_ == kOdometryRing) {
      // The lidar is silent: give the oldest held sample now.
      const core::OdometrySample& oldest = ring_[static_cast<std::size_t>(ring_head_)];
      {
        std::lock_guard<std::mutex> lock(mutex_);
        slam_->AddOdometry(oldest);
        ++status_.odometry;
        ++status_.odometry_forced;
      }
      last_fed_ns_ = std::max(last_fed_ns_, oldest.time_ns);
      ring_head_ = (ring_head_ + 1) % kOdometryRing;
      --ring_size_;
    }
    ring_[static_cast<std::size_t>((ring_head_ + ring_size_) % kOdometryRing)] = sample;
    ++ring_size_;
    newest_odometry_ns_ = std::max(newest_odometry_ns_, sample.time_ns);
  }
}

void SlamLoop::FeedOdometryUpTo(int64_t time_ns) {
  while (ring_size_ > 0) {
    const core::OdometrySample& sample = ring_[static_cast<std::size_t>(ring_head_)];
    if (!OdometryFirst(sample.time_ns, time_ns)) break;
    slam_->AddOdometry(sample);
    ++status_.odometry;
    last_fed_ns_ = std::max(last_fed_ns_, sample.time_ns);
    ring_head_ = (ring_head_ + 1) % kOdometryRing;
    --ring_size_;
  }
}

void SlamLoop::ProcessScan(const core::LaserScan& scan) {
  using SteadyClock = std::chrono::steady_clock;
  std::lock_guard<std::mutex> lock(mutex_);
  FeedOdometryUpTo(scan.end_time_ns);
  const SteadyClock::time_point t0 = SteadyClock::now();
  const core::LocalSlam2D::ScanResult result = slam_->AddRangeScan(scan);
  const double slam_ms = std::chrono::duration<double, std::milli>(SteadyClock::now() - t0).count();
  last_fed_ns_ = std::max(last_fed_ns_, scan.end_time_ns);
  ++status_.scans;
  status_.last_scan_time_ns = scan.end_time_ns;
  if (HasPose(result.status)) {
    ++status_.scans_with_pose;
    digest_.Add(result);
    solvers::Pose2D pose = result.pose;
    if (pose_graph_ != nullptr) {
      // At a capacity the graph refuses the node, counts it and says so in its warnings.
      if (result.inserted) (void)pose_graph_->AddNode(core::MakeNodeInput2D(*slam_, result));
      pose = core::Compose2D(pose_graph_->LocalToGlobal(), pose);
    }
    status_.x = pose.x;
    status_.y = pose.y;
    status_.theta = pose.theta;
    if (trajectory_.size() < trajectory_.capacity()) {
      trajectory_.push_back(MakeTrajectoryEntry(result));
      trajectory_ns_.push_back(result.time_ns);
      double x = 0.0, y = 0.0, theta = 0.0;
      if (truth_source_ != nullptr && truth_.size() < truth_.capacity() &&
          truth_source_->TruePoseAt(result.time_ns, &x, &y, &theta)) {
        truth_.push_back(TrajectoryEntry{trajectory_.back().time_s, x, y, theta});
      }
    } else {
      ++status_.trajectory_full;
    }
  }
  const double latency_ms = static_cast<double>(clock_.NowNs() - scan.end_time_ns) * 1e-6;
  const auto slot = static_cast<std::size_t>(latency_count_ % kLatencyWindow);
  slam_ms_[slot] = static_cast<float>(slam_ms);
  latency_ms_[slot] = static_cast<float>(latency_ms);
  ++latency_count_;
}

void SlamLoop::Run() {
  const int64_t start_ns = clock_.NowNs();
  if (options_.realtime_priority > 0) {
    sched_param param{};
    param.sched_priority = options_.realtime_priority;
    const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
    std::lock_guard<std::mutex> lock(mutex_);
    if (rc == 0) {
      status_.realtime = true;
    } else {
      priority_warning_ = "SCHED_FIFO priority " + std::to_string(options_.realtime_priority) +
                          " for the SLAM thread is not permitted (" + std::strerror(rc) +
                          "; needs CAP_SYS_NICE or LimitRTPRIO); it runs at normal priority";
    }
  }
  uint64_t processed = 0;
  for (;;) {
    const int64_t now = clock_.NowNs();
    heartbeat_.fetch_add(1, std::memory_order_relaxed);
    heartbeat_ns_.store(now, std::memory_order_relaxed);
    const bool stopping = stop_.load();
    DrainOdometry(now);
    // Before the first sample the chassis gets odometry_silence_ns from the loop's start.
    const int64_t last_heard =
        newest_odometry_arrival_ns_ == INT64_MIN ? start_ns : newest_odometry_arrival_ns_;
    const bool silent = odometry_source_ == nullptr || !options_.expect_odometry ||
                        now - last_heard > options_.odometry_silence_ns;
    while (scans_->read_available() > 0) {
      const core::LaserScan& scan = scans_->front();
      const bool newer_odometry = newest_odometry_ns_ > scan.end_time_ns;
      const bool timed_out = now - scan.end_time_ns > options_.odometry_hold_ns;
      if (!newer_odometry && !silent && !timed_out && !stopping) break;
      if (!newer_odometry) {
        std::lock_guard<std::mutex> lock(mutex_);
        ++status_.scans_not_held;
      }
      ProcessScan(scan);
      scans_->pop();
      ++processed;
      if (options_.after_scan != nullptr)
        options_.after_scan(options_.after_scan_context, processed);
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      status_.odometry_silent = silent;
    }
    if (stopping) {
      std::lock_guard<std::mutex> lock(mutex_);
      FeedOdometryUpTo(INT64_MAX);
      return;
    }
    std::unique_lock<std::mutex> lock(wake_mutex_);
    wake_cv_.wait_for(lock, std::chrono::nanoseconds(options_.idle_wake_ns),
                      [this] { return wake_; });
    wake_ = false;
  }
}

void SlamLoop::Snapshot(SlamSnapshot* snapshot) {
  std::shared_ptr<core::PoseGraph2D> graph;
  int num_submaps = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (snapshot->map_generation != map_generation_) {
      snapshot->grids.clear();
      snapshot->trajectory.clear();
      snapshot->trajectory_time_ns.clear();
      snapshot->truth.clear();
      snapshot->node_times_ns.clear();
      snapshot->node_local_poses.clear();
      snapshot->node_point_offsets.clear();
      snapshot->node_points.clear();
      snapshot->map_generation = map_generation_;
    }
    const core::ActiveSubmaps2D& submaps = slam_->submaps();
    std::vector<SlamSnapshot::Grid> grids;
    grids.reserve(static_cast<std::size_t>(submaps.num_views()));
    for (int i = 0; i < submaps.num_views(); ++i) {
      const core::SubmapView2D view = submaps.view(i);
      auto cached = std::find_if(snapshot->grids.begin(), snapshot->grids.end(),
                                 [&](const SlamSnapshot::Grid& g) {
                                   return g.index == view.index && g.finished && g.grid != nullptr;
                                 });
      if (view.finished && cached != snapshot->grids.end()) {
        grids.push_back(std::move(*cached));
        continue;
      }
      SlamSnapshot::Grid grid;
      grid.index = view.index;
      grid.finished = view.finished;
      grid.grid = std::make_unique<core::ProbabilityGrid2D>(view.limits, view.cells);
      grids.push_back(std::move(grid));
    }
    snapshot->grids = std::move(grids);
    snapshot->trajectory.insert(
        snapshot->trajectory.end(),
        trajectory_.begin() +
            static_cast<std::ptrdiff_t>(std::min(snapshot->trajectory.size(), trajectory_.size())),
        trajectory_.end());
    snapshot->truth.insert(snapshot->truth.end(),
                           truth_.begin() + static_cast<std::ptrdiff_t>(
                                                std::min(snapshot->truth.size(), truth_.size())),
                           truth_.end());
    snapshot->trajectory_time_ns.insert(
        snapshot->trajectory_time_ns.end(),
        trajectory_ns_.begin() + static_cast<std::ptrdiff_t>(std::min(
                                     snapshot->trajectory_time_ns.size(), trajectory_ns_.size())),
        trajectory_ns_.end());
    snapshot->pose_digest = digest_.value();
    snapshot->pose_count = digest_.count();
    graph = pose_graph_;
    num_submaps = slam_->submaps().num_submaps_created();
  }
  // The corrections outside the loop's mutex: the loop is never held up by them (the graph
  // publishes under its own lock, which it holds for copies only).
  snapshot->global_trajectory.clear();
  snapshot->node_global_poses.clear();
  snapshot->grid_corrections.clear();
  if (graph != nullptr) {
    std::vector<solvers::Pose2D> by_index(static_cast<std::size_t>(num_submaps));
    (void)graph->CopySubmapCorrections(by_index);
    for (const SlamSnapshot::Grid& g : snapshot->grids) {
      snapshot->grid_corrections.push_back(by_index[static_cast<std::size_t>(g.index)]);
    }
    std::vector<solvers::Pose2D> poses;
    poses.reserve(snapshot->trajectory.size());
    for (const TrajectoryEntry& e : snapshot->trajectory)
      poses.push_back({e.x_m, e.y_m, e.theta_rad});
    graph->CorrectPoses(snapshot->trajectory_time_ns, poses);
    graph->CopyNodes(&snapshot->node_times_ns, &snapshot->node_local_poses,
                     &snapshot->node_point_offsets, &snapshot->node_points);
    snapshot->node_global_poses = snapshot->node_local_poses;
    graph->CorrectPoses(snapshot->node_times_ns, snapshot->node_global_poses);
    snapshot->global_trajectory.reserve(poses.size());
    for (std::size_t i = 0; i < poses.size(); ++i) {
      snapshot->global_trajectory.push_back(
          TrajectoryEntry{snapshot->trajectory[i].time_s, poses[i].x, poses[i].y, poses[i].theta});
    }
  }
}

void SlamLoop::FinishGlobalSlam() {
  std::shared_ptr<core::PoseGraph2D> graph;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    graph = pose_graph_;
  }
  if (graph != nullptr) graph->Finish();
}

void SlamLoop::NewMap() {
  auto fresh = std::make_unique<core::LocalSlam2D>(options_.slam);
  std::shared_ptr<core::PoseGraph2D> fresh_graph;
  if (options_.pose_graph.enabled) {
    fresh_graph = std::make_shared<core::PoseGraph2D>(options_.pose_graph, options_.slam.submaps);
  }
  std::shared_ptr<core::PoseGraph2D> old_graph;  // ends (joining its worker) after the unlock
  std::lock_guard<std::mutex> lock(mutex_);
  slam_ = std::move(fresh);
  old_graph = std::move(pose_graph_);
  pose_graph_ = std::move(fresh_graph);
  trajectory_.clear();  // keeps its capacity
  trajectory_ns_.clear();
  truth_.clear();
  digest_ = PoseDigest();
  ++map_generation_;
  const uint64_t dropped = status_.scans_dropped;
  const bool realtime = status_.realtime;
  status_ = SlamLoopStatus();
  status_.scans_dropped = dropped;
  status_.realtime = realtime;
  latency_count_ = 0;
}

std::string SlamLoop::priority_warning() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return priority_warning_;
}

SlamLoopStatus SlamLoop::status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  SlamLoopStatus s = status_;
  if (slam_ != nullptr) {
    s.counters = slam_->counters();
    s.submaps = slam_->submaps().num_submaps_created();
    s.odometry_scale = slam_->extrapolator().odometry_scale();
    s.odometry_scale_metres = slam_->extrapolator().odometry_scale_metres();
  }
  if (pose_graph_ != nullptr) {
    s.global_slam = true;
    s.global = pose_graph_->counters();
    s.global_warnings = pose_graph_->warnings();
  }
  s.map_generation = map_generation_;
  s.pose_digest = digest_.value();
  const int n = static_cast<int>(std::min<uint64_t>(latency_count_, kLatencyWindow));
  s.slam_ms_p50 = Quantile(slam_ms_.data(), n, 0.5);
  s.slam_ms_p99 = Quantile(slam_ms_.data(), n, 0.99);
  s.slam_ms_max = Quantile(slam_ms_.data(), n, 1.0);
  s.latency_ms_p50 = Quantile(latency_ms_.data(), n, 0.5);
  s.latency_ms_p99 = Quantile(latency_ms_.data(), n, 0.99);
  s.latency_ms_max = Quantile(latency_ms_.data(), n, 1.0);
  return s;
}

}  // namespace app
