// app::ParseLocalSlamOptions / LoadLocalSlamOptions and ParseSlamOptions / LoadSlamOptions:
// the shipped config against the struct defaults, every key on its own, and every class of
// error, for [trajectory_builder_2d] and [pose_graph].

#include "app/slam_config.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <toml++/toml.h>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <string>
#include <vector>

#include "core/local_slam_2d.h"
#include "core/pose_graph_2d.h"
#include "core/scan_matcher_2d.h"

namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::IsEmpty;
using ::testing::MatchesRegex;
using ::testing::StartsWith;

using Options = core::LocalSlamOptions2D;

const std::string kConfigPath = std::string(LIMO_SOURCE_DIR) + "/config/limo-mapper.toml";

// The full dotted names of the fields that differ, written out field by field (independently
// of the parser's schema).
std::vector<std::string> Differences(const Options& a, const Options& b) {
  std::vector<std::string> out;
  const auto check = [&out](bool differs, const char* name) {
    if (differs) out.push_back(std::string("trajectory_builder_2d.") + name);
  };
#define LIMO_DIFF(field, name) check(!(a.field == b.field), name)
  LIMO_DIFF(use_imu_data, "use_imu_data");
  LIMO_DIFF(min_range, "min_range");
  LIMO_DIFF(max_range, "max_range");
  LIMO_DIFF(missing_data_ray_length, "missing_data_ray_length");
  LIMO_DIFF(voxel_filter_size, "voxel_filter_size");
  LIMO_DIFF(adaptive_voxel_filter.max_length, "adaptive_voxel_filter.max_length");
  LIMO_DIFF(adaptive_voxel_filter.min_num_points, "adaptive_voxel_filter.min_num_points");
  LIMO_DIFF(adaptive_voxel_filter.max_range, "adaptive_voxel_filter.max_range");
  LIMO_DIFF(use_online_correlative_scan_matching, "use_online_correlative_scan_matching");
  LIMO_DIFF(real_time_correlative_scan_matcher.linear_search_window,
            "real_time_correlative_scan_matcher.linear_search_window");
  LIMO_DIFF(real_time_correlative_scan_matcher.angular_search_window,
            "real_time_correlative_scan_matcher.angular_search_window");
  LIMO_DIFF(real_time_correlative_scan_matcher.translation_delta_cost_weight,
            "real_time_correlative_scan_matcher.translation_delta_cost_weight");
  LIMO_DIFF(real_time_correlative_scan_matcher.rotation_delta_cost_weight,
            "real_time_correlative_scan_matcher.rotation_delta_cost_weight");
  LIMO_DIFF(ceres_scan_matcher.occupied_space_weight, "ceres_scan_matcher.occupied_space_weight");
  LIMO_DIFF(ceres_scan_matcher.translation_weight, "ceres_scan_matcher.translation_weight");
  LIMO_DIFF(ceres_scan_matcher.rotation_weight, "ceres_scan_matcher.rotation_weight");
  LIMO_DIFF(ceres_scan_matcher.ceres_solver_options.use_nonmonotonic_steps,
            "ceres_scan_matcher.ceres_solver_options.use_nonmonotonic_steps");
  LIMO_DIFF(ceres_scan_matcher.ceres_solver_options.max_num_iterations,
            "ceres_scan_matcher.ceres_solver_options.max_num_iterations");
  LIMO_DIFF(ceres_scan_matcher.ceres_solver_options.num_threads,
            "ceres_scan_matcher.ceres_solver_options.num_threads");
  LIMO_DIFF(ceres_scan_matcher.solver, "ceres_scan_matcher.solver");
  LIMO_DIFF(unknown_cost_follows_free_space, "ceres_scan_matcher.unknown_cost_follows_free_space");
  LIMO_DIFF(motion_filter.max_time_seconds, "motion_filter.max_time_seconds");
  LIMO_DIFF(motion_filter.max_distance_meters, "motion_filter.max_distance_meters");
  LIMO_DIFF(motion_filter.max_angle_radians, "motion_filter.max_angle_radians");
  LIMO_DIFF(pose_extrapolator.constant_velocity.imu_gravity_time_constant,
            "pose_extrapolator.constant_velocity.imu_gravity_time_constant");
  LIMO_DIFF(pose_extrapolator.constant_velocity.pose_queue_duration,
            "pose_extrapolator.constant_velocity.pose_queue_duration");
  LIMO_DIFF(pose_extrapolator.integrate_odometry, "pose_extrapolator.integrate_odometry");
  LIMO_DIFF(pose_extrapolator.estimate_odometry_scale, "pose_extrapolator.estimate_odometry_scale");
  LIMO_DIFF(submaps.num_range_data, "submaps.num_range_data");
  LIMO_DIFF(submaps.grid_options_2d.resolution, "submaps.grid_options_2d.resolution");
  LIMO_DIFF(submaps.grid_options_2d.num_x_cells, "submaps.grid_options_2d.num_x_cells");
  LIMO_DIFF(submaps.grid_options_2d.num_y_cells, "submaps.grid_options_2d.num_y_cells");
  LIMO_DIFF(submaps.range_data_inserter.insert_free_space,
            "submaps.range_data_inserter.probability_grid_range_data_inserter.insert_free_space");
  LIMO_DIFF(submaps.range_data_inserter.hit_probability,
            "submaps.range_data_inserter.probability_grid_range_data_inserter.hit_probability");
  LIMO_DIFF(submaps.range_data_inserter.miss_probability,
            "submaps.range_data_inserter.probability_grid_range_data_inserter.miss_probability");
  LIMO_DIFF(submaps.max_num_finished_submaps, "submaps.max_num_finished_submaps");
  LIMO_DIFF(laser_mounting.x, "laser_mounting.x");
  LIMO_DIFF(laser_mounting.y, "laser_mounting.y");
  LIMO_DIFF(laser_mounting.yaw, "laser_mounting.yaw");
  LIMO_DIFF(use_odometry, "use_odometry");
#undef LIMO_DIFF
  return out;
}

// A key set to a value that is not its default, and the change it must make.
struct FieldRow {
  const char* key;  // below trajectory_builder_2d
  const char* value;
  std::function<void(Options&)> expect;
};

const std::vector<FieldRow>& FieldRows() {
  static const std::vector<FieldRow> rows = {
      {"use_imu_data", "true", [](Options& o) { o.use_imu_data = true; }},
      {"min_range", "0.3", [](Options& o) { o.min_range = 0.3; }},
      {"max_range", "12", [](Options& o) { o.max_range = 12.0; }},  // integer for a float
      {"missing_data_ray_length", "1.5", [](Options& o) { o.missing_data_ray_length = 1.5; }},
      {"voxel_filter_size", "0.05", [](Options& o) { o.voxel_filter_size = 0.05; }},
      {"adaptive_voxel_filter.max_length", "0.9",
       [](Options& o) { o.adaptive_voxel_filter.max_length = 0.9f; }},
      {"adaptive_voxel_filter.min_num_points", "150",
       [](Options& o) { o.adaptive_voxel_filter.min_num_points = 150; }},
      {"adaptive_voxel_filter.max_range", "20",
       [](Options& o) { o.adaptive_voxel_filter.max_range = 20.f; }},
      {"use_online_correlative_scan_matching", "true",
       [](Options& o) { o.use_online_correlative_scan_matching = true; }},
      {"real_time_correlative_scan_matcher.linear_search_window", "0.15",
       [](Options& o) { o.real_time_correlative_scan_matcher.linear_search_window = 0.15; }},
      {"real_time_correlative_scan_matcher.angular_search_window", "0.6108652381980153",
       [](Options& o) {
         o.real_time_correlative_scan_matcher.angular_search_window = 0.6108652381980153;
       }},
      {"real_time_correlative_scan_matcher.translation_delta_cost_weight", "10",
       [](Options& o) {
         o.real_time_correlative_scan_matcher.translation_delta_cost_weight = 10.0;
       }},
      {"real_time_correlative_scan_matcher.rotation_delta_cost_weight", "0.2",
       [](Options& o) { o.real_time_correlative_scan_matcher.rotation_delta_cost_weight = 0.2; }},
      {"ceres_scan_matcher.occupied_space_weight", "2.5",
       [](Options& o) { o.ceres_scan_matcher.occupied_space_weight = 2.5; }},
      {"ceres_scan_matcher.translation_weight", "20",
       [](Options& o) { o.ceres_scan_matcher.translation_weight = 20.0; }},
      {"ceres_scan_matcher.rotation_weight", "30.5",
       [](Options& o) { o.ceres_scan_matcher.rotation_weight = 30.5; }},
      {"ceres_scan_matcher.ceres_solver_options.use_nonmonotonic_steps", "true",
       [](Options& o) { o.ceres_scan_matcher.ceres_solver_options.use_nonmonotonic_steps = true; }},
      {"ceres_scan_matcher.ceres_solver_options.max_num_iterations", "10",
       [](Options& o) { o.ceres_scan_matcher.ceres_solver_options.max_num_iterations = 10; }},
      {"ceres_scan_matcher.ceres_solver_options.num_threads", "2",
       [](Options& o) { o.ceres_scan_matcher.ceres_solver_options.num_threads = 2; }},
      {"ceres_scan_matcher.solver", "\"ceres\"",
       [](Options& o) { o.ceres_scan_matcher.solver = core::ScanMatchSolver::kCeres; }},
      {"ceres_scan_matcher.unknown_cost_follows_free_space", "false",
       [](Options& o) { o.unknown_cost_follows_free_space = false; }},
      {"motion_filter.max_time_seconds", "2.5",
       [](Options& o) { o.motion_filter.max_time_seconds = 2.5; }},
      {"motion_filter.max_distance_meters", "0.1",
       [](Options& o) { o.motion_filter.max_distance_meters = 0.1; }},
      {"motion_filter.max_angle_radians", "0.05",
       [](Options& o) { o.motion_filter.max_angle_radians = 0.05; }},
      {"pose_extrapolator.constant_velocity.imu_gravity_time_constant", "5",
       [](Options& o) { o.pose_extrapolator.constant_velocity.imu_gravity_time_constant = 5.0; }},
      {"pose_extrapolator.constant_velocity.pose_queue_duration", "0.5",
       [](Options& o) { o.pose_extrapolator.constant_velocity.pose_queue_duration = 0.5; }},
      {"pose_extrapolator.integrate_odometry", "false",
       [](Options& o) { o.pose_extrapolator.integrate_odometry = false; }},
      {"pose_extrapolator.estimate_odometry_scale", "false",
       [](Options& o) { o.pose_extrapolator.estimate_odometry_scale = false; }},
      {"submaps.num_range_data", "35", [](Options& o) { o.submaps.num_range_data = 35; }},
      {"submaps.grid_options_2d.resolution", "0.1",
       [](Options& o) { o.submaps.grid_options_2d.resolution = 0.1; }},
      {"submaps.grid_options_2d.num_x_cells", "320",
       [](Options& o) { o.submaps.grid_options_2d.num_x_cells = 320; }},
      {"submaps.grid_options_2d.num_y_cells", "400",
       [](Options& o) { o.submaps.grid_options_2d.num_y_cells = 400; }},
      {"submaps.range_data_inserter.probability_grid_range_data_inserter.insert_free_space",
       "false", [](Options& o) { o.submaps.range_data_inserter.insert_free_space = false; }},
      {"submaps.range_data_inserter.probability_grid_range_data_inserter.hit_probability", "0.6",
       [](Options& o) { o.submaps.range_data_inserter.hit_probability = 0.6; }},
      {"submaps.range_data_inserter.probability_grid_range_data_inserter.miss_probability", "0.45",
       [](Options& o) { o.submaps.range_data_inserter.miss_probability = 0.45; }},
      {"submaps.max_num_finished_submaps", "16",
       [](Options& o) { o.submaps.max_num_finished_submaps = 16; }},
      {"laser_mounting.x", "0.1", [](Options& o) { o.laser_mounting.x = 0.1; }},
      {"laser_mounting.y", "-0.05", [](Options& o) { o.laser_mounting.y = -0.05; }},
      {"laser_mounting.yaw", "3.14", [](Options& o) { o.laser_mounting.yaw = 3.14; }},
      {"use_odometry", "false", [](Options& o) { o.use_odometry = false; }},
  };
  return rows;
}

// Keys that are accepted and change no field.
struct NoEffectRow {
  const char* key;
  const char* value;
  bool in_config_file;  // set (to its default) in config/limo-mapper.toml
};

constexpr NoEffectRow kNoEffectRows[] = {
    {"submaps.grid_options_2d.grid_type", "\"PROBABILITY_GRID\"", true},
    {"submaps.range_data_inserter.range_data_inserter_type", "\"PROBABILITY_GRID_INSERTER_2D\"",
     true},
    {"num_accumulated_range_data", "1", false},
    {"min_z", "-1.5", false},
    {"max_z", "0", false},
    {"imu_gravity_time_constant", "3", false},
    {"pose_extrapolator.use_imu_based", "false", false},
    {"loop_closure_adaptive_voxel_filter.max_length", "0.8", false},
    {"loop_closure_adaptive_voxel_filter.min_num_points", "50", false},
    {"loop_closure_adaptive_voxel_filter.max_range", "40", false},
};

struct Parsed {
  bool ok = false;
  Options options;
  std::string error;
};

Parsed Parse(const std::string& text,
             std::span<const std::string_view> reserved_tables = app::kDaemonTables) {
  Parsed p;
  p.ok = app::ParseLocalSlamOptions(text, "test.toml", &p.options, &p.error, reserved_tables);
  return p;
}

// One key under [trajectory_builder_2d], written as a dotted key on line 2.
Parsed ParseKey(const std::string& key, const std::string& value) {
  return Parse("[trajectory_builder_2d]\n" + key + " = " + value + "\n");
}

// toml++ places a dotted key at its last part: the column of that part, for a key that starts
// a line.
std::string KeyColumn(std::string_view dotted_key) {
  const std::size_t dot = dotted_key.rfind('.');
  return std::to_string(dot == std::string_view::npos ? 1 : dot + 2);
}

void CollectKeys(const toml::table& table, const std::string& prefix, std::set<std::string>* out) {
  for (auto&& [key, node] : table) {
    const std::string name =
        prefix.empty() ? std::string(key.str()) : prefix + "." + std::string(key.str());
    if (const toml::table* sub = node.as_table()) {
      CollectKeys(*sub, name, out);
    } else {
      out->insert(name);
    }
  }
}

TEST(SlamConfigTest, DifferencesSeesEveryField) {
  // A field added to the options (or a changed type) changes the size: add it to
  // Differences(), to the rows here, to the parser's schema and to config/limo-mapper.toml.
  EXPECT_EQ(sizeof(Options), 272u) << "core::LocalSlamOptions2D changed; see the comment";
}

TEST(SlamConfigTest, ShippedConfigEqualsTheDefaults) {
  Options options;
  options.max_range = -1.0;  // must be overwritten
  std::string error;
  ASSERT_TRUE(app::LoadLocalSlamOptions(kConfigPath, &options, &error)) << error;
  // All but the LIMO's own geometry: its lidar 0.103 m ahead of the chassis centre.
  EXPECT_THAT(Differences(options, Options{}),
              ElementsAre("trajectory_builder_2d.laser_mounting.x"));
  EXPECT_EQ(options.laser_mounting.x, 0.103);
}

TEST(SlamConfigTest, ShippedConfigSetsEveryKey) {
  std::set<std::string> in_file;
  try {
    // Only the SLAM table: the daemon's tables are app/daemon_config_test.cc's.
    const toml::table root = toml::parse_file(kConfigPath);
    ASSERT_NE(root["trajectory_builder_2d"].as_table(), nullptr);
    CollectKeys(*root["trajectory_builder_2d"].as_table(), "trajectory_builder_2d", &in_file);
  } catch (const toml::parse_error& e) {
    FAIL() << e.description();
  }
  std::set<std::string> expected;
  for (const FieldRow& row : FieldRows()) {
    expected.insert(std::string("trajectory_builder_2d.") + row.key);
  }
  for (const NoEffectRow& row : kNoEffectRows) {
    if (row.in_config_file) expected.insert(std::string("trajectory_builder_2d.") + row.key);
  }
  EXPECT_EQ(in_file, expected);
}

TEST(SlamConfigTest, EmptyTextGivesTheDefaults) {
  Options options;
  options.min_range = 7.0;
  std::string error;
  ASSERT_TRUE(app::ParseLocalSlamOptions("", "empty.toml", &options, &error)) << error;
  EXPECT_THAT(Differences(options, Options{}), IsEmpty());
}

TEST(SlamConfigTest, EachKeyChangesExactlyItsField) {
  for (const FieldRow& row : FieldRows()) {
    SCOPED_TRACE(row.key);
    const Parsed p = ParseKey(row.key, row.value);
    ASSERT_TRUE(p.ok) << p.error;
    EXPECT_THAT(Differences(p.options, Options{}),
                ElementsAre(std::string("trajectory_builder_2d.") + row.key));
    Options expected;
    row.expect(expected);
    EXPECT_THAT(Differences(p.options, expected), IsEmpty());
  }
}

TEST(SlamConfigTest, AllKeysTogetherInTheirTables) {
  // The same values, written as nested tables and inline tables rather than dotted keys.
  const Parsed p = Parse(R"(
[trajectory_builder_2d]
min_range = 0.3
submaps = { num_range_data = 35, grid_options_2d = { resolution = 0.1 } }
[trajectory_builder_2d.ceres_scan_matcher.ceres_solver_options]
max_num_iterations = 10
)");
  ASSERT_TRUE(p.ok) << p.error;
  Options expected;
  expected.min_range = 0.3;
  expected.submaps.num_range_data = 35;
  expected.submaps.grid_options_2d.resolution = 0.1;
  expected.ceres_scan_matcher.ceres_solver_options.max_num_iterations = 10;
  EXPECT_THAT(Differences(p.options, expected), IsEmpty());
}

TEST(SlamConfigTest, CompatibilityKeysChangeNothing) {
  for (const NoEffectRow& row : kNoEffectRows) {
    SCOPED_TRACE(row.key);
    const Parsed p = ParseKey(row.key, row.value);
    ASSERT_TRUE(p.ok) << p.error;
    EXPECT_THAT(Differences(p.options, Options{}), IsEmpty());
  }
}

TEST(SlamConfigTest, CompatibilityKeysWithAnEffectAreRejected) {
  struct Case {
    const char* key;
    const char* value;
    const char* message;
  };
  const Case cases[] = {
      {"num_accumulated_range_data", "10", "num_accumulated_range_data must be 1"},
      {"min_z", "0.1", "min_z <= 0 <= max_z"},
      {"max_z", "-0.1", "min_z <= 0 <= max_z"},
      {"imu_gravity_time_constant", "0", "imu_gravity_time_constant must be a positive"},
      {"pose_extrapolator.use_imu_based", "true", "use_imu_based must be false"},
      {"loop_closure_adaptive_voxel_filter.max_length", "0",
       "loop_closure_adaptive_voxel_filter max_length"},
      {"pose_extrapolator.imu_based", "{ pose_queue_duration = 5.0 }", "not supported"},
      {"submaps.range_data_inserter.tsdf_range_data_inserter", "{ truncation_distance = 0.3 }",
       "not supported"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.key);
    const Parsed p = ParseKey(c.key, c.value);
    ASSERT_FALSE(p.ok);
    EXPECT_THAT(p.error, StartsWith("test.toml:2:" + KeyColumn(c.key) + ": trajectory_builder_2d." +
                                    c.key + ": "));
    EXPECT_THAT(p.error, HasSubstr(c.message));
  }
}

TEST(SlamConfigTest, UnknownKeyNamesTheFullKeyAndLine) {
  const Parsed p = Parse("[trajectory_builder_2d.submaps]\nnum_range_dat = 35\n");
  ASSERT_FALSE(p.ok);
  EXPECT_EQ(p.error, "test.toml:2:1: trajectory_builder_2d.submaps.num_range_dat: unknown key");
}

TEST(SlamConfigTest, UnknownTablesAndKeysAnywhere) {
  struct Case {
    const char* text;
    const char* error;
  };
  const Case cases[] = {
      {"[trajectory_builder_2d.submap]\nnum_range_data = 3\n",
       "test.toml:1:24: trajectory_builder_2d.submap: unknown key"},
      {"\n[trajectory_builder_2d]\nmotion_filter.max_angle = 0.1\n",
       "test.toml:3:15: trajectory_builder_2d.motion_filter.max_angle: unknown key"},
      {"[trajectory_builder_2d]\n\"submaps.num_range_data\" = 3\n",
       "test.toml:2:1: trajectory_builder_2d.\"submaps.num_range_data\": unknown key"},
      {"[trajectory_builder_2d]\nsubmaps.num_range_data.x = 3\n",
       "test.toml:2:9: trajectory_builder_2d.submaps.num_range_data: expected an integer, got a "
       "table"},
      {"use_imu_data = true\n", "test.toml:1:1: use_imu_data: unknown key"},
      {"[laser]\nport = \"/dev/ttyUSB0\"\n",
       "test.toml:1:2: laser: unknown table (only [trajectory_builder_2d] and [pose_graph] are "
       "read here)"},
      {"[map_builder]\nuse_trajectory_builder_2d = true\n",
       "test.toml:1:2: map_builder: unknown table (only [trajectory_builder_2d] and [pose_graph] "
       "are read here)"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.text);
    const Parsed p = Parse(c.text);
    ASSERT_FALSE(p.ok);
    EXPECT_EQ(p.error, c.error);
  }
}

TEST(SlamConfigTest, ReservedTablesAreSkippedAndOnlyThose) {
  const std::string_view reserved[] = {"lidar", "chassis"};
  const std::string text =
      "[lidar]\nport = \"/dev/ttyUSB0\"\nanything = { goes = 1 }\n"
      "[chassis]\nbaud = 460800\n[trajectory_builder_2d]\nmax_range = 12.0\n";
  const Parsed p = Parse(text, reserved);
  ASSERT_TRUE(p.ok) << p.error;
  Options expected;
  expected.max_range = 12.0;
  EXPECT_THAT(Differences(p.options, expected), IsEmpty());

  const Parsed q = Parse(text + "[map]\nresolution = 0.05\n", reserved);
  ASSERT_FALSE(q.ok);
  EXPECT_THAT(q.error, HasSubstr("test.toml:8:2: map: unknown table"));
  // Without the reservation the same text is refused.
  EXPECT_FALSE(Parse(text, {}).ok);
  // The daemon's tables are reserved by default.
  EXPECT_TRUE(Parse(text).ok);
}

TEST(SlamConfigTest, WrongTypes) {
  struct Case {
    const char* key;
    const char* value;
    const char* message;
  };
  const Case cases[] = {
      {"submaps.num_range_data", "35.0", "expected an integer, got a float"},
      {"submaps.num_range_data", "3e1", "expected an integer, got a float"},
      {"ceres_scan_matcher.ceres_solver_options.max_num_iterations", "\"20\"",
       "expected an integer, got a string"},
      {"use_imu_data", "1", "expected a boolean (true or false), got an integer"},
      {"use_odometry", "\"yes\"", "expected a boolean (true or false), got a string"},
      {"max_range", "\"30\"", "expected a number, got a string"},
      {"max_range", "[30.0]", "expected a number, got an array"},
      {"min_range", "1979-05-27", "expected a number, got a date"},
      {"ceres_scan_matcher.solver", "1", "expected a string, got an integer"},
      {"submaps.grid_options_2d.grid_type", "true", "expected a string, got a boolean"},
      {"submaps", "90", "expected a table, got an integer"},
      {"motion_filter", "{ max_time_seconds = true }", "expected a number, got a boolean"},
      {"submaps.num_range_data", "3000000000", "3000000000 is out of the range of a 32-bit"},
      {"submaps.num_range_data", "-3000000000", "-3000000000 is out of the range of a 32-bit"},
      {"adaptive_voxel_filter.max_length", "1e300", "out of the range of a 32-bit float"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(std::string(c.key) + " = " + c.value);
    const Parsed p = ParseKey(c.key, c.value);
    ASSERT_FALSE(p.ok);
    EXPECT_THAT(p.error, MatchesRegex("test\\.toml:2:[0-9]+: trajectory_builder_2d\\..*"));
    EXPECT_THAT(p.error, HasSubstr(std::string("trajectory_builder_2d.") + c.key));
    EXPECT_THAT(p.error, HasSubstr(c.message));
  }
  const Parsed array_of_tables = Parse("[[trajectory_builder_2d]]\nmin_range = 1.0\n");
  ASSERT_FALSE(array_of_tables.ok);
  EXPECT_THAT(array_of_tables.error,
              HasSubstr("trajectory_builder_2d: expected a table, got an array"));
}

TEST(SlamConfigTest, NamesThatAreNotSupported) {
  const Parsed grid = ParseKey("submaps.grid_options_2d.grid_type", "\"TSDF\"");
  ASSERT_FALSE(grid.ok);
  EXPECT_EQ(grid.error,
            "test.toml:2:37: trajectory_builder_2d.submaps.grid_options_2d.grid_type: \"TSDF\" is "
            "not supported (only \"PROBABILITY_GRID\")");
  const Parsed inserter =
      ParseKey("submaps.range_data_inserter.range_data_inserter_type", "\"TSDF_INSERTER_2D\"");
  ASSERT_FALSE(inserter.ok);
  EXPECT_THAT(inserter.error, HasSubstr("\"TSDF_INSERTER_2D\" is not supported (only "
                                        "\"PROBABILITY_GRID_INSERTER_2D\")"));
  const Parsed solver = ParseKey("ceres_scan_matcher.solver", "\"g2o\"");
  ASSERT_FALSE(solver.ok);
  EXPECT_THAT(solver.error, HasSubstr("trajectory_builder_2d.ceres_scan_matcher.solver: unknown "
                                      "solver \"g2o\" (expected \"static_lm\" or \"ceres\")"));
}

TEST(SlamConfigTest, OutOfRangeValuesNameTheKeyAndLine) {
  struct Case {
    const char* key;
    const char* value;
    const char* message;  // part of the core Validate* message
  };
  const Case cases[] = {
      {"motion_filter.max_time_seconds", "-1", "max_time_seconds"},
      {"motion_filter.max_distance_meters", "nan", "max_distance_meters"},
      {"submaps.range_data_inserter.probability_grid_range_data_inserter.hit_probability", "0.4",
       "hit_probability"},
      {"submaps.range_data_inserter.probability_grid_range_data_inserter.miss_probability", "0.5",
       "miss_probability"},
      {"submaps.grid_options_2d.num_x_cells", "0", "num_x_cells"},
      {"submaps.grid_options_2d.resolution", "-0.05", "resolution"},
      {"adaptive_voxel_filter.min_num_points", "-1", "min_num_points"},
      {"adaptive_voxel_filter.max_length", "inf", "max_length"},
      {"ceres_scan_matcher.translation_weight", "0", "translation_weight"},
      {"ceres_scan_matcher.ceres_solver_options.max_num_iterations", "0", "max_num_iterations"},
      {"ceres_scan_matcher.ceres_solver_options.num_threads", "0", "num_threads"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.key);
    // The bad key on line 4, between valid ones.
    const Parsed p = Parse(std::string("[trajectory_builder_2d]\nmin_range = 0.1\n\n") + c.key +
                           " = " + c.value + "\nmax_range = 10\n");
    ASSERT_FALSE(p.ok);
    EXPECT_THAT(p.error, StartsWith("test.toml:4:" + KeyColumn(c.key) + ": trajectory_builder_2d." +
                                    c.key + ": "));
    EXPECT_THAT(p.error, HasSubstr(c.message));
  }
}

TEST(SlamConfigTest, AConstraintBetweenKeysNamesTheFirstOfThem) {
  // max_range must be >= min_range: either key alone is fine, together they fail, and the
  // message goes to the one written first.
  const Parsed p = Parse(
      "[trajectory_builder_2d]\nvoxel_filter_size = 0.05\nmin_range = 20\n"
      "max_range = 10\n");
  ASSERT_FALSE(p.ok);
  EXPECT_THAT(p.error, StartsWith("test.toml:3:1: trajectory_builder_2d.min_range: "));
  EXPECT_THAT(p.error, HasSubstr(">= min_range"));
  const Parsed q = Parse("[trajectory_builder_2d]\nmax_range = 10\nmin_range = 20\n");
  ASSERT_FALSE(q.ok);
  EXPECT_THAT(q.error, StartsWith("test.toml:2:1: trajectory_builder_2d.max_range: "));
  EXPECT_TRUE(ParseKey("min_range", "20").ok);
  EXPECT_TRUE(ParseKey("max_range", "10").ok);
}

TEST(SlamConfigTest, SeveralErrorsAreReportedInFileOrder) {
  const Parsed p =
      Parse("[trajectory_builder_2d]\nzeta = 1\nalpha = 2\nsubmaps.num_range_data = 1.5\n");
  ASSERT_FALSE(p.ok);
  EXPECT_EQ(p.error,
            "test.toml:2:1: trajectory_builder_2d.zeta: unknown key\n"
            "test.toml:3:1: trajectory_builder_2d.alpha: unknown key\n"
            "test.toml:4:26: trajectory_builder_2d.submaps.num_range_data: expected an integer, "
            "got a float");
}

TEST(SlamConfigTest, MalformedTomlGivesTheParsersMessageWithLineAndColumn) {
  const std::string texts[] = {
      "[trajectory_builder_2d\nmin_range = 1.0\n",
      "[trajectory_builder_2d]\nmin_range = 1.0\nmin_range = 2.0\n",
      "[trajectory_builder_2d]\nmin_range = \n",
      "[trajectory_builder_2d]\nmin_range = 1.0.0\n",
      std::string("[trajectory_builder_2d]\nmin_range = 1\0\n", 39),
      "[trajectory_builder_2d]\nmin_range = \"\xff\xfe\"\n",
  };
  for (const std::string& text : texts) {
    SCOPED_TRACE(text);
    const Parsed p = Parse(text);
    ASSERT_FALSE(p.ok);
    EXPECT_THAT(p.error, MatchesRegex("test\\.toml:[123]:[0-9]+: .+"));
  }
  const Parsed duplicate = Parse("[trajectory_builder_2d]\nmin_range = 1.0\nmin_range = 2.0\n");
  EXPECT_THAT(duplicate.error, StartsWith("test.toml:3:"));
}

TEST(SlamConfigTest, OptionsAreUntouchedOnFailure) {
  Options options;
  options.max_range = 123.0;
  options.submaps.num_range_data = 7;
  std::string error;
  EXPECT_FALSE(app::ParseLocalSlamOptions("[trajectory_builder_2d]\nmax_range = 5.0\nbad = 1\n",
                                          "t.toml", &options, &error));
  EXPECT_FALSE(error.empty());
  EXPECT_EQ(options.max_range, 123.0);
  EXPECT_EQ(options.submaps.num_range_data, 7);
}

TEST(SlamConfigTest, LoadReportsFilesThatCannotBeRead) {
  std::filesystem::create_directories(LIMO_TEST_TMP_DIR);
  Options options;
  std::string error;
  const std::string missing = std::string(LIMO_TEST_TMP_DIR) + "/no_such_config.toml";
  EXPECT_FALSE(app::LoadLocalSlamOptions(missing, &options, &error));
  EXPECT_THAT(error, StartsWith(missing + ": cannot open: "));

  EXPECT_FALSE(app::LoadLocalSlamOptions(LIMO_TEST_TMP_DIR, &options, &error));
  EXPECT_THAT(error, HasSubstr("is a directory"));

  const std::string big = std::string(LIMO_TEST_TMP_DIR) + "/big_config.toml";
  {
    std::ofstream out(big);
    const std::string comment = "#" + std::string(1023, 'x') + "\n";
    for (std::size_t i = 0; i <= app::kMaxConfigBytes / comment.size(); ++i) out << comment;
  }
  EXPECT_FALSE(app::LoadLocalSlamOptions(big, &options, &error));
  EXPECT_THAT(error, HasSubstr("larger than"));

  const std::string bad = std::string(LIMO_TEST_TMP_DIR) + "/bad_config.toml";
  std::ofstream(bad) << "[trajectory_builder_2d]\nmax_rang = 12.0\n";
  EXPECT_FALSE(app::LoadLocalSlamOptions(bad, &options, &error));
  EXPECT_EQ(error, bad + ":2:1: trajectory_builder_2d.max_rang: unknown key");

  const std::string good = std::string(LIMO_TEST_TMP_DIR) + "/good_config.toml";
  std::ofstream(good) << "[trajectory_builder_2d]\nmax_range = 12.0\n";
  ASSERT_TRUE(app::LoadLocalSlamOptions(good, &options, &error)) << error;
  EXPECT_EQ(options.max_range, 12.0);
}

// ---------------------------------------------------------------------------------------
// [pose_graph]

using PoseGraphOptions = core::PoseGraphOptions2D;

// The full dotted names of the pose-graph fields that differ, field by field.
std::vector<std::string> PoseGraphDifferences(const PoseGraphOptions& a,
                                              const PoseGraphOptions& b) {
  std::vector<std::string> out;
  const auto check = [&out](bool differs, const char* name) {
    if (differs) out.push_back(std::string("pose_graph.") + name);
  };
#define LIMO_DIFF(field, name) check(!(a.field == b.field), name)
  LIMO_DIFF(enabled, "enabled");
  LIMO_DIFF(optimize_every_n_nodes, "optimize_every_n_nodes");
  LIMO_DIFF(constraint_builder.sampling_ratio, "constraint_builder.sampling_ratio");
  LIMO_DIFF(constraint_builder.max_constraint_distance,
            "constraint_builder.max_constraint_distance");
  LIMO_DIFF(constraint_builder.min_score, "constraint_builder.min_score");
  LIMO_DIFF(constraint_builder.min_translation_information_ratio,
            "constraint_builder.min_translation_information_ratio");
  LIMO_DIFF(constraint_builder.weigh_loop_closures_by_information,
            "constraint_builder.weigh_loop_closures_by_information");
  LIMO_DIFF(constraint_builder.linear_search_window_growth,
            "constraint_builder.linear_search_window_growth");
  LIMO_DIFF(constraint_builder.angular_search_window_growth,
            "constraint_builder.angular_search_window_growth");
  LIMO_DIFF(constraint_builder.max_linear_search_window,
            "constraint_builder.max_linear_search_window");
  LIMO_DIFF(constraint_builder.max_angular_search_window,
            "constraint_builder.max_angular_search_window");
  LIMO_DIFF(constraint_builder.loop_closure_translation_weight,
            "constraint_builder.loop_closure_translation_weight");
  LIMO_DIFF(constraint_builder.loop_closure_rotation_weight,
            "constraint_builder.loop_closure_rotation_weight");
  LIMO_DIFF(constraint_builder.fast_correlative_scan_matcher.linear_search_window,
            "constraint_builder.fast_correlative_scan_matcher.linear_search_window");
  LIMO_DIFF(constraint_builder.fast_correlative_scan_matcher.angular_search_window,
            "constraint_builder.fast_correlative_scan_matcher.angular_search_window");
  LIMO_DIFF(constraint_builder.fast_correlative_scan_matcher.branch_and_bound_depth,
            "constraint_builder.fast_correlative_scan_matcher.branch_and_bound_depth");
  LIMO_DIFF(constraint_builder.ceres_scan_matcher.occupied_space_weight,
            "constraint_builder.ceres_scan_matcher.occupied_space_weight");
  LIMO_DIFF(constraint_builder.ceres_scan_matcher.translation_weight,
            "constraint_builder.ceres_scan_matcher.translation_weight");
  LIMO_DIFF(constraint_builder.ceres_scan_matcher.rotation_weight,
            "constraint_builder.ceres_scan_matcher.rotation_weight");
  LIMO_DIFF(constraint_builder.ceres_scan_matcher.ceres_solver_options.use_nonmonotonic_steps,
            "constraint_builder.ceres_scan_matcher.ceres_solver_options.use_nonmonotonic_steps");
  LIMO_DIFF(constraint_builder.ceres_scan_matcher.ceres_solver_options.max_num_iterations,
            "constraint_builder.ceres_scan_matcher.ceres_solver_options.max_num_iterations");
  LIMO_DIFF(constraint_builder.ceres_scan_matcher.ceres_solver_options.num_threads,
            "constraint_builder.ceres_scan_matcher.ceres_solver_options.num_threads");
  LIMO_DIFF(constraint_builder.ceres_scan_matcher.solver,
            "constraint_builder.ceres_scan_matcher.solver");
  LIMO_DIFF(matcher_translation_weight, "matcher_translation_weight");
  LIMO_DIFF(matcher_rotation_weight, "matcher_rotation_weight");
  LIMO_DIFF(optimization_problem.huber_scale, "optimization_problem.huber_scale");
  LIMO_DIFF(optimization_problem.loop_closure_robust_kernel,
            "optimization_problem.loop_closure_robust_kernel");
  LIMO_DIFF(optimization_problem.loop_closure_dcs_phi, "optimization_problem.loop_closure_dcs_phi");
  LIMO_DIFF(optimization_problem.local_slam_pose_translation_weight,
            "optimization_problem.local_slam_pose_translation_weight");
  LIMO_DIFF(optimization_problem.local_slam_pose_rotation_weight,
            "optimization_problem.local_slam_pose_rotation_weight");
  LIMO_DIFF(optimization_problem.odometry_translation_weight,
            "optimization_problem.odometry_translation_weight");
  LIMO_DIFF(optimization_problem.odometry_rotation_weight,
            "optimization_problem.odometry_rotation_weight");
  LIMO_DIFF(optimization_problem.max_num_iterations,
            "optimization_problem.ceres_solver_options.max_num_iterations");
  LIMO_DIFF(max_num_final_iterations, "max_num_final_iterations");
  LIMO_DIFF(max_num_nodes, "max_num_nodes");
  LIMO_DIFF(max_num_submaps, "max_num_submaps");
  LIMO_DIFF(max_points_per_node, "max_points_per_node");
  LIMO_DIFF(max_num_constraints, "max_num_constraints");
  LIMO_DIFF(max_pending_finished_submaps, "max_pending_finished_submaps");
#undef LIMO_DIFF
  return out;
}

struct PoseGraphFieldRow {
  const char* key;  // below pose_graph
  const char* value;
  std::function<void(PoseGraphOptions&)> expect;
};

const std::vector<PoseGraphFieldRow>& PoseGraphFieldRows() {
  using O = PoseGraphOptions;
  static const std::vector<PoseGraphFieldRow> rows = {
      {"enabled", "false", [](O& o) { o.enabled = false; }},
      {"optimize_every_n_nodes", "35", [](O& o) { o.optimize_every_n_nodes = 35; }},
      {"constraint_builder.sampling_ratio", "0.5",
       [](O& o) { o.constraint_builder.sampling_ratio = 0.5; }},
      {"constraint_builder.max_constraint_distance", "20",  // integer for a float
       [](O& o) { o.constraint_builder.max_constraint_distance = 20.0; }},
      {"constraint_builder.min_score", "0.65", [](O& o) { o.constraint_builder.min_score = 0.65; }},
      {"constraint_builder.min_translation_information_ratio", "0.25",
       [](O& o) { o.constraint_builder.min_translation_information_ratio = 0.25; }},
      {"constraint_builder.weigh_loop_closures_by_information", "false",
       [](O& o) { o.constraint_builder.weigh_loop_closures_by_information = false; }},
      {"constraint_builder.linear_search_window_growth", "0.05",
       [](O& o) { o.constraint_builder.linear_search_window_growth = 0.05; }},
      {"constraint_builder.angular_search_window_growth", "0.01",
       [](O& o) { o.constraint_builder.angular_search_window_growth = 0.01; }},
      {"constraint_builder.max_linear_search_window", "20",
       [](O& o) { o.constraint_builder.max_linear_search_window = 20.0; }},
      {"constraint_builder.max_angular_search_window", "1.5",
       [](O& o) { o.constraint_builder.max_angular_search_window = 1.5; }},
      {"constraint_builder.loop_closure_translation_weight", "2e4",
       [](O& o) { o.constraint_builder.loop_closure_translation_weight = 2e4; }},
      {"constraint_builder.loop_closure_rotation_weight", "5e4",
       [](O& o) { o.constraint_builder.loop_closure_rotation_weight = 5e4; }},
      {"constraint_builder.fast_correlative_scan_matcher.linear_search_window", "5.5",
       [](O& o) { o.constraint_builder.fast_correlative_scan_matcher.linear_search_window = 5.5; }},
      {"constraint_builder.fast_correlative_scan_matcher.angular_search_window",
       "0.3490658503988659",
       [](O& o) {
         o.constraint_builder.fast_correlative_scan_matcher.angular_search_window =
             0.3490658503988659;
       }},
      {"constraint_builder.fast_correlative_scan_matcher.branch_and_bound_depth", "6",
       [](O& o) { o.constraint_builder.fast_correlative_scan_matcher.branch_and_bound_depth = 6; }},
      {"constraint_builder.ceres_scan_matcher.occupied_space_weight", "15",
       [](O& o) { o.constraint_builder.ceres_scan_matcher.occupied_space_weight = 15.0; }},
      {"constraint_builder.ceres_scan_matcher.translation_weight", "5.5",
       [](O& o) { o.constraint_builder.ceres_scan_matcher.translation_weight = 5.5; }},
      {"constraint_builder.ceres_scan_matcher.rotation_weight", "2.5",
       [](O& o) { o.constraint_builder.ceres_scan_matcher.rotation_weight = 2.5; }},
      {"constraint_builder.ceres_scan_matcher.ceres_solver_options.use_nonmonotonic_steps", "false",
       [](O& o) {
         o.constraint_builder.ceres_scan_matcher.ceres_solver_options.use_nonmonotonic_steps =
             false;
       }},
      {"constraint_builder.ceres_scan_matcher.ceres_solver_options.max_num_iterations", "20",
       [](O& o) {
         o.constraint_builder.ceres_scan_matcher.ceres_solver_options.max_num_iterations = 20;
       }},
      {"constraint_builder.ceres_scan_matcher.ceres_solver_options.num_threads", "2",
       [](O& o) { o.constraint_builder.ceres_scan_matcher.ceres_solver_options.num_threads = 2; }},
      {"constraint_builder.ceres_scan_matcher.solver", "\"ceres\"",
       [](O& o) {
         o.constraint_builder.ceres_scan_matcher.solver = core::ScanMatchSolver::kCeres;
       }},
      {"matcher_translation_weight", "250", [](O& o) { o.matcher_translation_weight = 250.0; }},
      {"matcher_rotation_weight", "800.5", [](O& o) { o.matcher_rotation_weight = 800.5; }},
      {"optimization_problem.huber_scale", "5",
       [](O& o) { o.optimization_problem.huber_scale = 5; }},
      {"optimization_problem.loop_closure_robust_kernel", "\"dcs\"",
       [](O& o) {
         o.optimization_problem.loop_closure_robust_kernel = core::LoopClosureKernel2D::kDcs;
       }},
      {"optimization_problem.loop_closure_dcs_phi", "1e4",
       [](O& o) { o.optimization_problem.loop_closure_dcs_phi = 1e4; }},
      {"optimization_problem.local_slam_pose_translation_weight", "2e5",
       [](O& o) { o.optimization_problem.local_slam_pose_translation_weight = 2e5; }},
      {"optimization_problem.local_slam_pose_rotation_weight", "3e5",
       [](O& o) { o.optimization_problem.local_slam_pose_rotation_weight = 3e5; }},
      {"optimization_problem.odometry_translation_weight", "0",
       [](O& o) { o.optimization_problem.odometry_translation_weight = 0.0; }},
      {"optimization_problem.odometry_rotation_weight", "2e3",
       [](O& o) { o.optimization_problem.odometry_rotation_weight = 2e3; }},
      {"optimization_problem.ceres_solver_options.max_num_iterations", "25",
       [](O& o) { o.optimization_problem.max_num_iterations = 25; }},
      {"max_num_final_iterations", "100", [](O& o) { o.max_num_final_iterations = 100; }},
      {"max_num_nodes", "5000", [](O& o) { o.max_num_nodes = 5000; }},
      {"max_num_submaps", "64", [](O& o) { o.max_num_submaps = 64; }},
      {"max_points_per_node", "512", [](O& o) { o.max_points_per_node = 512; }},
      {"max_num_constraints", "1000", [](O& o) { o.max_num_constraints = 1000; }},
      {"max_pending_finished_submaps", "4", [](O& o) { o.max_pending_finished_submaps = 4; }},
  };
  return rows;
}

// Cartographer keys accepted as no-ops (set to a value other than Cartographer's default
// where several are accepted).
constexpr NoEffectRow kPoseGraphNoEffectRows[] = {
    {"constraint_builder.global_localization_min_score", "0.7", false},
    {"constraint_builder.log_matches", "false", false},
    {"constraint_builder.fast_correlative_scan_matcher_3d",
     "{ branch_and_bound_depth = 8, linear_z_search_window = 1.0, anything = \"goes\" }", false},
    {"constraint_builder.ceres_scan_matcher_3d",
     "{ occupied_space_weight_0 = 5.0, ceres_solver_options = { max_num_iterations = 10 } }",
     false},
    {"optimization_problem.fixed_frame_pose_translation_weight", "20", false},
    {"optimization_problem.fixed_frame_pose_rotation_weight", "0", false},
    {"optimization_problem.fixed_frame_pose_use_tolerant_loss", "true", false},
    {"optimization_problem.fixed_frame_pose_tolerant_loss_param_a", "-2", false},
    {"optimization_problem.fixed_frame_pose_tolerant_loss_param_b", "3", false},
    {"optimization_problem.acceleration_weight", "50", false},
    {"optimization_problem.rotation_weight", "1e3", false},
    {"optimization_problem.log_solver_summary", "true", false},
    {"optimization_problem.use_online_imu_extrinsics_in_3d", "false", false},
    {"optimization_problem.fix_z_in_3d", "true", false},
    {"optimization_problem.ceres_solver_options.use_nonmonotonic_steps", "false", false},
    {"optimization_problem.ceres_solver_options.num_threads", "4", false},
    {"global_sampling_ratio", "0.01", false},
    {"global_constraint_search_after_n_seconds", "0", false},
    {"log_residual_histograms", "false", false},
};

struct BothParsed {
  bool ok = false;
  app::SlamOptions options;
  std::string error;
};

BothParsed ParseBoth(const std::string& text) {
  BothParsed p;
  p.ok = app::ParseSlamOptions(text, "test.toml", &p.options, &p.error);
  return p;
}

// One key under [pose_graph], written as a dotted key on line 2.
BothParsed ParsePoseGraphKey(const std::string& key, const std::string& value) {
  return ParseBoth("[pose_graph]\n" + key + " = " + value + "\n");
}

TEST(SlamConfigTest, PoseGraphDifferencesSeesEveryField) {
  // A field added to core::PoseGraphOptions2D (or a changed type) changes the size: add it to
  // PoseGraphDifferences(), the rows here, the parser's schema and config/limo-mapper.toml.
  EXPECT_EQ(sizeof(PoseGraphOptions), 256u) << "core::PoseGraphOptions2D changed; see the comment";
  PoseGraphOptions all;
  for (const PoseGraphFieldRow& row : PoseGraphFieldRows()) row.expect(all);
  EXPECT_EQ(PoseGraphDifferences(all, PoseGraphOptions{}).size(), PoseGraphFieldRows().size());
  EXPECT_EQ(PoseGraphFieldRows().size(), 39u);
}

TEST(SlamConfigTest, ShippedConfigEqualsThePoseGraphDefaults) {
  app::SlamOptions options;
  options.pose_graph.max_num_nodes = -1;  // must be overwritten
  options.local.max_range = -1.0;
  std::string error;
  ASSERT_TRUE(app::LoadSlamOptions(kConfigPath, &options, &error)) << error;
  EXPECT_THAT(PoseGraphDifferences(options.pose_graph, PoseGraphOptions{}), IsEmpty());
  EXPECT_THAT(Differences(options.local, Options{}),
              ElementsAre("trajectory_builder_2d.laser_mounting.x"));
}

TEST(SlamConfigTest, ShippedConfigSetsEveryPoseGraphKey) {
  std::set<std::string> in_file;
  try {
    const toml::table root = toml::parse_file(kConfigPath);
    ASSERT_NE(root["pose_graph"].as_table(), nullptr);
    CollectKeys(*root["pose_graph"].as_table(), "pose_graph", &in_file);
  } catch (const toml::parse_error& e) {
    FAIL() << e.description();
  }
  std::set<std::string> expected;
  for (const PoseGraphFieldRow& row : PoseGraphFieldRows()) {
    expected.insert(std::string("pose_graph.") + row.key);
  }
  EXPECT_EQ(in_file, expected);
}

TEST(SlamConfigTest, EachPoseGraphKeyChangesExactlyItsField) {
  for (const PoseGraphFieldRow& row : PoseGraphFieldRows()) {
    SCOPED_TRACE(row.key);
    const BothParsed p = ParsePoseGraphKey(row.key, row.value);
    ASSERT_TRUE(p.ok) << p.error;
    EXPECT_THAT(PoseGraphDifferences(p.options.pose_graph, PoseGraphOptions{}),
                ElementsAre(std::string("pose_graph.") + row.key));
    PoseGraphOptions expected;
    row.expect(expected);
    EXPECT_THAT(PoseGraphDifferences(p.options.pose_graph, expected), IsEmpty());
    EXPECT_THAT(Differences(p.options.local, Options{}), IsEmpty());
  }
}

TEST(SlamConfigTest, BothTablesTogetherAndInTheirTables) {
  const BothParsed p = ParseBoth(R"(
[trajectory_builder_2d]
min_range = 0.3
[pose_graph]
optimize_every_n_nodes = 45
constraint_builder = { min_score = 0.6, fast_correlative_scan_matcher = { branch_and_bound_depth = 5 } }
[pose_graph.optimization_problem.ceres_solver_options]
max_num_iterations = 20
[trajectory_builder_2d.submaps]
num_range_data = 35
)");
  ASSERT_TRUE(p.ok) << p.error;
  Options local;
  local.min_range = 0.3;
  local.submaps.num_range_data = 35;
  EXPECT_THAT(Differences(p.options.local, local), IsEmpty());
  PoseGraphOptions graph;
  graph.optimize_every_n_nodes = 45;
  graph.constraint_builder.min_score = 0.6;
  graph.constraint_builder.fast_correlative_scan_matcher.branch_and_bound_depth = 5;
  graph.optimization_problem.max_num_iterations = 20;
  EXPECT_THAT(PoseGraphDifferences(p.options.pose_graph, graph), IsEmpty());
}

TEST(SlamConfigTest, PoseGraphCompatibilityKeysChangeNothing) {
  for (const NoEffectRow& row : kPoseGraphNoEffectRows) {
    SCOPED_TRACE(row.key);
    const BothParsed p = ParsePoseGraphKey(row.key, row.value);
    ASSERT_TRUE(p.ok) << p.error;
    EXPECT_THAT(PoseGraphDifferences(p.options.pose_graph, PoseGraphOptions{}), IsEmpty());
    EXPECT_THAT(Differences(p.options.local, Options{}), IsEmpty());
  }
}

TEST(SlamConfigTest, PoseGraphCompatibilityKeysWithAnEffectAreRejected) {
  struct Case {
    const char* key;
    const char* value;
    const char* message;
  };
  const Case cases[] = {
      {"constraint_builder.global_localization_min_score", "1.5",
       "global_localization_min_score must be in [0, 1)"},
      {"optimization_problem.odometry_translation_weight", "-1", "odometry_*_weight must be >= 0"},
      {"optimization_problem.odometry_rotation_weight", "nan", "odometry_*_weight must be >= 0"},
      {"optimization_problem.fixed_frame_pose_translation_weight", "-1",
       "fixed_frame_pose_*_weight must be finite and >= 0"},
      {"optimization_problem.fixed_frame_pose_tolerant_loss_param_a", "nan", "param_a must be"},
      {"optimization_problem.fixed_frame_pose_tolerant_loss_param_b", "-1", "_param_b finite"},
      {"optimization_problem.acceleration_weight", "inf",
       "acceleration_weight and rotation_weight"},
      {"optimization_problem.rotation_weight", "-3", "acceleration_weight and rotation_weight"},
      {"optimization_problem.ceres_solver_options.use_nonmonotonic_steps", "true",
       "use_nonmonotonic_steps must be false"},
      {"optimization_problem.ceres_solver_options.num_threads", "0",
       "num_threads must be in [1, 1024]"},
      {"global_sampling_ratio", "2", "global_sampling_ratio must be in [0, 1]"},
      {"global_constraint_search_after_n_seconds", "-1",
       "global_constraint_search_after_n_seconds must be finite"},
      {"overlapping_submaps_trimmer_2d", "{ fresh_submaps_count = 1 }",
       "not supported (submaps are not trimmed here)"},
      {"constraint_builder.fast_correlative_scan_matcher_3d", "8",
       "expected a table, got an integer"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.key);
    const BothParsed p = ParsePoseGraphKey(c.key, c.value);
    ASSERT_FALSE(p.ok);
    EXPECT_THAT(p.error,
                StartsWith("test.toml:2:" + KeyColumn(c.key) + ": pose_graph." + c.key + ": "));
    EXPECT_THAT(p.error, HasSubstr(c.message));
  }
}

TEST(SlamConfigTest, PoseGraphUnknownKeysAnywhere) {
  struct Case {
    const char* text;
    const char* error;
  };
  const Case cases[] = {
      {"[pose_graph.constraint_builder]\nmin_scor = 0.5\n",
       "test.toml:2:1: pose_graph.constraint_builder.min_scor: unknown key"},
      {"[pose_graph]\nfast_correlative_scan_matcher.linear_search_window = 3\n",
       "test.toml:2:1: pose_graph.fast_correlative_scan_matcher: unknown key"},
      {"[pose_graph.optimization_problem]\nmax_num_iterations = 10\n",
       "test.toml:2:1: pose_graph.optimization_problem.max_num_iterations: unknown key"},
      {"[pose_graph.constraint_builder.ceres_scan_matcher_2d]\nrotation_weight = 1\n",
       "test.toml:1:32: pose_graph.constraint_builder.ceres_scan_matcher_2d: unknown key"},
      {"[pose_graph]\nenabled = true\n[pose_graph.trimmer]\nx = 1\n",
       "test.toml:3:13: pose_graph.trimmer: unknown key"},
      {"[trajectory_builder_2d]\noptimize_every_n_nodes = 90\n",
       "test.toml:2:1: trajectory_builder_2d.optimize_every_n_nodes: unknown key"},
      {"[pose_graph]\nmin_range = 0.5\n", "test.toml:2:1: pose_graph.min_range: unknown key"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.text);
    const BothParsed p = ParseBoth(c.text);
    ASSERT_FALSE(p.ok);
    EXPECT_EQ(p.error, c.error);
  }
}

TEST(SlamConfigTest, PoseGraphWrongTypes) {
  struct Case {
    const char* key;
    const char* value;
    const char* message;
  };
  const Case cases[] = {
      {"enabled", "1", "expected a boolean (true or false), got an integer"},
      {"optimize_every_n_nodes", "90.0", "expected an integer, got a float"},
      {"constraint_builder.min_score", "\"0.5\"", "expected a number, got a string"},
      {"constraint_builder.fast_correlative_scan_matcher.branch_and_bound_depth", "7.5",
       "expected an integer, got a float"},
      {"constraint_builder.ceres_scan_matcher.solver", "1", "expected a string, got an integer"},
      {"constraint_builder", "3", "expected a table, got an integer"},
      {"optimization_problem.ceres_solver_options", "[50]", "expected a table, got an array"},
      {"max_num_nodes", "3000000000", "3000000000 is out of the range of a 32-bit integer"},
      {"optimization_problem.ceres_solver_options.num_threads", "7.0",
       "expected an integer, got a float"},
      {"constraint_builder.log_matches", "1", "expected a boolean (true or false), got an integer"},
      {"constraint_builder.fast_correlative_scan_matcher_3d", "\"none\"",
       "expected a table, got a string"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(std::string(c.key) + " = " + c.value);
    const BothParsed p = ParsePoseGraphKey(c.key, c.value);
    ASSERT_FALSE(p.ok);
    EXPECT_THAT(p.error, MatchesRegex("test\\.toml:2:[0-9]+: pose_graph\\..*"));
    EXPECT_THAT(p.error, HasSubstr(std::string("pose_graph.") + c.key + ": "));
    EXPECT_THAT(p.error, HasSubstr(c.message));
  }
  const BothParsed array_of_tables = ParseBoth("[[pose_graph]]\nenabled = true\n");
  ASSERT_FALSE(array_of_tables.ok);
  EXPECT_THAT(array_of_tables.error, HasSubstr("pose_graph: expected a table, got an array"));
  const BothParsed solver =
      ParsePoseGraphKey("constraint_builder.ceres_scan_matcher.solver", "\"g2o\"");
  ASSERT_FALSE(solver.ok);
  EXPECT_THAT(solver.error, HasSubstr("pose_graph.constraint_builder.ceres_scan_matcher.solver: "
                                      "unknown solver \"g2o\""));
  const BothParsed kernel =
      ParsePoseGraphKey("optimization_problem.loop_closure_robust_kernel", "\"tukey\"");
  ASSERT_FALSE(kernel.ok);
  EXPECT_THAT(kernel.error, HasSubstr("pose_graph.optimization_problem.loop_closure_robust_kernel: "
                                      "unknown kernel \"tukey\" (expected \"huber\" or \"dcs\")"));
}

TEST(SlamConfigTest, PoseGraphOutOfRangeValuesNameTheKeyAndLine) {
  struct Case {
    const char* key;
    const char* value;
    const char* message;  // part of core::ValidatePoseGraphOptions2D's message
  };
  const Case cases[] = {
      {"optimize_every_n_nodes", "-1", "optimize_every_n_nodes"},
      {"constraint_builder.sampling_ratio", "1.5", "sampling_ratio"},
      {"constraint_builder.max_constraint_distance", "-1", "max_constraint_distance"},
      {"constraint_builder.min_score", "1", "min_score"},
      {"constraint_builder.min_translation_information_ratio", "1.5",
       "min_translation_information_ratio"},
      {"constraint_builder.min_translation_information_ratio", "-0.1",
       "min_translation_information_ratio"},
      {"constraint_builder.linear_search_window_growth", "-0.1", "linear_search_window_growth"},
      {"constraint_builder.angular_search_window_growth", "2", "angular_search_window_growth"},
      {"constraint_builder.max_linear_search_window", "1", "max_linear_search_window"},
      {"constraint_builder.max_angular_search_window", "4", "max_angular_search_window"},
      {"constraint_builder.loop_closure_translation_weight", "0", "loop_closure_*_weight"},
      {"constraint_builder.loop_closure_rotation_weight", "nan", "loop_closure_*_weight"},
      {"constraint_builder.fast_correlative_scan_matcher.linear_search_window", "-1",
       "linear_search_window"},
      {"constraint_builder.fast_correlative_scan_matcher.angular_search_window", "4",
       "angular_search_window"},
      {"constraint_builder.fast_correlative_scan_matcher.branch_and_bound_depth", "13",
       "branch_and_bound_depth"},
      {"constraint_builder.ceres_scan_matcher.occupied_space_weight", "0", "occupied_space_weight"},
      {"constraint_builder.ceres_scan_matcher.ceres_solver_options.max_num_iterations", "0",
       "max_num_iterations"},
      {"constraint_builder.ceres_scan_matcher.ceres_solver_options.num_threads", "0",
       "num_threads"},
      {"matcher_translation_weight", "-5", "matcher_*_weight"},
      {"optimization_problem.huber_scale", "0", "huber_scale"},
      {"optimization_problem.loop_closure_dcs_phi", "0", "loop_closure_dcs_phi"},
      {"optimization_problem.local_slam_pose_rotation_weight", "inf", "local_slam_pose_*_weight"},
      {"optimization_problem.ceres_solver_options.max_num_iterations", "0", "max_num_iterations"},
      {"max_num_final_iterations", "0", "max_num_final_iterations"},
      {"max_num_nodes", "0", "max_num_nodes"},
      {"max_num_submaps", "0", "max_num_submaps"},
      {"max_points_per_node", "20000", "max_points_per_node"},
      {"max_num_constraints", "-1", "max_num_constraints"},
      {"max_pending_finished_submaps", "31", "max_pending_finished_submaps"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.key);
    // The bad key on line 4, between valid ones.
    const BothParsed p = ParseBoth(std::string("[pose_graph]\nenabled = true\n\n") + c.key + " = " +
                                   c.value + "\nglobal_sampling_ratio = 0.01\n");
    ASSERT_FALSE(p.ok);
    EXPECT_THAT(p.error,
                StartsWith("test.toml:4:" + KeyColumn(c.key) + ": pose_graph." + c.key + ": "));
    EXPECT_THAT(p.error, HasSubstr(c.message));
  }
}

TEST(SlamConfigTest, APoseGraphConstraintBetweenKeysNamesTheFirstOfThem) {
  // max_num_nodes * max_points_per_node is bounded: each alone is fine, together they fail.
  const BothParsed p =
      ParseBoth("[pose_graph]\nmax_points_per_node = 4096\nmax_num_nodes = 1000000\n");
  ASSERT_FALSE(p.ok);
  EXPECT_THAT(p.error, StartsWith("test.toml:2:1: pose_graph.max_points_per_node: "));
  EXPECT_THAT(p.error, HasSubstr("max_num_nodes * max_points_per_node"));
  EXPECT_TRUE(ParsePoseGraphKey("max_points_per_node", "4096").ok);
  EXPECT_TRUE(ParsePoseGraphKey("max_num_nodes", "1000000").ok);
}

TEST(SlamConfigTest, TheLocalLoaderValidatesAndIgnoresThePoseGraph) {
  Options options;
  std::string error;
  ASSERT_TRUE(app::ParseLocalSlamOptions(
      "[trajectory_builder_2d]\nmax_range = 12.0\n[pose_graph]\nmax_num_nodes = 100\n", "t.toml",
      &options, &error))
      << error;
  Options expected;
  expected.max_range = 12.0;
  EXPECT_THAT(Differences(options, expected), IsEmpty());
  EXPECT_FALSE(app::ParseLocalSlamOptions(
      "[trajectory_builder_2d]\nmax_range = 12.0\n[pose_graph.constraint_builder]\nmin_score = 2\n",
      "t.toml", &options, &error));
  EXPECT_THAT(error, StartsWith("t.toml:4:1: pose_graph.constraint_builder.min_score: "));
  EXPECT_FALSE(
      app::ParseLocalSlamOptions("[pose_graph]\nmax_num_node = 1\n", "t.toml", &options, &error));
  EXPECT_EQ(error, "t.toml:2:1: pose_graph.max_num_node: unknown key");
  EXPECT_EQ(options.max_range, 12.0);  // untouched by the failures
}

TEST(SlamConfigTest, SlamOptionsAreUntouchedOnFailure) {
  app::SlamOptions options;
  options.local.max_range = 123.0;
  options.pose_graph.max_num_nodes = 77;
  std::string error;
  EXPECT_FALSE(app::ParseSlamOptions(
      "[trajectory_builder_2d]\nmax_range = 5.0\n[pose_graph]\nmax_num_nodes = 5\nbad = 1\n",
      "t.toml", &options, &error));
  EXPECT_EQ(error, "t.toml:5:1: pose_graph.bad: unknown key");
  EXPECT_EQ(options.local.max_range, 123.0);
  EXPECT_EQ(options.pose_graph.max_num_nodes, 77);
  // The reserved tables are skipped as for the local loader, and only those.
  const std::string_view reserved[] = {"lidar"};
  EXPECT_TRUE(app::ParseSlamOptions("[lidar]\nx = 1\n[pose_graph]\nmax_num_nodes = 5\n", "t.toml",
                                    &options, &error, reserved))
      << error;
  EXPECT_EQ(options.pose_graph.max_num_nodes, 5);
  EXPECT_FALSE(app::ParseSlamOptions("[lidar]\nx = 1\n", "t.toml", &options, &error, {}));
}

TEST(SlamConfigTest, LoadSlamOptionsReadsAFile) {
  std::filesystem::create_directories(LIMO_TEST_TMP_DIR);
  app::SlamOptions options;
  std::string error;
  const std::string missing = std::string(LIMO_TEST_TMP_DIR) + "/no_such_slam_config.toml";
  EXPECT_FALSE(app::LoadSlamOptions(missing, &options, &error));
  EXPECT_THAT(error, StartsWith(missing + ": cannot open: "));
  const std::string bad = std::string(LIMO_TEST_TMP_DIR) + "/bad_pose_graph_config.toml";
  std::ofstream(bad) << "[pose_graph]\n\nmax_num_submaps = 0\n";
  EXPECT_FALSE(app::LoadSlamOptions(bad, &options, &error));
  EXPECT_THAT(error, StartsWith(bad + ":3:1: pose_graph.max_num_submaps: "));
  const std::string good = std::string(LIMO_TEST_TMP_DIR) + "/good_pose_graph_config.toml";
  std::ofstream(good) << "[trajectory_builder_2d]\nmax_range = 12.0\n[pose_graph]\nenabled = "
                         "false\n";
  ASSERT_TRUE(app::LoadSlamOptions(good, &options, &error)) << error;
  EXPECT_EQ(options.local.max_range, 12.0);
  EXPECT_FALSE(options.pose_graph.enabled);
}

}  // namespace
