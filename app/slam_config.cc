#include "app/slam_config.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <toml++/toml.h>
#include <algorithm>
#include <array>
#include <cerrno>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <system_error>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include "app/atomic_file.h"
#include "app/toml_limits.h"
#include "app/toml_text.h"
#include "core/scan_matcher_2d.h"
#include "core/voxel_filter_2d.h"

namespace app {
namespace {

constexpr std::string_view kLocalTable = "trajectory_builder_2d";
constexpr std::string_view kPoseGraphTable = "pose_graph";

// Everything a file can set: the options, and the Cartographer keys that have no counterpart
// here. Those are accepted only with values for which they make no difference (checked in
// Validate()), so a tuned Cartographer configuration carries over or fails loudly.
//
// [trajectory_builder_2d]:
//   num_accumulated_range_data  must be 1: one T-mini Pro revolution is one scan, scans are
//                               not accumulated;
//   min_z, max_z                need min_z <= 0 <= max_z: our range data is planar (z = 0),
//                               so Cartographer's z crop then keeps every point (any other
//                               values would drop every point);
//   imu_gravity_time_constant   (the top-level one, "only for ROS" in Cartographer) any
//                               positive number; no effect (the extrapolator's own key is
//                               pose_extrapolator.constant_velocity.imu_gravity_time_constant);
//   pose_extrapolator.use_imu_based  must be false (2D has only constant_velocity);
//   loop_closure_adaptive_voxel_filter.*  range-checked like adaptive_voxel_filter; no effect
//                               (there is no loop closure here).
// Cartographer's pose_extrapolator.imu_based and
// submaps.range_data_inserter.tsdf_range_data_inserter tables are rejected (kUnsupported).
//
// [pose_graph] (one 2D trajectory, no IMU, no fixed-frame poses, no logging of matches or
// solver summaries here):
//   constraint_builder.global_localization_min_score  range-checked like min_score, [0, 1);
//                               no effect (it gates matches against other trajectories);
//   constraint_builder.log_matches, optimization_problem.log_solver_summary,
//   log_residual_histograms     any boolean; no effect (logging only);
//   optimization_problem.fixed_frame_pose_translation_weight, _rotation_weight (>= 0),
//   fixed_frame_pose_use_tolerant_loss (any boolean), fixed_frame_pose_tolerant_loss_param_a,
//   _param_b (finite, b >= 0)   range-checked; no effect (they act only on fixed-frame pose
//                               data, e.g. GNSS, which nothing here provides);
//   optimization_problem.acceleration_weight, rotation_weight (>= 0),
//   use_online_imu_extrinsics_in_3d, fix_z_in_3d (any boolean)
//                               no effect (3D only);
//   optimization_problem.ceres_solver_options.use_nonmonotonic_steps  must be false (the
//                               optimiser takes monotonic Levenberg-Marquardt steps);
//   optimization_problem.ceres_solver_options.num_threads  any count in [1, 1024]; no effect
//                               (the optimiser runs on the pose graph's one worker thread and
//                               Ceres' threads do not change its result);
//   global_sampling_ratio       range-checked, [0, 1]; no effect (several trajectories only);
//   global_constraint_search_after_n_seconds  range-checked, >= 0; no effect (the same);
//   constraint_builder.fast_correlative_scan_matcher_3d, constraint_builder.ceres_scan_matcher_3d
//                               tables skipped unread, any content (3D only; kSkippedTables).
// Cartographer's overlapping_submaps_trimmer_2d is rejected (kUnsupported).
struct Settings {
  core::LocalSlamOptions2D slam;
  int num_accumulated_range_data = 1;
  double min_z = -0.8;
  double max_z = 2.0;
  double imu_gravity_time_constant = 10.0;
  bool use_imu_based = false;
  core::AdaptiveVoxelFilterOptions loop_closure_adaptive_voxel_filter{0.9f, 100, 50.f};

  core::PoseGraphOptions2D pose_graph;
  struct PoseGraphCompatibility {  // Cartographer's defaults
    double global_localization_min_score = 0.6;
    bool log_matches = true;
    double fixed_frame_pose_translation_weight = 1e1;
    double fixed_frame_pose_rotation_weight = 1e2;
    bool fixed_frame_pose_use_tolerant_loss = false;
    double fixed_frame_pose_tolerant_loss_param_a = 1.0;
    double fixed_frame_pose_tolerant_loss_param_b = 1.0;
    double acceleration_weight = 1.1e2;
    double rotation_weight = 1.6e4;
    bool log_solver_summary = false;
    bool use_online_imu_extrinsics_in_3d = true;
    bool fix_z_in_3d = false;
    bool use_nonmonotonic_steps = false;  // optimization_problem.ceres_solver_options
    int num_threads = 7;                  // optimization_problem.ceres_solver_options
    double global_sampling_ratio = 0.003;
    bool log_residual_histograms = true;
    double global_constraint_search_after_n_seconds = 10.0;
  } pg;
};

bool FiniteAtLeastZero(double v) { return std::isfinite(v) && v >= 0.0; }

std::string ValidatePoseGraphCompatibility(const Settings::PoseGraphCompatibility& c) {
  if (!(c.global_localization_min_score >= 0.0 && c.global_localization_min_score < 1.0)) {
    return "pose_graph.constraint_builder.global_localization_min_score must be in [0, 1)";
  }
  if (!FiniteAtLeastZero(c.fixed_frame_pose_translation_weight) ||
      !FiniteAtLeastZero(c.fixed_frame_pose_rotation_weight)) {
    return "pose_graph.optimization_problem.fixed_frame_pose_*_weight must be finite and >= 0";
  }
  if (!std::isfinite(c.fixed_frame_pose_tolerant_loss_param_a) ||
      !FiniteAtLeastZero(c.fixed_frame_pose_tolerant_loss_param_b)) {
    return "pose_graph.optimization_problem.fixed_frame_pose_tolerant_loss_param_a must be "
           "finite and _param_b finite and >= 0";
  }
  if (!FiniteAtLeastZero(c.acceleration_weight) || !FiniteAtLeastZero(c.rotation_weight)) {
    return "pose_graph.optimization_problem.acceleration_weight and rotation_weight must be "
           "finite and >= 0";
  }
  if (c.use_nonmonotonic_steps) {
    return "pose_graph.optimization_problem.ceres_solver_options.use_nonmonotonic_steps must be "
           "false (the optimiser takes monotonic steps)";
  }
  if (c.num_threads < 1 || c.num_threads > 1024) {
    return "pose_graph.optimization_problem.ceres_solver_options.num_threads must be in [1, "
           "1024]";
  }
  if (!(c.global_sampling_ratio >= 0.0 && c.global_sampling_ratio <= 1.0)) {
    return "pose_graph.global_sampling_ratio must be in [0, 1]";
  }
  if (!FiniteAtLeastZero(c.global_constraint_search_after_n_seconds)) {
    return "pose_graph.global_constraint_search_after_n_seconds must be finite and >= 0";
  }
  return {};
}

// Empty when valid, otherwise a message naming the bad value.
std::string Validate(const Settings& s) {
  if (const std::string_view m = core::ValidateLocalSlamOptions2D(s.slam); !m.empty()) {
    return std::string(m);
  }
  if (s.num_accumulated_range_data != 1) {
    return "num_accumulated_range_data must be 1 (every scan is matched on its own here)";
  }
  if (!(s.min_z <= 0.0 && s.max_z >= 0.0)) {
    return "min_z <= 0 <= max_z is required (the range data is planar, z = 0; other values "
           "would drop every point)";
  }
  if (!(s.imu_gravity_time_constant > 0.0 && std::isfinite(s.imu_gravity_time_constant))) {
    return "imu_gravity_time_constant must be a positive number of seconds";
  }
  if (s.use_imu_based) {
    return "pose_extrapolator.use_imu_based must be false (2D has only the constant_velocity "
           "extrapolator)";
  }
  if (const std::string_view m =
          core::ValidateAdaptiveVoxelFilterOptions(s.loop_closure_adaptive_voxel_filter);
      !m.empty()) {
    return "loop_closure_" + std::string(m);
  }
  if (const std::string_view m = core::ValidatePoseGraphOptions2D(s.pose_graph); !m.empty()) {
    return std::string(m);
  }
  return ValidatePoseGraphCompatibility(s.pg);
}

// A key's target: a field of Settings, or (FixedString) the one string value accepted.
struct FixedString {
  std::string_view value;
};
using Target = std::variant<bool& (*)(Settings&), double& (*)(Settings&), float& (*)(Settings&),
                            int& (*)(Settings&), core::ScanMatchSolver& (*)(Settings&),
                            core::LoopClosureKernel2D& (*)(Settings&), FixedString>;

struct Entry {
  std::string_view path;  // full dotted key, from the top-level table
  Target target;
};

#define LIMO_FIELD(member) [](Settings& s) -> decltype(auto) { return (s.member); }

// The schema: trajectory_builder_2d in Cartographer's order (trajectory_builder_2d.lua),
// then our additions; then pose_graph.
const std::array kEntries = {
    Entry{"trajectory_builder_2d.use_imu_data", LIMO_FIELD(slam.use_imu_data)},
    Entry{"trajectory_builder_2d.min_range", LIMO_FIELD(slam.min_range)},
    Entry{"trajectory_builder_2d.max_range", LIMO_FIELD(slam.max_range)},
    Entry{"trajectory_builder_2d.min_z", LIMO_FIELD(min_z)},
    Entry{"trajectory_builder_2d.max_z", LIMO_FIELD(max_z)},
    Entry{"trajectory_builder_2d.missing_data_ray_length",
          LIMO_FIELD(slam.missing_data_ray_length)},
    Entry{"trajectory_builder_2d.num_accumulated_range_data",
          LIMO_FIELD(num_accumulated_range_data)},
    Entry{"trajectory_builder_2d.voxel_filter_size", LIMO_FIELD(slam.voxel_filter_size)},
    Entry{"trajectory_builder_2d.adaptive_voxel_filter.max_length",
          LIMO_FIELD(slam.adaptive_voxel_filter.max_length)},
    Entry{"trajectory_builder_2d.adaptive_voxel_filter.min_num_points",
          LIMO_FIELD(slam.adaptive_voxel_filter.min_num_points)},
    Entry{"trajectory_builder_2d.adaptive_voxel_filter.max_range",
          LIMO_FIELD(slam.adaptive_voxel_filter.max_range)},
    Entry{"trajectory_builder_2d.loop_closure_adaptive_voxel_filter.max_length",
          LIMO_FIELD(loop_closure_adaptive_voxel_filter.max_length)},
    Entry{"trajectory_builder_2d.loop_closure_adaptive_voxel_filter.min_num_points",
          LIMO_FIELD(loop_closure_adaptive_voxel_filter.min_num_points)},
    Entry{"trajectory_builder_2d.loop_closure_adaptive_voxel_filter.max_range",
          LIMO_FIELD(loop_closure_adaptive_voxel_filter.max_range)},
    Entry{"trajectory_builder_2d.use_online_correlative_scan_matching",
          LIMO_FIELD(slam.use_online_correlative_scan_matching)},
    Entry{"trajectory_builder_2d.real_time_correlative_scan_matcher.linear_search_window",
          LIMO_FIELD(slam.real_time_correlative_scan_matcher.linear_search_window)},
    Entry{"trajectory_builder_2d.real_time_correlative_scan_matcher.angular_search_window",
          LIMO_FIELD(slam.real_time_correlative_scan_matcher.angular_search_window)},
    Entry{"trajectory_builder_2d.real_time_correlative_scan_matcher.translation_delta_cost_weight",
          LIMO_FIELD(slam.real_time_correlative_scan_matcher.translation_delta_cost_weight)},
    Entry{"trajectory_builder_2d.real_time_correlative_scan_matcher.rotation_delta_cost_weight",
          LIMO_FIELD(slam.real_time_correlative_scan_matcher.rotation_delta_cost_weight)},
    Entry{"trajectory_builder_2d.ceres_scan_matcher.occupied_space_weight",
          LIMO_FIELD(slam.ceres_scan_matcher.occupied_space_weight)},
    Entry{"trajectory_builder_2d.ceres_scan_matcher.translation_weight",
          LIMO_FIELD(slam.ceres_scan_matcher.translation_weight)},
    Entry{"trajectory_builder_2d.ceres_scan_matcher.rotation_weight",
          LIMO_FIELD(slam.ceres_scan_matcher.rotation_weight)},
    Entry{"trajectory_builder_2d.ceres_scan_matcher.ceres_solver_options.use_nonmonotonic_steps",
          LIMO_FIELD(slam.ceres_scan_matcher.ceres_solver_options.use_nonmonotonic_steps)},
    Entry{"trajectory_builder_2d.ceres_scan_matcher.ceres_solver_options.max_num_iterations",
          LIMO_FIELD(slam.ceres_scan_matcher.ceres_solver_options.max_num_iterations)},
    Entry{"trajectory_builder_2d.ceres_scan_matcher.ceres_solver_options.num_threads",
          LIMO_FIELD(slam.ceres_scan_matcher.ceres_solver_options.num_threads)},
    Entry{"trajectory_builder_2d.ceres_scan_matcher.solver",
          LIMO_FIELD(slam.ceres_scan_matcher.solver)},
    Entry{"trajectory_builder_2d.ceres_scan_matcher.unknown_cost_follows_free_space",
          LIMO_FIELD(slam.unknown_cost_follows_free_space)},
    Entry{"trajectory_builder_2d.motion_filter.max_time_seconds",
          LIMO_FIELD(slam.motion_filter.max_time_seconds)},
    Entry{"trajectory_builder_2d.motion_filter.max_distance_meters",
          LIMO_FIELD(slam.motion_filter.max_distance_meters)},
    Entry{"trajectory_builder_2d.motion_filter.max_angle_radians",
          LIMO_FIELD(slam.motion_filter.max_angle_radians)},
    Entry{"trajectory_builder_2d.imu_gravity_time_constant", LIMO_FIELD(imu_gravity_time_constant)},
    Entry{"trajectory_builder_2d.pose_extrapolator.use_imu_based", LIMO_FIELD(use_imu_based)},
    Entry{"trajectory_builder_2d.pose_extrapolator.constant_velocity.imu_gravity_time_constant",
          LIMO_FIELD(slam.pose_extrapolator.constant_velocity.imu_gravity_time_constant)},
    Entry{"trajectory_builder_2d.pose_extrapolator.constant_velocity.pose_queue_duration",
          LIMO_FIELD(slam.pose_extrapolator.constant_velocity.pose_queue_duration)},
    Entry{"trajectory_builder_2d.pose_extrapolator.integrate_odometry",
          LIMO_FIELD(slam.pose_extrapolator.integrate_odometry)},
    Entry{"trajectory_builder_2d.pose_extrapolator.estimate_odometry_scale",
          LIMO_FIELD(slam.pose_extrapolator.estimate_odometry_scale)},
    Entry{"trajectory_builder_2d.submaps.num_range_data", LIMO_FIELD(slam.submaps.num_range_data)},
    Entry{"trajectory_builder_2d.submaps.grid_options_2d.grid_type",
          FixedString{"PROBABILITY_GRID"}},
    Entry{"trajectory_builder_2d.submaps.grid_options_2d.resolution",
          LIMO_FIELD(slam.submaps.grid_options_2d.resolution)},
    Entry{"trajectory_builder_2d.submaps.grid_options_2d.num_x_cells",
          LIMO_FIELD(slam.submaps.grid_options_2d.num_x_cells)},
    Entry{"trajectory_builder_2d.submaps.grid_options_2d.num_y_cells",
          LIMO_FIELD(slam.submaps.grid_options_2d.num_y_cells)},
    Entry{"trajectory_builder_2d.submaps.range_data_inserter.range_data_inserter_type",
          FixedString{"PROBABILITY_GRID_INSERTER_2D"}},
    Entry{"trajectory_builder_2d.submaps.range_data_inserter.probability_grid_range_data_inserter."
          "insert_free_space",
          LIMO_FIELD(slam.submaps.range_data_inserter.insert_free_space)},
    Entry{"trajectory_builder_2d.submaps.range_data_inserter.probability_grid_range_data_inserter."
          "hit_probability",
          LIMO_FIELD(slam.submaps.range_data_inserter.hit_probability)},
    Entry{"trajectory_builder_2d.submaps.range_data_inserter.probability_grid_range_data_inserter."
          "miss_probability",
          LIMO_FIELD(slam.submaps.range_data_inserter.miss_probability)},
    Entry{"trajectory_builder_2d.submaps.max_num_finished_submaps",
          LIMO_FIELD(slam.submaps.max_num_finished_submaps)},
    Entry{"trajectory_builder_2d.laser_mounting.x", LIMO_FIELD(slam.laser_mounting.x)},
    Entry{"trajectory_builder_2d.laser_mounting.y", LIMO_FIELD(slam.laser_mounting.y)},
    Entry{"trajectory_builder_2d.laser_mounting.yaw", LIMO_FIELD(slam.laser_mounting.yaw)},
    Entry{"trajectory_builder_2d.use_odometry", LIMO_FIELD(slam.use_odometry)},
    // pose_graph.lua's order, then our additions.
    Entry{"pose_graph.enabled", LIMO_FIELD(pose_graph.enabled)},
    Entry{"pose_graph.optimize_every_n_nodes", LIMO_FIELD(pose_graph.optimize_every_n_nodes)},
    Entry{"pose_graph.constraint_builder.sampling_ratio",
          LIMO_FIELD(pose_graph.constraint_builder.sampling_ratio)},
    Entry{"pose_graph.constraint_builder.max_constraint_distance",
          LIMO_FIELD(pose_graph.constraint_builder.max_constraint_distance)},
    Entry{"pose_graph.constraint_builder.min_score",
          LIMO_FIELD(pose_graph.constraint_builder.min_score)},
    Entry{"pose_graph.constraint_builder.min_translation_information_ratio",
          LIMO_FIELD(pose_graph.constraint_builder.min_translation_information_ratio)},
    Entry{"pose_graph.constraint_builder.weigh_loop_closures_by_information",
          LIMO_FIELD(pose_graph.constraint_builder.weigh_loop_closures_by_information)},
    Entry{"pose_graph.constraint_builder.linear_search_window_growth",
          LIMO_FIELD(pose_graph.constraint_builder.linear_search_window_growth)},
    Entry{"pose_graph.constraint_builder.angular_search_window_growth",
          LIMO_FIELD(pose_graph.constraint_builder.angular_search_window_growth)},
    Entry{"pose_graph.constraint_builder.max_linear_search_window",
          LIMO_FIELD(pose_graph.constraint_builder.max_linear_search_window)},
    Entry{"pose_graph.constraint_builder.max_angular_search_window",
          LIMO_FIELD(pose_graph.constraint_builder.max_angular_search_window)},
    Entry{"pose_graph.constraint_builder.global_localization_min_score",
          LIMO_FIELD(pg.global_localization_min_score)},
    Entry{"pose_graph.constraint_builder.loop_closure_translation_weight",
          LIMO_FIELD(pose_graph.constraint_builder.loop_closure_translation_weight)},
    Entry{"pose_graph.constraint_builder.loop_closure_rotation_weight",
          LIMO_FIELD(pose_graph.constraint_builder.loop_closure_rotation_weight)},
    Entry{"pose_graph.constraint_builder.log_matches", LIMO_FIELD(pg.log_matches)},
    Entry{"pose_graph.constraint_builder.fast_correlative_scan_matcher.linear_search_window",
          LIMO_FIELD(
              pose_graph.constraint_builder.fast_correlative_scan_matcher.linear_search_window)},
    Entry{"pose_graph.constraint_builder.fast_correlative_scan_matcher.angular_search_window",
          LIMO_FIELD(
              pose_graph.constraint_builder.fast_correlative_scan_matcher.angular_search_window)},
    Entry{"pose_graph.constraint_builder.fast_correlative_scan_matcher.branch_and_bound_depth",
          LIMO_FIELD(
              pose_graph.constraint_builder.fast_correlative_scan_matcher.branch_and_bound_depth)},
    Entry{"pose_graph.constraint_builder.ceres_scan_matcher.occupied_space_weight",
          LIMO_FIELD(pose_graph.constraint_builder.ceres_scan_matcher.occupied_space_weight)},
    Entry{"pose_graph.constraint_builder.ceres_scan_matcher.translation_weight",
          LIMO_FIELD(pose_graph.constraint_builder.ceres_scan_matcher.translation_weight)},
    Entry{"pose_graph.constraint_builder.ceres_scan_matcher.rotation_weight",
          LIMO_FIELD(pose_graph.constraint_builder.ceres_scan_matcher.rotation_weight)},
    Entry{"pose_graph.constraint_builder.ceres_scan_matcher.ceres_solver_options."
          "use_nonmonotonic_steps",
          LIMO_FIELD(pose_graph.constraint_builder.ceres_scan_matcher.ceres_solver_options
                         .use_nonmonotonic_steps)},
    Entry{"pose_graph.constraint_builder.ceres_scan_matcher.ceres_solver_options."
          "max_num_iterations",
          LIMO_FIELD(pose_graph.constraint_builder.ceres_scan_matcher.ceres_solver_options
                         .max_num_iterations)},
    Entry{"pose_graph.constraint_builder.ceres_scan_matcher.ceres_solver_options.num_threads",
          LIMO_FIELD(
              pose_graph.constraint_builder.ceres_scan_matcher.ceres_solver_options.num_threads)},
    Entry{"pose_graph.constraint_builder.ceres_scan_matcher.solver",
          LIMO_FIELD(pose_graph.constraint_builder.ceres_scan_matcher.solver)},
    Entry{"pose_graph.matcher_translation_weight",
          LIMO_FIELD(pose_graph.matcher_translation_weight)},
    Entry{"pose_graph.matcher_rotation_weight", LIMO_FIELD(pose_graph.matcher_rotation_weight)},
    Entry{"pose_graph.optimization_problem.huber_scale",
          LIMO_FIELD(pose_graph.optimization_problem.huber_scale)},
    Entry{"pose_graph.optimization_problem.loop_closure_robust_kernel",
          LIMO_FIELD(pose_graph.optimization_problem.loop_closure_robust_kernel)},
    Entry{"pose_graph.optimization_problem.loop_closure_dcs_phi",
          LIMO_FIELD(pose_graph.optimization_problem.loop_closure_dcs_phi)},
    Entry{"pose_graph.optimization_problem.acceleration_weight",
          LIMO_FIELD(pg.acceleration_weight)},
    Entry{"pose_graph.optimization_problem.rotation_weight", LIMO_FIELD(pg.rotation_weight)},
    Entry{"pose_graph.optimization_problem.local_slam_pose_translation_weight",
          LIMO_FIELD(pose_graph.optimization_problem.local_slam_pose_translation_weight)},
    Entry{"pose_graph.optimization_problem.local_slam_pose_rotation_weight",
          LIMO_FIELD(pose_graph.optimization_problem.local_slam_pose_rotation_weight)},
    Entry{"pose_graph.optimization_problem.odometry_translation_weight",
          LIMO_FIELD(pose_graph.optimization_problem.odometry_translation_weight)},
    Entry{"pose_graph.optimization_problem.odometry_rotation_weight",
          LIMO_FIELD(pose_graph.optimization_problem.odometry_rotation_weight)},
    Entry{"pose_graph.optimization_problem.fixed_frame_pose_translation_weight",
          LIMO_FIELD(pg.fixed_frame_pose_translation_weight)},
    Entry{"pose_graph.optimization_problem.fixed_frame_pose_rotation_weight",
          LIMO_FIELD(pg.fixed_frame_pose_rotation_weight)},
    Entry{"pose_graph.optimization_problem.fixed_frame_pose_use_tolerant_loss",
          LIMO_FIELD(pg.fixed_frame_pose_use_tolerant_loss)},
    Entry{"pose_graph.optimization_problem.fixed_frame_pose_tolerant_loss_param_a",
          LIMO_FIELD(pg.fixed_frame_pose_tolerant_loss_param_a)},
    Entry{"pose_graph.optimization_problem.fixed_frame_pose_tolerant_loss_param_b",
          LIMO_FIELD(pg.fixed_frame_pose_tolerant_loss_param_b)},
    Entry{"pose_graph.optimization_problem.log_solver_summary", LIMO_FIELD(pg.log_solver_summary)},
    Entry{"pose_graph.optimization_problem.use_online_imu_extrinsics_in_3d",
          LIMO_FIELD(pg.use_online_imu_extrinsics_in_3d)},
    Entry{"pose_graph.optimization_problem.fix_z_in_3d", LIMO_FIELD(pg.fix_z_in_3d)},
    Entry{"pose_graph.optimization_problem.ceres_solver_options.use_nonmonotonic_steps",
          LIMO_FIELD(pg.use_nonmonotonic_steps)},
    Entry{"pose_graph.optimization_problem.ceres_solver_options.max_num_iterations",
          LIMO_FIELD(pose_graph.optimization_problem.max_num_iterations)},
    Entry{"pose_graph.optimization_problem.ceres_solver_options.num_threads",
          LIMO_FIELD(pg.num_threads)},
    Entry{"pose_graph.max_num_final_iterations", LIMO_FIELD(pose_graph.max_num_final_iterations)},
    Entry{"pose_graph.global_sampling_ratio", LIMO_FIELD(pg.global_sampling_ratio)},
    Entry{"pose_graph.log_residual_histograms", LIMO_FIELD(pg.log_residual_histograms)},
    Entry{"pose_graph.global_constraint_search_after_n_seconds",
          LIMO_FIELD(pg.global_constraint_search_after_n_seconds)},
    Entry{"pose_graph.max_num_nodes", LIMO_FIELD(pose_graph.max_num_nodes)},
    Entry{"pose_graph.max_num_submaps", LIMO_FIELD(pose_graph.max_num_submaps)},
    Entry{"pose_graph.max_points_per_node", LIMO_FIELD(pose_graph.max_points_per_node)},
    Entry{"pose_graph.max_num_constraints", LIMO_FIELD(pose_graph.max_num_constraints)},
    Entry{"pose_graph.max_pending_finished_submaps",
          LIMO_FIELD(pose_graph.max_pending_finished_submaps)},
};

#undef LIMO_FIELD

// Cartographer tables that exist there but are not implemented here.
struct Unsupported {
  std::string_view path;
  std::string_view reason;
};
constexpr std::array kUnsupported = {
    Unsupported{"trajectory_builder_2d.pose_extrapolator.imu_based",
                "not supported (2D has only the constant_velocity extrapolator)"},
    Unsupported{"trajectory_builder_2d.submaps.range_data_inserter.tsdf_range_data_inserter",
                "not supported (only PROBABILITY_GRID_INSERTER_2D)"},
    Unsupported{"pose_graph.overlapping_submaps_trimmer_2d",
                "not supported (submaps are not trimmed here)"},
};

// Cartographer tables accepted with any content and not read: they configure 3D only.
constexpr std::array<std::string_view, 2> kSkippedTables = {
    "pose_graph.constraint_builder.fast_correlative_scan_matcher_3d",
    "pose_graph.constraint_builder.ceres_scan_matcher_3d",
};

const Entry* FindEntry(std::string_view path) {
  for (const Entry& e : kEntries) {
    if (e.path == path) return &e;
  }
  return nullptr;
}

bool IsTable(std::string_view path) {
  for (const Entry& e : kEntries) {
    if (e.path.size() > path.size() && e.path.starts_with(path) && e.path[path.size()] == '.') {
      return true;
    }
  }
  return false;
}

struct Located {
  uint32_t line = 0;
  uint32_t column = 0;
  std::string text;
};

struct Applied {
  const Entry* entry = nullptr;
  uint32_t line = 0;
  uint32_t column = 0;
  std::string key;  // full dotted key
};

bool Earlier(uint32_t line_a, uint32_t column_a, uint32_t line_b, uint32_t column_b) {
  return line_a != line_b ? line_a < line_b : column_a < column_b;
}

class Reader {
 public:
  Reader(std::string_view source, Settings* settings) : source_(source), settings_(settings) {}

  void ReadRoot(const toml::table& root, std::span<const std::string_view> reserved_tables) {
    for (auto&& [key, node] : root) {
      const std::string_view name = key.str();
      if (name == kLocalTable || name == kPoseGraphTable) {
        if (const toml::table* table = node.as_table()) {
          ReadTable(*table, std::string(name));
        } else {
          Error(key.source(), std::string(name),
                "expected a table, got " + std::string(TomlTypeName(node.type())));
        }
      } else if (std::find(reserved_tables.begin(), reserved_tables.end(), name) ==
                 reserved_tables.end()) {
        Error(key.source(), Quoted(name),
              node.is_table()
                  ? "unknown table (only [trajectory_builder_2d] and [pose_graph] are read here)"
                  : "unknown key");
      }
    }
  }

  // Sorted by place in the file.
  std::vector<Located>& errors() {
    std::stable_sort(errors_.begin(), errors_.end(), [](const Located& a, const Located& b) {
      return Earlier(a.line, a.column, b.line, b.column);
    });
    return errors_;
  }
  std::vector<Applied>& applied() {
    std::stable_sort(applied_.begin(), applied_.end(), [](const Applied& a, const Applied& b) {
      return Earlier(a.line, a.column, b.line, b.column);
    });
    return applied_;
  }

  void Error(const toml::source_region& where, const std::string& key, std::string_view what) {
    errors_.push_back({where.begin.line, where.begin.column,
                       std::string(source_) + ":" + std::to_string(where.begin.line) + ":" +
                           std::to_string(where.begin.column) + ": " + key + ": " +
                           std::string(what)});
  }

 private:
  static std::string Quoted(std::string_view name) {
    if (IsBareTomlKey(name)) return std::string(name);
    std::string quoted(1, '"');  // appended, not '"' + name (GCC 12's -Wrestrict misfires)
    quoted += name;
    quoted += '"';
    return quoted;
  }

  void ReadTable(const toml::table& table, const std::string& path) {
    for (auto&& [key, node] : table) {
      const std::string_view name = key.str();
      const std::string full = path + "." + Quoted(name);
      const Entry* entry = IsBareTomlKey(name) ? FindEntry(full) : nullptr;
      const bool skipped =
          IsBareTomlKey(name) &&
          std::find(kSkippedTables.begin(), kSkippedTables.end(), full) != kSkippedTables.end();
      if (entry != nullptr) {
        Apply(*entry, node, full, key.source());
      } else if (skipped || (IsBareTomlKey(name) && IsTable(full))) {
        if (const toml::table* sub = node.as_table()) {
          if (!skipped) ReadTable(*sub, full);
        } else {
          Error(key.source(), full,
                "expected a table, got " + std::string(TomlTypeName(node.type())));
        }
      } else {
        std::string_view what = "unknown key";
        for (const Unsupported& u : kUnsupported) {
          if (u.path == full) what = u.reason;
        }
        Error(key.source(), full, what);
      }
    }
  }

  void Apply(const Entry& entry, const toml::node& node, const std::string& full,
             const toml::source_region& key_source) {
    const toml::source_region& where = node.source();
    const std::string got = "got " + std::string(TomlTypeName(node.type()));
    std::visit(
        [&](auto target) {
          using T = decltype(target);
          if constexpr (std::is_same_v<T, bool& (*)(Settings&)>) {
            if (const auto* v = node.as_boolean()) {
              target(*settings_) = v->get();
            } else {
              return Error(where, full, "expected a boolean (true or false), " + got);
            }
          } else if constexpr (std::is_same_v<T, double& (*)(Settings&)> ||
                               std::is_same_v<T, float& (*)(Settings&)>) {
            double value = 0.0;
            if (const auto* i = node.as_integer()) {
              value = static_cast<double>(i->get());
            } else if (const auto* f = node.as_floating_point()) {
              value = f->get();
            } else {
              return Error(where, full, "expected a number, " + got);
            }
            if constexpr (std::is_same_v<T, float& (*)(Settings&)>) {
              if (std::isfinite(value) && std::fabs(value) > FLT_MAX) {
                return Error(where, full, "out of the range of a 32-bit float");
              }
              target(*settings_) = static_cast<float>(value);
            } else {
              target(*settings_) = value;
            }
          } else if constexpr (std::is_same_v<T, int& (*)(Settings&)>) {
            const auto* i = node.as_integer();
            if (i == nullptr) {
              return Error(where, full, "expected an integer, " + got);
            }
            if (i->get() < std::numeric_limits<int>::min() ||
                i->get() > std::numeric_limits<int>::max()) {
              return Error(where, full,
                           std::to_string(i->get()) + " is out of the range of a 32-bit integer");
            }
            target(*settings_) = static_cast<int>(i->get());
          } else if constexpr (std::is_same_v<T, core::ScanMatchSolver& (*)(Settings&)>) {
            const auto* s = node.as_string();
            if (s == nullptr) {
              return Error(where, full, "expected a string, " + got);
            }
            const std::optional<core::ScanMatchSolver> solver =
                core::ParseScanMatchSolver(s->get());
            if (!solver) {
              return Error(
                  where, full,
                  "unknown solver \"" + s->get() + "\" (expected \"static_lm\" or \"ceres\")");
            }
            target(*settings_) = *solver;
          } else if constexpr (std::is_same_v<T, core::LoopClosureKernel2D& (*)(Settings&)>) {
            const auto* s = node.as_string();
            if (s == nullptr) {
              return Error(where, full, "expected a string, " + got);
            }
            const std::optional<core::LoopClosureKernel2D> kernel =
                core::ParseLoopClosureKernel2D(s->get());
            if (!kernel) {
              return Error(where, full,
                           "unknown kernel \"" + s->get() + "\" (expected \"huber\" or \"dcs\")");
            }
            target(*settings_) = *kernel;
          } else {
            static_assert(std::is_same_v<T, FixedString>);
            const auto* s = node.as_string();
            if (s == nullptr) {
              return Error(where, full, "expected a string, " + got);
            }
            if (s->get() != target.value) {
              return Error(where, full,
                           "\"" + s->get() + "\" is not supported (only \"" +
                               std::string(target.value) + "\")");
            }
          }
          applied_.push_back({&entry, key_source.begin.line, key_source.begin.column, full});
        },
        entry.target);
  }

  const std::string_view source_;
  Settings* const settings_;
  std::vector<Located> errors_;
  std::vector<Applied> applied_;
};

// Sets the field of `entry` in *settings back to its default.
void Revert(const Entry& entry, Settings* settings) {
  std::visit(
      [&](auto target) {
        if constexpr (!std::is_same_v<decltype(target), FixedString>) {
          Settings defaults;
          target(*settings) = target(defaults);
        }
      },
      entry.target);
}

bool ParseImpl(std::string_view toml_text, std::string_view source_name, SlamOptions* options,
               std::string* error, std::span<const std::string_view> reserved_tables) {
  // toml++ recurses per key part and nesting level: refuse deep text before it sees it.
  if (!CheckTomlLimits(toml_text, source_name, error)) return false;
  toml::table root;
  try {
    root = toml::parse(toml_text, source_name);
  } catch (const toml::parse_error& e) {
    *error = TomlParseErrorMessage(source_name, static_cast<int>(e.source().begin.line),
                                   static_cast<int>(e.source().begin.column), e.description());
    return false;
  }

  Settings settings;
  Reader reader(source_name, &settings);
  reader.ReadRoot(root, reserved_tables);
  if (!reader.errors().empty()) {
    error->clear();
    for (const Located& e : reader.errors()) {
      if (!error->empty()) *error += "\n";
      *error += e.text;
    }
    return false;
  }

  const std::string message = Validate(settings);
  if (!message.empty()) {
    // Name the first key (in file order) whose value takes part: putting it back to its
    // default changes the verdict.
    for (const Applied& a : reader.applied()) {
      Settings trial = settings;
      Revert(*a.entry, &trial);
      if (Validate(trial) != message) {
        *error = std::string(source_name) + ":" + std::to_string(a.line) + ":" +
                 std::to_string(a.column) + ": " + a.key + ": " + message;
        return false;
      }
    }
    *error = std::string(source_name) + ": " + message;
    return false;
  }
  options->local = settings.slam;
  options->pose_graph = settings.pose_graph;
  return true;
}

}  // namespace

bool ParseSlamOptions(std::string_view toml_text, std::string_view source_name,
                      SlamOptions* options, std::string* error,
                      std::span<const std::string_view> reserved_tables) {
  try {
    return ParseImpl(toml_text, source_name, options, error, reserved_tables);
  } catch (const std::exception& e) {
    *error = std::string(source_name) + ": " + e.what();
  } catch (...) {
    *error = std::string(source_name) + ": unexpected failure while reading the config";
  }
  return false;
}

bool ParseLocalSlamOptions(std::string_view toml_text, std::string_view source_name,
                           core::LocalSlamOptions2D* options, std::string* error,
                           std::span<const std::string_view> reserved_tables) {
  SlamOptions both;
  if (!ParseSlamOptions(toml_text, source_name, &both, error, reserved_tables)) return false;
  *options = both.local;
  return true;
}

namespace {

struct FdCloser {
  int fd;
  ~FdCloser() { close(fd); }
};

}  // namespace

std::string TomlParseErrorMessage(std::string_view source_name, int line, int column,
                                  std::string_view description) {
  std::string out =
      std::string(source_name) + ":" + std::to_string(line) + ":" + std::to_string(column) + ": ";
  for (const char c : description) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '\n') {
      out += "\\n";
    } else if (c == '\r') {
      out += "\\r";
    } else if (c == '\t') {
      out += "\\t";
    } else if (u < 0x20 || u == 0x7f) {
      char hex[8];
      std::snprintf(hex, sizeof(hex), "\\x%02x", u);
      out += hex;
    } else {
      out += c;
    }
  }
  return out;
}

bool ReadConfigFile(const std::string& path, std::string* text, std::string* error) {
  try {
    // O_NONBLOCK: a FIFO opens at once instead of waiting for a writer; fstat then refuses it.
    const int fd = open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
      *error = path + ": cannot open: " + std::strerror(errno);
      return false;
    }
    const FdCloser closer{fd};
    struct stat st {};
    if (fstat(fd, &st) != 0) {
      *error = path + ": cannot stat: " + std::strerror(errno);
      return false;
    }
    if (S_ISDIR(st.st_mode)) {
      *error = path + ": is a directory, not a config file";
      return false;
    }
    if (!S_ISREG(st.st_mode)) {
      *error = path + " is not a regular file (" + FileTypeName(st.st_mode) +
               "); expected a config file";
      return false;
    }
    if (static_cast<uint64_t>(st.st_size) > kMaxConfigBytes) {
      *error =
          path + ": larger than " + std::to_string(kMaxConfigBytes) + " bytes; not a config file";
      return false;
    }
    text->clear();
    char buffer[4096];
    for (;;) {
      const ssize_t n = read(fd, buffer, sizeof(buffer));
      if (n < 0) {
        if (errno == EINTR) continue;
        *error = path + ": read error: " + std::strerror(errno);
        return false;
      }
      if (n == 0) break;
      text->append(buffer, static_cast<std::size_t>(n));
      if (text->size() > kMaxConfigBytes) {  // the file grew while read
        *error =
            path + ": larger than " + std::to_string(kMaxConfigBytes) + " bytes; not a config file";
        return false;
      }
    }
    return true;
  } catch (const std::exception& e) {
    *error = path + ": " + e.what();
  } catch (...) {
    *error = path + ": unexpected failure while reading the config";
  }
  return false;
}

bool LoadSlamOptions(const std::string& path, SlamOptions* options, std::string* error,
                     std::span<const std::string_view> reserved_tables) {
  std::string text;
  return ReadConfigFile(path, &text, error) &&
         ParseSlamOptions(text, path, options, error, reserved_tables);
}

bool LoadLocalSlamOptions(const std::string& path, core::LocalSlamOptions2D* options,
                          std::string* error, std::span<const std::string_view> reserved_tables) {
  std::string text;
  return ReadConfigFile(path, &text, error) &&
         ParseLocalSlamOptions(text, path, options, error, reserved_tables);
}

}  // namespace app
