#include "app/preflight.h"

#include <fcntl.h>
#include <unistd.h>

#include <Eigen/Core>
#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <string>
#include <system_error>
#include <utility>

#include "app/trajectory_file.h"
#include "core/laser_scan.h"
#include "core/pose_graph_2d.h"
#include "solvers/scan_match_problem.h"

namespace app {
namespace {

// Bytes a cell of a full ProbabilityGrid2D takes: the uint16 cell, its float mirror for the
// scan matchers and its slot in the update list (int).
constexpr uint64_t kGridBytesPerCell = sizeof(uint16_t) + sizeof(float) + sizeof(int);
// A finished submap's cells as stored in the pool and the hand-over slots.
constexpr uint64_t kStoredBytesPerCell = sizeof(uint16_t);
// A pose graph node's slot, its global pose and its two published corrections (an upper
// bound on the private NodeSlot: time, two poses, offsets, submap indices and origins).
constexpr uint64_t kNodeBytes = 160 + 3 * sizeof(solvers::Pose2D);

std::string Count(uint64_t n) { return std::to_string(n); }

}  // namespace

std::string FormatBytes(uint64_t bytes) {
  static constexpr const char* kUnits[] = {"KiB", "MiB", "GiB", "TiB", "PiB"};
  if (bytes < 1024) return std::to_string(bytes) + " bytes";
  double value = static_cast<double>(bytes) / 1024.0;
  std::size_t unit = 0;
  while (value >= 1024.0 && unit + 1 < std::size(kUnits)) {
    value /= 1024.0;
    ++unit;
  }
  char text[64];
  std::snprintf(text, sizeof(text), "%.1f", value);
  std::string number = text;
  if (number.size() > 2 && number.compare(number.size() - 2, 2, ".0") == 0) {
    number.resize(number.size() - 2);
  }
  return number + " " + kUnits[unit];
}

MemoryEstimate EstimateDaemonMemory(const DaemonConfig& config) {
  MemoryEstimate estimate;
  const auto add = [&estimate](std::string what, uint64_t bytes) {
    estimate.items.push_back({std::move(what), bytes});
    estimate.total_bytes += bytes;
  };
  const core::SubmapsOptions2D& submaps = config.slam.submaps;
  const uint64_t nx = static_cast<uint64_t>(std::max(submaps.grid_options_2d.num_x_cells, 0));
  const uint64_t ny = static_cast<uint64_t>(std::max(submaps.grid_options_2d.num_y_cells, 0));
  const uint64_t cells = nx * ny;
  const std::string grid_size = Count(nx) + " x " + Count(ny) + " cells";
  const uint64_t finished = static_cast<uint64_t>(std::max(submaps.max_num_finished_submaps, 0));

  // Local SLAM.
  add("trajectory_builder_2d.submaps.grid_options_2d.num_x_cells x num_y_cells = " + grid_size +
          " x 3 active submap grids",
      3 * cells * kGridBytesPerCell);
  add("trajectory_builder_2d.submaps.max_num_finished_submaps = " + Count(finished) +
          " finished submaps of " + grid_size,
      finished * cells * kStoredBytesPerCell);

  // Global SLAM.
  const core::PoseGraphOptions2D& pg = config.pose_graph;
  if (pg.enabled) {
    const uint64_t nodes = static_cast<uint64_t>(std::max(pg.max_num_nodes, 0));
    const uint64_t points = static_cast<uint64_t>(std::max(pg.max_points_per_node, 0));
    add("pose_graph.max_num_nodes x max_points_per_node = " + Count(nodes) + " x " + Count(points) +
            " points",
        nodes * points * sizeof(Eigen::Vector2f));
    add("pose_graph.max_num_nodes = " + Count(nodes) + " nodes", nodes * kNodeBytes);
    const uint64_t constraints =
        static_cast<uint64_t>(std::max(pg.max_num_constraints, 0)) + 4 * nodes;
    add("pose_graph.max_num_constraints + 4 x max_num_nodes = " + Count(constraints) +
            " constraints",
        2 * constraints * sizeof(core::PoseGraph2D::Constraint));
    const uint64_t pending = static_cast<uint64_t>(std::max(pg.max_pending_finished_submaps, 0));
    add("pose_graph.max_pending_finished_submaps = " + Count(pending) + " hand-over slots of " +
            grid_size,
        pending * cells * kStoredBytesPerCell);
  }

  // The daemon's own storage.
  const uint64_t poses = static_cast<uint64_t>(std::max(config.output.max_trajectory_poses, 0));
  const bool simulated =
      config.lidar.source == DeviceSource::kSimulated ||
      (config.chassis.enabled && config.chassis.source == DeviceSource::kSimulated);
  const uint64_t pose_bytes =
      sizeof(TrajectoryEntry) + sizeof(int64_t) + (simulated ? sizeof(TrajectoryEntry) : 0);
  // Twice: the SLAM loop's and the map snapshot's copy.
  add("output.max_trajectory_poses = " + Count(poses) + " poses", 2 * poses * pose_bytes);
  const uint64_t scans = static_cast<uint64_t>(std::max(config.lidar.queue_capacity, 0)) + 1;
  add("lidar.queue_capacity = " + Count(scans - 1) + " scans", scans * sizeof(core::LaserScan));

  std::stable_sort(estimate.items.begin(), estimate.items.end(),
                   [](const MemoryItem& a, const MemoryItem& b) { return a.bytes > b.bytes; });
  return estimate;
}

uint64_t PhysicalMemoryBytes() {
  const long pages = sysconf(_SC_PHYS_PAGES);
  const long page_size = sysconf(_SC_PAGE_SIZE);
  if (pages <= 0 || page_size <= 0) return 0;
  return static_cast<uint64_t>(pages) * static_cast<uint64_t>(page_size);
}

bool CheckDaemonMemory(const DaemonConfig& config, uint64_t physical_bytes, std::string* error) {
  const MemoryEstimate estimate = EstimateDaemonMemory(config);
  const double budget_mib = config.realtime.memory_budget_mib;
  const double budget_bytes = budget_mib * 1024.0 * 1024.0;
  const bool over_budget = static_cast<double>(estimate.total_bytes) > budget_bytes;
  const bool over_physical = physical_bytes != 0 && estimate.total_bytes > physical_bytes;
  if (!over_budget && !over_physical) return true;
  std::string text = "needs " + FormatBytes(estimate.total_bytes) + ":";
  const std::size_t shown = std::min<std::size_t>(estimate.items.size(), 3);
  for (std::size_t i = 0; i < shown; ++i) {
    text += (i == 0 ? " " : "; ") + estimate.items[i].what + " = " +
            FormatBytes(estimate.items[i].bytes);
  }
  if (over_budget) {
    char budget[64];
    std::snprintf(budget, sizeof(budget), "%.17g", budget_mib);
    text += std::string("; over realtime.memory_budget_mib = ") + budget;
  }
  if (over_physical) {
    text += "; more than the " + FormatBytes(physical_bytes) + " of physical memory";
  }
  *error = std::move(text);
  return false;
}

bool CheckSlamMemory(const core::LocalSlamOptions2D& slam,
                     const core::PoseGraphOptions2D& pose_graph, std::string* error) {
  DaemonConfig config;
  config.slam = slam;
  config.pose_graph = pose_graph;
  config.lidar.source = DeviceSource::kReal;  // no simulated truth
  const uint64_t physical = PhysicalMemoryBytes();
  // No budget of its own: the machine is the limit.
  config.realtime.memory_budget_mib =
      physical != 0 ? static_cast<double>(physical) / (1024.0 * 1024.0) : 1e300;
  if (CheckDaemonMemory(config, physical, error)) return true;
  // The daemon's budget does not apply here; say what does.
  const std::size_t budget = error->find("; over realtime.memory_budget_mib");
  if (budget != std::string::npos) {
    const std::size_t end = error->find(';', budget + 2);
    error->erase(budget, end == std::string::npos ? std::string::npos : end - budget);
  }
  return false;
}

bool CheckOutputDirectory(const std::string& directory, std::string* error) {
  const std::string prefix = "output.directory: " + directory + " is not writable: ";
  std::error_code ec;
  std::filesystem::create_directories(directory, ec);
  if (ec) {
    *error = prefix + ec.message();
    return false;
  }
  if (!std::filesystem::is_directory(directory, ec)) {
    *error = prefix + "not a directory";
    return false;
  }
  const std::string probe =
      (std::filesystem::path(directory) / (".limo-mapper-probe-" + std::to_string(getpid())))
          .string();
  const int fd = open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
  if (fd < 0) {
    *error = prefix + std::strerror(errno);
    return false;
  }
  close(fd);
  unlink(probe.c_str());
  return true;
}

bool CheckDaemonCanRun(const DaemonConfig& config, std::string* error) {
  try {
    std::string memory_error;
    std::string directory_error;
    const bool memory_ok = CheckDaemonMemory(config, PhysicalMemoryBytes(), &memory_error);
    const bool directory_ok = CheckOutputDirectory(config.output.directory, &directory_error);
    if (memory_ok && directory_ok) return true;
    *error = memory_error;
    if (!directory_ok) *error += (error->empty() ? "" : "\n") + directory_error;
    return false;
  } catch (const std::exception& e) {
    *error = std::string("cannot check the config: ") + e.what();
  } catch (...) {
    *error = "cannot check the config: unexpected failure";
  }
  return false;
}

}  // namespace app
