// Hostile configs against the real binary (docs/reliability.md): text that would overflow
// toml++'s stack (in a config file and in a recording's header), lines and files too long,
// a FIFO or a device where a file is expected, capacities the machine cannot hold, an output
// folder that cannot be written, and a few hundred mutations of the shipped config. Every
// run is under `timeout 10`: each must end by itself with exit code 0 or the usage error (or
// the failure code of replay) and a message, never a signal or a hang.

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "sim_hal/raw_log.h"
#include "tests/support/run_limo_mapper.h"

namespace {

using tests::CommandOutcome;

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;
constexpr int kTimeoutExit = 124;  // timeout(1) when the command ran out of time

const std::string kDir = std::string(LIMO_TEST_TMP_DIR) + "/config_attack_test";

std::string Repeat(std::string_view piece, int n) {
  std::string out;
  out.reserve(piece.size() * static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) out += piece;
  return out;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

std::string Write(const std::string& name, const std::string& text) {
  const std::string path = kDir + "/" + name;
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

// limo-mapper with `arguments`, from kDir, under timeout(1).
CommandOutcome RunMapper(const std::string& arguments) {
  return tests::RunCommand("cd '" + kDir + "' && timeout 10 " + std::string(LIMO_MAPPER_BIN) + " " +
                           arguments);
}

CommandOutcome Check(const std::string& config_path) {
  return RunMapper("run --check --config '" + config_path + "'");
}

// A recording (one file, one record) whose header carries `config_text`.
std::string WriteRecording(const std::string& name, const std::string& config_text) {
  const std::string dir = kDir + "/" + name;
  std::filesystem::remove_all(dir);
  sim::RawLogWriter writer;
  sim::RawLogWriterOptions options;
  options.sync_on_flush = false;
  options.start_monotonic_ns = 1'000'000'000;
  options.start_utc_ns = 1'700'000'000'000'000'000;
  std::string error;
  EXPECT_TRUE(writer.Open(dir, "rec", config_text, options, &error)) << error;
  writer.AppendLidarReset(1'000'000'000);
  const std::string path(writer.path());
  writer.Close();
  return path;
}

// The shipped config with its output folder in kDir ("out", relative to the working folder).
std::string ShippedConfigText() {
  std::string text = ReadFile(std::string(LIMO_SOURCE_DIR) + "/config/limo-mapper.toml");
  const std::string from = "directory = \"/var/lib/limo-mapper\"";
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos);
  if (at != std::string::npos) text.replace(at, from.size(), "directory = \"out\"");
  return text;
}

class ConfigAttackTest : public ::testing::Test {
 protected:
  void SetUp() override { std::filesystem::create_directories(kDir); }
};

TEST_F(ConfigAttackTest, TheShippedConfigPassesTheCheck) {
  const CommandOutcome o = Check(Write("shipped.toml", ShippedConfigText()));
  EXPECT_EQ(o.exit_code, kExitOk) << o.output;
  EXPECT_NE(o.output.find("shipped.toml: ok"), std::string::npos) << o.output;
}

TEST_F(ConfigAttackTest, DeepDottedKeyInAConfigFile) {
  const std::string path = Write("deep.toml", "a" + Repeat(".a", 40000) + " = 1\n");
  const CommandOutcome o = Check(path);
  EXPECT_EQ(o.exit_code, kExitUsage) << o.output.substr(0, 500);
  EXPECT_NE(o.output.find(path + ":1: key has 40001 dotted parts, more than 16"), std::string::npos)
      << o.output.substr(0, 500);
  // And as the --config of replay.
  const CommandOutcome r =
      RunMapper("replay '" + WriteRecording("deep_replay", "") + "' --config '" + path + "'");
  EXPECT_EQ(r.exit_code, kExitUsage) << r.output.substr(0, 500);
  EXPECT_NE(r.output.find(path + ":1: key has 40001 dotted parts, more than 16"), std::string::npos)
      << r.output.substr(0, 500);
}

TEST_F(ConfigAttackTest, DeepTableHeaderInAConfigFile) {
  const std::string path = Write("deep_header.toml", "[a" + Repeat(".a", 40000) + "]\n");
  const CommandOutcome o = Check(path);
  EXPECT_EQ(o.exit_code, kExitUsage) << o.output.substr(0, 500);
  EXPECT_NE(o.output.find(path + ":1: table header has 40001 dotted parts, more than 16"),
            std::string::npos)
      << o.output.substr(0, 500);
}

TEST_F(ConfigAttackTest, DeepKeyInARecordingHeader) {
  const std::string log =
      WriteRecording("deep_header_log", "[pose_graph]\na" + Repeat(".a", 40000) + " = 1\n");
  const CommandOutcome o = RunMapper("replay '" + log + "' --out '" + kDir + "/deep_header_out'");
  EXPECT_EQ(o.exit_code, kExitFailure) << o.output.substr(0, 500);
  EXPECT_NE(o.output.find(log + " (the recorded config):2: key has 40001 dotted parts, more "
                                "than 16"),
            std::string::npos)
      << o.output.substr(0, 500);
  const std::string arrays =
      WriteRecording("deep_array_log", "x = " + Repeat("[", 100000) + Repeat("]", 100000));
  const CommandOutcome a = RunMapper("replay '" + arrays + "' --out '" + kDir + "/deep_array_out'");
  EXPECT_EQ(a.exit_code, kExitFailure) << a.output.substr(0, 500);
  EXPECT_NE(a.output.find(":1: arrays and inline tables nested 17 deep, more than 16"),
            std::string::npos)
      << a.output.substr(0, 500);
}

TEST_F(ConfigAttackTest, LongLine) {
  const std::string path = Write("long.toml", "[lidar]\n#" + std::string(5000, 'x') + "\n");
  const CommandOutcome o = Check(path);
  EXPECT_EQ(o.exit_code, kExitUsage) << o.output.substr(0, 500);
  EXPECT_NE(o.output.find(path + ":2: line has 5001 bytes, more than 4096"), std::string::npos)
      << o.output.substr(0, 500);
}

TEST_F(ConfigAttackTest, DeepInlineArraysAndTables) {
  const std::string arrays =
      Write("arrays.toml", "[lidar]\nx = " + Repeat("[", 3000) + Repeat("]", 3000) + "\n");
  CommandOutcome o = Check(arrays);
  EXPECT_EQ(o.exit_code, kExitUsage) << o.output.substr(0, 500);
  EXPECT_NE(o.output.find(arrays + ":2: arrays and inline tables nested 17 deep, more than 16"),
            std::string::npos)
      << o.output.substr(0, 500);
  const std::string tables = Write("tables.toml", "x = " + Repeat("{a = ", 1000) + "1\n");
  o = Check(tables);
  EXPECT_EQ(o.exit_code, kExitUsage) << o.output.substr(0, 500);
  EXPECT_NE(o.output.find(tables + ":1: arrays and inline tables nested 17 deep, more than 16"),
            std::string::npos)
      << o.output.substr(0, 500);
}

TEST_F(ConfigAttackTest, HugeFile) {
  const std::string path = Write("huge.toml", Repeat("# " + std::string(100, 'x') + "\n", 20000));
  const CommandOutcome o = Check(path);
  EXPECT_EQ(o.exit_code, kExitUsage) << o.output;
  EXPECT_NE(o.output.find(path + ": larger than 1048576 bytes; not a config file"),
            std::string::npos)
      << o.output;
}

TEST_F(ConfigAttackTest, FifoAsConfigReturnsAtOnce) {
  const std::string path = kDir + "/fifo.toml";
  std::filesystem::remove(path);
  ASSERT_EQ(mkfifo(path.c_str(), 0600), 0);
  const auto start = std::chrono::steady_clock::now();
  const CommandOutcome o = Check(path);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(seconds, 5.0);
  EXPECT_EQ(o.exit_code, kExitUsage) << o.output;
  EXPECT_NE(o.output.find(path + " is not a regular file (a FIFO)"), std::string::npos) << o.output;
  // replay --config reads through the same reader.
  const CommandOutcome r =
      RunMapper("replay '" + WriteRecording("fifo_replay", "") + "' --config '" + path + "'");
  EXPECT_EQ(r.exit_code, kExitUsage) << r.output;
  EXPECT_NE(r.output.find(path + " is not a regular file (a FIFO)"), std::string::npos) << r.output;
}

TEST_F(ConfigAttackTest, DevZeroAsConfig) {
  const CommandOutcome o = Check("/dev/zero");
  EXPECT_EQ(o.exit_code, kExitUsage) << o.output;
  EXPECT_NE(o.output.find("/dev/zero is not a regular file (a character device)"),
            std::string::npos)
      << o.output;
}

TEST_F(ConfigAttackTest, DeviceAsSimWorld) {
  const std::string path = Write("zero_world.toml",
                                 "[lidar]\nsource = \"simulated\"\n[output]\ndirectory = "
                                 "\"out\"\n[sim]\nworld = \"/dev/zero\"\n");
  const CommandOutcome o = Check(path);
  EXPECT_EQ(o.exit_code, kExitUsage) << o.output;
  EXPECT_NE(o.output.find(path + ":6:1: sim.world: /dev/zero is not a regular file"),
            std::string::npos)
      << o.output;
}

TEST_F(ConfigAttackTest, CapacitiesBeyondTheBudget) {
  const std::string nodes = Write("nodes.toml",
                                  "[output]\ndirectory = \"out\"\n[pose_graph]\nmax_num_nodes = "
                                  "2097152\nmax_points_per_node = 1024\n");
  CommandOutcome o = Check(nodes);
  EXPECT_EQ(o.exit_code, kExitUsage) << o.output;
  EXPECT_NE(o.output.find(nodes + ": needs "), std::string::npos) << o.output;
  EXPECT_NE(o.output.find("pose_graph.max_num_nodes x max_points_per_node = 2097152 x 1024 "
                          "points = 16 GiB"),
            std::string::npos)
      << o.output;
  EXPECT_NE(o.output.find("; over realtime.memory_budget_mib = 4096"), std::string::npos)
      << o.output;

  const std::string grid = Write("grid.toml",
                                 "[output]\ndirectory = \"out\"\n"
                                 "[trajectory_builder_2d.submaps.grid_options_2d]\n"
                                 "num_x_cells = 16384\nnum_y_cells = 16384\n");
  o = Check(grid);
  EXPECT_EQ(o.exit_code, kExitUsage) << o.output;
  EXPECT_NE(o.output.find(grid + ": needs "), std::string::npos) << o.output;
  EXPECT_NE(o.output.find("16384 x 16384 cells"), std::string::npos) << o.output;
  EXPECT_NE(o.output.find("; over realtime.memory_budget_mib = 4096"), std::string::npos)
      << o.output;
}

// A recording's header is untrusted: a capacity in it gets a message, never std::bad_alloc.
TEST_F(ConfigAttackTest, CapacitiesBeyondTheMachineInAReplay) {
  const std::string grid_text =
      "[trajectory_builder_2d.submaps.grid_options_2d]\nnum_x_cells = 16384\nnum_y_cells = "
      "16384\n";
  const std::string log = WriteRecording("huge_grid_log", grid_text);
  CommandOutcome o = RunMapper("replay '" + log + "' --out '" + kDir + "/huge_grid_out'");
  EXPECT_EQ(o.exit_code, kExitFailure) << o.output.substr(0, 500);
  EXPECT_NE(o.output.find(log + ": the options cannot run here: needs "), std::string::npos)
      << o.output.substr(0, 500);
  EXPECT_NE(o.output.find("of physical memory"), std::string::npos) << o.output.substr(0, 500);
  EXPECT_EQ(o.output.find("bad_alloc"), std::string::npos) << o.output.substr(0, 500);
  // The same options given with --config.
  const std::string config = Write("huge_grid.toml", grid_text);
  o = RunMapper("replay '" + log + "' --config '" + config + "' --out '" + kDir +
                "/huge_grid_out'");
  EXPECT_EQ(o.exit_code, kExitUsage) << o.output.substr(0, 500);
  EXPECT_NE(o.output.find(config + ": the options cannot run here: needs "), std::string::npos)
      << o.output.substr(0, 500);
}

TEST_F(ConfigAttackTest, OutputFolderThatCannotBeWritten) {
  // Tests run as root, which permission bits do not stop: a folder under a regular file.
  const std::string file = Write("a_file", "x");
  const std::string path =
      Write("unwritable.toml", "[output]\ndirectory = \"" + file + "/maps\"\n");
  const CommandOutcome o = Check(path);
  EXPECT_EQ(o.exit_code, kExitUsage) << o.output;
  EXPECT_NE(o.output.find("output.directory: " + file + "/maps is not writable: Not a directory"),
            std::string::npos)
      << o.output;
}

// Byte flips, inserted brackets and quotes, truncations, duplicated lines and deep nesting of
// the shipped config: every one is accepted or refused with a message.
TEST_F(ConfigAttackTest, GeneratedHostileConfigs) {
  const std::string base = ShippedConfigText();
  // The output folder's line is left alone, so that no mutation names a folder elsewhere.
  const std::size_t keep_begin = base.find("directory = \"out\"");
  const std::size_t keep_end = keep_begin + std::string("directory = \"out\"").size();
  std::mt19937 random(20261224);
  const auto pick = [&random](std::size_t n) {
    return std::uniform_int_distribution<std::size_t>(0, n - 1)(random);
  };
  const auto free_position = [&](const std::string& text) {
    for (;;) {
      const std::size_t at = pick(text.size());
      if (at < keep_begin || at >= keep_end) return at;
    }
  };
  const std::vector<std::string> pieces = {"[",      "]",   "{",    "}",        "\"",  "'",
                                           "\"\"\"", "'''", ".",    "=",        "\n",  "#",
                                           "\\",     "\t",  "\xff", "\xc3\x28", "nan", "1e999"};
  int tried = 0;
  int refused = 0;
  for (int i = 0; i < 200; ++i) {
    std::string text = base;
    std::string kind;
    switch (i % 6) {
      case 0:  // truncation
        kind = "truncated";
        text.resize(pick(text.size()));
        break;
      case 1:  // byte flips
        kind = "flipped";
        for (int k = 0; k < 1 + static_cast<int>(pick(8)); ++k) {
          text[free_position(text)] = static_cast<char>(pick(256));
        }
        break;
      case 2:  // structural characters inserted
        kind = "inserted";
        for (int k = 0; k < 1 + static_cast<int>(pick(4)); ++k) {
          text.insert(free_position(text), pieces[pick(pieces.size())]);
        }
        break;
      case 3: {  // a line duplicated (a duplicate key or table)
        kind = "duplicated";
        const std::size_t at = text.rfind('\n', free_position(text));
        const std::size_t begin = at == std::string::npos ? 0 : at + 1;
        const std::size_t end = text.find('\n', begin);
        const std::string line =
            text.substr(begin, end == std::string::npos ? std::string::npos : end - begin + 1);
        text.insert(begin, line);
        break;
      }
      case 4: {  // deep nesting appended or inserted
        kind = "nested";
        const int depth = 10 + static_cast<int>(pick(60000));  // 40000 overflowed toml++
        const std::string deep = i % 12 == 4 ? "\nz = " + Repeat("[", depth) + "\n"
                                             : "\n" + Repeat("b.", depth) + "b = 1\n";
        text.insert(text.rfind('\n', free_position(text)) + 1, deep);
        break;
      }
      default: {  // a table appended with hostile values
        kind = "values";
        text += "\n[pose_graph]\nmax_num_nodes = " + std::to_string(pick(20000000)) +
                "\nmax_points_per_node = " + std::to_string(pick(5000)) + "\n";
        break;
      }
    }
    const std::string path = Write("mutation.toml", text);
    const CommandOutcome o = Check(path);
    ++tried;
    ASSERT_NE(o.exit_code, kTimeoutExit) << kind << " #" << i << ": timed out";
    ASSERT_TRUE(o.exit_code == kExitOk || o.exit_code == kExitUsage)
        << kind << " #" << i << ": exit " << o.exit_code << "\n"
        << o.output.substr(0, 1000);
    if (o.exit_code == kExitUsage) {
      ++refused;
      EXPECT_NE(o.output.find("limo-mapper run: "), std::string::npos)
          << kind << " #" << i << ": " << o.output.substr(0, 1000);
      EXPECT_NE(o.output.find(path), std::string::npos)
          << kind << " #" << i << ": " << o.output.substr(0, 1000);
    } else {
      EXPECT_NE(o.output.find(path + ": ok"), std::string::npos) << o.output;
    }
    // The same text as a recording's header, through replay, now and then.
    if (i % 10 == 0) {
      const std::string log = WriteRecording("mutation_log", text);
      const CommandOutcome r =
          RunMapper("replay '" + log + "' --no-images --out '" + kDir + "/mutation_out'");
      ++tried;
      ASSERT_TRUE(r.exit_code == kExitOk || r.exit_code == kExitFailure)
          << kind << " #" << i << " (replay): exit " << r.exit_code << "\n"
          << r.output.substr(0, 1000);
    }
  }
  std::printf("config attack: %d hostile inputs tried, %d refused with a message\n", tried,
              refused);
  EXPECT_EQ(tried, 220);
}

}  // namespace
