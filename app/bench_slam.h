#ifndef LIMO_APP_BENCH_SLAM_H_
#define LIMO_APP_BENCH_SLAM_H_

// limo-mapper bench slam: SLAM on generated office floors with ground truth. Each building
// is sim::GenerateOfficeWorld(seed + i), mapped with one of two sensors:
//  - kTminiPro: driven by the demo's simulated LIMO (the T-mini Pro and base models under the
//    real drivers) with the robot's SLAM (local and, unless turned off, global SLAM with
//    Cartographer's defaults, as config/limo-mapper.toml);
//  - kLaser180: sim::SimulateLaserLog writes a CARMEN log of a 180-degree 5 Hz laser with the
//    Freiburg logs' odometry noise, and app::RunReplay replays it with the given options
//    (config/freiburg.toml by default), exactly as the real logs are replayed.
// Scored against the simulated truth: the ATE (nothing aligned), the relative error over
// pairs of poses in both compositions (Cartographer's compute_relations_metrics,
// (pose1^-1 pose2) true^-1, and Kuemmerle's, true^-1 (pose1^-1 pose2)): for the T-mini Pro
// pairs 10 s apart, for the laser relations like the Freiburg ones (1 s and 5 s apart, and
// pairs where the path comes back), the share of the map's walls within 10 cm of the
// world's, the loop closures right and wrong against the truth, the map verdict
// (core/map_verdict_2d.h: what the user sees without a truth) and how well the scans held
// their translation.
//
// Units: metres, degrees. Threads: the caller's (and the pose graph's worker). Allocates:
// freely (an offline tool).

#include <cmath>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "app/slam_config.h"
#include "core/pose_graph_2d.h"
#include "core/rigid_2d.h"

namespace app {

enum class BenchSensor { kTminiPro, kLaser180 };

struct BenchSlamOptions {
  int buildings = 5;
  uint64_t seed = 1;
  bool loop_closure = true;
  // When not empty: each building's world file is written there (and, for kLaser180, its
  // CARMEN log and relations file, which `replay` and `eval` take as they are).
  std::string out;
  BenchSensor sensor = BenchSensor::kTminiPro;
  SlamOptions laser_slam;  // kLaser180: the options the logs are replayed with
  // kTminiPro: when set, these replace the demo's SLAM options (DefaultDemoSlamOptions and
  // Cartographer's [pose_graph]); the lidar and base models stay the demo's.
  std::optional<SlamOptions> tmini_slam;
  // kLaser180: people walking and spurious returns in the logs (sim::LaserLogOptions).
  int people = 0;
  double spurious_return_share = 0.0;
  // kTminiPro: put the robot down on each floor as by hand (DemoOptions::placement_seed =
  // the floor's seed: up to 3 cm and 3 degrees off its start) instead of exactly at it.
  bool hand_placed = false;
};

// A loop closure is right when it agrees with the truth within these (Hess et al.'s bounds
// for a satisfied constraint).
inline constexpr double kTruthClosureTranslationM = 0.2;
inline constexpr double kTruthClosureRotationRad = 1.0 * 3.14159265358979323846 / 180.0;

// The breaks a map is judged again with (loop closure on), each a rigid
// motion of the second half of the path and of the submaps it began, in the frame of the node
// halfway along it: a turn of 3 degrees about that node (a closure at the wrong angle: 26 cm
// at 5 m) and a slide of 1 m along its heading (a corridor closed a door's spacing off). The
// verdict must flag every copy.
inline constexpr solvers::Pose2D kBreaks[] = {
    {0.0, 0.0, 3.0 * 3.14159265358979323846 / 180.0},
    {1.0, 0.0, 0.0},
};

// One loop closure against the truth, all three as the relative pose of the same two nodes k
// and j: the closure's measurement, the final graph's and the true one.
//   kRight: the closure agrees with the truth within the bounds;
//   kWrong: it does not, and the graph does not satisfy it (the robust loss let it go, or
//           the other constraints outvoted it);
//   kWrongSatisfied: wrong, and the graph agrees with it within the bounds, as it does with
//           the truth (a closure just beyond the bounds, 0.21 m off say, and a graph between);
//   kWrongKept: wrong, the graph agrees with it and not with the truth: it bent the map.
enum class ClosureAgainstTruth { kRight, kWrong, kWrongSatisfied, kWrongKept };
inline bool WithinTruthClosureBounds(const solvers::Pose2D& error) {
  return std::hypot(error.x, error.y) <= kTruthClosureTranslationM &&
         std::abs(core::NormalizeAngle2D(error.theta)) <= kTruthClosureRotationRad;
}
inline ClosureAgainstTruth JudgeClosureAgainstTruth(const solvers::Pose2D& measured,
                                                    const solvers::Pose2D& graph,
                                                    const solvers::Pose2D& truth) {
  const solvers::Pose2D truth_inverse = core::Inverse2D(truth);
  if (WithinTruthClosureBounds(core::Compose2D(truth_inverse, measured))) {
    return ClosureAgainstTruth::kRight;
  }
  if (!WithinTruthClosureBounds(core::Compose2D(core::Inverse2D(measured), graph))) {
    return ClosureAgainstTruth::kWrong;
  }
  return WithinTruthClosureBounds(core::Compose2D(truth_inverse, graph))
             ? ClosureAgainstTruth::kWrongSatisfied
             : ClosureAgainstTruth::kWrongKept;
}

struct TruthClosures {
  int right = 0;
  int wrong = 0;
  // Wrong ones the final graph satisfies within the same bounds (kWrongSatisfied and
  // kWrongKept), and of those the ones it follows away from the truth (kWrongKept).
  int wrong_satisfied = 0;
  int wrong_kept = 0;
  int unknown = 0;  // no truth for one of its nodes
};

// The rigid motion A minimising sum |A estimate_i - truth_i|^2 over the positions (closed
// form: the centroids, then the angle of sum cross / sum dot of the centred points).
solvers::Pose2D AlignRigid2D(std::span<const solvers::Pose2D> estimate,
                             std::span<const solvers::Pose2D> truth);

// The graph's loop closures against the truth: closure (submap s, node j) is compared, through
// the intra-submap constraint of s's first node k, as the relative pose of k and j
// (z_sk^-1 z_sj) with the true one (truth(k)^-1 truth(j)) and the optimized one (k^-1 j):
// JudgeClosureAgainstTruth. truth: a node's time (pipeline time) to its true pose, nullopt
// when unknown. After Finish().
TruthClosures CountClosuresAgainstTruth(
    const core::PoseGraph2D& graph,
    const std::function<std::optional<solvers::Pose2D>(int64_t time_ns)>& truth);

struct BuildingFigures {
  uint64_t seed = 0;
  double length_m = 0.0;
  double width_m = 0.0;
  bool cross_corridor = false;
  double path_m = 0.0;
  double sim_seconds = 0.0;
  double wall_seconds = 0.0;
  bool path_completed = false;
  int scans = 0;
  double ate_rms_m = 0.0;
  double ate_max_m = 0.0;
  double rotation_rms_deg = 0.0;
  double odometry_ate_rms_m = 0.0;
  // Mean relation errors (see above): Cartographer's composition, then Kuemmerle's.
  double relative_trans_m = 0.0;
  double relative_rot_deg = 0.0;
  double relative_trans_kuemmerle_m = 0.0;
  int relations = 0;
  double walls_within = 0.0;  // share of occupied cells within 10 cm of a wall
  // The same two after the rigid motion that best fits the trajectory to the truth (least
  // squares over the positions): the map's shape, whatever its heading at the start.
  double ate_aligned_rms_m = 0.0;
  double walls_within_aligned = 0.0;
  uint64_t loop_closures = 0;
  TruthClosures truth_closures;
  double weak_share = 0.0;  // matched scans with a translation information ratio < 0.05
  // The map verdict: for kLaser180 as `replay` gives it, for kTminiPro as the daemon does
  // (the graph's nodes; judged = false without loop closure).
  bool judged = false;
  bool consistent = false;
  int disagreeing_places = 0;
  double disagreeing_share = 0.0;
  // The same map broken on purpose (kBreaks, with loop closure): how many broken copies were
  // judged, and how many of them the verdict (the graph's nodes against the whole map)
  // flagged.
  int broken_judged = 0;
  int broken_flagged = 0;
  // The verdict against the other passes as well (each node against the map without its own
  // stretch of the path; with loop closure): on the map as it is, and the broken copies
  // flagged by either.
  bool other_passes_consistent = true;
  int other_passes_places = 0;
  double other_passes_mean_agreement = 0.0;
  int broken_flagged_other_passes = 0;
};

// Runs one building. False with *error when the simulation fails.
[[nodiscard]] bool RunBenchBuilding(uint64_t seed, const BenchSlamOptions& options,
                                    BuildingFigures* figures, std::string* error);

}  // namespace app

#endif  // LIMO_APP_BENCH_SLAM_H_
