#ifndef LIMO_APP_RELATIONS_METRIC_H_
#define LIMO_APP_RELATIONS_METRIC_H_

// The relations metric of Kümmerle et al., "On measuring the accuracy of SLAM algorithms"
// (Autonomous Robots 27(4), 2009), as `limo-mapper eval` computes it: for every relation
// (the verified pose of the robot at t2 in the frame of the robot at t1), the estimated
// relative motion E = pose(t1)^-1 * pose(t2) from a trajectory is compared with the true
// relation T, and the translation norm (m) and |rotation angle| (rad, normalised to
// [-pi, pi]) of the error are summarised as mean and sample standard deviation (n - 1).
//
// The composition order matters for the translation (not for the angle):
//  - kKuemmerle: error = T^-1 * E, the paper's delta (-) delta* (|t| = |t_E - t_T|); the
//    default, because the published figures of ../shared/data/README.md (raw odometry
//    7.370 m and 0.0235 m near on Intel, 0.549 m on ACES) and the targets quoted from them
//    come out of this order.
//  - kCartographer: error = E * T^-1, as Cartographer's compute_relations_metrics does
//    (|t| = |t_E - R(E) R(T)^-1 t_T|).
//
// Poses of the trajectory are found by exact time: times are compared as integer
// microseconds, llround(t * 1e6), since the logs, the relations and the trajectory files all
// print 6 decimals. A time that occurs several times in the trajectory (counted) resolves to
// its first occurrence. Only a time missing from the trajectory is interpolated, linearly
// (the angle along the shorter arc) between the entries with the nearest times before and
// after it, by time value rather than file order (Intel's labels go backwards); relations
// with an end outside the trajectory's time span are dropped (counted).
//
// Threads: any; no shared state. Allocates: freely (an offline tool).

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "app/trajectory_file.h"

namespace app {

// One line `t1 t2 x y z roll pitch yaw` of a relations file (seconds, metres, radians).
struct Relation {
  double t1_s = 0.0;
  double t2_s = 0.0;
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
  int line = 0;  // line number in its file (1-based), 0 when built in code
};

// Reads a relations file into *relations (cleared first). Blank and '#' lines are skipped.
// Every other line must hold exactly 8 finite numbers with z, roll and pitch zero (within
// 1e-9): the metric is planar, and a non-planar relation would give a silently wrong answer.
// Returns false and sets *error ("<path>:<line>: ...", or the path and the reason when it
// cannot be read).
[[nodiscard]] bool ReadRelationsFile(const std::string& path, std::vector<Relation>* relations,
                                     std::string* error);

enum class RelationsComposition {
  kCartographer,  // error = E * T^-1
  kKuemmerle,     // error = T^-1 * E
};

// "cartographer" or "kuemmerle".
[[nodiscard]] std::string_view ToString(RelationsComposition c);
[[nodiscard]] std::optional<RelationsComposition> ParseRelationsComposition(std::string_view s);

struct RelationsMetricOptions {
  // Use only relations whose two ends are at most this many scans apart, the scan index of a
  // time being its position (0-based, file order) in the trajectory file; for an
  // interpolated time, the position of the bracketing entry nearer in time (the earlier one
  // on a tie).
  std::optional<int64_t> max_scan_gap;
  RelationsComposition composition = RelationsComposition::kKuemmerle;
};

// Mean and sample standard deviation (n - 1); std is NaN for fewer than 2 values, both are
// NaN for none.
struct MeanStd {
  double mean = 0.0;
  double std = 0.0;
};
[[nodiscard]] MeanStd ComputeMeanStd(std::span<const double> values);

// The error of one used relation.
struct RelationError {
  std::size_t relation = 0;  // index into the relations given
  double translation_m = 0.0;
  double rotation_rad = 0.0;  // signed, in [-pi, pi]
};

struct RelationsMetricResult {
  std::size_t relations_in_file = 0;    // relations given
  std::size_t used = 0;                 // relations scored
  std::size_t interpolated = 0;         // used relations with at least one interpolated end
  std::size_t dropped = 0;              // an end outside the trajectory's time span
  std::size_t beyond_max_scan_gap = 0;  // left out by max_scan_gap (inside the span)
  std::size_t duplicate_times = 0;      // trajectory entries whose time occurred before
  MeanStd trans_abs_m;                  // |t|
  MeanStd trans_sq_m2;                  // t^2
  MeanStd rot_abs_deg;                  // |angle|
  MeanStd rot_sq_deg2;                  // angle^2
  std::vector<RelationError> errors;    // one per used relation, in relation order
};

// Scores `relations` against `trajectory`. Returns std::nullopt and sets *error when the
// trajectory is empty or no relation could be scored (the message says why: all outside
// the time span, or all beyond max_scan_gap).
[[nodiscard]] std::optional<RelationsMetricResult> ComputeRelationsMetric(
    std::span<const Relation> relations, std::span<const TrajectoryEntry> trajectory,
    const RelationsMetricOptions& options, std::string* error);

// Seconds to integer microseconds, the key by which times are compared.
[[nodiscard]] int64_t TimeKeyMicroseconds(double time_s);

}  // namespace app

#endif  // LIMO_APP_RELATIONS_METRIC_H_
