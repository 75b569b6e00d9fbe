#ifndef LIMO_APP_DEMO_SIM_H_
#define LIMO_APP_DEMO_SIM_H_

// app::RunDemoSimulation: the simulated half of `limo-mapper demo`. A simulated LIMO drives
// a scripted path through a world file (sim_hal/world_file.h) and the real drivers and
// pipeline map it:
//
//   sim::LimoBaseModel --UART bytes--> limo::UartCanBridge --> limo::Chassis (odometry)
//        ^ velocity commands <-- a turn-then-drive waypoint follower (through the Chassis,
//                                as a teleop sends them)
//   sim::TminiProModel (ray-casts the world at the lidar's true pose on the base)
//        --serial bytes--> tmini::Driver --> core::LaserScan --> core::LocalSlam2D
//
// Everything runs in one thread on a manual sim::SimClock stepped in DemoOptions::step_ns
// steps (the lidar through sim::SteppedSerialPort), so a run is deterministic: the same
// options give a bit-identical trajectory, and a 2-minute path takes seconds of wall time.
//
// The follower steers on the true pose (as a person with a remote watches the robot), so
// the path does not depend on the estimate. Per scan the result records the SLAM pose, the
// true pose of the tracking frame (the base) and the chassis odometry, the latter two
// expressed relative to their values at the first scan's time (the local frame starts at
// the tracking frame's pose at the first scan), so no alignment is applied. The lidar's
// returns are traced back to the wall samples (every 5 cm) they hit, for the coverage.
//
// Units: metres, radians (degrees where a name says so), nanoseconds of the simulated clock.
// Threads: runs on the caller's thread. Allocates: freely (an offline tool; the pipeline
// itself allocates in its constructor only with the static LM backend).

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/local_slam_2d.h"
#include "core/map_renderer_2d.h"
#include "core/pose_graph_2d.h"
#include "sim_hal/limo_base_model.h"
#include "sim_hal/tmini_pro_model.h"
#include "sim_hal/world_2d.h"
#include "sim_hal/world_file.h"

namespace app {

struct DemoOptions {
  std::string world_path;  // a world file with a start and waypoints
  // When not empty, parsed instead of reading world_path (which then only names it in
  // messages): the world embedded in the binary.
  std::string world_text;
  core::LocalSlamOptions2D slam;  // DefaultDemoSlamOptions(), or from a config file
  // Global SLAM behind local SLAM, as the daemon runs it (pose_graph.enabled = false: local
  // SLAM alone). Nodes wait for room in the graph, so a run stays deterministic.
  core::PoseGraphOptions2D pose_graph;
  // Stop after this much driving even if the path goes on; 0: the whole path, within a limit
  // that follows from the world file (DrivingLimitSeconds).
  double max_sim_seconds = 0.0;
  int max_waypoints = 0;  // follow only the first n waypoints (0: all)
  double max_linear_mps = 0.4;
  double max_angular_radps = 0.8;
  double waypoint_tolerance_m = 0.12;
  bool uart_bridge = true;          // false: the chassis on a SimCanBus
  int64_t step_ns = 1'000'000;      // simulation step
  double settle_seconds = 1.0;      // standing still before and after the path
  sim::LimoBaseModelOptions base;   // DefaultDemoBaseOptions()
  sim::TminiProModelOptions lidar;  // DefaultDemoLidarOptions()
  // Where the robot is put down. placement_seed 0: exactly at the world file's start. Else off
  // it by up to placement_offset_m in x and in y and placement_heading_rad in heading (uniform,
  // drawn from the seed), as a person puts a real robot down by eye (PlacedStart). Exactly at
  // a start parallel to walls a whole number of grid cells away (a floor plan in round
  // metres), those walls lie exactly on cell boundaries of the map's grid, which no real
  // placement does (docs/benchmarks.md, "Where the robot is put down").
  uint64_t placement_seed = 0;
  double placement_offset_m = 0.03;
  double placement_heading_rad = 3.0 * 3.14159265358979323846 / 180.0;
  // Called about once per simulated second with the simulated time and the scans so far.
  std::function<void(double sim_seconds, uint64_t scans)> progress;
};

// Cartographer's defaults adjusted to the T-mini Pro on a LIMO (12 m range, the lidar 10 cm
// ahead of the base's centre) and its wheel odometry (integrated by the extrapolator).
core::LocalSlamOptions2D DefaultDemoSlamOptions();
// A base with a little wheel slip and gyro bias and noise, so that odometry drifts.
sim::LimoBaseModelOptions DefaultDemoBaseOptions();
// A T-mini Pro at 10 Hz with 1 cm range noise, mounted as DefaultDemoSlamOptions() says.
sim::TminiProModelOptions DefaultDemoLidarOptions();
// The driving time after which a run with max_sim_seconds = 0 gives up on the path (a
// waypoint the follower cannot reach): three times the path's length at max_linear_mps, plus
// three times a half turn at max_angular_radps per waypoint, plus a minute.
double DrivingLimitSeconds(const sim::WorldFile& world, std::size_t num_waypoints,
                           const DemoOptions& options);
// All of the above, with `world_path`.
DemoOptions DefaultDemoOptions(const std::string& world_path);
// The pose the robot is put down at: `start`, or with placement_seed > 0 `start` moved by the
// placement draw of `options`.
sim::Pose2D PlacedStart(const sim::Pose2D& start, const DemoOptions& options);

struct DemoScanRecord {
  int64_t time_ns = 0;  // the scan's last beam
  core::LocalSlam2D::ScanStatus status = core::LocalSlam2D::ScanStatus::kMatched;
  sim::Pose2D slam;         // the pipeline's pose (local frame)
  sim::Pose2D truth;        // the true base pose relative to the truth at the first scan
  sim::Pose2D odometry;     // the chassis odometry relative to its value at the first scan
  sim::Pose2D truth_world;  // the true base pose in the world
  // ScanResult's translation_information_ratio (0 unless matched).
  double translation_information_ratio = 0.0;
};

// Error of a trajectory against the truth, with nothing aligned.
struct TrajectoryError {
  double translation_rms_m = 0.0;
  double translation_max_m = 0.0;
  double translation_final_m = 0.0;
  double rotation_rms_deg = 0.0;
};

// The world's segments sampled every <= 5 cm (both ends included), and which samples a
// lidar return hit.
struct WallSamples {
  std::vector<sim::Vec2> points;
  std::vector<uint32_t> first;  // per segment: index of its first sample; one past the end last
  std::vector<uint8_t> seen;    // per sample
};
WallSamples MakeWallSamples(const sim::World2D& world, double spacing_m = 0.05);

struct WallMatch {
  int occupied_cells = 0;        // rendered cells with p > 0.65
  double fraction_within = 0.0;  // of those, the share within the tolerance of a segment
  double mean_distance_m = 0.0;
  double p95_distance_m = 0.0;
  int samples_seen = 0;  // wall samples a return hit
  int samples_total = 0;
  double coverage = 0.0;  // share of the seen samples with an occupied cell in tolerance
};

// Compares a rendered map (local frame) with the world. `world_from_local` places the local
// frame in the world (the true tracking pose at the first scan).
WallMatch ComputeWallMatch(const core::OccupancyGrid2D& map, const sim::World2D& world,
                           const sim::Pose2D& world_from_local, const WallSamples& samples,
                           double tolerance_m = 0.10, double occupied_threshold = 0.65);

struct DemoResult {
  sim::WorldFile world;
  sim::Pose2D placed_start;           // where the robot was put down (PlacedStart), in the world
  std::vector<DemoScanRecord> scans;  // every scan the pipeline gave a pose for
  sim::Pose2D world_from_local;       // the true tracking pose at the first scan
  TrajectoryError slam_error;
  TrajectoryError odometry_error;
  WallSamples wall_samples;
  WallMatch wall_match;
  core::OccupancyGrid2D map;  // the submaps rendered into one grid (placed by global SLAM)
  // The submaps the map was rendered from: each one's grid (finished ones copied), its index
  // (the pose graph's submap index) and its local-to-global correction (identity without
  // global SLAM).
  std::vector<std::unique_ptr<core::ProbabilityGrid2D>> submap_grids;
  std::vector<int> submap_indices;
  std::vector<solvers::Pose2D> submap_corrections;
  std::unique_ptr<core::LocalSlam2D> slam;
  std::unique_ptr<core::PoseGraph2D> pose_graph;  // when options.pose_graph.enabled
  bool stopped_by_limit = false;  // max_sim_seconds or DrivingLimitSeconds ended the path
  int waypoints_reached = 0;
  int waypoints_total = 0;
  bool path_completed = false;
  double sim_seconds = 0.0;  // from the first scan to the end
  double path_length_m = 0.0;
  double wall_seconds = 0.0;
  uint64_t lidar_checksum_errors = 0;
  uint64_t lidar_revolutions = 0;
  uint64_t chassis_commands = 0;
  uint64_t odometry_samples = 0;
};

// The share of the matched scans whose translation information ratio is below
// core::kWeakConstraintRatio (corridor-like); 0 when none was matched.
double WeakConstraintShare(const DemoResult& result);

// Loads the world, runs the simulation and fills *result (metrics included). False with
// *error (naming the file, the option or the device) when the world cannot be loaded, has
// no waypoints, the options are invalid, a device does not come up, or nothing was mapped.
[[nodiscard]] bool RunDemoSimulation(const DemoOptions& options, DemoResult* result,
                                     std::string* error);

}  // namespace app

#endif  // LIMO_APP_DEMO_SIM_H_
