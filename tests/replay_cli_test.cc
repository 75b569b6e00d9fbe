// limo-mapper replay end to end: a CARMEN log written here from the simulated room (FLASER
// lines with their odometry), plain and bzip2-compressed, gives the map files, the
// trajectory (with the log's own time stamps, close to the truth) and the JSON figures;
// bad input gives a clear error and the right exit code. The Freiburg logs' replays are in
// freiburg_replay_test.

#include <bzlib.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "sim_hal/world_2d.h"
#include "sim_scans.h"
#include "tests/support/run_limo_mapper.h"

namespace {

namespace fs = std::filesystem;
using tests::RunLimoMapper;

// Each test has its own folder: ctest runs them as separate processes, in parallel.
std::string TestDir() {
  const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = std::string(info->test_suite_name()) + "." + info->name();
  for (char& c : name) {
    if (c == '/') c = '_';
  }
  return std::string(LIMO_TEST_TMP_DIR) + "/replay_cli_test/" + name;
}

struct TruthPose {
  double time_s;
  sim::Pose2D pose;
};

// 180 beams over the front half, 1 degree apart from -90 degrees, like the Freiburg SICKs;
// Unix-like time stamps with 6 decimals. Returns the true poses.
std::vector<TruthPose> WriteLog(const std::string& path, int num_scans) {
  const sim::World2D world = tests::slam::MakeRoom();
  const tests::slam::Motion motion;
  std::ofstream out(path);
  out << "# CARMEN log written by replay_cli_test\nPARAM robot_name sim\n";
  std::vector<TruthPose> truth;
  for (int i = 0; i < num_scans; ++i) {
    const int64_t t_ns = static_cast<int64_t>(i) * tests::slam::kSecond / 5;
    const sim::Pose2D pose = motion.PoseAt(t_ns);
    const double time_s = 976052857.337530 + static_cast<double>(t_ns) * 1e-9;
    char stamp[32];
    std::snprintf(stamp, sizeof(stamp), "%.6f", time_s);
    const tests::slam::Motion odom_motion{motion.radius * 1.04, motion.speed * 1.04, 0.0};
    const sim::Pose2D odom = odom_motion.PoseAt(t_ns);
    out << "FLASER 180";
    for (int k = 0; k < 180; ++k) {
      const double angle = pose.theta - M_PI / 2 + k * M_PI / 180;
      const auto hit = world.CastRay({pose.x, pose.y}, angle, 80.0);
      char reading[16];
      std::snprintf(reading, sizeof(reading), " %.2f", hit.has_value() ? hit->range : 81.83);
      out << reading;
    }
    char poses[160];
    std::snprintf(poses, sizeof(poses), " %.6f %.6f %.6f %.6f %.6f %.6f", odom.x, odom.y,
                  odom.theta, odom.x, odom.y, odom.theta);
    out << poses << " " << stamp << " sim " << i * 0.2 << "\n";
    truth.push_back({std::stod(stamp), pose});
  }
  return truth;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// `text` compressed as a bzip2 stream (empty on failure).
std::string Bzip2(const std::string& text) {
  std::string packed(text.size() + 1024, '\0');
  unsigned int size = static_cast<unsigned int>(packed.size());
  if (BZ2_bzBuffToBuffCompress(packed.data(), &size, const_cast<char*>(text.data()),
                               static_cast<unsigned int>(text.size()), 9, 0, 0) != BZ_OK) {
    return {};
  }
  packed.resize(size);
  return packed;
}

double JsonNumber(const std::string& json, const std::string& key) {
  const std::size_t at = json.find("\"" + key + "\":");
  if (at == std::string::npos) return std::nan("");
  return std::stod(json.substr(at + key.size() + 3));
}

class ReplayCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::remove_all(kTmp);
    fs::create_directories(kTmp);
  }
  const std::string kTmp = TestDir();
};

TEST_F(ReplayCliTest, WritesMapTrajectoryAndFigures) {
  const std::string log = kTmp + "/room.clf";
  const std::vector<TruthPose> truth = WriteLog(log, 150);
  const std::string out = kTmp + "/out";
  // Local SLAM alone: this log's odometry is 4% long, and global SLAM's odometry constraints
  // at Cartographer's weight (1e5, equal to the local SLAM links) pull the trajectory to
  // 0.10 m off; global SLAM is checked on the Freiburg logs and by the daemon tests.
  const tests::CommandOutcome o =
      RunLimoMapper("replay " + log + " --out " + out + " --json --no-loop-closure");
  ASSERT_EQ(o.exit_code, 0) << o.output;
  EXPECT_NE(o.output.find("\"loop_closure\": false"), std::string::npos) << o.output;
  EXPECT_EQ(JsonNumber(o.output, "scans"), 150.0) << o.output;
  EXPECT_NEAR(JsonNumber(o.output, "data_seconds"), 149 * 0.2, 1e-3);
  for (const char* key : {"wall_seconds", "realtime_factor", "mean_scan_us", "p99_scan_us"}) {
    EXPECT_GT(JsonNumber(o.output, key), 0.0) << key << " in " << o.output;
  }
  EXPECT_GE(JsonNumber(o.output, "submaps"), 1.0);
  for (const char* file : {"map.pgm", "map.yaml", "map.png", "trajectory.png", "trajectory.txt"}) {
    EXPECT_TRUE(fs::is_regular_file(out + "/" + file)) << file;
  }
  const std::string yaml = ReadFile(out + "/map.yaml");
  for (const char* field : {"image: map.pgm", "resolution: 0.05", "negate: 0",
                            "occupied_thresh: 0.65", "free_thresh: 0.196", "origin: ["}) {
    EXPECT_NE(yaml.find(field), std::string::npos) << field << " in\n" << yaml;
  }
  const std::string pgm = ReadFile(out + "/map.pgm");
  ASSERT_EQ(pgm.substr(0, 2), "P5");
  int counts[256] = {};
  for (std::size_t i = pgm.size() / 2; i < pgm.size(); ++i) ++counts[static_cast<uint8_t>(pgm[i])];
  EXPECT_GT(counts[254], 100);  // free
  EXPECT_GT(counts[0], 20);     // occupied
  EXPECT_GT(counts[205], 10);   // unknown

  // One line per scan, each with the log's own time stamp, close to the truth (the local
  // frame is the first pose's; the robot starts at the origin heading along x).
  std::ifstream trajectory(out + "/trajectory.txt");
  std::string line;
  std::size_t n = 0;
  double worst = 0.0;
  while (std::getline(trajectory, line)) {
    if (line.empty() || line[0] == '#') continue;
    double t = 0, x = 0, y = 0, theta = 0;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf %lf %lf %lf", &t, &x, &y, &theta), 4) << line;
    ASSERT_LT(n, truth.size());
    EXPECT_EQ(std::llround(t * 1e6), std::llround(truth[n].time_s * 1e6)) << line;
    worst = std::max(worst, std::hypot(x - truth[n].pose.x, y - truth[n].pose.y));
    ++n;
  }
  EXPECT_EQ(n, truth.size());
  EXPECT_LT(worst, 0.08);  // the odometry alone is 4% long: about 1 m off by the end

  // The per-scan constraint report: a line per trajectory entry with its time, -1 for the
  // first scan (not matched) and a ratio in [0, 1] for the others; the room holds every scan
  // (the summary's weak share is 0 and its median well above the corridor-like 0.05).
  std::ifstream constraints(out + "/scan_constraints.txt");
  std::size_t lines = 0;
  int unmatched = 0;
  while (std::getline(constraints, line)) {
    if (line.empty() || line[0] == '#') continue;
    double t = 0, ratio = 0;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf %lf", &t, &ratio), 2) << line;
    ASSERT_LT(lines, truth.size());
    EXPECT_EQ(std::llround(t * 1e6), std::llround(truth[lines].time_s * 1e6)) << line;
    if (ratio < 0.0) {
      ++unmatched;
    } else {
      EXPECT_LE(ratio, 1.0) << line;
    }
    ++lines;
  }
  EXPECT_EQ(lines, truth.size());
  EXPECT_EQ(unmatched, 1);
  EXPECT_GT(JsonNumber(o.output, "constraint_ratio_median"), 0.1) << o.output;
  EXPECT_EQ(JsonNumber(o.output, "weakly_constrained_share"), 0.0) << o.output;
}

TEST_F(ReplayCliTest, ReadsBzip2AndTheCeresBackend) {
  const std::string log = kTmp + "/room.clf";
  WriteLog(log, 60);
  const std::string packed = Bzip2(ReadFile(log));
  ASSERT_FALSE(packed.empty());
  const std::string bz2 = kTmp + "/room.clf.bz2";
  std::ofstream(bz2, std::ios::binary) << packed;
  const tests::CommandOutcome lm =
      RunLimoMapper("replay " + bz2 + " --out " + kTmp + "/lm --json --no-images");
  ASSERT_EQ(lm.exit_code, 0) << lm.output;
  EXPECT_EQ(JsonNumber(lm.output, "scans"), 60.0);
  const tests::CommandOutcome ceres =
      RunLimoMapper("replay " + bz2 + " --solver ceres --out " + kTmp + "/ceres --json");
  ASSERT_EQ(ceres.exit_code, 0) << ceres.output;
  EXPECT_NE(ceres.output.find("\"solver\": \"ceres\""), std::string::npos) << ceres.output;
  EXPECT_FALSE(fs::exists(kTmp + "/lm/map.pgm"));  // --no-images
  EXPECT_TRUE(fs::exists(kTmp + "/ceres/map.pgm"));
}

TEST_F(ReplayCliTest, BadInputGivesClearErrors) {
  const tests::CommandOutcome missing = RunLimoMapper("replay " + kTmp + "/nothing.clf");
  EXPECT_EQ(missing.exit_code, 2) << missing.output;
  EXPECT_NE(missing.output.find("nothing.clf"), std::string::npos) << missing.output;

  const std::string garbage = kTmp + "/garbage.clf";
  {
    std::ofstream out(garbage, std::ios::binary);
    for (int i = 0; i < 5000; ++i) out.put(static_cast<char>((i * 7919) & 0xff));
  }
  const tests::CommandOutcome junk = RunLimoMapper("replay " + garbage + " --out " + kTmp);
  EXPECT_EQ(junk.exit_code, 1) << junk.output;
  EXPECT_NE(junk.output.find("no laser records"), std::string::npos) << junk.output;

  const std::string log = kTmp + "/room.clf";
  WriteLog(log, 20);
  const std::string packed = Bzip2(ReadFile(log));
  ASSERT_FALSE(packed.empty());
  const std::string truncated = kTmp + "/cut.clf.bz2";
  std::ofstream(truncated, std::ios::binary) << packed.substr(0, packed.size() / 2);
  const tests::CommandOutcome cut = RunLimoMapper("replay " + truncated + " --out " + kTmp);
  EXPECT_EQ(cut.exit_code, 1) << cut.output;
  EXPECT_NE(cut.output.find("cut.clf.bz2"), std::string::npos) << cut.output;

  const tests::CommandOutcome solver = RunLimoMapper("replay " + log + " --solver gauss");
  EXPECT_EQ(solver.exit_code, 2) << solver.output;
  EXPECT_NE(solver.output.find("gauss"), std::string::npos) << solver.output;

  const std::string config = kTmp + "/bad.toml";
  std::ofstream(config) << "[trajectory_builder_2d.submaps]\nnum_range_dat = 35\n";
  const tests::CommandOutcome bad = RunLimoMapper("replay " + log + " --config " + config);
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_NE(bad.output.find("num_range_dat"), std::string::npos) << bad.output;
}

// Deterministic: the same log gives a byte-identical trajectory file (the same check on
// Intel is in freiburg_replay_test).
TEST_F(ReplayCliTest, SameLogGivesTheSameTrajectoryFile) {
  const std::string log = kTmp + "/room.clf";
  WriteLog(log, 120);
  std::string trajectories[2];
  for (int run = 0; run < 2; ++run) {
    const std::string out = kTmp + "/run" + std::to_string(run);
    const tests::CommandOutcome o = RunLimoMapper("replay " + log + " --no-images --out " + out);
    ASSERT_EQ(o.exit_code, 0) << o.output;
    trajectories[run] = ReadFile(out + "/trajectory.txt");
  }
  EXPECT_GT(trajectories[0].size(), 1000u);
  EXPECT_TRUE(trajectories[0] == trajectories[1]);
}

}  // namespace
