#include "app/replay_outputs.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <system_error>

#include "app/atomic_file.h"
#include "app/map_files.h"
#include "app/map_verdict.h"
#include "app/trajectory_file.h"

namespace app {

bool RenderMap(const core::LocalSlam2D& slam, const core::PoseGraph2D* pose_graph,
               core::OccupancyGrid2D* map, std::string* error) {
  const std::vector<std::unique_ptr<core::ProbabilityGrid2D>> grids =
      CopySubmapGrids(slam.submaps());
  std::vector<const core::ProbabilityGrid2D*> pointers;
  pointers.reserve(grids.size());
  for (const auto& grid : grids) pointers.push_back(grid.get());
  std::vector<solvers::Pose2D> corrections;
  if (pose_graph != nullptr) {
    std::vector<solvers::Pose2D> by_index(
        static_cast<std::size_t>(slam.submaps().num_submaps_created()));
    (void)pose_graph->CopySubmapCorrections(by_index);
    for (int i = 0; i < slam.submaps().num_views(); ++i) {
      corrections.push_back(by_index[static_cast<std::size_t>(slam.submaps().view(i).index)]);
    }
  }
  return RenderPlacedMap(pointers, corrections, map, error);
}

bool RenderPlacedMap(std::span<const core::ProbabilityGrid2D* const> grids,
                     std::span<const solvers::Pose2D> corrections, core::OccupancyGrid2D* map,
                     std::string* error) {
  std::vector<core::PlacedSubmap2D> placed;
  placed.reserve(grids.size());
  for (std::size_t i = 0; i < grids.size(); ++i) {
    placed.push_back({grids[i], i < corrections.size() ? corrections[i] : solvers::Pose2D{}});
  }
  core::MapRenderer2D renderer;
  switch (renderer.Render(std::span<const core::PlacedSubmap2D>(placed), map)) {
    case core::RenderStatus::kRendered:
      return true;
    case core::RenderStatus::kNothingKnown:
      *error = "the map is empty: no submap knows a cell";
      return false;
    case core::RenderStatus::kTooLarge:
      *error = TooLargeMapError(std::span<const core::PlacedSubmap2D>(placed));
      return false;
    case core::RenderStatus::kBadPose:
      *error = "a submap's global pose is not finite";
      return false;
  }
  return false;
}

namespace {

// The scans the verdict judges: every inserted scan at its trajectory entry's pose, and (when
// `scan_submaps` is given) the first submap it was inserted into.
void ReplayVerdictScans(const ReplayResult& result, std::vector<core::MapVerdictScan2D>* scans,
                        std::vector<int>* scan_submaps) {
  scans->reserve(result.verdict_entries.size());
  for (std::size_t k = 0; k < result.verdict_entries.size(); ++k) {
    const std::size_t entry = static_cast<std::size_t>(result.verdict_entries[k]);
    if (entry >= result.trajectory.size() || k + 1 >= result.verdict_point_offsets.size()) break;
    const TrajectoryEntry& e = result.trajectory[entry];
    const uint32_t begin = result.verdict_point_offsets[k];
    const uint32_t end = result.verdict_point_offsets[k + 1];
    scans->push_back(
        {solvers::Pose2D{e.x_m, e.y_m, e.theta_rad},
         std::span<const Eigen::Vector2f>(result.verdict_points.data() + begin, end - begin)});
    if (scan_submaps != nullptr) {
      scan_submaps->push_back(k < result.verdict_submaps.size() ? result.verdict_submaps[k] : -1);
    }
  }
}

}  // namespace

core::MapVerdictStatus ComputeReplayVerdict(const ReplayResult& result,
                                            const core::OccupancyGrid2D& map,
                                            core::MapVerdict2D* verdict) {
  std::vector<core::MapVerdictScan2D> scans;
  ReplayVerdictScans(result, &scans, nullptr);
  return core::ComputeMapVerdict2D(map, scans, core::MapVerdictOptions2D{}, verdict);
}

core::MapVerdictStatus ComputeReplayOtherPassesVerdict(const ReplayResult& result,
                                                       core::MapVerdict2D* verdict) {
  const core::ActiveSubmaps2D& submaps = result.slam->submaps();
  const std::vector<std::unique_ptr<core::ProbabilityGrid2D>> grids = CopySubmapGrids(submaps);
  std::vector<solvers::Pose2D> by_index(static_cast<std::size_t>(submaps.num_submaps_created()));
  if (result.pose_graph != nullptr) (void)result.pose_graph->CopySubmapCorrections(by_index);
  std::vector<core::PlacedSubmap2D> placed;
  std::vector<int> indices;
  for (int i = 0; i < submaps.num_views() && i < static_cast<int>(grids.size()); ++i) {
    const int index = submaps.view(i).index;
    placed.push_back(
        {grids[static_cast<std::size_t>(i)].get(), by_index[static_cast<std::size_t>(index)]});
    indices.push_back(index);
  }
  std::vector<core::MapVerdictScan2D> scans;
  std::vector<int> scan_submaps;
  ReplayVerdictScans(result, &scans, &scan_submaps);
  return JudgeAgainstOtherPasses(placed, indices, scans, scan_submaps, verdict);
}

namespace {

// "time ratio" per trajectory entry (its time, the translation information ratio of its
// scan, -1 when not matched) under a '#' header.
bool WriteScanConstraints(const std::string& path, const ReplayResult& result, std::string* error) {
  return WriteFileAtomically(
      path,
      [&result](std::FILE* f) {
        if (std::fprintf(f,
                         "# time translation_information_ratio (lambda_min / lambda_max of the "
                         "matched scan's translation information; -1: not matched)\n") < 0) {
          return false;
        }
        const std::size_t n = std::min(result.trajectory.size(), result.constraint_ratios.size());
        for (std::size_t i = 0; i < n; ++i) {
          if (std::fprintf(f, "%.6f %.4f\n", result.trajectory[i].time_s,
                           static_cast<double>(result.constraint_ratios[i])) < 0) {
            return false;
          }
        }
        return true;
      },
      error);
}

}  // namespace

bool WriteReplayOutputs(const std::string& dir, const ReplayResult& result, bool images,
                        ReplayOutputs* outputs, std::string* error) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) {
    *error = "cannot create " + dir + ": " + ec.message();
    return false;
  }
  const std::string trajectory_path = dir + "/trajectory.txt";
  if (!WriteTrajectoryFile(trajectory_path, result.trajectory, error)) return false;
  outputs->files.push_back(trajectory_path);
  const std::string constraints_path = dir + "/scan_constraints.txt";
  if (!WriteScanConstraints(constraints_path, result, error)) return false;
  outputs->files.push_back(constraints_path);
  if (!RenderMap(*result.slam, result.pose_graph.get(), &outputs->map, error)) {
    if (images) return false;
    return true;  // no map, no verdict: the trajectory is written
  }
  outputs->verdict_status = ComputeReplayVerdict(result, outputs->map, &outputs->verdict);
  outputs->other_passes_status = ComputeReplayOtherPassesVerdict(result, &outputs->other_passes);
  if (!images) return true;
  if (!WriteRosMap(outputs->map, dir, "map", error)) return false;
  outputs->files.push_back(dir + "/map.pgm");
  outputs->files.push_back(dir + "/map.yaml");
  // map.png rings the places where the scans disagree with the map (map.pgm stays plain).
  const std::vector<Eigen::Vector3d> rings = VerdictRings(outputs->verdict);
  if (!WriteMapPng(outputs->map, dir + "/map.png", error, rings)) return false;
  outputs->files.push_back(dir + "/map.png");
  std::vector<Eigen::Vector2d> xy;
  xy.reserve(result.trajectory.size());
  for (const TrajectoryEntry& entry : result.trajectory) xy.emplace_back(entry.x_m, entry.y_m);
  TrajectoryPngOptions png;
  png.rings = rings;
  png.other_rings = VerdictRings(outputs->other_passes);
  if (!WriteTrajectoryPng(outputs->map, xy, dir + "/trajectory.png", error, {}, png)) return false;
  outputs->files.push_back(dir + "/trajectory.png");
  return true;
}

void PrintProgress(std::FILE* out, const char* label, double fraction, uint64_t scans) {
  if (fraction < 0.0) {
    std::fprintf(out, "\r%s: %llu scans", label, static_cast<unsigned long long>(scans));
  } else {
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(fraction * kWidth + 0.5);
    char bar[kWidth + 1];
    for (int i = 0; i < kWidth; ++i) bar[i] = i < filled ? '#' : '-';
    bar[kWidth] = '\0';
    std::fprintf(out, "\r%s [%s] %3d%%  %llu scans", label, bar,
                 static_cast<int>(fraction * 100.0 + 0.5), static_cast<unsigned long long>(scans));
  }
  std::fflush(out);
}

}  // namespace app
