// `limo-mapper eval` end to end on small files: the JSON keys and values, the table, and the
// exit codes of bad files and bad arguments.

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <optional>
#include <string>

namespace {

struct Outcome {
  int exit_code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Per test: ctest runs the tests as separate processes, in parallel.
std::string TmpPath(const std::string& name) {
  const std::string dir = std::string(LIMO_TEST_TMP_DIR) + "/eval_cli_test/" +
                          ::testing::UnitTest::GetInstance()->current_test_info()->name();
  std::filesystem::create_directories(dir);
  return dir + "/" + name;
}

std::string Write(const std::string& name, const std::string& text) {
  const std::string path = TmpPath(name);
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

Outcome RunEval(const std::string& arguments) {
  const std::string out_path = TmpPath("stdout");
  const std::string err_path = TmpPath("stderr");
  const std::string command =
      std::string(LIMO_MAPPER_BIN) + " eval " + arguments + " >" + out_path + " 2>" + err_path;
  const int status = std::system(command.c_str());
  Outcome o;
  o.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  o.out = Slurp(out_path);
  o.err = Slurp(err_path);
  return o;
}

// The number after "key": in a one-line JSON object (nullopt when absent or null).
std::optional<double> JsonNumber(const std::string& json, const std::string& key) {
  const std::string quoted = "\"" + key + "\": ";
  const std::size_t at = json.find(quoted);
  if (at == std::string::npos) return std::nullopt;
  const char* start = json.c_str() + at + quoted.size();
  char* end = nullptr;
  const double v = std::strtod(start, &end);
  if (end == start) return std::nullopt;
  return v;
}

// Errors of 0.1 m, 0.3 m and 0 m along x, over 1, 1 and 2 scans.
const char* const kTrajectory =
    "# time x y theta\n"
    "1.000000 0.000000 0.000000 0.000000000\n"
    "2.000000 1.100000 0.000000 0.000000000\n"
    "3.000000 1.400000 0.000000 0.000000000\n";
const char* const kRelations =
    "1.000000 2.000000 1.0 0.0 0.0 0.0 0.0 0.0\n"
    "2.000000 3.000000 0.0 0.0 0.0 0.0 0.0 0.0\n"
    "1.000000 3.000000 1.4 0.0 0.0 0.0 0.0 0.0\n";

class EvalCli : public ::testing::Test {
 protected:
  void SetUp() override {
    trajectory_ = Write("small.traj", kTrajectory);
    relations_ = Write("small.relations", kRelations);
  }
  std::string Files() const { return "--relations " + relations_ + " --trajectory " + trajectory_; }
  std::string trajectory_;
  std::string relations_;
};

TEST_F(EvalCli, JsonHasEveryKeyWithTheRightValues) {
  const Outcome o = RunEval(Files() + " --json --max-scan-gap 1");
  ASSERT_EQ(o.exit_code, 0) << o.err;
  EXPECT_EQ(o.out.front(), '{');
  EXPECT_EQ(o.out.back(), '\n');
  EXPECT_EQ(o.out.find('\n'), o.out.size() - 1) << "one line";
  EXPECT_EQ(JsonNumber(o.out, "relations"), 2.0);
  EXPECT_NEAR(JsonNumber(o.out, "trans_abs_mean").value_or(-1), 0.2, 1e-9);
  EXPECT_NEAR(JsonNumber(o.out, "trans_abs_std").value_or(-1), std::sqrt(0.02), 1e-9);
  EXPECT_NEAR(JsonNumber(o.out, "trans_sq_mean").value_or(-1), 0.05, 1e-9);
  EXPECT_NEAR(JsonNumber(o.out, "trans_sq_std").value_or(-1), std::sqrt(2 * 0.04 * 0.04), 1e-9);
  for (const char* key : {"rot_abs_mean_deg", "rot_abs_std_deg", "rot_sq_mean", "rot_sq_std"}) {
    EXPECT_NEAR(JsonNumber(o.out, key).value_or(-1), 0.0, 1e-9) << key;
  }
  EXPECT_EQ(JsonNumber(o.out, "interpolated"), 0.0);
  EXPECT_EQ(JsonNumber(o.out, "dropped"), 0.0);
  EXPECT_EQ(JsonNumber(o.out, "max_scan_gap"), 1.0);
  EXPECT_EQ(JsonNumber(o.out, "beyond_max_scan_gap"), 1.0);
  EXPECT_NE(o.out.find("\"composition\": \"kuemmerle\""), std::string::npos) << o.out;
}

TEST_F(EvalCli, WithoutAGapEveryRelationCountsAndTheGapKeyIsAbsent) {
  const Outcome o = RunEval(Files() + " --json");
  ASSERT_EQ(o.exit_code, 0) << o.err;
  EXPECT_EQ(JsonNumber(o.out, "relations"), 3.0);
  EXPECT_NEAR(JsonNumber(o.out, "trans_abs_mean").value_or(-1), 0.4 / 3, 1e-9);
  EXPECT_EQ(o.out.find("max_scan_gap"), std::string::npos) << o.out;
}

TEST_F(EvalCli, InterpolatedAndDroppedRelationsAreCounted) {
  const std::string relations = Write("interp.relations",
                                      "1.0 2.5 1.25 0 0 0 0 0\n"   // 2.5: halfway, x 1.25
                                      "1.0 3.5 1.0 0 0 0 0 0\n");  // after the last scan
  const Outcome o =
      RunEval("--relations " + relations + " --trajectory " + trajectory_ + " --json");
  ASSERT_EQ(o.exit_code, 0) << o.err;
  EXPECT_EQ(JsonNumber(o.out, "relations"), 1.0);
  EXPECT_EQ(JsonNumber(o.out, "interpolated"), 1.0);
  EXPECT_EQ(JsonNumber(o.out, "dropped"), 1.0);
  EXPECT_NEAR(JsonNumber(o.out, "trans_abs_mean").value_or(-1), 0.0, 1e-9);
  EXPECT_NE(o.out.find("\"trans_abs_std\": null"), std::string::npos) << "one value: " << o.out;
}

TEST_F(EvalCli, CompositionOption) {
  // 1 m forward with a 0.5 rad turn against 1 m forward: 2 sin(0.25) m in Cartographer's
  // order, 0 in the paper's.
  const std::string trajectory = Write("turn.traj", "1 0 0 0\n2 1 0 0.5\n");
  const std::string relations = Write("turn.relations", "1 2 1 0 0 0 0 0\n");
  const std::string files = "--relations " + relations + " --trajectory " + trajectory;
  const Outcome carto = RunEval(files + " --json --composition cartographer");
  const Outcome kuem = RunEval(files + " --json");  // the default
  ASSERT_EQ(carto.exit_code, 0) << carto.err;
  ASSERT_EQ(kuem.exit_code, 0) << kuem.err;
  EXPECT_NEAR(JsonNumber(carto.out, "trans_abs_mean").value_or(-1), 2 * std::sin(0.25), 1e-9);
  EXPECT_NEAR(JsonNumber(kuem.out, "trans_abs_mean").value_or(-1), 0.0, 1e-9);
  EXPECT_NEAR(JsonNumber(kuem.out, "rot_abs_mean_deg").value_or(-1), 0.5 * 180 / std::numbers::pi,
              1e-7);
  EXPECT_NE(kuem.out.find("\"composition\": \"kuemmerle\""), std::string::npos) << kuem.out;
  // Both compositions are reported either way.
  for (const Outcome* o : {&carto, &kuem}) {
    const std::size_t at = o->out.find("\"cartographer\": {");
    ASSERT_NE(at, std::string::npos) << o->out;
    EXPECT_NEAR(JsonNumber(o->out.substr(at), "trans_abs_mean").value_or(-1), 2 * std::sin(0.25),
                1e-9);
    const std::size_t k = o->out.find("\"kuemmerle\": {");
    ASSERT_NE(k, std::string::npos) << o->out;
    EXPECT_NEAR(JsonNumber(o->out.substr(k), "trans_abs_mean").value_or(-1), 0.0, 1e-9);
  }
  const Outcome table = RunEval(files);
  EXPECT_NE(table.out.find("and with error = (pose1^-1 * pose2) * true^-1 (cartographer):\n"
                           "  abs translation       0.49481 +- n/a m"),
            std::string::npos)
      << table.out;
}

TEST_F(EvalCli, HumanOutputIsATable) {
  const Outcome o = RunEval(Files() + " --max-scan-gap 1");
  ASSERT_EQ(o.exit_code, 0) << o.err;
  EXPECT_NE(o.out.find("relations used        2 of 3"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("interpolated          0"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("dropped (outside)     0"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("beyond max scan gap   1"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("abs translation       0.20000 +- 0.14142 m"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("sq translation        0.05000 +- 0.05657 m^2"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("abs rotation          0.00000 +- 0.00000 deg"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("sq rotation"), std::string::npos) << o.out;
}

TEST_F(EvalCli, BadFilesExitOneWithAMessageThatNamesThem) {
  const std::string missing = TmpPath("missing.relations");
  Outcome o = RunEval("--relations " + missing + " --trajectory " + trajectory_);
  EXPECT_EQ(o.exit_code, 1);
  EXPECT_NE(o.err.find(missing + ": cannot open"), std::string::npos) << o.err;

  const std::string bad = Write("bad.traj", "1 0 0 0\n2 0 zero 0\n");
  o = RunEval("--relations " + relations_ + " --trajectory " + bad);
  EXPECT_EQ(o.exit_code, 1);
  EXPECT_NE(o.err.find(bad + ":2: 'zero' is not a number"), std::string::npos) << o.err;

  const std::string short_line = Write("short.relations", "1 2 1 0 0 0 0 0\n1 2 1\n");
  o = RunEval("--relations " + short_line + " --trajectory " + trajectory_);
  EXPECT_EQ(o.exit_code, 1);
  EXPECT_NE(o.err.find(short_line + ":2: expected 8 numbers, found 3"), std::string::npos) << o.err;

  const std::string empty = Write("empty.relations", "# nothing\n");
  o = RunEval("--relations " + empty + " --trajectory " + trajectory_);
  EXPECT_EQ(o.exit_code, 1);
  EXPECT_NE(o.err.find("no relations"), std::string::npos) << o.err;

  const std::string elsewhere = Write("elsewhere.relations", "50 51 1 0 0 0 0 0\n");
  o = RunEval("--relations " + elsewhere + " --trajectory " + trajectory_);
  EXPECT_EQ(o.exit_code, 1);
  EXPECT_NE(o.err.find("no relation matched"), std::string::npos) << o.err;
  EXPECT_TRUE(o.out.empty()) << o.out;
}

TEST_F(EvalCli, BadArgumentsExitTwo) {
  for (const std::string& args :
       {Files() + " --max-scan-gap -1", Files() + " --max-scan-gap many",
        Files() + " --composition sideways", "--relations " + relations_, std::string("")}) {
    const Outcome o = RunEval(args);
    EXPECT_EQ(o.exit_code, 2) << args << "\n" << o.out << o.err;
    EXPECT_FALSE(o.err.empty()) << args;
  }
  const Outcome o = RunEval(Files() + " --max-scan-gap many");
  EXPECT_NE(o.err.find("many"), std::string::npos) << o.err;
}

}  // namespace
