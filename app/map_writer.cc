#include "app/map_writer.h"

#include <chrono>
#include <cstdio>
#include <filesystem>

#include "app/map_files.h"
#include "app/map_verdict.h"
#include "app/trajectory_file.h"
#include "core/map_renderer_2d.h"

namespace app {

MapWriter::MapWriter(const MapWriterOptions& options, SlamLoop& loop, hal::Clock& clock)
    : options_(options), loop_(loop), clock_(clock) {}

MapWriter::~MapWriter() { Stop(); }

void MapWriter::Start() {
  if (thread_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = false;
  }
  thread_ = std::thread([this] { Run(); });
}

void MapWriter::Stop() {
  if (!thread_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

uint64_t MapWriter::RequestSave() {
  uint64_t ticket = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ticket = ++requested_;
  }
  cv_.notify_all();
  return ticket;
}

bool MapWriter::WaitForSave(uint64_t ticket, int64_t timeout_ns, std::string* error) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (!cv_.wait_for(lock, std::chrono::nanoseconds(timeout_ns), [&] { return done_ >= ticket; })) {
    *error = "the map writer did not finish in time";
    return false;
  }
  if (!last_ok_) {
    *error = status_.last_error;
    return false;
  }
  return true;
}

bool MapWriter::SaveNow(std::string* error) { return SaveThen(nullptr, error); }

bool MapWriter::SaveThen(const std::function<bool(std::string*)>& then, std::string* error) {
  uint64_t serving = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    serving = requested_;
  }
  std::unique_lock<std::mutex> save_lock(save_mutex_);
  bool ok = SaveLocked(error);
  if (ok && then) {
    ok = then(error);
    snapshot_ = SlamSnapshot();
  }
  save_lock.unlock();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    done_ = std::max(done_, serving);
    last_ok_ = ok;
  }
  cv_.notify_all();
  return ok;
}

void MapWriter::Reset() {
  std::lock_guard<std::mutex> lock(save_mutex_);
  snapshot_ = SlamSnapshot();
}

MapWriterStatus MapWriter::status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return status_;
}

void MapWriter::Run() {
  int64_t next_periodic = options_.period_ns > 0 ? clock_.NowNs() + options_.period_ns : 0;
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      const auto wait = std::chrono::nanoseconds(
          options_.period_ns > 0 ? std::max<int64_t>(next_periodic - clock_.NowNs(), 0)
                                 : int64_t{3'600'000'000'000});
      cv_.wait_for(lock, wait, [&] { return stop_ || requested_ > done_; });
      if (stop_) return;
      const bool due = options_.period_ns > 0 && clock_.NowNs() >= next_periodic;
      if (!due && requested_ <= done_) continue;
    }
    std::string error;
    if (!SaveNow(&error)) {
      std::fprintf(stderr, "limo-mapper: saving the map failed: %s\n", error.c_str());
    }
    if (options_.period_ns > 0) next_periodic = clock_.NowNs() + options_.period_ns;
  }
}

namespace {

// The verdict of the snapshot's rendered map, judged against global SLAM's nodes (false
// without them).
bool JudgeSnapshot(const SlamSnapshot& snapshot, const core::OccupancyGrid2D& map,
                   core::MapVerdict2D* verdict) {
  const std::size_t n = snapshot.node_times_ns.size();
  if (n == 0 || snapshot.node_global_poses.size() != n ||
      snapshot.node_point_offsets.size() != n + 1) {
    return false;
  }
  std::vector<core::MapVerdictScan2D> scans;
  scans.reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    const uint32_t begin = snapshot.node_point_offsets[k];
    const uint32_t end = snapshot.node_point_offsets[k + 1];
    scans.push_back(
        {snapshot.node_global_poses[k],
         std::span<const Eigen::Vector2f>(snapshot.node_points.data() + begin, end - begin)});
  }
  return core::ComputeMapVerdict2D(map, scans, core::MapVerdictOptions2D{}, verdict) ==
         core::MapVerdictStatus::kJudged;
}

}  // namespace

bool MapWriter::SaveLocked(std::string* error) {
  const auto t0 = std::chrono::steady_clock::now();
  loop_.Snapshot(&snapshot_);
  const std::string& dir = options_.directory;
  auto fail = [&](const std::string& why) {
    *error = why;
    std::lock_guard<std::mutex> lock(mutex_);
    ++status_.failures;
    status_.last_error = why;
    return false;
  };
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return fail("cannot create " + dir + ": " + ec.message());
  int width = 0;
  int height = 0;
  std::vector<const core::ProbabilityGrid2D*> grids;
  grids.reserve(snapshot_.grids.size());
  for (const SlamSnapshot::Grid& g : snapshot_.grids) grids.push_back(g.grid.get());
  std::string why;
  std::string verdict_json = "null";
  if (!grids.empty()) {
    core::OccupancyGrid2D map;
    core::MapRenderer2D renderer;
    // Each submap where global SLAM last placed it (identity without global SLAM).
    std::vector<core::PlacedSubmap2D> placed;
    placed.reserve(grids.size());
    for (std::size_t i = 0; i < grids.size(); ++i) {
      placed.push_back({grids[i], i < snapshot_.grid_corrections.size()
                                      ? snapshot_.grid_corrections[i]
                                      : solvers::Pose2D{}});
    }
    const core::RenderStatus render =
        renderer.Render(std::span<const core::PlacedSubmap2D>(placed), &map);
    if (render == core::RenderStatus::kTooLarge) {
      return fail(TooLargeMapError(std::span<const core::PlacedSubmap2D>(placed)));
    }
    if (render == core::RenderStatus::kBadPose) return fail("a submap's global pose is not finite");
    if (render == core::RenderStatus::kRendered) {
      if (!WriteRosMap(map, dir, "map", &why)) return fail(why);
      core::MapVerdict2D verdict;
      const bool judged = JudgeSnapshot(snapshot_, map, &verdict);
      if (judged) verdict_json = MapVerdictJson(verdict, 20);
      // map.png rings the places where the scans disagree (map.pgm stays the plain map).
      const std::vector<Eigen::Vector3d> rings =
          judged ? VerdictRings(verdict) : std::vector<Eigen::Vector3d>{};
      if (options_.png && !WriteMapPng(map, dir + "/map.png", &why, rings)) return fail(why);
      width = map.limits.cell_limits().num_y_cells;
      height = map.limits.cell_limits().num_x_cells;
    }
  }
  // The map frame's trajectory: global SLAM's when it runs.
  const std::vector<TrajectoryEntry>& trajectory =
      snapshot_.global_trajectory.empty() ? snapshot_.trajectory : snapshot_.global_trajectory;
  if (!WriteTrajectoryFile(dir + "/trajectory.txt", trajectory, &why)) return fail(why);
  if (!snapshot_.truth.empty()) {
    if (!WriteTrajectoryFile(dir + "/truth.txt", snapshot_.truth, &why)) return fail(why);
  }
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::lock_guard<std::mutex> lock(mutex_);
  ++status_.saves;
  status_.last_save_ns = clock_.NowNs();
  status_.last_save_ms = ms;
  status_.last_pose_count = snapshot_.pose_count;
  status_.last_width = width;
  status_.last_height = height;
  status_.last_error.clear();
  status_.last_verdict_json = verdict_json;
  return true;
}

}  // namespace app
