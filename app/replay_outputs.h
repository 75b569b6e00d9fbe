#ifndef LIMO_APP_REPLAY_OUTPUTS_H_
#define LIMO_APP_REPLAY_OUTPUTS_H_

// What `limo-mapper replay` and `limo-mapper demo` write: trajectory.txt, and with images the
// merged map (map.pgm + map.yaml in the ROS map_server format, map.png) and trajectory.png
// (the map with the trajectory over it). Also the progress line both commands show.
//
// Allocates: freely (runs after the scan loop).

#include <cstdint>
#include <cstdio>
#include <span>
#include <string>
#include <vector>

#include "app/map_verdict.h"
#include "app/replay.h"
#include "core/map_renderer_2d.h"
#include "core/map_verdict_2d.h"

namespace app {

struct ReplayOutputs {
  std::vector<std::string> files;  // written, in order
  core::OccupancyGrid2D map;       // the merged map (rendered with or without images)
  // The map verdict (core/map_verdict_2d.h) of the map against the inserted scans at their
  // final poses; trajectory.png rings its places in red.
  core::MapVerdictStatus verdict_status = core::MapVerdictStatus::kNoMap;
  core::MapVerdict2D verdict;
  // The same scans against the other passes only (JudgeAgainstOtherPasses).
  core::MapVerdictStatus other_passes_status = core::MapVerdictStatus::kNoMap;
  core::MapVerdict2D other_passes;
};

// The verdict on `map`, the map RenderMap() made of `result`: every scan it inserted, judged
// at its trajectory entry's pose (global after FinishPoseGraph).
core::MapVerdictStatus ComputeReplayVerdict(const ReplayResult& result,
                                            const core::OccupancyGrid2D& map,
                                            core::MapVerdict2D* verdict);
// The verdict of the same scans against the other passes of `result` (its submaps placed
// as RenderMap places them).
core::MapVerdictStatus ComputeReplayOtherPassesVerdict(const ReplayResult& result,
                                                       core::MapVerdict2D* verdict);
// Creates `dir` if needed, writes the outputs and judges the map (rendered also without
// images). False with *error naming the file that failed.
[[nodiscard]] bool WriteReplayOutputs(const std::string& dir, const ReplayResult& result,
                                      bool images, ReplayOutputs* outputs, std::string* error);

// Merges the submaps of `slam` into one occupancy grid, each placed by global SLAM's
// correction when `pose_graph` is given (else in the local frame). False with *error when
// nothing is known or the map is too large.
[[nodiscard]] bool RenderMap(const core::LocalSlam2D& slam, const core::PoseGraph2D* pose_graph,
                             core::OccupancyGrid2D* map, std::string* error);
// The same from copied grids and their local-to-global corrections (identity if empty).
[[nodiscard]] bool RenderPlacedMap(std::span<const core::ProbabilityGrid2D* const> grids,
                                   std::span<const solvers::Pose2D> corrections,
                                   core::OccupancyGrid2D* map, std::string* error);

// "\r<label> [#####-----]  42%  5123 scans" (fraction < 0: no bar, counts only).
void PrintProgress(std::FILE* out, const char* label, double fraction, uint64_t scans);

}  // namespace app

#endif  // LIMO_APP_REPLAY_OUTPUTS_H_
