// The adversarial suite's recording attacks: `limo-mapper replay` (the real binary) on raw
// recordings with files deleted from the middle of a session, a session whose folder vanished
// at a rotation, inputs that are not regular files (/dev/zero, a FIFO, a directory), large
// files of zeros and of random bytes, damaged headers, and a few hundred mutations of a valid
// recording. Every run is wrapped in `timeout 20`: it must end with exit code 0, 1 or 2 and,
// when not 0, a message; never a signal, never the timeout.
//
// The recording comes from `limo-mapper run` on the simulated robot (a few seconds, one
// file), made once per build folder (under a lock: ctest runs the tests as parallel
// processes) and split here into a session of small files through sim::RawLogWriter.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "app/control_socket.h"
#include "sim_hal/raw_log.h"
#include "tests/support/run_limo_mapper.h"
#include "tests/support/socket_path.h"

extern char** environ;

namespace {

namespace fs = std::filesystem;
using tests::CommandOutcome;

constexpr uint64_t kSessionFileBytes = 8 << 10;  // the split session's max_file_bytes

std::string Root() { return std::string(LIMO_TEST_TMP_DIR) + "/recording_attack_test"; }

// Each test has its own folder: ctest runs them as separate processes, in parallel.
std::string TestDir() {
  const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string dir = Root() + "/" + info->name();
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

CommandOutcome Replay(const std::string& arguments) {
  return tests::RunCommand("timeout -k 5 20 " + std::string(LIMO_MAPPER_BIN) + " replay " +
                           arguments);
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

double JsonNumber(const std::string& json, const std::string& key) {
  const std::size_t at = json.find("\"" + key + "\": ");
  if (at == std::string::npos) return std::nan("");
  return std::stod(json.substr(at + key.size() + 4));
}

// How many times `needle` occurs in `text`.
int Count(const std::string& text, const std::string& needle) {
  int n = 0;
  for (std::size_t at = text.find(needle); at != std::string::npos;
       at = text.find(needle, at + needle.size())) {
    ++n;
  }
  return n;
}

// An outcome a hostile input may have: it ended by itself (no signal, no timeout) with 0, or
// with 1 or 2 and the command's message.
::testing::AssertionResult EndedCleanly(const CommandOutcome& o) {
  if (o.exit_code == 0) return ::testing::AssertionSuccess();
  if ((o.exit_code == 1 || o.exit_code == 2) &&
      o.output.find("limo-mapper replay: ") != std::string::npos) {
    return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << "exit " << o.exit_code << " (124: timeout, "
                                       << ">= 128: signal), output:\n"
                                       << o.output.substr(0, 2000);
}

// The daemon's config for the simulated robot (standing still), recording into dir/out.
std::string WriteRunConfig(const std::string& dir, const std::string& socket,
                           const std::string& output_extra) {
  const std::string config = dir + "/limo-mapper.toml";
  std::ofstream(config)
      << "[lidar]\nsource = \"simulated\"\ndevice = \"/dev/sim-lidar\"\n"
         "[chassis]\nsource = \"simulated\"\ntransport = \"uart\"\ndevice = \"/dev/sim-base\"\n"
         "[output]\ndirectory = \""
      << dir << "/out\"\nmap_save_period_s = 60\nrecord = true\n"
      << output_extra << "[control]\nsocket_path = \"" << socket << "\"\n"
      << "[sim]\nworld = \"" << LIMO_SOURCE_DIR << "/config/worlds/apartment.world\"\nseed = 3\n"
      << "[trajectory_builder_2d]\nmin_range = 0.05\nmax_range = 12.0\n"
         "missing_data_ray_length = 5.0\nuse_odometry = true\n"
         "[trajectory_builder_2d.laser_mounting]\nx = 0.10\n";
  return config;
}

// `limo-mapper run` in the background (output to a file), SIGKILLed if the test ends first.
class Daemon {
 public:
  ~Daemon() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  bool Start(const std::string& config, const std::string& log) {
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
    std::vector<std::string> args = {LIMO_MAPPER_BIN, "run", "--config", config};
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    const int rc = posix_spawn(&pid_, LIMO_MAPPER_BIN, &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    if (rc != 0) pid_ = -1;
    return rc == 0;
  }
  // SIGTERM, then the exit code (-1 on a signal or after 30 s).
  int Stop() {
    if (pid_ <= 0) return -1;
    kill(pid_, SIGTERM);
    for (int i = 0; i < 3000; ++i) {
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return -1;
  }

 private:
  pid_t pid_ = -1;
};

std::string Status(const std::string& socket) {
  app::ControlClient client;
  std::string reply;
  std::string error;
  if (!client.Connect(socket, 2'000'000'000, &error) ||
      !client.Call("status", &reply, 5'000'000'000, &error)) {
    return "";
  }
  return reply;
}

// The scans the daemon has matched, from its status reply; -1 when it does not answer.
int StatusScans(const std::string& status) {
  const std::size_t at = status.find(",\"scans\":");
  if (at == std::string::npos) return -1;
  return std::atoi(status.c_str() + at + 9);
}

// The scans the fixture recording holds at least: enough for a session of many 8 KiB files
// in which every file but the first has scans.
constexpr int kFixtureScans = 50;

// The single-file recording of `limo-mapper run` on the simulated robot (standing still),
// stopped by SIGTERM once the daemon has matched kFixtureScans scans (however slowly it starts:
// a sanitizer build on a loaded machine takes seconds), made once.
std::string DaemonRecording() {
  const std::string dir = Root() + "/fixture";
  fs::create_directories(dir);
  const std::string done = dir + "/recording.path";
  const int lock = open((Root() + "/fixture.lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  EXPECT_GE(lock, 0);
  flock(lock, LOCK_EX);
  std::string path = ReadText(done);
  if (path.empty() || !fs::exists(path)) {
    fs::remove_all(dir + "/out");
    const std::string socket = tests::ShortSocketPath(dir + "/ctl");
    const std::string config = WriteRunConfig(dir, socket, "");
    Daemon daemon;
    EXPECT_TRUE(daemon.Start(config, dir + "/daemon.log"));
    int scans = -1;
    for (int i = 0; i < 1200 && scans < kFixtureScans; ++i) {  // at most two minutes
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      scans = StatusScans(Status(socket));
    }
    EXPECT_GE(scans, kFixtureScans) << ReadText(dir + "/daemon.log");
    EXPECT_EQ(daemon.Stop(), 0) << ReadText(dir + "/daemon.log");  // the recording is flushed
    path.clear();
    for (const auto& entry : fs::directory_iterator(dir + "/out")) {
      if (entry.path().extension() == ".lmlog") path = entry.path().string();
    }
    if (!path.empty()) WriteBytes(done, path);
  }
  flock(lock, LOCK_UN);
  close(lock);
  return path;
}

struct Session {
  std::vector<std::string> files;  // 000, 001, ...
  std::string stem;                // the path without "-NNN.lmlog"
};

std::string SessionFileName(const std::string& stem, uint32_t n) {
  char digits[16];
  std::snprintf(digits, sizeof(digits), "-%03u.lmlog", n);
  return stem + digits;
}

// Copies every record of `source` into a session of small files in `dir`, with the source's
// session times and config. `between` runs after each record with the writer (to break it).
template <typename Between>
Session SplitRecording(const std::string& source, const std::string& dir, Between between) {
  sim::RawLogReader reader;
  EXPECT_EQ(reader.Open(source, sim::RawLogScope::kThisFileOnly), sim::RawLogStatus::kOk)
      << reader.error_message();
  sim::RawLogWriterOptions options;
  options.directory = dir;
  options.prefix = "recording";
  options.config_text = reader.header().config;
  options.max_file_bytes = kSessionFileBytes;
  options.sync_on_flush = false;
  options.start_monotonic_ns = reader.header().start_monotonic_ns;
  options.start_utc_ns = reader.header().start_utc_ns;
  sim::RawLogWriter writer;
  std::string error;
  EXPECT_TRUE(writer.Open(options, &error)) << error;
  Session session;
  const std::string first(writer.path());
  session.stem = first.substr(0, first.size() - std::string("-000.lmlog").size());
  sim::RawLogRecord r;
  uint64_t index = 0;
  while (reader.Next(&r) == sim::RawLogStatus::kOk) {
    switch (static_cast<sim::RawRecordType>(r.type)) {
      case sim::RawRecordType::kLidarBytes:
        writer.AppendLidarBytes(r.bytes, r.time_ns);
        break;
      case sim::RawRecordType::kCanReceived:
        writer.AppendCanFrame(r.frame, false, r.time_ns);
        break;
      case sim::RawRecordType::kCanSent:
        writer.AppendCanFrame(r.frame, true, r.time_ns);
        break;
      default:
        writer.AppendLidarReset(r.time_ns);
        break;
    }
    between(writer, index++);
  }
  writer.Close();
  for (uint32_t n = 0; n <= writer.sequence() + 1; ++n) {
    if (fs::exists(SessionFileName(session.stem, n))) {
      session.files.push_back(SessionFileName(session.stem, n));
    }
  }
  return session;
}

Session SplitRecording(const std::string& source, const std::string& dir) {
  return SplitRecording(source, dir, [](sim::RawLogWriter&, uint64_t) {});
}

std::string Base(const std::string& path) { return fs::path(path).filename().string(); }

class RecordingAttackTest : public ::testing::Test {
 protected:
  void SetUp() override {
    recording_ = DaemonRecording();
    ASSERT_FALSE(recording_.empty()) << "limo-mapper run left no recording";
    dir_ = TestDir();
  }
  std::string recording_;
  std::string dir_;
};

// Files deleted from the middle of a session: the replay goes on past each gap (exit 0), and
// names each gap on stderr and in the JSON, from whichever file of the session it starts.
TEST_F(RecordingAttackTest, DeletedMiddleFilesAreNamedAsGaps) {
  const Session session = SplitRecording(recording_, dir_ + "/session");
  ASSERT_GE(session.files.size(), 7u) << "the fixture recording is too short to split";
  const CommandOutcome whole =
      Replay(session.files[0] + " --json --no-images --no-loop-closure --out " + dir_ + "/whole");
  ASSERT_EQ(whole.exit_code, 0) << whole.output;
  EXPECT_NE(whole.output.find("\"gaps\": []"), std::string::npos) << whole.output;
  EXPECT_EQ(whole.output.find("replay: warning"), std::string::npos) << whole.output;
  const double all_scans = JsonNumber(whole.output, "scans");
  ASSERT_GT(all_scans, 10.0) << whole.output;

  fs::remove(session.files[2]);
  fs::remove(session.files[4]);
  fs::remove(session.files[5]);
  const std::string one_gap =
      Base(session.files[2]) + " is missing: the replay has a gap between 001 and 003";
  const std::string two_files = Base(session.files[4]) + " to " + Base(session.files[5]) +
                                " are missing (2 files): the replay has a gap between 003 and 006";
  for (const std::size_t start : {std::size_t{0}, std::size_t{3}, session.files.size() - 1}) {
    const CommandOutcome o = Replay(session.files[start] +
                                    " --json --no-images --no-loop-closure --out " + dir_ + "/gap");
    ASSERT_EQ(o.exit_code, 0) << o.output;
    EXPECT_NE(o.output.find("limo-mapper replay: warning: " + one_gap), std::string::npos)
        << o.output;
    EXPECT_NE(o.output.find("limo-mapper replay: warning: " + two_files), std::string::npos)
        << o.output;
    EXPECT_EQ(Count(o.output, "limo-mapper replay: warning: "), 2) << o.output;
    EXPECT_EQ(Count(o.output, "\"reason\": \"missing\""), 2) << o.output;
    EXPECT_NE(o.output.find("\"first\": 4, \"last\": 5, \"previous\": 3, \"next\": 6"),
              std::string::npos)
        << o.output;
    const double scans = JsonNumber(o.output, "scans");
    EXPECT_LT(scans, all_scans) << o.output;
    EXPECT_GT(scans, 0.0) << o.output;
  }
  // The text summary lists them too.
  const CommandOutcome text =
      Replay(session.files[0] + " --no-images --no-loop-closure --out " + dir_ + "/text");
  ASSERT_EQ(text.exit_code, 0) << text.output;
  EXPECT_NE(text.output.find("  gap: " + one_gap), std::string::npos) << text.output;
  EXPECT_NE(text.output.find("2 gaps (3 files missing, 0 skipped)"), std::string::npos)
      << text.output;
}

// The original defect end to end: the folder vanished when the next file was due, and the
// writer took a new number for every record (file 000, then 1886), so that replaying 000 gave
// part of the recording with no warning. Now the rotation waits for the folder and the session
// replays whole: the same scans as without the outage, no gap, no hole in the numbers.
TEST_F(RecordingAttackTest, AFolderThatVanishesAtARotationLeavesNoSilentGap) {
  const Session reference = SplitRecording(recording_, dir_ + "/reference");
  const CommandOutcome whole = Replay(reference.files[0] + " --json --no-images --out " + dir_ +
                                      "/reference-out --no-loop-closure");
  ASSERT_EQ(whole.exit_code, 0) << whole.output;
  // How many records file 000 holds: the rotation to 001 comes with the next one.
  sim::RawLogReader first;
  ASSERT_EQ(first.Open(reference.files[0], sim::RawLogScope::kThisFileOnly),
            sim::RawLogStatus::kOk);
  sim::RawLogRecord r;
  uint64_t in_first = 0;
  while (first.Next(&r) == sim::RawLogStatus::kOk) ++in_first;
  ASSERT_GT(in_first, 10u);
  const std::string folder = dir_ + "/session";
  const std::string moved = dir_ + "/session.moved";
  // The folder is replaced by a file a few records before 001 is due (the open file 000 stays
  // writable), and comes back a few records after, before the next flush.
  bool broken = false;
  bool restored = false;
  const Session session =
      SplitRecording(recording_, folder, [&](sim::RawLogWriter& w, uint64_t index) {
        if (index + 3 == in_first) {
          fs::rename(folder, moved);
          std::ofstream(folder) << "not a folder\n";
          broken = true;
        } else if (index == in_first + 3) {
          EXPECT_EQ(w.sequence(), 1u);
          fs::remove(folder);
          fs::rename(moved, folder);
          w.Flush();
          restored = true;
        }
      });
  ASSERT_TRUE(broken);
  ASSERT_TRUE(restored) << "the rotation to 001 never came while the folder was gone";
  ASSERT_GE(session.files.size(), 3u);
  ASSERT_EQ(session.files.size(), reference.files.size());
  for (uint32_t n = 0; n < session.files.size(); ++n) {
    EXPECT_EQ(session.files[n], SessionFileName(session.stem, n)) << "a hole in the numbers";
    // Nothing lost: the same bytes as the session written without the outage.
    EXPECT_TRUE(ReadText(session.files[n]) == ReadText(reference.files[n])) << session.files[n];
  }
  const CommandOutcome o =
      Replay(session.files[0] + " --json --no-images --no-loop-closure --out " + dir_ + "/out");
  ASSERT_EQ(o.exit_code, 0) << o.output;
  EXPECT_NE(o.output.find("\"gaps\": []"), std::string::npos) << o.output;
  EXPECT_EQ(JsonNumber(o.output, "scans"), JsonNumber(whole.output, "scans")) << o.output;
  EXPECT_EQ(o.output.find("replay: warning"), std::string::npos) << o.output;
}

// Not regular files are refused at once with a clear message; a FIFO without a writer never
// blocks the replay, whatever its name.
TEST_F(RecordingAttackTest, NonRegularInputsAreRefusedPromptly) {
  const std::string fifo_clf = dir_ + "/x.clf";
  const std::string fifo_raw = dir_ + "/recording-20261224-101500-000.lmlog";
  ASSERT_EQ(mkfifo(fifo_clf.c_str(), 0644), 0);
  ASSERT_EQ(mkfifo(fifo_raw.c_str(), 0644), 0);
  fs::create_directories(dir_ + "/folder.clf");
  int tried = 0;
  for (const std::string& input : {std::string("/dev/zero"), std::string("/dev/null"), fifo_clf,
                                   fifo_raw, dir_ + "/folder.clf", dir_}) {
    const auto t0 = std::chrono::steady_clock::now();
    const CommandOutcome o = Replay(input + " --out " + dir_ + "/out");
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_EQ(o.exit_code, 2) << input << ": " << o.output;
    EXPECT_NE(o.output.find("limo-mapper replay: " + input + " is not a regular file"),
              std::string::npos)
        << o.output;
    EXPECT_LT(seconds, 5.0) << input;
    ++tried;
  }
  EXPECT_NE(Replay("/dev/zero").output.find("(a character device)"), std::string::npos);
  EXPECT_NE(Replay(fifo_clf).output.find("(a FIFO)"), std::string::npos);
  EXPECT_NE(Replay(dir_).output.find("(a directory)"), std::string::npos);
  const CommandOutcome missing = Replay(dir_ + "/nothing.lmlog");
  EXPECT_EQ(missing.exit_code, 2) << missing.output;
  EXPECT_NE(missing.output.find("nothing.lmlog: No such file or directory"), std::string::npos)
      << missing.output;
  std::printf("non-regular inputs tried: %d\n", tried);
}

// Big files of zeros and of random bytes, as CARMEN logs and as recordings (also behind a
// valid header): each ends promptly with an error naming the problem, or counted faults.
TEST_F(RecordingAttackTest, ZerosAndRandomBytesEndPromptlyWithAnError) {
  const std::string zeros(50 << 20, '\0');
  std::mt19937 rng(7);
  std::string random(8 << 20, '\0');
  for (char& c : random) c = static_cast<char>(rng());
  const std::string header = ReadText(recording_).substr(0, 4096);
  sim::RawLogReader reader;
  ASSERT_EQ(reader.Open(recording_, sim::RawLogScope::kThisFileOnly), sim::RawLogStatus::kOk);
  const std::size_t header_bytes = sim::kRawLogHeaderFixedBytes + reader.header().config.size() + 4;
  struct Case {
    std::string name;
    std::string bytes;
    int exit_code;
    std::string message;
  };
  const std::vector<Case> cases = {
      {"zeros.clf", zeros, 1, "zeros.clf: no laser records"},
      {"random.clf", random, 1, "random.clf: no laser records"},
      {"zeros.lmlog", zeros, 1, "zeros.lmlog: not a limo-mapper recording (bad magic)"},
      {"random.lmlog", random, 1, "random.lmlog: not a limo-mapper recording (bad magic)"},
      {"header-zeros.lmlog", header.substr(0, header_bytes) + zeros, 1,
       "header-zeros.lmlog: no lidar scan in the recording"},
      {"header-random.lmlog", header.substr(0, header_bytes) + random, 1,
       "header-random.lmlog: no lidar scan in the recording"},
  };
  for (const Case& c : cases) {
    const std::string path = dir_ + "/" + c.name;
    WriteBytes(path, c.bytes);
    const auto t0 = std::chrono::steady_clock::now();
    const CommandOutcome o = Replay(path + " --no-images --out " + dir_ + "/out");
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_TRUE(EndedCleanly(o)) << c.name;
    EXPECT_EQ(o.exit_code, c.exit_code) << c.name << ": " << o.output;
    EXPECT_NE(o.output.find(c.message), std::string::npos) << c.name << ": " << o.output;
    EXPECT_LT(seconds, 15.0) << c.name;
    fs::remove(path);
  }
  std::printf("zero and random inputs tried: %zu\n", cases.size());
}

// Each kind of header damage gets its own message and exit code 1; a damaged .lmlog is never
// read as a CARMEN log ("no laser records").
TEST_F(RecordingAttackTest, DamagedHeadersAreNamed) {
  const std::string good = ReadText(recording_);
  ASSERT_GT(good.size(), 1000u);
  struct Case {
    std::string name;
    std::string bytes;
    std::string message;
  };
  std::string bad_magic = good;
  bad_magic.replace(0, 8, "NOTALOG!");
  std::string one_flip = good;
  one_flip[3] = static_cast<char>(one_flip[3] ^ 0x20);
  std::string bad_crc = good;
  bad_crc[20] = static_cast<char>(bad_crc[20] ^ 0x01);  // the session start: the CRC fails
  std::string version = good;
  version[8] = 9;
  std::string lengths = good;
  lengths[36] = static_cast<char>(0xff);  // the config length
  const std::vector<Case> cases = {
      {"magic.lmlog", bad_magic, "magic.lmlog: not a limo-mapper recording (bad magic)"},
      {"flip.lmlog", one_flip, "flip.lmlog: not a limo-mapper recording (bad magic)"},
      {"short.lmlog", good.substr(0, 30),
       "short.lmlog: truncated header: the file ends after 30 bytes"},
      {"empty.lmlog", "", "empty.lmlog: truncated header: the file is empty"},
      {"crc.lmlog", bad_crc, "crc.lmlog: corrupt header: its CRC does not match"},
      {"version.lmlog", version, "version.lmlog: format version 9 is not supported"},
      {"lengths.lmlog", lengths, "lengths.lmlog: corrupt header (header length"},
  };
  for (const Case& c : cases) {
    const std::string path = dir_ + "/" + c.name;
    WriteBytes(path, c.bytes);
    const CommandOutcome o = Replay(path + " --no-images --out " + dir_ + "/out");
    EXPECT_EQ(o.exit_code, 1) << c.name << ": " << o.output;
    EXPECT_NE(o.output.find("limo-mapper replay: " + path.substr(0, path.size() - c.name.size())),
              std::string::npos)
        << o.output;
    EXPECT_NE(o.output.find(c.message), std::string::npos) << c.name << ": " << o.output;
    EXPECT_EQ(o.output.find("no laser records"), std::string::npos) << c.name << ": " << o.output;
  }
  std::printf("damaged headers tried: %zu\n", cases.size());
}

// A few hundred mutations of a small valid recording (byte flips, truncations, splices,
// duplicated and zeroed stretches, in the header and in the records): every replay ends by
// itself within its timeout, with 0 or an error and a message.
TEST_F(RecordingAttackTest, MutatedRecordingsNeverHangNorCrash) {
  const Session session = SplitRecording(recording_, dir_ + "/session");
  ASSERT_GE(session.files.size(), 2u);
  // One small file from inside the session that replays by itself with a few scans, tried
  // where the mutants are replayed (alone in their folder, without the session's other files,
  // which a replay in place would join).
  const std::string path = dir_ + "/mutant.lmlog";
  std::string good;
  for (std::size_t f = 1; f < session.files.size() && good.empty(); ++f) {
    const std::string candidate = ReadText(session.files[f]);
    WriteBytes(path, candidate);
    const CommandOutcome o =
        Replay(path + " --json --no-images --no-loop-closure --out " + dir_ + "/out");
    if (o.exit_code == 0 && JsonNumber(o.output, "scans") >= 2) good = candidate;
  }
  ASSERT_GT(good.size(), 2000u) << "no file of the session replays by itself with scans";
  std::mt19937 rng(20261224);
  auto pick = [&](std::size_t n) {
    return static_cast<std::size_t>(rng() % std::max<std::size_t>(n, 1));
  };
  int tried = 0;
  int ok = 0;
  int refused = 0;
  constexpr int kMutations = 300;
  for (int i = 0; i < kMutations; ++i) {
    std::string m = good;
    switch (i % 6) {
      case 0:  // a few flipped bytes anywhere
        for (int k = 0, n = 1 + static_cast<int>(pick(8)); k < n; ++k) {
          m[pick(m.size())] ^= static_cast<char>(1 + pick(255));
        }
        break;
      case 1:  // a flipped byte in the header
        m[pick(64)] ^= static_cast<char>(1 << pick(8));
        break;
      case 2:  // truncated
        m.resize(pick(m.size()));
        break;
      case 3: {  // a stretch moved elsewhere (splice)
        const std::size_t from = pick(m.size());
        const std::size_t length = pick(std::min<std::size_t>(512, m.size() - from));
        const std::string piece = m.substr(from, length);
        m.erase(from, length);
        m.insert(pick(m.size()), piece);
        break;
      }
      case 4: {  // a stretch duplicated
        const std::size_t from = pick(m.size());
        const std::string piece = m.substr(from, pick(1024));
        m.insert(pick(m.size()), piece);
        break;
      }
      default: {  // a stretch zeroed
        const std::size_t from = pick(m.size());
        const std::size_t length = std::min(m.size() - from, pick(2048));
        std::fill(m.begin() + static_cast<std::ptrdiff_t>(from),
                  m.begin() + static_cast<std::ptrdiff_t>(from + length), '\0');
        break;
      }
    }
    WriteBytes(path, m);
    const CommandOutcome o =
        Replay(path + " --json --no-images --no-loop-closure --out " + dir_ + "/out");
    ASSERT_TRUE(EndedCleanly(o)) << "mutation " << i;
    ++tried;
    if (o.exit_code == 0) {
      ++ok;
    } else {
      ++refused;
    }
  }
  std::printf("mutated recordings tried: %d (%d replayed, %d refused with a message)\n", tried, ok,
              refused);
  EXPECT_EQ(tried, kMutations);
  EXPECT_GT(ok, 0);       // most damage is survivable: counted and skipped
  EXPECT_GT(refused, 0);  // and some is not (headers, truncation inside the header)
}

// A field of the status reply's recording object ("key":value, no spaces); NaN if absent.
double RecordingField(const std::string& status, const std::string& key) {
  const std::size_t object = status.find("\"recording\":{");
  if (object == std::string::npos) return std::nan("");
  const std::size_t at = status.find("\"" + key + "\":", object);
  if (at == std::string::npos) return std::nan("");
  const std::string value = status.substr(at + key.size() + 3, 5);
  if (value.rfind("true", 0) == 0) return 1.0;
  if (value.rfind("false", 0) == 0) return 0.0;
  return std::stod(status.substr(at + key.size() + 3));
}

// The daemon's recorder when the next file's name is taken (a symlink planted there): the
// status reply reports the failing rotation (a fault naming the file, rotation_failures
// bounded to about one a second, lost records once the held ones fill the buffer) and the
// sequence stays 1; when the name is freed the rotation succeeds, nothing is followed or
// overwritten, and the session replays with no gap. Takes about a minute: the daemon
// rotates after 1 MiB (its smallest record_max_file_mib).
TEST_F(RecordingAttackTest, TheDaemonReportsAFailingRotationAndRecovers) {
  const std::string socket = tests::ShortSocketPath(dir_ + "/ctl");
  const std::string config = WriteRunConfig(dir_, socket, "record_max_file_mib = 1\n");
  Daemon daemon;
  ASSERT_TRUE(daemon.Start(config, dir_ + "/daemon.log"));
  std::string first;
  for (int i = 0; i < 200 && first.empty(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    if (!fs::exists(dir_ + "/out")) continue;
    for (const auto& entry : fs::directory_iterator(dir_ + "/out")) {
      if (entry.path().extension() == ".lmlog") first = entry.path().string();
    }
  }
  ASSERT_FALSE(first.empty()) << ReadText(dir_ + "/daemon.log");
  const std::string stem = first.substr(0, first.size() - std::string("-000.lmlog").size());
  const std::string next = SessionFileName(stem, 1);
  const std::string victim = dir_ + "/victim.txt";
  WriteBytes(victim, "keep me\n");
  fs::create_symlink(victim, next);

  // Wait for the rotation (1 MiB) to fail, then for the held records to fill the buffer.
  std::string status;
  const auto t0 = std::chrono::steady_clock::now();
  double records_at_failure = 0;
  for (int i = 0; i < 120; ++i) {
    std::this_thread::sleep_for(std::chrono::seconds(1));
    status = Status(socket);
    if (records_at_failure == 0 && RecordingField(status, "failing") == 1.0) {
      records_at_failure = RecordingField(status, "records");
    }
    if (RecordingField(status, "lost") > 0) break;
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(RecordingField(status, "failing"), 1.0) << status;
  EXPECT_EQ(RecordingField(status, "sequence"), 1.0) << status;
  EXPECT_GT(RecordingField(status, "lost"), 0.0) << status;
  EXPECT_GE(RecordingField(status, "rotation_failures"), 1.0) << status;
  EXPECT_LE(RecordingField(status, "rotation_failures"), seconds + 2) << status;
  EXPECT_GT(RecordingField(status, "records"), records_at_failure) << status;
  EXPECT_NE(status.find("recording: cannot create " + next + ": File exists (retrying; "),
            std::string::npos)
      << status;
  EXPECT_NE(status.find(" records lost)"), std::string::npos) << status;
  EXPECT_EQ(RecordingField(status, "files"), 1.0) << status;

  // The name is freed: the next flush (within a second) creates 001.
  fs::remove(next);
  for (int i = 0; i < 50; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    status = Status(socket);
    if (RecordingField(status, "failing") == 0.0) break;
  }
  EXPECT_EQ(RecordingField(status, "failing"), 0.0) << status;
  EXPECT_EQ(RecordingField(status, "sequence"), 1.0) << status;
  EXPECT_EQ(RecordingField(status, "files"), 2.0) << status;
  EXPECT_EQ(status.find("cannot create"), std::string::npos) << status;
  EXPECT_EQ(daemon.Stop(), 0) << ReadText(dir_ + "/daemon.log");

  EXPECT_EQ(ReadText(victim), "keep me\n");
  EXPECT_TRUE(fs::is_regular_file(fs::symlink_status(next))) << next;
  const CommandOutcome o =
      Replay(first + " --json --no-images --no-loop-closure --out " + dir_ + "/replay");
  ASSERT_EQ(o.exit_code, 0) << o.output;
  EXPECT_NE(o.output.find("\"gaps\": []"), std::string::npos) << o.output;
  EXPECT_GT(JsonNumber(o.output, "scans"), 100.0) << o.output;
}

}  // namespace
