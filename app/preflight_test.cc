// app::CheckDaemonCanRun and its parts: the memory the capacities need against the budget and
// the machine, with the consumers named; the output folder's probe.

#include "app/preflight.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "app/daemon_config.h"

namespace {

using ::testing::EndsWith;
using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;

constexpr uint64_t kGiB = uint64_t{1} << 30;

app::DaemonConfig Parse(const std::string& text) {
  app::DaemonConfig config;
  std::string error;
  EXPECT_TRUE(app::ParseDaemonConfig(text, "t.toml", "", &config, &error)) << error;
  return config;
}

TEST(PreflightTest, FormatBytes) {
  EXPECT_EQ(app::FormatBytes(512), "512 bytes");
  EXPECT_EQ(app::FormatBytes(1536), "1.5 KiB");
  EXPECT_EQ(app::FormatBytes(16 * kGiB), "16 GiB");
  EXPECT_EQ(app::FormatBytes(17 * kGiB + kGiB / 5), "17.2 GiB");
  EXPECT_EQ(app::FormatBytes(3 * (kGiB << 10)), "3 TiB");
}

TEST(PreflightTest, ShippedConfigsFitTheDefaultBudget) {
  for (const char* name :
       {"limo-mapper.toml", "sim-robot.toml", "freiburg.toml", "revo_lds.toml"}) {
    app::DaemonConfig config;
    std::string error;
    ASSERT_TRUE(
        app::LoadDaemonConfig(std::string(LIMO_SOURCE_DIR) + "/config/" + name, &config, &error))
        << error;
    const app::MemoryEstimate estimate = app::EstimateDaemonMemory(config);
    EXPECT_TRUE(app::CheckDaemonMemory(config, 0, &error))
        << name << ": " << error << " (" << app::FormatBytes(estimate.total_bytes) << ")";
    EXPECT_LT(estimate.total_bytes, 4096 * (uint64_t{1} << 20)) << name;
  }
}

TEST(PreflightTest, EstimateAddsUpAndIsSortedLargestFirst) {
  const app::MemoryEstimate e = app::EstimateDaemonMemory(app::DaemonConfig{});
  ASSERT_GE(e.items.size(), 8u);
  uint64_t sum = 0;
  for (std::size_t i = 0; i < e.items.size(); ++i) {
    sum += e.items[i].bytes;
    if (i > 0) {
      EXPECT_GE(e.items[i - 1].bytes, e.items[i].bytes) << e.items[i].what;
    }
  }
  EXPECT_EQ(sum, e.total_bytes);
  // Default node points: 20000 x 1024 x 8 bytes.
  bool found = false;
  for (const app::MemoryItem& item : e.items) {
    if (item.what == "pose_graph.max_num_nodes x max_points_per_node = 20000 x 1024 points") {
      EXPECT_EQ(item.bytes, 20000u * 1024u * 8u);
      found = true;
    }
  }
  EXPECT_TRUE(found);
  // Without global SLAM the pose graph's storage is not counted.
  app::DaemonConfig local;
  local.pose_graph.enabled = false;
  EXPECT_LT(app::EstimateDaemonMemory(local).total_bytes + 20000u * 1024u * 8u, e.total_bytes);
}

TEST(PreflightTest, NodePointsOverTheBudgetAreRefusedWithTheirKeys) {
  const app::DaemonConfig config =
      Parse("[pose_graph]\nmax_num_nodes = 2097152\nmax_points_per_node = 1024\n");
  std::string error;
  EXPECT_FALSE(app::CheckDaemonMemory(config, 0, &error));
  EXPECT_THAT(error, StartsWith("needs "));
  EXPECT_THAT(error, HasSubstr(" GiB: pose_graph.max_num_nodes x max_points_per_node = 2097152 x "
                               "1024 points = 16 GiB; "));
  EXPECT_THAT(error, EndsWith("; over realtime.memory_budget_mib = 4096"));
  // A larger budget lets it through (when the machine is not asked).
  app::DaemonConfig generous = config;
  generous.realtime.memory_budget_mib = 1048576;
  EXPECT_TRUE(app::CheckDaemonMemory(generous, 0, &error)) << error;
  // But not past the machine's memory.
  EXPECT_FALSE(app::CheckDaemonMemory(generous, 8 * kGiB, &error));
  EXPECT_THAT(error, EndsWith("; more than the 8 GiB of physical memory"));
  EXPECT_THAT(error, Not(HasSubstr("memory_budget_mib")));
}

TEST(PreflightTest, HugeSubmapGridsAreRefused) {
  const app::DaemonConfig config = Parse(
      "[trajectory_builder_2d.submaps.grid_options_2d]\nnum_x_cells = 16384\n"
      "num_y_cells = 16384\n");
  std::string error;
  EXPECT_FALSE(app::CheckDaemonMemory(config, 0, &error));
  EXPECT_THAT(error, HasSubstr("16384 x 16384 cells"));
  EXPECT_THAT(error, HasSubstr("trajectory_builder_2d.submaps.max_num_finished_submaps = 256 "
                               "finished submaps of 16384 x 16384 cells = 128 GiB"));
  EXPECT_THAT(error, EndsWith("; over realtime.memory_budget_mib = 4096"));
}

TEST(PreflightTest, TheBudgetIsAKey) {
  app::DaemonConfig config = Parse("[realtime]\nmemory_budget_mib = 64\n");
  EXPECT_EQ(config.realtime.memory_budget_mib, 64.0);
  std::string error;
  EXPECT_FALSE(app::CheckDaemonMemory(config, 0, &error));  // the defaults need more
  EXPECT_THAT(error, EndsWith("; over realtime.memory_budget_mib = 64"));
}

TEST(PreflightTest, OutputDirectoryIsCreatedAndProbed) {
  const std::string dir = std::string(LIMO_TEST_TMP_DIR) + "/preflight_out/new";
  std::filesystem::remove_all(dir);
  std::string error;
  ASSERT_TRUE(app::CheckOutputDirectory(dir, &error)) << error;
  EXPECT_TRUE(std::filesystem::is_directory(dir));
  EXPECT_TRUE(std::filesystem::is_empty(dir));                   // the probe is gone
  ASSERT_TRUE(app::CheckOutputDirectory(dir, &error)) << error;  // and again, existing

  // Root ignores permission bits; a folder under a regular file cannot be made by anyone.
  const std::string file = std::string(LIMO_TEST_TMP_DIR) + "/preflight_out/file";
  {
    FILE* f = std::fopen(file.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fclose(f);
  }
  EXPECT_FALSE(app::CheckOutputDirectory(file + "/sub", &error));
  EXPECT_EQ(error, "output.directory: " + file + "/sub is not writable: Not a directory");
  EXPECT_FALSE(app::CheckOutputDirectory(file, &error));
  EXPECT_THAT(error, StartsWith("output.directory: " + file + " is not writable: "));

  app::DaemonConfig config;
  config.output.directory = file + "/sub";
  EXPECT_FALSE(app::CheckDaemonCanRun(config, &error));
  EXPECT_EQ(error, "output.directory: " + file + "/sub is not writable: Not a directory");
  config.output.directory = dir;
  EXPECT_TRUE(app::CheckDaemonCanRun(config, &error)) << error;
}

}  // namespace
