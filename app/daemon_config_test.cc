// app::ParseDaemonConfig / LoadDaemonConfig / FormatDaemonConfig: the shipped configs, every
// key on its own, the round trip, and every kind of error.

#include "app/daemon_config.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <toml++/toml.h>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <string>
#include <vector>

#include "app/slam_config.h"
#include "core/local_slam_2d.h"
#include "core/scan_matcher_2d.h"

namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::IsEmpty;
using ::testing::MatchesRegex;
using ::testing::StartsWith;

using app::DaemonConfig;

const std::string kConfigDir = std::string(LIMO_SOURCE_DIR) + "/config";
const std::string kShippedPath = kConfigDir + "/limo-mapper.toml";
const std::string kSimRobotPath = kConfigDir + "/sim-robot.toml";
const std::string kApartment =
    std::filesystem::path(kConfigDir + "/worlds/apartment.world").lexically_normal().string();

// The dotted names of the fields that differ, written out field by field (independently of
// the parser's schema). source_text and source_path are not compared.
std::vector<std::string> Differences(const DaemonConfig& a, const DaemonConfig& b) {
  std::vector<std::string> out;
  const auto check = [&out](bool differs, const char* name) {
    if (differs) out.emplace_back(name);
  };
#define LIMO_DIFF(field, name) check(!(a.field == b.field), name)
  LIMO_DIFF(lidar.source, "lidar.source");
  LIMO_DIFF(lidar.device, "lidar.device");
  LIMO_DIFF(lidar.baud, "lidar.baud");
  LIMO_DIFF(lidar.frequency_hz, "lidar.frequency_hz");
  LIMO_DIFF(lidar.watchdog_s, "lidar.watchdog_s");
  LIMO_DIFF(lidar.queue_capacity, "lidar.queue_capacity");
  LIMO_DIFF(chassis.enabled, "chassis.enabled");
  LIMO_DIFF(chassis.source, "chassis.source");
  LIMO_DIFF(chassis.transport, "chassis.transport");
  LIMO_DIFF(chassis.device, "chassis.device");
  LIMO_DIFF(chassis.baud, "chassis.baud");
  LIMO_DIFF(chassis.interface, "chassis.interface");
  LIMO_DIFF(chassis.deadman_s, "chassis.deadman_s");
  LIMO_DIFF(chassis.max_linear_mps, "chassis.max_linear_mps");
  LIMO_DIFF(chassis.max_angular_radps, "chassis.max_angular_radps");
  LIMO_DIFF(chassis.silence_s, "chassis.silence_s");
  LIMO_DIFF(gpio.enabled, "gpio.enabled");
  LIMO_DIFF(gpio.chip, "gpio.chip");
  LIMO_DIFF(gpio.status_led_line, "gpio.status_led_line");
  LIMO_DIFF(gpio.status_led_active_low, "gpio.status_led_active_low");
  LIMO_DIFF(gpio.save_button_line, "gpio.save_button_line");
  LIMO_DIFF(gpio.save_button_active_low, "gpio.save_button_active_low");
  LIMO_DIFF(gpio.lidar_power_line, "gpio.lidar_power_line");
  LIMO_DIFF(gpio.lidar_power_active_low, "gpio.lidar_power_active_low");
  LIMO_DIFF(output.directory, "output.directory");
  LIMO_DIFF(output.map_save_period_s, "output.map_save_period_s");
  LIMO_DIFF(output.png, "output.png");
  LIMO_DIFF(output.record, "output.record");
  LIMO_DIFF(output.record_max_file_mib, "output.record_max_file_mib");
  LIMO_DIFF(output.max_trajectory_poses, "output.max_trajectory_poses");
  LIMO_DIFF(output.keep_maps, "output.keep_maps");
  LIMO_DIFF(output.new_map_min_interval_s, "output.new_map_min_interval_s");
  LIMO_DIFF(control.socket_path, "control.socket_path");
  LIMO_DIFF(control.group, "control.group");
  LIMO_DIFF(control.max_clients, "control.max_clients");
  LIMO_DIFF(control.idle_timeout_s, "control.idle_timeout_s");
  LIMO_DIFF(realtime.slam_priority, "realtime.slam_priority");
  LIMO_DIFF(realtime.lidar_priority, "realtime.lidar_priority");
  LIMO_DIFF(realtime.chassis_priority, "realtime.chassis_priority");
  LIMO_DIFF(realtime.lock_memory, "realtime.lock_memory");
  LIMO_DIFF(realtime.memory_budget_mib, "realtime.memory_budget_mib");
  LIMO_DIFF(sim.world, "sim.world");
  LIMO_DIFF(sim.seed, "sim.seed");
  LIMO_DIFF(sim.lidar_range_noise_m, "sim.lidar_range_noise_m");
  LIMO_DIFF(sim.wheel_slip, "sim.wheel_slip");
  LIMO_DIFF(sim.angular_slip, "sim.angular_slip");
#define LIMO_SLAM(field) LIMO_DIFF(slam.field, "slam." #field)
  LIMO_SLAM(use_imu_data);
  LIMO_SLAM(min_range);
  LIMO_SLAM(max_range);
  LIMO_SLAM(missing_data_ray_length);
  LIMO_SLAM(voxel_filter_size);
  LIMO_SLAM(adaptive_voxel_filter.max_length);
  LIMO_SLAM(adaptive_voxel_filter.min_num_points);
  LIMO_SLAM(adaptive_voxel_filter.max_range);
  LIMO_SLAM(use_online_correlative_scan_matching);
  LIMO_SLAM(real_time_correlative_scan_matcher.linear_search_window);
  LIMO_SLAM(real_time_correlative_scan_matcher.angular_search_window);
  LIMO_SLAM(real_time_correlative_scan_matcher.translation_delta_cost_weight);
  LIMO_SLAM(real_time_correlative_scan_matcher.rotation_delta_cost_weight);
  LIMO_SLAM(ceres_scan_matcher.occupied_space_weight);
  LIMO_SLAM(ceres_scan_matcher.translation_weight);
  LIMO_SLAM(ceres_scan_matcher.rotation_weight);
  LIMO_SLAM(ceres_scan_matcher.ceres_solver_options.use_nonmonotonic_steps);
  LIMO_SLAM(ceres_scan_matcher.ceres_solver_options.max_num_iterations);
  LIMO_SLAM(ceres_scan_matcher.ceres_solver_options.num_threads);
  LIMO_SLAM(ceres_scan_matcher.solver);
  LIMO_SLAM(unknown_cost_follows_free_space);
  LIMO_SLAM(motion_filter.max_time_seconds);
  LIMO_SLAM(motion_filter.max_distance_meters);
  LIMO_SLAM(motion_filter.max_angle_radians);
  LIMO_SLAM(pose_extrapolator.constant_velocity.imu_gravity_time_constant);
  LIMO_SLAM(pose_extrapolator.constant_velocity.pose_queue_duration);
  LIMO_SLAM(pose_extrapolator.integrate_odometry);
  LIMO_SLAM(pose_extrapolator.estimate_odometry_scale);
  LIMO_SLAM(submaps.num_range_data);
  LIMO_SLAM(submaps.grid_options_2d.resolution);
  LIMO_SLAM(submaps.grid_options_2d.num_x_cells);
  LIMO_SLAM(submaps.grid_options_2d.num_y_cells);
  LIMO_SLAM(submaps.range_data_inserter.insert_free_space);
  LIMO_SLAM(submaps.range_data_inserter.hit_probability);
  LIMO_SLAM(submaps.range_data_inserter.miss_probability);
  LIMO_SLAM(submaps.max_num_finished_submaps);
  LIMO_SLAM(laser_mounting.x);
  LIMO_SLAM(laser_mounting.y);
  LIMO_SLAM(laser_mounting.yaw);
  LIMO_SLAM(use_odometry);
#undef LIMO_SLAM
#define LIMO_GRAPH(field) LIMO_DIFF(pose_graph.field, "pose_graph." #field)
  LIMO_GRAPH(enabled);
  LIMO_GRAPH(optimize_every_n_nodes);
  LIMO_GRAPH(constraint_builder.sampling_ratio);
  LIMO_GRAPH(constraint_builder.max_constraint_distance);
  LIMO_GRAPH(constraint_builder.min_score);
  LIMO_GRAPH(constraint_builder.min_translation_information_ratio);
  LIMO_GRAPH(constraint_builder.weigh_loop_closures_by_information);
  LIMO_GRAPH(constraint_builder.linear_search_window_growth);
  LIMO_GRAPH(constraint_builder.angular_search_window_growth);
  LIMO_GRAPH(constraint_builder.max_linear_search_window);
  LIMO_GRAPH(constraint_builder.max_angular_search_window);
  LIMO_GRAPH(constraint_builder.loop_closure_translation_weight);
  LIMO_GRAPH(constraint_builder.loop_closure_rotation_weight);
  LIMO_GRAPH(constraint_builder.fast_correlative_scan_matcher.linear_search_window);
  LIMO_GRAPH(constraint_builder.fast_correlative_scan_matcher.angular_search_window);
  LIMO_GRAPH(constraint_builder.fast_correlative_scan_matcher.branch_and_bound_depth);
  LIMO_GRAPH(constraint_builder.ceres_scan_matcher.occupied_space_weight);
  LIMO_GRAPH(constraint_builder.ceres_scan_matcher.translation_weight);
  LIMO_GRAPH(constraint_builder.ceres_scan_matcher.rotation_weight);
  LIMO_GRAPH(constraint_builder.ceres_scan_matcher.ceres_solver_options.use_nonmonotonic_steps);
  LIMO_GRAPH(constraint_builder.ceres_scan_matcher.ceres_solver_options.max_num_iterations);
  LIMO_GRAPH(constraint_builder.ceres_scan_matcher.ceres_solver_options.num_threads);
  LIMO_GRAPH(constraint_builder.ceres_scan_matcher.solver);
  LIMO_GRAPH(matcher_translation_weight);
  LIMO_GRAPH(matcher_rotation_weight);
  LIMO_GRAPH(optimization_problem.huber_scale);
  LIMO_GRAPH(optimization_problem.loop_closure_robust_kernel);
  LIMO_GRAPH(optimization_problem.loop_closure_dcs_phi);
  LIMO_GRAPH(optimization_problem.local_slam_pose_translation_weight);
  LIMO_GRAPH(optimization_problem.local_slam_pose_rotation_weight);
  LIMO_GRAPH(optimization_problem.odometry_translation_weight);
  LIMO_GRAPH(optimization_problem.odometry_rotation_weight);
  LIMO_GRAPH(optimization_problem.max_num_iterations);
  LIMO_GRAPH(max_num_final_iterations);
  LIMO_GRAPH(max_num_nodes);
  LIMO_GRAPH(max_num_submaps);
  LIMO_GRAPH(max_points_per_node);
  LIMO_GRAPH(max_num_constraints);
  LIMO_GRAPH(max_pending_finished_submaps);
#undef LIMO_GRAPH
#undef LIMO_DIFF
  return out;
}

// A daemon key set to a value that is not its default, and the change it must make.
struct FieldRow {
  const char* table;
  const char* key;
  const char* value;
  std::function<void(DaemonConfig&)> expect;
};

const std::vector<FieldRow>& FieldRows() {
  using app::ChassisTransport;
  using app::DeviceSource;
  static const std::vector<FieldRow> rows = {
      {"lidar", "device", "\"/dev/ttyUSB1\"",
       [](DaemonConfig& c) { c.lidar.device = "/dev/ttyUSB1"; }},
      {"lidar", "baud", "230400", [](DaemonConfig&) {}},  // the only value: no change
      {"lidar", "frequency_hz", "7.5", [](DaemonConfig& c) { c.lidar.frequency_hz = 7.5; }},
      {"lidar", "watchdog_s", "2", [](DaemonConfig& c) { c.lidar.watchdog_s = 2.0; }},
      {"lidar", "queue_capacity", "16", [](DaemonConfig& c) { c.lidar.queue_capacity = 16; }},
      {"chassis", "enabled", "false", [](DaemonConfig& c) { c.chassis.enabled = false; }},
      {"chassis", "transport", "\"socketcan\"",
       [](DaemonConfig& c) { c.chassis.transport = ChassisTransport::kSocketCan; }},
      {"chassis", "device", "\"/dev/ttyTHS1\"",
       [](DaemonConfig& c) { c.chassis.device = "/dev/ttyTHS1"; }},
      {"chassis", "baud", "115200", [](DaemonConfig& c) { c.chassis.baud = 115200; }},
      {"chassis", "interface", "\"vcan0\"", [](DaemonConfig& c) { c.chassis.interface = "vcan0"; }},
      {"chassis", "deadman_s", "0.5", [](DaemonConfig& c) { c.chassis.deadman_s = 0.5; }},
      {"chassis", "max_linear_mps", "0.4", [](DaemonConfig& c) { c.chassis.max_linear_mps = 0.4; }},
      {"chassis", "max_angular_radps", "1",
       [](DaemonConfig& c) { c.chassis.max_angular_radps = 1; }},
      {"chassis", "silence_s", "1.5", [](DaemonConfig& c) { c.chassis.silence_s = 1.5; }},
      {"gpio", "enabled", "true\nstatus_led_line = 2",
       [](DaemonConfig& c) {
         c.gpio.enabled = true;
         c.gpio.status_led_line = 2;
       }},
      {"gpio", "chip", "\"/dev/gpiochip1\"",
       [](DaemonConfig& c) { c.gpio.chip = "/dev/gpiochip1"; }},
      {"gpio", "status_led_line", "17", [](DaemonConfig& c) { c.gpio.status_led_line = 17; }},
      {"gpio", "status_led_active_low", "true",
       [](DaemonConfig& c) { c.gpio.status_led_active_low = true; }},
      {"gpio", "save_button_line", "0", [](DaemonConfig& c) { c.gpio.save_button_line = 0; }},
      {"gpio", "save_button_active_low", "false",
       [](DaemonConfig& c) { c.gpio.save_button_active_low = false; }},
      {"gpio", "lidar_power_line", "511", [](DaemonConfig& c) { c.gpio.lidar_power_line = 511; }},
      {"gpio", "lidar_power_active_low", "true",
       [](DaemonConfig& c) { c.gpio.lidar_power_active_low = true; }},
      {"output", "directory", "\"maps\"", [](DaemonConfig& c) { c.output.directory = "maps"; }},
      {"output", "map_save_period_s", "0", [](DaemonConfig& c) { c.output.map_save_period_s = 0; }},
      {"output", "png", "false", [](DaemonConfig& c) { c.output.png = false; }},
      {"output", "record", "true", [](DaemonConfig& c) { c.output.record = true; }},
      {"output", "record_max_file_mib", "4096",
       [](DaemonConfig& c) { c.output.record_max_file_mib = 4096; }},
      {"output", "max_trajectory_poses", "1000",
       [](DaemonConfig& c) { c.output.max_trajectory_poses = 1000; }},
      {"control", "socket_path", "\"/tmp/limo.sock\"",
       [](DaemonConfig& c) { c.control.socket_path = "/tmp/limo.sock"; }},
      {"output", "keep_maps", "3", [](DaemonConfig& c) { c.output.keep_maps = 3; }},
      {"output", "new_map_min_interval_s", "0",
       [](DaemonConfig& c) { c.output.new_map_min_interval_s = 0; }},
      {"control", "group", "\"limo-mapper\"",
       [](DaemonConfig& c) { c.control.group = "limo-mapper"; }},
      {"control", "max_clients", "2", [](DaemonConfig& c) { c.control.max_clients = 2; }},
      {"control", "idle_timeout_s", "1.5", [](DaemonConfig& c) { c.control.idle_timeout_s = 1.5; }},
      {"realtime", "slam_priority", "50", [](DaemonConfig& c) { c.realtime.slam_priority = 50; }},
      {"realtime", "lidar_priority", "99", [](DaemonConfig& c) { c.realtime.lidar_priority = 99; }},
      {"realtime", "chassis_priority", "1",
       [](DaemonConfig& c) { c.realtime.chassis_priority = 1; }},
      {"realtime", "lock_memory", "true", [](DaemonConfig& c) { c.realtime.lock_memory = true; }},
      {"realtime", "memory_budget_mib", "128.5",
       [](DaemonConfig& c) { c.realtime.memory_budget_mib = 128.5; }},
      {"sim", "world", "\"worlds/apartment.world\"",
       [](DaemonConfig& c) { c.sim.world = kApartment; }},
      {"sim", "seed", "9223372036854775807",
       [](DaemonConfig& c) { c.sim.seed = 9223372036854775807ull; }},
      {"sim", "lidar_range_noise_m", "0", [](DaemonConfig& c) { c.sim.lidar_range_noise_m = 0; }},
      {"sim", "wheel_slip", "0.5", [](DaemonConfig& c) { c.sim.wheel_slip = 0.5; }},
      {"sim", "angular_slip", "0.1", [](DaemonConfig& c) { c.sim.angular_slip = 0.1; }},
      // The two device sources, each with the world it needs.
      {"lidar", "source", "\"simulated\"\n[sim]\nworld = \"worlds/apartment.world\"",
       [](DaemonConfig& c) {
         c.lidar.source = DeviceSource::kSimulated;
         c.sim.world = kApartment;
       }},
      {"chassis", "source", "\"simulated\"\n[sim]\nworld = \"worlds/apartment.world\"",
       [](DaemonConfig& c) {
         c.chassis.source = DeviceSource::kSimulated;
         c.sim.world = kApartment;
       }},
  };
  return rows;
}

struct Parsed {
  bool ok = false;
  DaemonConfig config;
  std::string error;
};

Parsed Parse(const std::string& text, const std::string& base_dir = kConfigDir) {
  Parsed p;
  p.ok = app::ParseDaemonConfig(text, "test.toml", base_dir, &p.config, &p.error);
  return p;
}

// The error for a text that must fail; "" (and a test failure) when it parses.
std::string ErrorOf(const std::string& text) {
  const Parsed p = Parse(text);
  EXPECT_FALSE(p.ok) << text;
  return p.error;
}

// Every field different from its default (and valid).
DaemonConfig AllChanged() {
  DaemonConfig c;
  c.lidar = {app::DeviceSource::kSimulated, "/dev/ttyUSB7", 230400, 11.5, 0.3, 3};
  c.chassis = {false,
               app::DeviceSource::kSimulated,
               app::ChassisTransport::kSocketCan,
               "/dev/ttyS\"quoted\"\\",
               230400,
               "can1",
               1.25,
               0.1,
               0.7,
               9.5};
  c.gpio = {true, "gpiochip2", 3, true, 4, false, 5, true};
  c.output = {"/srv/maps with spaces", 1.0, false, true, 1.0, 123456, 7, 30.0};
  c.control = {"relative/ctl.sock", "dialout", 3, 2.5};
  c.realtime = {10, 20, 30, true, 100.0};
  c.sim = {kApartment, 123456789012345ull, 0.1, 0.0, 0.25};
  core::LocalSlamOptions2D& s = c.slam;
  s.use_imu_data = true;
  s.min_range = 0.1;
  s.max_range = 11.9;
  s.missing_data_ray_length = 1.0 / 3.0;
  s.voxel_filter_size = 0.03;
  s.adaptive_voxel_filter = {0.7f, 150, 1.0f / 3.0f};
  s.use_online_correlative_scan_matching = true;
  s.real_time_correlative_scan_matcher = {0.2, 0.5, 1e-3, 2.5};
  s.ceres_scan_matcher.occupied_space_weight = 2.0;
  s.ceres_scan_matcher.translation_weight = 5.5;
  s.ceres_scan_matcher.rotation_weight = 41.0;
  s.ceres_scan_matcher.ceres_solver_options = {true, 12, 2};
  s.ceres_scan_matcher.solver = core::ScanMatchSolver::kCeres;
  s.unknown_cost_follows_free_space = false;
  s.motion_filter = {4.0, 0.1, 0.02};
  s.pose_extrapolator.constant_velocity = {9.0, 0.5};
  s.pose_extrapolator.integrate_odometry = false;
  s.pose_extrapolator.estimate_odometry_scale = false;
  s.submaps.num_range_data = 45;
  s.submaps.grid_options_2d = {0.025, 512, 384};
  s.submaps.range_data_inserter = {0.6, 0.4, false};
  s.submaps.max_num_finished_submaps = 8;
  s.laser_mounting = {0.1, -0.02, 3.0};
  s.use_odometry = false;
  core::PoseGraphOptions2D& g = c.pose_graph;
  g.enabled = false;
  g.optimize_every_n_nodes = 45;
  g.constraint_builder.sampling_ratio = 1.0 / 3.0;
  g.constraint_builder.max_constraint_distance = 12.5;
  g.constraint_builder.min_score = 0.6;
  g.constraint_builder.min_translation_information_ratio = 0.3;
  g.constraint_builder.weigh_loop_closures_by_information = false;
  g.constraint_builder.linear_search_window_growth = 0.04;
  g.constraint_builder.angular_search_window_growth = 0.008;
  g.constraint_builder.max_linear_search_window = 25.0;
  g.constraint_builder.max_angular_search_window = 2.5;
  g.constraint_builder.loop_closure_translation_weight = 2e4;
  g.constraint_builder.loop_closure_rotation_weight = 3e5;
  g.constraint_builder.fast_correlative_scan_matcher = {5.0, 0.3, 6};
  g.constraint_builder.ceres_scan_matcher = {
      15.0, 5.0, 2.0, {false, 12, 2}, core::ScanMatchSolver::kCeres};
  g.matcher_translation_weight = 250.0;
  g.matcher_rotation_weight = 800.0;
  g.optimization_problem = {5.0, 2e5, 3e5, 4e4, 5e4, 25};
  g.optimization_problem.loop_closure_robust_kernel = core::LoopClosureKernel2D::kDcs;
  g.optimization_problem.loop_closure_dcs_phi = 2.5e5;
  g.max_num_final_iterations = 100;
  g.max_num_nodes = 5000;
  g.max_num_submaps = 64;
  g.max_points_per_node = 512;
  g.max_num_constraints = 1000;
  g.max_pending_finished_submaps = 4;
  return c;
}

void CollectKeys(const toml::table& table, const std::string& prefix, std::set<std::string>* out) {
  for (auto&& [key, node] : table) {
    const std::string name = prefix + "." + std::string(key.str());
    if (const toml::table* sub = node.as_table()) {
      CollectKeys(*sub, name, out);
    } else {
      out->insert(name);
    }
  }
}

TEST(DaemonConfigTest, DifferencesSeesEveryField) {
  // A field added to a config struct changes its size: add it to Differences(), FieldRows(),
  // AllChanged(), the schema in daemon_config.cc and config/limo-mapper.toml.
  EXPECT_EQ(sizeof(app::LidarConfig), 72u);
  EXPECT_EQ(sizeof(app::ChassisConfig), 112u);
  EXPECT_EQ(sizeof(app::GpioConfig), 64u);
  EXPECT_EQ(sizeof(app::OutputConfig), 72u);
  EXPECT_EQ(sizeof(app::ControlConfig), 80u);
  EXPECT_EQ(sizeof(app::RealtimeConfig), 24u);
  EXPECT_EQ(sizeof(app::SimConfig), 64u);
  EXPECT_EQ(sizeof(core::LocalSlamOptions2D), 272u);
  EXPECT_EQ(sizeof(core::PoseGraphOptions2D), 256u);
  // And the checker itself sees a change in every field.
  const DaemonConfig all = AllChanged();
  EXPECT_EQ(Differences(all, DaemonConfig{}).size(), 45u + 40u + 39u);  // all but lidar.baud
}

TEST(DaemonConfigTest, ShippedConfigEqualsTheDefaults) {
  DaemonConfig config;
  config.lidar.queue_capacity = 99;  // must be overwritten
  config.slam.max_range = -1.0;
  std::string error;
  ASSERT_TRUE(app::LoadDaemonConfig(kShippedPath, &config, &error)) << error;
  // All but the LIMO's own geometry: its lidar 0.103 m ahead of the chassis centre.
  EXPECT_THAT(Differences(config, DaemonConfig{}), ElementsAre("slam.laser_mounting.x"));
  EXPECT_EQ(config.slam.laser_mounting.x, 0.103);
  EXPECT_EQ(config.source_path, kShippedPath);
  std::ifstream in(kShippedPath);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(config.source_text, text);
}

TEST(DaemonConfigTest, ShippedConfigSetsEveryDaemonKey) {
  std::set<std::string> in_file;
  try {
    const toml::table root = toml::parse_file(kShippedPath);
    for (std::string_view table : app::kDaemonTables) {
      ASSERT_NE(root[table].as_table(), nullptr) << table;
      CollectKeys(*root[table].as_table(), std::string(table), &in_file);
    }
  } catch (const toml::parse_error& e) {
    FAIL() << e.description();
  }
  std::set<std::string> expected;
  for (const FieldRow& row : FieldRows()) {
    expected.insert(std::string(row.table) + "." + row.key);
  }
  EXPECT_EQ(in_file, expected);
}

TEST(DaemonConfigTest, SimRobotConfigParsesAndItsWorldResolves) {
  DaemonConfig config;
  std::string error;
  ASSERT_TRUE(app::LoadDaemonConfig(kSimRobotPath, &config, &error)) << error;
  EXPECT_EQ(config.lidar.source, app::DeviceSource::kSimulated);
  EXPECT_EQ(config.chassis.source, app::DeviceSource::kSimulated);
  EXPECT_TRUE(config.chassis.enabled);
  EXPECT_EQ(config.sim.world, kApartment);
  EXPECT_TRUE(std::filesystem::is_regular_file(config.sim.world));
  EXPECT_EQ(config.output.directory, "out/sim-robot");
  EXPECT_EQ(config.control.socket_path, "out/sim-robot/control.sock");
  // The SLAM values of `limo-mapper demo` (app/demo_sim.cc, DefaultDemoSlamOptions).
  EXPECT_EQ(config.slam.max_range, 12.0);
  EXPECT_EQ(config.slam.min_range, 0.05);
  EXPECT_EQ(config.slam.laser_mounting.x, 0.10);
  EXPECT_EQ(config.slam.laser_mounting.y, 0.0);
  EXPECT_TRUE(config.slam.use_odometry);
  EXPECT_TRUE(config.slam.pose_extrapolator.integrate_odometry);

  // The world is found from any working directory: it is relative to the file's folder.
  const std::filesystem::path cwd = std::filesystem::current_path();
  std::filesystem::current_path("/");
  DaemonConfig again;
  const bool ok = app::LoadDaemonConfig(kSimRobotPath, &again, &error);
  std::filesystem::current_path(cwd);
  ASSERT_TRUE(ok) << error;
  EXPECT_EQ(again.sim.world, kApartment);
}

TEST(DaemonConfigTest, EmptyFileGivesAllDefaults) {
  Parsed p = Parse("");
  ASSERT_TRUE(p.ok) << p.error;
  EXPECT_THAT(Differences(p.config, DaemonConfig{}), IsEmpty());

  std::filesystem::create_directories(LIMO_TEST_TMP_DIR);
  const std::string path = std::string(LIMO_TEST_TMP_DIR) + "/daemon_config_empty.toml";
  std::ofstream(path).close();
  DaemonConfig config;
  config.output.png = false;
  std::string error;
  ASSERT_TRUE(app::LoadDaemonConfig(path, &config, &error)) << error;
  EXPECT_THAT(Differences(config, DaemonConfig{}), IsEmpty());
  EXPECT_EQ(config.source_text, "");
  EXPECT_EQ(config.source_path, path);
}

TEST(DaemonConfigTest, EachKeyChangesExactlyItsField) {
  for (const FieldRow& row : FieldRows()) {
    SCOPED_TRACE(std::string(row.table) + "." + row.key);
    std::string text = "[";  // appended, not "[" + ... (GCC 12's -Wrestrict misfires)
    text += row.table;
    text += "]\n" + std::string(row.key) + " = " + row.value + "\n";
    const Parsed p = Parse(text);
    ASSERT_TRUE(p.ok) << p.error;
    DaemonConfig expected;
    row.expect(expected);
    EXPECT_THAT(Differences(p.config, expected), IsEmpty());
  }
}

TEST(DaemonConfigTest, SlamTableIsReadWithTheDaemonTables) {
  const Parsed p = Parse(
      "[lidar]\nwatchdog_s = 2\n[trajectory_builder_2d]\nmax_range = 12\n"
      "[trajectory_builder_2d.laser_mounting]\nx = 0.1\n[chassis]\nenabled = false\n");
  ASSERT_TRUE(p.ok) << p.error;
  DaemonConfig expected;
  expected.lidar.watchdog_s = 2.0;
  expected.slam.max_range = 12.0;
  expected.slam.laser_mounting.x = 0.1;
  expected.chassis.enabled = false;
  EXPECT_THAT(Differences(p.config, expected), IsEmpty());
}

TEST(DaemonConfigTest, PoseGraphTableIsReadWithTheOthers) {
  const Parsed p = Parse(
      "[pose_graph]\noptimize_every_n_nodes = 30\n[lidar]\nwatchdog_s = 2\n"
      "[pose_graph.constraint_builder]\nmin_score = 0.65\n[trajectory_builder_2d]\n"
      "max_range = 12\n");
  ASSERT_TRUE(p.ok) << p.error;
  DaemonConfig expected;
  expected.lidar.watchdog_s = 2.0;
  expected.slam.max_range = 12.0;
  expected.pose_graph.optimize_every_n_nodes = 30;
  expected.pose_graph.constraint_builder.min_score = 0.65;
  EXPECT_THAT(Differences(p.config, expected), IsEmpty());
  // Its errors are slam_config's, in file order with the daemon's.
  EXPECT_EQ(ErrorOf("[pose_graph]\nmax_num_node = 1\n[lidar]\nbaud = 1\n"
                    "[pose_graph.optimization_problem]\nhuber_scale = \"10\"\n"),
            "test.toml:2:1: pose_graph.max_num_node: unknown key\n"
            "test.toml:4:8: lidar.baud: unsupported baud rate (got 1; expected 230400, the "
            "T-mini Pro's only baud rate)\n"
            "test.toml:6:15: pose_graph.optimization_problem.huber_scale: expected a number, got "
            "a string");
  EXPECT_THAT(ErrorOf("[pose_graph]\nmax_num_submaps = 0\n"),
              StartsWith("test.toml:2:1: pose_graph.max_num_submaps: "));
  // A failure leaves the config untouched.
  DaemonConfig config;
  config.pose_graph.max_num_nodes = 77;
  std::string error;
  EXPECT_FALSE(app::ParseDaemonConfig("[pose_graph]\nmax_num_nodes = 0\n", "test.toml", "/",
                                      &config, &error));
  EXPECT_EQ(config.pose_graph.max_num_nodes, 77);
}

TEST(DaemonConfigTest, FormatRoundTrips) {
  std::vector<DaemonConfig> configs = {DaemonConfig{}, AllChanged()};
  DaemonConfig sim_robot;
  std::string error;
  ASSERT_TRUE(app::LoadDaemonConfig(kSimRobotPath, &sim_robot, &error)) << error;
  configs.push_back(sim_robot);
  for (const DaemonConfig& config : configs) {
    const std::string text = app::FormatDaemonConfig(config);
    SCOPED_TRACE(text);
    // From another folder: the world is written resolved.
    const Parsed p = Parse(text, "/");
    ASSERT_TRUE(p.ok) << p.error;
    EXPECT_THAT(Differences(p.config, config), IsEmpty());
    EXPECT_EQ(app::FormatDaemonConfig(p.config), text);
  }
  // Every key is written: each daemon key of the schema appears in the text.
  const std::string text = app::FormatDaemonConfig(DaemonConfig{});
  for (const FieldRow& row : FieldRows()) {
    EXPECT_THAT(text, HasSubstr("\n" + std::string(row.key) + " = ")) << row.key;
  }
  EXPECT_THAT(text, HasSubstr("[trajectory_builder_2d]\n"));
  EXPECT_THAT(text, HasSubstr("[pose_graph]\n"));
  // And the SLAM part alone goes through slam_config as it is.
  core::LocalSlamOptions2D slam;
  ASSERT_TRUE(
      app::ParseLocalSlamOptions(app::FormatDaemonConfig(AllChanged()), "f.toml", &slam, &error))
      << error;
  DaemonConfig with_slam;
  with_slam.slam = slam;
  DaemonConfig expected;
  expected.slam = AllChanged().slam;
  EXPECT_THAT(Differences(with_slam, expected), IsEmpty());
  // And both SLAM tables through ParseSlamOptions.
  app::SlamOptions both;
  ASSERT_TRUE(app::ParseSlamOptions(app::FormatDaemonConfig(AllChanged()), "f.toml", &both, &error))
      << error;
  with_slam.pose_graph = both.pose_graph;
  expected.pose_graph = AllChanged().pose_graph;
  EXPECT_THAT(Differences(with_slam, expected), IsEmpty());
}

TEST(DaemonConfigTest, UnknownKeyNamesTheKeyAndWhatIsAccepted) {
  EXPECT_EQ(ErrorOf("[lidar]\nbaud = 230400\nbaudrate = 230400\n"),
            "test.toml:3:1: lidar.baudrate: unknown key (got baudrate; expected one of source, "
            "device, baud, frequency_hz, watchdog_s, queue_capacity)");
  EXPECT_EQ(ErrorOf("\n[control]\n\"socket path\" = \"/tmp/x\"\n"),
            "test.toml:3:1: control.\"socket path\": unknown key (got \"socket path\"; expected "
            "one of socket_path, group, max_clients, idle_timeout_s)");
  EXPECT_THAT(ErrorOf("device = \"/dev/ttyUSB0\"\n"),
              StartsWith("test.toml:1:1: device: unknown key (got device = \"/dev/ttyUSB0\" at the "
                         "top level; expected a table: one of [lidar], [chassis], [gpio]"));
}

TEST(DaemonConfigTest, UnknownTableNamesTheTablesThatExist) {
  EXPECT_EQ(ErrorOf("[lidar]\nwatchdog_s = 2\n\n[lidr]\ndevice = \"/dev/x\"\n"),
            "test.toml:4:2: lidr: unknown table (got [lidr]; expected one of [lidar], [chassis], "
            "[gpio], [output], [control], [realtime], [sim], [trajectory_builder_2d], "
            "[pose_graph])");
  EXPECT_EQ(ErrorOf("[gpio.extra]\nline = 3\n"),
            "test.toml:1:7: gpio.extra: unknown table (got extra; expected one of enabled, chip, "
            "status_led_line, status_led_active_low, save_button_line, save_button_active_low, "
            "lidar_power_line, lidar_power_active_low)");
}

TEST(DaemonConfigTest, WrongTypeNamesTheTypeValueAndExpectation) {
  EXPECT_EQ(ErrorOf("[lidar]\nbaud = \"230400\"\n"),
            "test.toml:2:8: lidar.baud: wrong type (got a string \"230400\"; expected an integer: "
            "230400, the T-mini Pro's only baud rate)");
  EXPECT_EQ(ErrorOf("[chassis]\nenabled = 1\n"),
            "test.toml:2:11: chassis.enabled: wrong type (got an integer 1; expected a boolean: "
            "true or false)");
  EXPECT_EQ(ErrorOf("[lidar]\nqueue_capacity = 8.0\n"),
            "test.toml:2:18: lidar.queue_capacity: wrong type (got a float 8.0; expected an "
            "integer: 2..64 scans)");
  EXPECT_EQ(ErrorOf("[output]\ndirectory = [\"a\"]\n"),
            "test.toml:2:13: output.directory: wrong type (got an array; expected a string: a "
            "folder path such as \"/var/lib/limo-mapper\")");
  EXPECT_EQ(ErrorOf("[chassis]\ndeadman_s = \"0.25\"\n"),
            "test.toml:2:13: chassis.deadman_s: wrong type (got a string \"0.25\"; expected a "
            "number: 0.05..2 s)");
  EXPECT_EQ(ErrorOf("lidar = 5\n"),
            "test.toml:1:1: lidar: not a table (got an integer 5; expected the table [lidar])");
  EXPECT_THAT(ErrorOf("[[sim]]\nseed = 1\n"),
              HasSubstr("sim: not a table (got an array; expected the table [sim])"));
  EXPECT_THAT(ErrorOf("[sim]\nseed = 1979-05-27\n"),
              HasSubstr("test.toml:2:8: sim.seed: wrong type (got a date; expected an integer"));
  // An integer where a number is expected is fine.
  const Parsed p = Parse("[chassis]\nmax_linear_mps = 1\n");
  ASSERT_TRUE(p.ok) << p.error;
  EXPECT_EQ(p.config.chassis.max_linear_mps, 1.0);
}

TEST(DaemonConfigTest, OutOfRangeNamesTheKeyValueAcceptedAndLine) {
  struct Case {
    const char* table;
    const char* key;
    const char* value;
    const char* got;       // the value as the message writes it
    const char* accepted;  // part of what the message says is accepted
  };
  const Case cases[] = {
      {"lidar", "baud", "115200", "115200", "230400, the T-mini Pro's only baud rate"},
      {"lidar", "frequency_hz", "5.9", "5.9", "0 (keep the device's) or 6..12 Hz"},
      {"lidar", "frequency_hz", "12.01", "12.01", "6..12 Hz"},
      {"lidar", "frequency_hz", "nan", "nan", "6..12 Hz"},
      {"lidar", "watchdog_s", "0.1", "0.1", "0.2..10 s"},
      {"lidar", "watchdog_s", "inf", "inf", "0.2..10 s"},
      {"lidar", "queue_capacity", "1", "1", "2..64 scans"},
      {"lidar", "queue_capacity", "65", "65", "2..64 scans"},
      {"lidar", "queue_capacity", "4294967298", "4294967298", "2..64 scans"},
      {"lidar", "device", "\"\"", "\"\"", "a serial device path"},
      {"chassis", "baud", "9600", "9600", "460800 (the LIMO's UART), 230400 or 115200"},
      {"chassis", "baud", "-460800", "-460800", "460800"},
      {"chassis", "interface", "\"can0123456789abc\"", "\"can0123456789abc\"", "1..15 characters"},
      {"chassis", "interface", "\"\"", "\"\"", "1..15 characters"},
      {"chassis", "interface", "\"can/0\"", "\"can/0\"", "no '/', ':' or blanks"},
      {"chassis", "interface", "\"can0:1\"", "\"can0:1\"", "no '/', ':' or blanks"},
      {"chassis", "interface", "\"..\"", "\"..\"", "1..15 characters"},
      {"chassis", "deadman_s", "0.04", "0.04", "0.05..2 s"},
      {"chassis", "deadman_s", "2.5", "2.5", "0.05..2 s"},
      {"chassis", "max_linear_mps", "0", "0", "(0, 1.0] m/s"},
      {"chassis", "max_linear_mps", "1.01", "1.01", "(0, 1.0] m/s"},
      {"chassis", "max_angular_radps", "2.5", "2.5", "(0, 2.47] rad/s"},
      {"chassis", "max_angular_radps", "-1", "-1", "(0, 2.47] rad/s"},
      {"chassis", "silence_s", "0.05", "0.05", "0.1..10 s"},
      {"chassis", "silence_s", "11", "11", "0.1..10 s"},
      {"gpio", "chip", "\"\"", "\"\"", "a GPIO chip name"},
      {"gpio", "status_led_line", "512", "512", "-1 (none) or a line offset 0..511"},
      {"gpio", "save_button_line", "-2", "-2", "-1 (none) or a line offset 0..511"},
      {"output", "directory", "\"\"", "\"\"", "a folder path"},
      {"output", "map_save_period_s", "0.5", "0.5",
       "0 (only on request, button and stop) or >= 1 s"},
      {"output", "map_save_period_s", "-1", "-1", ">= 1 s"},
      {"output", "record_max_file_mib", "0.5", "0.5", "1..4096 MiB"},
      {"output", "record_max_file_mib", "5000", "5000", "1..4096 MiB"},
      {"output", "max_trajectory_poses", "999", "999", "1000..100000000 poses"},
      {"output", "max_trajectory_poses", "100000001", "100000001", "1000..100000000 poses"},
      {"control", "socket_path", "\"\"", "\"\"", "1..107 bytes"},
      {"control", "group", "\"a:b\"", "\"a:b\"", "no ':'"},
      {"control", "group", "\"limo mapper\"", "\"limo mapper\"", "or blanks"},
      {"realtime", "slam_priority", "100", "100",
       "0 (normal scheduling) or a SCHED_FIFO priority 1..99"},
      {"realtime", "lidar_priority", "-1", "-1", "1..99"},
      {"realtime", "chassis_priority", "1000", "1000", "1..99"},
      {"realtime", "memory_budget_mib", "63.9", "63.9", "64..1048576 MiB"},
      {"realtime", "memory_budget_mib", "1048577", "1048577", "64..1048576 MiB"},
      {"sim", "seed", "-1", "-1", "an integer 0..2^63-1"},
      {"sim", "lidar_range_noise_m", "0.11", "0.11", "0..0.1 m"},
      {"sim", "lidar_range_noise_m", "-0.01", "-0.01", "0..0.1 m"},
      {"sim", "wheel_slip", "0.6", "0.6", "0..0.5"},
      {"sim", "angular_slip", "-0.1", "-0.1", "0..0.5"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(std::string(c.table) + "." + c.key + " = " + c.value);
    // The bad key on line 4, after a valid one.
    const std::string error =
        ErrorOf("# a comment\n[" + std::string(c.table) + "]\n\n" + c.key + " = " + c.value + "\n");
    const std::string prefix = "test.toml:4:" + std::to_string(std::string(c.key).size() + 4) +
                               ": " + c.table + "." + c.key + ": ";
    EXPECT_THAT(error, StartsWith(prefix));
    EXPECT_THAT(error, HasSubstr(std::string(" (got ") + c.got + "; expected "));
    EXPECT_THAT(error, HasSubstr(c.accepted));
    EXPECT_EQ(error.find('\n'), std::string::npos);  // one error
  }
  // A socket path of exactly 107 bytes fits; 108 does not.
  const std::string fits(app::kMaxSocketPathBytes, 's');
  EXPECT_TRUE(Parse("[control]\nsocket_path = \"" + fits + "\"\n").ok);
  EXPECT_THAT(ErrorOf("[control]\nsocket_path = \"" + fits + "s\"\n"),
              StartsWith("test.toml:2:15: control.socket_path: invalid socket path (got \"sss"));
  // A NUL in a string is refused.
  EXPECT_THAT(ErrorOf("[lidar]\ndevice = \"/dev/tty\\u0000x\"\n"),
              HasSubstr("lidar.device: a NUL character in a string (got \"/dev/tty\\u0000x\";"));
}

TEST(DaemonConfigTest, BadEnumStringsNameTheWordsAccepted) {
  EXPECT_EQ(ErrorOf("[lidar]\nsource = \"simulate\"\n"),
            "test.toml:2:10: lidar.source: unknown device source (got \"simulate\"; expected "
            "\"real\" or \"simulated\")");
  EXPECT_EQ(ErrorOf("[chassis]\nsource = \"Real\"\n"),
            "test.toml:2:10: chassis.source: unknown device source (got \"Real\"; expected "
            "\"real\" or \"simulated\")");
  EXPECT_EQ(ErrorOf("[chassis]\ntransport = \"can\"\n"),
            "test.toml:2:13: chassis.transport: unknown transport (got \"can\"; expected \"uart\" "
            "or \"socketcan\")");
  EXPECT_THAT(ErrorOf("[chassis]\ntransport = 1\n"),
              HasSubstr("chassis.transport: wrong type (got an integer 1; expected a string: "
                        "\"uart\" or \"socketcan\")"));
}

TEST(DaemonConfigTest, ASimulatedDeviceNeedsAWorld) {
  EXPECT_EQ(ErrorOf("[lidar]\nsource = \"simulated\"\n"),
            "test.toml:2:1: sim.world: required: lidar.source is \"simulated\" (got "
            "no sim.world; expected sim.world = a world file such as \"worlds/apartment.world\", "
            "or source = \"real\")");
  EXPECT_EQ(ErrorOf("[sim]\nworld = \"\"\n[chassis]\nsource = \"simulated\"\n"),
            "test.toml:4:1: sim.world: required: chassis.source is \"simulated\" "
            "(got sim.world = \"\"; expected sim.world = a world file such as "
            "\"worlds/apartment.world\", or source = \"real\")");
  EXPECT_THAT(ErrorOf("[chassis]\nsource = \"simulated\"\n[lidar]\nsource = \"simulated\"\n"),
              StartsWith("test.toml:4:1: sim.world: required: lidar.source and "
                         "chassis.source are \"simulated\""));
  // A disabled chassis is not simulated; with a world both are fine.
  EXPECT_TRUE(Parse("[chassis]\nenabled = false\nsource = \"simulated\"\n").ok);
  const Parsed p = Parse(
      "[lidar]\nsource = \"simulated\"\n[chassis]\nsource = \"simulated\"\n"
      "[sim]\nworld = \"worlds/apartment.world\"\n");
  ASSERT_TRUE(p.ok) << p.error;
  EXPECT_EQ(p.config.sim.world, kApartment);
}

TEST(DaemonConfigTest, AWorldThatDoesNotExistNamesTheResolvedPath) {
  const std::string resolved = kConfigDir + "/worlds/no_such.world";
  EXPECT_EQ(ErrorOf("[lidar]\nsource = \"simulated\"\n[sim]\nworld = \"worlds/../worlds/"
                    "no_such.world\"\n"),
            "test.toml:4:1: sim.world: no such file: " + resolved +
                " (got \"worlds/../worlds/no_such.world\"; expected an existing world file (a "
                "relative path is relative to the config file's folder))");
  // Checked even when no device is simulated, and an absolute path is kept as it is.
  EXPECT_THAT(ErrorOf("[sim]\nworld = \"/nonexistent/x.world\"\n"),
              StartsWith("test.toml:2:1: sim.world: no such file: /nonexistent/x.world (got"));
  EXPECT_THAT(ErrorOf("[sim]\nworld = \"worlds\"\n"),
              StartsWith("test.toml:2:1: sim.world: is a directory: " + kConfigDir + "/worlds"));
  // The same relative world from another base folder is not found.
  const Parsed p = Parse("[sim]\nworld = \"worlds/apartment.world\"\n", "/");
  ASSERT_FALSE(p.ok);
  EXPECT_THAT(p.error, HasSubstr("no such file: /worlds/apartment.world"));
}

// A world that is not a regular file (/dev/zero would be read forever) or is too large.
TEST(DaemonConfigTest, AWorldThatIsNotARegularFile) {
  DaemonConfig config;
  std::string error;
  EXPECT_FALSE(
      app::ParseDaemonConfig("[lidar]\nsource = \"simulated\"\n[sim]\nworld = \"/dev/zero\"\n",
                             "t.toml", "", &config, &error));
  EXPECT_EQ(error,
            "t.toml:4:1: sim.world: /dev/zero is not a regular file (got \"/dev/zero\"; expected "
            "a world file)");
}

TEST(DaemonConfigTest, GpioEnabledWithoutLines) {
  EXPECT_EQ(ErrorOf("[gpio]\nchip = \"gpiochip1\"\nenabled = true\n"),
            "test.toml:3:1: gpio.enabled: no GPIO line is set (got true; expected at least one "
            "of gpio.status_led_line, gpio.save_button_line, gpio.lidar_power_line set to a "
            "line 0..511, or gpio.enabled = false)");
  const Parsed p = Parse("[gpio]\nenabled = true\nsave_button_line = 0\n");
  ASSERT_TRUE(p.ok) << p.error;
  EXPECT_EQ(p.config.gpio.save_button_line, 0);
  // A bad line is reported as such, not as "no line".
  EXPECT_THAT(ErrorOf("[gpio]\nenabled = true\nsave_button_line = 600\n"),
              MatchesRegex("test\\.toml:3:20: gpio\\.save_button_line: out of range \\(got 600;"
                           "[^\n]*"));
}

TEST(DaemonConfigTest, TwoGpioFunctionsOnOneLine) {
  EXPECT_EQ(ErrorOf("[gpio]\nenabled = true\nlidar_power_line = 12\nstatus_led_line = 12\n"),
            "test.toml:4:1: gpio.status_led_line: the same line as gpio.lidar_power_line (got 12; "
            "expected a line that no other GPIO function uses)");
  const std::string all_three =
      ErrorOf("[gpio]\nstatus_led_line = 3\nsave_button_line = 3\nlidar_power_line = 3\n");
  EXPECT_EQ(all_three,
            "test.toml:3:1: gpio.save_button_line: the same line as gpio.status_led_line (got 3; "
            "expected a line that no other GPIO function uses)\n"
            "test.toml:4:1: gpio.lidar_power_line: the same line as gpio.status_led_line (got 3; "
            "expected a line that no other GPIO function uses)\n"
            "test.toml:4:1: gpio.lidar_power_line: the same line as gpio.save_button_line (got 3; "
            "expected a line that no other GPIO function uses)");
  EXPECT_TRUE(Parse("[gpio]\nenabled = true\nstatus_led_line = 3\nsave_button_line = 4\n").ok);
}

TEST(DaemonConfigTest, SlamErrorsAreSlamConfigsInFileOrderWithTheOthers) {
  const std::string text =
      "[lidar]\nbaud = 1\n[trajectory_builder_2d]\nmax_rang = 1\n[chassis]\nbaud = 2\n"
      "[trajectory_builder_2d.submaps]\nnum_range_data = 1.5\n";
  EXPECT_EQ(ErrorOf(text),
            "test.toml:2:8: lidar.baud: unsupported baud rate (got 1; expected 230400, the "
            "T-mini Pro's only baud rate)\n"
            "test.toml:4:1: trajectory_builder_2d.max_rang: unknown key\n"
            "test.toml:6:8: chassis.baud: unsupported baud rate (got 2; expected 460800 (the "
            "LIMO's UART), 230400 or 115200)\n"
            "test.toml:8:18: trajectory_builder_2d.submaps.num_range_data: expected an integer, "
            "got a float");
  // A range error of the SLAM options is slam_config's message, word for word.
  const std::string slam_text =
      "[lidar]\nwatchdog_s = 2\n[trajectory_builder_2d]\nmin_range = 20\n"
      "max_range = 10\n";
  core::LocalSlamOptions2D options;
  std::string slam_error;
  ASSERT_FALSE(app::ParseLocalSlamOptions(slam_text, "test.toml", &options, &slam_error));
  EXPECT_EQ(ErrorOf(slam_text), slam_error);
  EXPECT_THAT(slam_error, StartsWith("test.toml:4:1: trajectory_builder_2d.min_range: "));
}

TEST(DaemonConfigTest, MalformedTomlGivesTheParsersLineAndColumn) {
  const std::string texts[] = {
      "[lidar\nbaud = 230400\n",
      "[lidar]\nbaud = 230400\nbaud = 230400\n",
      "[lidar]\nbaud = \n",
      "[chassis]\ndeadman_s = 0.2.5\n",
      "[sim]\nworld = \"\xff\xfe\"\n",
      std::string("[lidar]\nbaud = 1\0\n", 17),
      // The parser quotes the damaged value, newline and all: the message stays one line.
      "[pose_graph]\nenabled = tr\ne\n",
  };
  for (const std::string& text : texts) {
    SCOPED_TRACE(text);
    EXPECT_THAT(ErrorOf(text), MatchesRegex("test\\.toml:[123]:[0-9]+: [^\n]+"));
  }
  EXPECT_THAT(ErrorOf("[lidar]\nbaud = 230400\nbaud = 230400\n"), StartsWith("test.toml:3:"));
}

TEST(DaemonConfigTest, DamagedFilesFailCleanly) {
  // Prefixes of the shipped file (a file cut short) and single changed bytes: each parses or
  // fails with located messages, and never throws or crashes.
  std::ifstream in(kShippedPath);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GT(text.size(), 1000u);
  int failures = 0;
  const auto check = [&failures](const std::string& damaged) {
    const Parsed p = Parse(damaged);
    if (p.ok) return;
    ++failures;
    std::size_t start = 0;
    while (start < p.error.size()) {
      const std::size_t end = std::min(p.error.find('\n', start), p.error.size());
      ASSERT_THAT(p.error.substr(start, end - start), MatchesRegex("test\\.toml:[0-9]+:[0-9]+: .+"))
          << damaged;
      start = end + 1;
    }
  };
  for (std::size_t n = 0; n < text.size(); n += 13) check(text.substr(0, n));
  const char replacements[] = {'"', '[', '=', '\n', 'x', '1', '\0', '.'};
  for (std::size_t i = 0; i < text.size(); i += 29) {
    std::string damaged = text;
    damaged[i] = replacements[(i / 29) % sizeof(replacements)];
    check(damaged);
  }
  EXPECT_GT(failures, 100);  // most damage is caught
}

TEST(DaemonConfigTest, ConfigIsUntouchedOnFailure) {
  DaemonConfig config;
  config.lidar.device = "/dev/keep";
  config.source_path = "kept.toml";
  std::string error;
  EXPECT_FALSE(app::ParseDaemonConfig("[lidar]\ndevice = \"/dev/other\"\nbad = 1\n", "t.toml",
                                      kConfigDir, &config, &error));
  EXPECT_THAT(error, HasSubstr("lidar.bad: unknown key"));
  EXPECT_EQ(config.lidar.device, "/dev/keep");
  EXPECT_EQ(config.source_path, "kept.toml");
}

TEST(DaemonConfigTest, FilesThatCannotBeRead) {
  std::filesystem::create_directories(LIMO_TEST_TMP_DIR);
  DaemonConfig config;
  std::string error;
  const std::string missing = std::string(LIMO_TEST_TMP_DIR) + "/no_such_daemon_config.toml";
  EXPECT_FALSE(app::LoadDaemonConfig(missing, &config, &error));
  EXPECT_EQ(error, missing + ": cannot open: No such file or directory");

  EXPECT_FALSE(app::LoadDaemonConfig(LIMO_TEST_TMP_DIR, &config, &error));
  EXPECT_THAT(error, HasSubstr("is a directory"));

  const std::string big = std::string(LIMO_TEST_TMP_DIR) + "/daemon_config_big.toml";
  {
    std::ofstream out(big);
    const std::string comment = "#" + std::string(1023, 'x') + "\n";
    for (std::size_t i = 0; i <= app::kMaxConfigBytes / comment.size(); ++i) out << comment;
  }
  EXPECT_FALSE(app::LoadDaemonConfig(big, &config, &error));
  EXPECT_THAT(error, HasSubstr("larger than"));

  // A FIFO or a device is refused at once, without waiting for a writer or reading forever.
  const std::string fifo = std::string(LIMO_TEST_TMP_DIR) + "/daemon_config.fifo";
  std::filesystem::remove(fifo);
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_FALSE(app::LoadDaemonConfig(fifo, &config, &error));
  EXPECT_EQ(error, fifo + " is not a regular file (a FIFO); expected a config file");
  std::filesystem::remove(fifo);
  EXPECT_FALSE(app::LoadDaemonConfig("/dev/zero", &config, &error));
  EXPECT_EQ(error, "/dev/zero is not a regular file (a character device); expected a config file");

  // A file in another folder resolves its world there.
  const std::string dir = std::string(LIMO_TEST_TMP_DIR) + "/daemon_config_dir";
  std::filesystem::create_directories(dir + "/w");
  std::ofstream(dir + "/w/room.world") << "wall 0 0 1 0\n";
  const std::string path = dir + "/robot.toml";
  std::ofstream(path) << "[lidar]\nsource = \"simulated\"\n[sim]\nworld = \"w/room.world\"\n";
  ASSERT_TRUE(app::LoadDaemonConfig(path, &config, &error)) << error;
  EXPECT_EQ(config.sim.world, std::filesystem::path(dir + "/w/room.world").lexically_normal());
  std::ofstream(path) << "[lidar]\nsource = \"simulated\"\n[sim]\nworld = \"w/nope.world\"\n";
  EXPECT_FALSE(app::LoadDaemonConfig(path, &config, &error));
  EXPECT_EQ(error, path + ":4:1: sim.world: no such file: " +
                       std::filesystem::path(dir).lexically_normal().string() +
                       "/w/nope.world (got \"w/nope.world\"; expected an existing world file (a "
                       "relative path is relative to the config file's folder))");
}

}  // namespace
