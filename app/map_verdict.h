#ifndef LIMO_APP_MAP_VERDICT_H_
#define LIMO_APP_MAP_VERDICT_H_

// The map verdict (core/map_verdict_2d.h) as `limo-mapper replay` and the daemon's map writer
// compute and report it: from copied submap grids placed as the map is (rendered again, as
// the map files are), and its JSON.
//
// Threads: free functions, reentrant. Allocates: freely (a render of the map); at the end of
// a replay or at a map save, never in the SLAM loop.

#include <Eigen/Core>
#include <span>
#include <string>
#include <vector>

#include "core/map_renderer_2d.h"
#include "core/map_verdict_2d.h"
#include "core/probability_grid_2d.h"
#include "solvers/scan_match_problem.h"

namespace app {

// Renders the map from `grids`, each placed by its local-to-global correction (identity if
// `corrections` is short), and judges `scans` (final global poses) against it.
core::MapVerdictStatus ComputeVerdictFromGrids(
    std::span<const core::ProbabilityGrid2D* const> grids,
    std::span<const solvers::Pose2D> corrections, std::span<const core::MapVerdictScan2D> scans,
    core::MapVerdict2D* verdict);

// The verdict as a JSON object: consistent, sentence, scans, mean_agreement,
// point_agreement, disagreeing_scans, disagreeing_share, scattered_disagreeing_scans,
// num_places and places [{x, y, first_scan, last_scan, scans, nearby_scans,
// mean_agreement}] (the first `max_places`).
std::string MapVerdictJson(const core::MapVerdict2D& verdict, int max_places = 50);

// Rings for trajectory.png: each place, with the place radius.
std::vector<Eigen::Vector3d> VerdictRings(const core::MapVerdict2D& verdict);

}  // namespace app

#endif  // LIMO_APP_MAP_VERDICT_H_
