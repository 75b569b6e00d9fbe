#ifndef LIMO_CORE_MAP_VERDICT_2D_H_
#define LIMO_CORE_MAP_VERDICT_2D_H_

// core::ComputeMapVerdict2D: a verdict on a finished map computed from the data alone, with
// no ground truth: scan-to-map agreement (reference robust_slam.md section 3). Every scan is
// re-projected at its final pose into the final rendered map, and the share of its endpoints
// that fall on an occupied cell (probability > occupied_probability, map_server's 0.65) or
// within tolerance_cells of one (Chebyshev distance, default 1 cell) is its agreement.
//
// Why this separates good maps from broken ones: a scan that sits where the map puts it finds
// its returns on the walls (the map was built from it and from the other passes). Where a
// part of the trajectory is misplaced (a loop closed twice at different angles, a corridor
// that returns crossing its first pass), two sets of submaps claim the same cells, one as wall,
// the other as free space; the renderer's mean of log-odds then leaves neither wall occupied
// there, and the scans of both passes lose their endpoints. A rotation error of d radians
// moves an endpoint at range r by r*d: 10 degrees puts every return beyond 0.45 m off by more
// than the 1.5-cell tolerance at 5 cm cells.
// The limit: a clean rigid copy (one pass shifted as a whole) keeps its walls wherever the
// other pass saw nothing (beyond the walls) and its scans agree with their own copy there,
// about half of their points: the agreement halves but stays above min_scan_agreement
// (map_verdict_2d_test, DoubledWallsOfAnUnclosedLoopHalveTheAgreement). Judging each scan
// against a map of the other passes only, on the cells they saw (unknown_is_miss false,
// free_probability 0.196), catches that too: app::JudgeAgainstOtherPasses, which `replay`
// reports beside this verdict and `bench slam` applies to maps broken on purpose; save-map
// and ctl status do not yet.
//
// Thresholds (MapVerdictOptions2D), from the sensor and the cell, not from one log:
//   * min_scan_agreement 0.25: a scan disagrees when fewer than a quarter of its endpoints are on
//     walls. Ranging noise (1-3 cm for the SICK lasers and the T-mini Pro) is well inside the
//     tolerance of +-1.5 cells, so the endpoints of a well placed scan that miss are returns
//     from things that moved (people, doors), glass, and clutter that other viewpoints' rays
//     clear: in cluttered rooms up to about half of a scan (Intel's good map: 1 % of its scans
//     below 0.46). A scan misplaced along one wall direction only keeps the returns on the
//     walls parallel to its error, about half of them in a rectangular room, and is not
//     flagged (nor is its wall doubled much); one misplaced in both directions, or rotated by a
//     few degrees, keeps few. A quarter leaves room on both sides: the good maps' worst scans
//     are near 0.3 (ACES: 0.4 % of its scans below 0.25), the broken maps' places near 0.1.
//   * place_radius_m 2.0: disagreeing scans within 2 m of a place's centre (the mean of its
//     scans' positions) belong to that place (a room, or twice a corridor's width).
//   * min_place_scans 5 and min_place_share 0.25: a place is reported when at least 5 scans
//     disagree there and they are at least a quarter of all the scans taken within
//     place_radius_m of its centre. Fewer, or a small share of a much visited spot, is a person
//     walking by or a few scans the matcher got wrong in a place the other passes map well: not
//     a region to drive through again (their count is in scattered_disagreeing_scans).
//   * max_disagreeing_share 0.05: even with no place, more than 5 % of the scans disagreeing
//     (scattered) is a broken map.
// Rule: consistent <=> no place and disagreeing_share <= max_disagreeing_share.
// Measured (docs/benchmarks.md, "Map verdict"): good maps (Intel and ACES with loop closure)
// have under 1 % of their scans below a quarter and no place; broken ones (Intel without loop
// closure, MIT CSAIL, the Freiburg hospital) 10 % and more, and tens of places.
// Sentence: "consistent: 97.8 % of scan points on walls", or "3 places disagree; drive through
// them again", or (no place, too many scattered) "12.0 % of scans disagree; drive through the
// map again".
//
// Scans with fewer than min_points judged endpoints (within max_range_m when it is set; on
// known cells unless unknown_is_miss) are not judged (counted in scans_skipped).
//
// Units: metres, radians; poses map the scan's frame (the tracking frame of its points) into
// the map frame. Threads: a free function, reentrant. Allocates: freely (a dilated occupancy
// mask the size of the map, the per-scan results, the places); it runs at the end of a replay
// or when a map is saved, never in the scan loop.

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/map_renderer_2d.h"
#include "solvers/scan_match_problem.h"

namespace core {

struct MapVerdictOptions2D {
  double occupied_probability = 0.65;   // a cell above it is a wall (map_server's threshold)
  int tolerance_cells = 1;              // an endpoint this many cells from a wall is on it
  double min_scan_agreement = 0.25;     // below it a scan disagrees
  double place_radius_m = 2.0;          // disagreeing scans this close form one place
  int min_place_scans = 5;              // a place needs this many disagreeing scans
  double min_place_share = 0.25;        // ... and this share of the scans near its centre
  double max_disagreeing_share = 0.05;  // consistent needs at most this share of scans
  bool unknown_is_miss = true;          // endpoints on unknown cells count as misses
  // Endpoints on known cells off the walls count as misses where the cell's probability is
  // at most this, and are not judged above it (1: every known cell; 0.196, map_server's
  // free threshold: only cells seen as free, as against other passes of the path).
  double free_probability = 1.0;
  double max_range_m = 0.0;  // farther endpoints are not judged (0: all are)
  int min_points = 10;       // scans with fewer judged points are not judged
};

// Empty when valid, otherwise a message naming the bad value.
[[nodiscard]] std::string_view ValidateMapVerdictOptions2D(const MapVerdictOptions2D& options);

// One scan: its final pose in the map frame, its points in the scan (tracking) frame, and the
// map it is judged against (an index into the maps given).
struct MapVerdictScan2D {
  solvers::Pose2D pose;
  std::span<const Eigen::Vector2f> points;
  int map = 0;
};

// A region where scans disagree with the map.
struct MapVerdictPlace2D {
  double x = 0.0, y = 0.0;  // mean position of its disagreeing scans, map frame, metres
  int first_scan = 0;       // indices into the scans given, first and last disagreeing
  int last_scan = 0;
  int num_scans = 0;     // disagreeing scans in it
  int nearby_scans = 0;  // judged scans within place_radius_m of (x, y)
  double mean_agreement = 0.0;
};

struct MapVerdict2D {
  int scans = 0;                 // judged
  int scans_skipped = 0;         // fewer than min_points judged endpoints
  double mean_agreement = 0.0;   // mean over judged scans of their agreement, 0..1
  double point_agreement = 0.0;  // endpoints on walls over all judged endpoints, 0..1
  int disagreeing_scans = 0;
  double disagreeing_share = 0.0;         // disagreeing_scans / scans
  std::vector<MapVerdictPlace2D> places;  // min_place_scans or more, by first scan
  int scattered_disagreeing_scans = 0;    // disagreeing, in no reported place
  // Per scan given: its agreement, or -1 when not judged; its endpoints on walls and judged
  // (0 and 0 when it has fewer points than min_points).
  std::vector<float> scan_agreement;
  std::vector<int> scan_points_on;
  std::vector<int> scan_points_judged;
  bool consistent = false;
  std::string sentence;
};

enum class MapVerdictStatus {
  kJudged,
  kNoMap,     // the map has no cells
  kNoScans,   // no scan with min_points judged endpoints
  kBadInput,  // a pose or a point is not finite
};

// Judges `scans` against `maps` (options valid; every scan's map index in range, the maps
// in one frame). *verdict is replaced; on a status other than kJudged it holds consistent
// false and a sentence saying why.
[[nodiscard]] MapVerdictStatus ComputeMapVerdict2D(std::span<const OccupancyGrid2D* const> maps,
                                                   std::span<const MapVerdictScan2D> scans,
                                                   const MapVerdictOptions2D& options,
                                                   MapVerdict2D* verdict);
// What ComputeMapVerdict2D concludes from the counted endpoints: `verdict` holds every scan's
// scan_points_on and scan_points_judged (scans judged against maps one at a time, so that
// not every map is held at once); fills the rest (agreements, shares, places, sentence).
[[nodiscard]] MapVerdictStatus ConcludeMapVerdict2D(std::span<const MapVerdictScan2D> scans,
                                                    const MapVerdictOptions2D& options,
                                                    MapVerdict2D* verdict);
// The same against one map (every scan's map index 0).
[[nodiscard]] MapVerdictStatus ComputeMapVerdict2D(const OccupancyGrid2D& map,
                                                   std::span<const MapVerdictScan2D> scans,
                                                   const MapVerdictOptions2D& options,
                                                   MapVerdict2D* verdict);

}  // namespace core

#endif  // LIMO_CORE_MAP_VERDICT_2D_H_
