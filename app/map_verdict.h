#ifndef LIMO_APP_MAP_VERDICT_H_
#define LIMO_APP_MAP_VERDICT_H_

// The map verdict (core/map_verdict_2d.h) as `limo-mapper replay` and the daemon's map writer
// report it (both judge the map they have just rendered for the map files): its JSON and the
// rings drawn on trajectory.png.
//
// Threads: free functions, reentrant. Allocates: freely; at the end of a replay or at a map
// save, never in the SLAM loop.

#include <Eigen/Core>
#include <span>
#include <string>
#include <vector>

#include "core/map_verdict_2d.h"

namespace app {

// The verdict as a JSON object: consistent, sentence, scans, mean_agreement,
// point_agreement, disagreeing_scans, disagreeing_share, scattered_disagreeing_scans,
// num_places and places [{x, y, first_scan, last_scan, scans, nearby_scans,
// mean_agreement}] (the first `max_places`).
std::string MapVerdictJson(const core::MapVerdict2D& verdict, int max_places = 50);

// Rings for trajectory.png: each place, with the place radius.
std::vector<Eigen::Vector3d> VerdictRings(const core::MapVerdict2D& verdict);

}  // namespace app

#endif  // LIMO_APP_MAP_VERDICT_H_
