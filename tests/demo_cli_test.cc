// limo-mapper demo as a user runs it: --json prints one object with the metrics and the
// files it wrote (which exist and are maps), the text output names the same figures, and bad
// arguments are refused with a message that names them.

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

namespace {

struct Outcome {
  int exit_code = -1;
  std::string out;  // stdout only
  std::string all;  // stdout, then stderr
};

Outcome RunLimoMapper(const std::string& arguments) {
  // Per test: ctest runs the tests as separate processes, in parallel.
  const std::string err_path = std::string(LIMO_TEST_TMP_DIR) + "/demo_cli_stderr_" +
                               ::testing::UnitTest::GetInstance()->current_test_info()->name() +
                               ".txt";
  std::filesystem::create_directories(LIMO_TEST_TMP_DIR);
  const std::string command = std::string(LIMO_MAPPER_BIN) + " " + arguments + " 2>" + err_path;
  Outcome outcome;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return outcome;
  std::array<char, 4096> buffer{};
  size_t n = 0;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0) {
    outcome.out.append(buffer.data(), n);
  }
  const int status = pclose(pipe);
  outcome.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream err(err_path);
  outcome.all = outcome.out + std::string(std::istreambuf_iterator<char>(err), {});
  return outcome;
}

// The number after "key": in a flat scan of the JSON text (our output has unique keys).
double NumberAfter(const std::string& json, const std::string& key, std::size_t from = 0) {
  const std::size_t at = json.find("\"" + key + "\": ", from);
  if (at == std::string::npos) return -1e300;
  return std::stod(json.substr(at + key.size() + 4));
}

TEST(DemoCli, JsonPrintsOneObjectWithTheMetricsAndWritesTheMap) {
  const std::string out_dir = std::string(LIMO_TEST_TMP_DIR) + "/demo_cli_out";
  std::filesystem::remove_all(out_dir);
  const Outcome o = RunLimoMapper("demo --json --waypoints 3 --out " + out_dir);
  ASSERT_EQ(o.exit_code, 0) << o.all;
  // One line, one object.
  ASSERT_FALSE(o.out.empty());
  EXPECT_EQ(o.out.front(), '{') << o.out;
  EXPECT_EQ(o.out.find('\n'), o.out.size() - 1) << o.out;
  EXPECT_EQ(o.out[o.out.size() - 2], '}') << o.out;
  for (const char* key : {"world",
                          "solver",
                          "scans",
                          "sim_seconds",
                          "wall_seconds",
                          "path_length_m",
                          "waypoints_reached",
                          "waypoints_total",
                          "path_completed",
                          "ate",
                          "odometry_ate",
                          "rms_m",
                          "max_m",
                          "final_m",
                          "rotation_rms_deg",
                          "wall_match",
                          "occupied_cells",
                          "fraction_within_0_10_m",
                          "mean_distance_m",
                          "p95_distance_m",
                          "coverage",
                          "wall_samples_seen",
                          "wall_samples_total",
                          "lidar_revolutions",
                          "lidar_checksum_errors",
                          "chassis_commands",
                          "odometry_samples",
                          "out_dir",
                          "files"}) {
    EXPECT_NE(o.out.find(std::string("\"") + key + "\": "), std::string::npos) << key;
  }
  EXPECT_NE(o.out.find("\"world\": \"apartment.world (built in)\""), std::string::npos);
  EXPECT_NE(o.out.find("\"path_completed\": true"), std::string::npos) << o.out;
  EXPECT_EQ(NumberAfter(o.out, "waypoints_reached"), 3.0);
  EXPECT_GT(NumberAfter(o.out, "scans"), 100.0);
  const double ate = NumberAfter(o.out, "rms_m", o.out.find("\"ate\""));
  const double odometry_ate = NumberAfter(o.out, "rms_m", o.out.find("\"odometry_ate\""));
  EXPECT_GE(ate, 0.0);
  EXPECT_LT(ate, 0.05);
  EXPECT_GT(odometry_ate, ate);
  EXPECT_GT(NumberAfter(o.out, "fraction_within_0_10_m"), 0.9);
  for (const char* file :
       {"map.pgm", "map.yaml", "map.png", "trajectory.png", "trajectory.txt", "ground_truth.txt"}) {
    const std::string path = out_dir + "/" + file;
    EXPECT_NE(o.out.find(path), std::string::npos) << file;
    ASSERT_TRUE(std::filesystem::exists(path)) << path;
    EXPECT_GT(std::filesystem::file_size(path), 20u) << path;
  }
  std::ifstream yaml(out_dir + "/map.yaml");
  const std::string text((std::istreambuf_iterator<char>(yaml)), {});
  EXPECT_NE(text.find("resolution: 0.05"), std::string::npos) << text;
}

TEST(DemoCli, TextOutputNamesTheFigures) {
  const std::string out_dir = std::string(LIMO_TEST_TMP_DIR) + "/demo_cli_text";
  const Outcome o = RunLimoMapper("demo --waypoints 2 --out " + out_dir);
  ASSERT_EQ(o.exit_code, 0) << o.all;
  EXPECT_NE(o.out.find("ATE rms"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("odometry:"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("within 0.10 m of a wall"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find(out_dir + "/map.pgm"), std::string::npos) << o.out;
  EXPECT_NE(o.all.find("s simulated"), std::string::npos) << o.all;  // the progress line
}

TEST(DemoCli, BadArgumentsAreNamed) {
  Outcome o = RunLimoMapper("demo --solver gauss");
  EXPECT_EQ(o.exit_code, 2);
  EXPECT_NE(o.all.find("gauss"), std::string::npos) << o.all;
  o = RunLimoMapper("demo --world /nonexistent/flat.world");
  EXPECT_EQ(o.exit_code, 1);
  EXPECT_NE(o.all.find("/nonexistent/flat.world: No such file or directory"), std::string::npos)
      << o.all;
  const std::string bad = std::string(LIMO_TEST_TMP_DIR) + "/bad.world";
  std::ofstream(bad) << "wall 0 0 1 0\nwaypoint 1 x\n";
  o = RunLimoMapper("demo --world " + bad);
  EXPECT_EQ(o.exit_code, 1);
  EXPECT_NE(o.all.find(bad + ":2: 'x' is not a number"), std::string::npos) << o.all;
  o = RunLimoMapper("demo --waypoints -1");
  EXPECT_EQ(o.exit_code, 2);
  EXPECT_NE(o.all.find("--waypoints"), std::string::npos) << o.all;
}

// --config maps with a TOML file's SLAM options instead of the demo's: Cartographer's own
// (config/revo_lds.toml: an 8 m range, no odometry integration) give another trajectory; a
// bad value is named with its key, a missing file with its path.
TEST(DemoCli, ConfigGivesTheSlamOptions) {
  const std::string out_dir = std::string(LIMO_TEST_TMP_DIR) + "/demo_cli_config";
  const std::string run = "demo --json --skip-dataset --waypoints 2 --out " + out_dir;
  const Outcome own = RunLimoMapper(run);
  ASSERT_EQ(own.exit_code, 0) << own.all;
  const Outcome revo = RunLimoMapper(run + " --config " + LIMO_CONFIG_DIR + "/revo_lds.toml");
  ASSERT_EQ(revo.exit_code, 0) << revo.all;
  const double own_ate = NumberAfter(own.out, "rms_m");
  const double revo_ate = NumberAfter(revo.out, "rms_m");
  EXPECT_GT(own_ate, 0.0) << own.out;
  EXPECT_GT(revo_ate, 0.0) << revo.out;
  EXPECT_NE(own_ate, revo_ate);
  const std::string bad = std::string(LIMO_TEST_TMP_DIR) + "/demo_cli_bad.toml";
  std::ofstream(bad) << "[trajectory_builder_2d]\nmax_range = -1.0\n";
  Outcome o = RunLimoMapper(run + " --config " + bad);
  EXPECT_EQ(o.exit_code, 2);
  EXPECT_NE(o.all.find("max_range"), std::string::npos) << o.all;
  o = RunLimoMapper(run + " --config /nonexistent/slam.toml");
  EXPECT_EQ(o.exit_code, 2);
  EXPECT_NE(o.all.find("/nonexistent/slam.toml"), std::string::npos) << o.all;
  // The config's solver, unless --solver is given; the JSON names the one used.
  const std::string ceres = std::string(LIMO_TEST_TMP_DIR) + "/demo_cli_ceres.toml";
  std::ofstream(ceres) << "[trajectory_builder_2d.ceres_scan_matcher]\nsolver = \"ceres\"\n";
  o = RunLimoMapper(run + " --config " + ceres);
  ASSERT_EQ(o.exit_code, 0) << o.all;
  EXPECT_NE(o.out.find("\"solver\": \"ceres\""), std::string::npos) << o.out;
  o = RunLimoMapper(run + " --config " + ceres + " --solver static_lm");
  ASSERT_EQ(o.exit_code, 0) << o.all;
  EXPECT_NE(o.out.find("\"solver\": \"static_lm\""), std::string::npos) << o.out;
}

// Without the Freiburg logs the demo says so and goes on (with them: freiburg_replay_test).
TEST(DemoCli, WithoutTheLogsTheReplayIsSkipped) {
  const std::string out_dir = std::string(LIMO_TEST_TMP_DIR) + "/demo_cli_nodata";
  const Outcome text =
      RunLimoMapper("demo --waypoints 2 --data-dir /nonexistent/data --out " + out_dir);
  ASSERT_EQ(text.exit_code, 0) << text.all;
  EXPECT_NE(text.out.find("Intel replay is skipped"), std::string::npos) << text.out;
  const Outcome json =
      RunLimoMapper("demo --json --waypoints 2 --data-dir /nonexistent/data --out " + out_dir);
  ASSERT_EQ(json.exit_code, 0) << json.all;
  EXPECT_NE(json.out.find("\"intel\": null"), std::string::npos) << json.out;
}

// bench slam --hand-placed puts the robot down off each floor's start (its seed as the
// placement seed): another trajectory than exactly at the start, and said in the JSON; only
// for the T-mini Pro.
TEST(DemoCli, BenchSlamHandPlacedPutsTheRobotDownOffTheStart) {
  const std::string run = "bench slam --buildings 1 --seed 17 --no-loop-closure --json";
  const Outcome exact = RunLimoMapper(run);
  ASSERT_EQ(exact.exit_code, 0) << exact.all;
  const Outcome hand = RunLimoMapper(run + " --hand-placed");
  ASSERT_EQ(hand.exit_code, 0) << hand.all;
  EXPECT_NE(exact.out.find("\"hand_placed\": false"), std::string::npos) << exact.out;
  EXPECT_NE(hand.out.find("\"hand_placed\": true"), std::string::npos) << hand.out;
  EXPECT_NE(NumberAfter(exact.out, "ate_rms_m"), NumberAfter(hand.out, "ate_rms_m"));
  EXPECT_GT(NumberAfter(hand.out, "ate_rms_m"), 0.0);
  const Outcome laser = RunLimoMapper("bench slam --sensor laser180 --buildings 1 --hand-placed");
  EXPECT_EQ(laser.exit_code, 2);
  EXPECT_NE(laser.all.find("--hand-placed needs --sensor tmini"), std::string::npos) << laser.all;
}

// bench slam on one generated floor (seed 17: 30.3 m x 19.3 m, one ring, 92 m of path):
// one JSON object with the floor's figures, the path driven to its end, loops closed; the
// floor's world file is written and the demo drives it.
TEST(DemoCli, BenchSlamScoresAGeneratedFloorAndWritesItsWorld) {
  const std::string out_dir = std::string(LIMO_TEST_TMP_DIR) + "/bench_slam_worlds";
  std::filesystem::remove_all(out_dir);
  const Outcome o = RunLimoMapper("bench slam --buildings 1 --seed 17 --json --out " + out_dir);
  ASSERT_EQ(o.exit_code, 0) << o.all;
  EXPECT_EQ(o.out.find('\n'), o.out.size() - 1) << o.out;  // one line
  EXPECT_NE(o.out.find("\"path_completed\": true"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("\"loop_closure\": true"), std::string::npos) << o.out;
  EXPECT_EQ(NumberAfter(o.out, "seed"), 17.0);
  EXPECT_GT(NumberAfter(o.out, "length_m"), 30.0);
  EXPECT_GT(NumberAfter(o.out, "path_m"), 80.0);
  EXPECT_GT(NumberAfter(o.out, "loop_closures"), 10.0);
  const double ate = NumberAfter(o.out, "ate_rms_m");
  EXPECT_GT(ate, 0.0);
  EXPECT_EQ(NumberAfter(o.out, "median_ate_rms_m"), NumberAfter(o.out, "worst_ate_rms_m"));
  EXPECT_GT(NumberAfter(o.out, "relative_trans_m"), 0.0);
  const double walls = NumberAfter(o.out, "walls_within");
  EXPECT_GT(walls, 0.0);
  EXPECT_LE(walls, 1.0);
  // Every loop closure is judged against the truth (its nodes' true poses are known).
  EXPECT_EQ(NumberAfter(o.out, "closures_unknown"), 0.0);
  EXPECT_EQ(NumberAfter(o.out, "closures_right") + NumberAfter(o.out, "closures_wrong"),
            NumberAfter(o.out, "loop_closures"));
  EXPECT_GT(NumberAfter(o.out, "closures_right"), NumberAfter(o.out, "closures_wrong"));
  // docs/benchmarks.md, "Generated office floors": with the odometry's scale learnt, every
  // floor's shape within 0.05 m aligned (this one 0.028 m; 0.056 m with the odometry weighed
  // as local SLAM) and no wrong closure kept on it.
  EXPECT_LT(NumberAfter(o.out, "ate_aligned_rms_m"), 0.08);
  EXPECT_EQ(NumberAfter(o.out, "closures_wrong_kept"), 0.0);
  EXPECT_GE(NumberAfter(o.out, "closures_wrong_satisfied"), 0.0) << o.out;
  EXPECT_LE(NumberAfter(o.out, "closures_wrong_satisfied"), NumberAfter(o.out, "closures_wrong"));
  EXPECT_NE(o.out.find("\"verdict_judged\": true"), std::string::npos) << o.out;
  // The map as it is holds against the other passes too; of its two copies broken on purpose
  // (docs/benchmarks.md, "Maps broken on purpose, and the verdict against the other passes")
  // the whole-map verdict flags neither (one ring: the second half overlaps the first only
  // where the path closes it), the other passes flag the 3-degree turn and not the 1 m slide
  // along the corridor.
  EXPECT_NE(o.out.find("\"other_passes_consistent\": true"), std::string::npos) << o.out;
  EXPECT_EQ(NumberAfter(o.out, "broken_judged"), 2.0);
  EXPECT_EQ(NumberAfter(o.out, "broken_flagged"), 0.0);
  EXPECT_EQ(NumberAfter(o.out, "broken_flagged_with_other_passes"), 1.0);
  const std::string world = out_dir + "/office-17.world";
  ASSERT_TRUE(std::filesystem::is_regular_file(world));
  const Outcome demo = RunLimoMapper(
      "demo --skip-dataset --json --no-loop-closure --max-seconds 20 "
      "--world " +
      world + " --out " + out_dir + "/demo");
  ASSERT_EQ(demo.exit_code, 0) << demo.all;
  EXPECT_NE(demo.out.find("\"stopped_by_limit\": true"), std::string::npos) << demo.out;
  EXPECT_NE(demo.out.find("\"loop_closure\": false"), std::string::npos) << demo.out;
  const Outcome bad = RunLimoMapper("bench slam --buildings 0");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.all.find("--buildings"), std::string::npos) << bad.all;
}

// With the 180-degree laser, bench slam writes the floor's CARMEN log and relations file, and
// its figures are what `replay` and `eval` give on them: the relation errors in both
// compositions, from the same replay (the replay is deterministic). The loop closures are
// judged against the truth and the map verdict is given.
TEST(DemoCli, BenchSlamWithTheLaserWritesALogThatReplayAndEvalScoreTheSame) {
  const std::string out_dir = std::string(LIMO_TEST_TMP_DIR) + "/bench_slam_laser";
  std::filesystem::remove_all(out_dir);
  const std::string config = std::string(LIMO_CONFIG_DIR) + "/" + LIMO_LASER_CONFIG;
  const Outcome o = RunLimoMapper(
      "bench slam --sensor laser180 --buildings 1 --seed 3 --json "
      "--config " +
      config + " --out " + out_dir);
  ASSERT_EQ(o.exit_code, 0) << o.all;
  EXPECT_NE(o.out.find("\"sensor\": \"laser180\""), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("\"path_completed\": true"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("\"verdict_judged\": true"), std::string::npos) << o.out;
  EXPECT_GT(NumberAfter(o.out, "relations"), 100.0);
  EXPECT_GT(NumberAfter(o.out, "loop_closures"), 0.0);
  EXPECT_EQ(NumberAfter(o.out, "closures_unknown"), 0.0);
  EXPECT_EQ(NumberAfter(o.out, "closures_right") + NumberAfter(o.out, "closures_wrong"),
            NumberAfter(o.out, "loop_closures"));
  // SLAM beats the odometry (a few degrees per metre of heading drift) by far; the map's
  // shape holds (measured 0.063 m aligned) and no wrong closure is kept.
  EXPECT_LT(NumberAfter(o.out, "ate_rms_m"), 0.2 * NumberAfter(o.out, "odometry_ate_rms_m"));
  EXPECT_LT(NumberAfter(o.out, "ate_aligned_rms_m"), 0.1);
  EXPECT_EQ(NumberAfter(o.out, "closures_wrong_kept"), 0.0);
  EXPECT_GE(NumberAfter(o.out, "closures_wrong_satisfied"), 0.0) << o.out;
  EXPECT_LE(NumberAfter(o.out, "closures_wrong_satisfied"), NumberAfter(o.out, "closures_wrong"));
  // Its two copies broken on purpose are judged too: the whole-map verdict flags neither, the
  // other passes one (measured), and the map as it is holds against them.
  EXPECT_NE(o.out.find("\"other_passes_consistent\": true"), std::string::npos) << o.out;
  EXPECT_EQ(NumberAfter(o.out, "broken_judged"), 2.0);
  EXPECT_EQ(NumberAfter(o.out, "broken_flagged"), 0.0);
  EXPECT_EQ(NumberAfter(o.out, "broken_flagged_with_other_passes"), 1.0);
  const std::string log = out_dir + "/office-3.clf";
  const std::string relations = out_dir + "/office-3.relations";
  ASSERT_TRUE(std::filesystem::is_regular_file(log));
  ASSERT_TRUE(std::filesystem::is_regular_file(relations));
  ASSERT_TRUE(std::filesystem::is_regular_file(out_dir + "/office-3.world"));
  const Outcome replay = RunLimoMapper("replay " + log + " --config " + config +
                                       " --no-images --json --out " + out_dir + "/replay");
  ASSERT_EQ(replay.exit_code, 0) << replay.all;
  EXPECT_EQ(NumberAfter(replay.out, "scans"), NumberAfter(o.out, "scans"));
  const Outcome eval = RunLimoMapper("eval --relations " + relations + " --trajectory " + out_dir +
                                     "/replay/trajectory.txt --json");
  ASSERT_EQ(eval.exit_code, 0) << eval.all;
  EXPECT_EQ(NumberAfter(eval.out, "relations"), NumberAfter(o.out, "relations"));
  const std::size_t cartographer = eval.out.find("\"cartographer\"");
  const std::size_t kuemmerle = eval.out.find("\"kuemmerle\": {");
  ASSERT_NE(cartographer, std::string::npos) << eval.out;
  ASSERT_NE(kuemmerle, std::string::npos) << eval.out;
  EXPECT_NEAR(NumberAfter(eval.out, "trans_abs_mean", cartographer),
              NumberAfter(o.out, "relative_trans_m"), 1e-4);
  EXPECT_NEAR(NumberAfter(eval.out, "trans_abs_mean", kuemmerle),
              NumberAfter(o.out, "relative_trans_kuemmerle_m"), 1e-4);
  const Outcome bad = RunLimoMapper("bench slam --sensor sonar");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.all.find("sonar"), std::string::npos) << bad.all;
  // People and spurious returns belong to the laser's logs.
  const Outcome people = RunLimoMapper("bench slam --people 3");
  EXPECT_EQ(people.exit_code, 2);
  EXPECT_NE(people.all.find("laser180"), std::string::npos) << people.all;
  const Outcome share = RunLimoMapper("bench slam --sensor laser180 --spurious-returns 0.7");
  EXPECT_EQ(share.exit_code, 2);
  EXPECT_NE(share.all.find("--spurious-returns"), std::string::npos) << share.all;
}

}  // namespace
