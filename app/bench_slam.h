#ifndef LIMO_APP_BENCH_SLAM_H_
#define LIMO_APP_BENCH_SLAM_H_

// limo-mapper bench slam: SLAM on generated office floors with ground truth. Each building
// is sim::GenerateOfficeWorld(seed + i), driven by the demo's simulated LIMO (the T-mini Pro
// and base models under the real drivers) with the robot's SLAM (local and, unless turned
// off, global SLAM with Cartographer's defaults, as config/limo-mapper.toml), and scored
// against the simulated truth: the ATE (nothing aligned), the relative error over pairs of
// poses 10 s apart in the composition of Cartographer's compute_relations_metrics
// ((pose1^-1 pose2) true^-1), the share of the map's walls within 10 cm of the world's, the
// loop closures and how well the scans held their translation.
//
// Units: metres, degrees. Threads: the caller's (and the pose graph's worker). Allocates:
// freely (an offline tool).

#include <cstdint>
#include <string>
#include <vector>

namespace app {

struct BenchSlamOptions {
  int buildings = 5;
  uint64_t seed = 1;
  bool loop_closure = true;
  std::string out;  // when not empty: each building's world file is written there
};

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
  double relative_trans_m = 0.0;  // mean over pairs 10 s apart
  double relative_rot_deg = 0.0;
  double walls_within = 0.0;  // share of occupied cells within 10 cm of a wall
  uint64_t loop_closures = 0;
  double weak_share = 0.0;  // matched scans with a translation information ratio < 0.05
};

// Runs one building. False with *error when the simulation fails.
[[nodiscard]] bool RunBenchBuilding(uint64_t seed, const BenchSlamOptions& options,
                                    BuildingFigures* figures, std::string* error);

}  // namespace app

#endif  // LIMO_APP_BENCH_SLAM_H_
