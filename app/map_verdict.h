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

// The verdict against the other passes: every scan judged against a map rendered without the
// submaps of its own stretch of the path (kPassSubmaps consecutive submaps from the one it was
// first inserted into), on the cells the other submaps saw only: an endpoint on a wall of
// theirs agrees, one on a cell they saw as free (kOtherPassesFreeProbability) misses, others
// are not judged, and a scan disagrees when fewer than kOtherPassesMinAgreement of its judged
// endpoints agree. A pass moved as a whole against another keeps its own walls where the
// other saw nothing, and there its scans agree with the whole map (core/map_verdict_2d.h: a
// clean rigid copy); against the other passes they do not.
inline constexpr int kPassSubmaps = 2;
// map_server's free threshold: a wall another pass saw faintly from afar is no evidence.
inline constexpr double kOtherPassesFreeProbability = 0.196;
// A scan disagrees when fewer than half of its endpoints judged there land on the other
// passes' walls: what changed between the passes (doors, people, furniture) takes some of a
// well placed scan's (on average 0.98 of Intel's judged endpoints agree, 0.92 of ACES',
// 1.000 on the generated T-mini floors: `replay --json` and `bench slam --json` give them as
// mean_agreement of verdict_other_passes and other_passes_mean_agreement), a pass moved off
// its place most.
inline constexpr double kOtherPassesMinAgreement = 0.5;
// Passes placed within a few centimetres of each other are one map (the accuracy targets are
// of that order): an endpoint within 2 cells (10 cm at 5 cm) of their wall agrees. A pass
// moved by a wrong closure is off by tens of centimetres to metres.
inline constexpr int kOtherPassesToleranceCells = 2;

// `submaps` placed in the map frame with `submap_indices` their indices (creation order);
// `scans` in the map frame with `scan_submaps` the index of the first submap each was
// inserted into (-1: unknown, not judged). kNoScans (and *verdict consistent) when no scan
// has other passes to be judged against; kNoMap when nothing could be rendered.
[[nodiscard]] core::MapVerdictStatus JudgeAgainstOtherPasses(
    std::span<const core::PlacedSubmap2D> submaps, std::span<const int> submap_indices,
    std::span<const core::MapVerdictScan2D> scans, std::span<const int> scan_submaps,
    core::MapVerdict2D* verdict);

}  // namespace app

#endif  // LIMO_APP_MAP_VERDICT_H_
