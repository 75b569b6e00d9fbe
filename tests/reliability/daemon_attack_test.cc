// The daemon attacked as a user's machine would attack it: restarts, crashes at every step of
// a save, planted symlinks and owner's files in its output folder, clients that hold every
// control slot, stop and new-map storms. The real `limo-mapper run` on the simulated robot.
// Each test names the promise of docs/reliability.md it checks.

#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "app/atomic_file.h"
#include "app/map_archive.h"
#include "tests/daemon/daemon_harness.h"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using tests::ControlCall;
using tests::DaemonProcess;

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

struct Daemon {
  std::string dir;
  std::string config;
  std::string socket;
  DaemonProcess process;
  int runs = 0;

  explicit Daemon(const std::string& name, const std::string& extra = "", double save_s = 1.0)
      : dir(tests::DaemonTestDir("attack_" + name)),
        config(tests::WriteDaemonConfig(dir, extra, save_s)),
        socket(tests::DaemonSocketPath(dir)) {}

  std::string out() const { return dir + "/out"; }
  std::string log_path() const { return dir + "/run" + std::to_string(runs) + ".log"; }

  bool Start(const std::vector<std::string>& env = {}) {
    ++runs;
    return process.Start(config, log_path(), env) && tests::WaitForDaemon(socket, process);
  }
  // SIGTERM and the exit code (nullopt: still running after 60 s).
  std::optional<int> Stop() {
    process.Signal(SIGTERM);
    return process.Wait(60.0);
  }
  std::string Status() { return ControlCall(socket, "status"); }
  // Waits until status says the map was saved `saves` times.
  bool WaitForSaves(double saves, double timeout_s = 30.0) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < end) {
      if (tests::JsonNumber(Status(), "saves", "\"map\":{") >= saves) return true;
      std::this_thread::sleep_for(50ms);
    }
    return false;
  }
};

std::vector<std::string> Archives(const std::string& out) {
  std::vector<std::string> found;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(out + "/maps", ec)) {
    if (app::IsArchiveFolderName(entry.path().filename().string())) {
      found.push_back(entry.path().string());
    }
  }
  std::sort(found.begin(), found.end());
  return found;
}

// A map pair that loads, whose image was written no later than its YAML: the image of the
// YAML's own save (a newer image beside an older YAML is a torn pair).
::testing::AssertionResult WholePair(const std::string& folder) {
  std::string error;
  const std::optional<app::RosMap> map = app::ReadRosMap(folder + "/map.yaml", &error);
  if (!map) return ::testing::AssertionFailure() << folder << ": " << error;
  struct stat image {
  }, yaml{};
  if (stat((folder + "/" + map->image).c_str(), &image) != 0 ||
      stat((folder + "/map.yaml").c_str(), &yaml) != 0) {
    return ::testing::AssertionFailure() << folder << ": cannot stat the pair";
  }
  const auto ns = [](const timespec& t) { return t.tv_sec * 1'000'000'000LL + t.tv_nsec; };
  if (ns(image.st_mtim) > ns(yaml.st_mtim)) {
    return ::testing::AssertionFailure()
           << folder << ": " << map->image << " is newer than the map.yaml that names it";
  }
  return ::testing::AssertionSuccess();
}

// Promise: no map lost. A restart never overwrites the previous run's map.
TEST(DaemonAttack, ARestartArchivesThePreviousMapAndStatusNamesIt) {
  Daemon d("restart");
  ASSERT_TRUE(d.Start()) << d.process.Log();
  ASSERT_TRUE(d.WaitForSaves(1)) << d.process.Log();
  ASSERT_EQ(d.Stop(), 0) << d.process.Log();
  const std::string first_trajectory = ReadText(d.out() + "/trajectory.txt");
  const std::string first_yaml = ReadText(d.out() + "/map.yaml");
  ASSERT_GT(first_trajectory.size(), 100u);
  ASSERT_TRUE(WholePair(d.out()));

  ASSERT_TRUE(d.Start()) << d.process.Log();
  const std::vector<std::string> archives = Archives(d.out());
  ASSERT_EQ(archives.size(), 1u);
  EXPECT_EQ(ReadText(archives[0] + "/trajectory.txt"), first_trajectory);
  EXPECT_EQ(ReadText(archives[0] + "/map.yaml"), first_yaml);
  EXPECT_TRUE(WholePair(archives[0]));
  EXPECT_EQ(tests::JsonString(d.Status(), "previous"), archives[0]) << d.Status();
  EXPECT_NE(d.process.Log().find("the previous run's map is kept in " + archives[0]),
            std::string::npos)
      << d.process.Log();
  ASSERT_TRUE(d.WaitForSaves(1)) << d.process.Log();
  EXPECT_NE(ReadText(d.out() + "/trajectory.txt"), first_trajectory);
  ASSERT_EQ(d.Stop(), 0) << d.process.Log();
}

// Promise: no map lost, whatever step a crash interrupts. SIGKILL before each rename in turn
// (the archive at start-up, the image, the YAML, the picture, the trajectories).
TEST(DaemonAttack, AKillBeforeEveryRenameLeavesWholeMapsAndLosesNone) {
  Daemon d("kill_each_rename");
  const std::string preload = "LD_PRELOAD=" + std::string(LIMO_FAULT_INJECT_LIB);
  int kills = 0;
  int expected_maps = 0;  // map.yaml files in out/ and maps/*/ together: never fewer
  for (int at = 1; at <= 9; ++at) {
    ++d.runs;
    ASSERT_TRUE(
        d.process.Start(d.config, d.log_path(),
                        {preload, "LIMO_FAULT_ACTION=kill", "LIMO_FAULT_AT=" + std::to_string(at),
                         "ASAN_OPTIONS=verify_asan_link_order=0"}));
    const std::optional<int> code = d.process.Wait(30.0);
    if (!code.has_value()) {
      d.Stop();
      FAIL() << "rename " << at << " never came: " << d.process.Log();
    }
    EXPECT_EQ(*code, 128 + SIGKILL) << at << ": " << d.process.Log();
    kills += *code == 128 + SIGKILL ? 1 : 0;
    // Whatever is on disk is whole and names only our own files.
    int maps = 0;
    if (fs::exists(d.out() + "/map.yaml")) {
      EXPECT_TRUE(WholePair(d.out())) << "killed before rename " << at;
      ++maps;
    }
    for (const std::string& archive : Archives(d.out())) {
      if (fs::exists(archive + "/map.yaml")) {
        EXPECT_TRUE(WholePair(archive)) << "killed before rename " << at;
        ++maps;
      }
    }
    EXPECT_GE(maps, expected_maps) << "a map went missing when killed before rename " << at;
    expected_maps = std::max(expected_maps, maps);
  }
  EXPECT_EQ(kills, 9);
  EXPECT_GE(expected_maps, 2);
  // A clean run afterwards: the leftovers of the kills go, the last map is archived whole.
  ASSERT_TRUE(d.Start()) << d.process.Log();
  for (const auto& entry : fs::directory_iterator(d.out())) {
    EXPECT_FALSE(app::IsOwnTemporaryName(entry.path().filename().string())) << entry.path();
  }
  ASSERT_EQ(d.Stop(), 0) << d.process.Log();
  std::printf("killed %d times before a rename; %d whole maps kept\n", kills, expected_maps);
}

// Promise: a failed write is counted and retried; the map on disk stays whole.
TEST(DaemonAttack, FailedRenamesAreCountedAndTheMapOnDiskStaysWhole) {
  Daemon d("fail_renames");
  const std::string preload = "LD_PRELOAD=" + std::string(LIMO_FAULT_INJECT_LIB);
  // The first save's image rename fails (the first rename: nothing to archive yet), then two
  // renames of the next save.
  ASSERT_TRUE(d.Start({preload, "LIMO_FAULT_ACTION=fail", "LIMO_FAULT_AT=1", "LIMO_FAULT_COUNT=3",
                       "ASAN_OPTIONS=verify_asan_link_order=0"}))
      << d.process.Log();
  ASSERT_TRUE(d.WaitForSaves(2)) << d.process.Log();
  const std::string status = d.Status();
  EXPECT_GE(tests::JsonNumber(status, "failures", "\"map\":{"), 2.0) << status;
  EXPECT_TRUE(WholePair(d.out()));
  ASSERT_EQ(d.Stop(), 0) << d.process.Log();
  EXPECT_TRUE(WholePair(d.out()));
  EXPECT_NE(d.process.Log().find(std::strerror(EIO)), std::string::npos) << d.process.Log();
}

// Promise: start-up removes only names the daemon made; a planted symlink is never followed.
TEST(DaemonAttack, TheOwnersFilesStayAndPlantedSymlinksAreNotFollowed) {
  Daemon d("owners_files");
  fs::create_directories(d.out() + "/x.tmpdir");
  const std::set<std::string> owners = {"thesis.tmp.docx", "notes.tmpl", ".notes.txt.tmp.abcdef"};
  for (const std::string& name : owners) WriteText(d.out() + "/" + name, "mine");
  WriteText(d.out() + "/.map.pgm.tmp.Ab12Cd", "a save interrupted long ago");
  const std::string victim = d.dir + "/victim";
  WriteText(victim, "precious\n");
  for (const char* name : {"trajectory.txt.tmp", "truth.txt.tmp", "map.png"}) {
    ASSERT_EQ(symlink(victim.c_str(), (d.out() + "/" + name).c_str()), 0) << name;
  }
  ASSERT_TRUE(d.Start()) << d.process.Log();
  ASSERT_TRUE(d.WaitForSaves(2)) << d.process.Log();
  ASSERT_EQ(d.Stop(), 0) << d.process.Log();
  for (const std::string& name : owners) {
    EXPECT_EQ(ReadText(d.out() + "/" + name), "mine") << name;
  }
  EXPECT_TRUE(fs::is_directory(d.out() + "/x.tmpdir"));
  EXPECT_FALSE(fs::exists(d.out() + "/.map.pgm.tmp.Ab12Cd"));
  EXPECT_EQ(ReadText(victim), "precious\n");
  EXPECT_FALSE(fs::is_symlink(d.out() + "/map.png"));  // replaced by the real picture
  EXPECT_TRUE(WholePair(d.out()));
}

// Promise: nobody is locked out. Idle clients in every slot; `stop` still gets through,
// latches, and only `resume` releases it.
TEST(DaemonAttack, IdleClientsInEverySlotDoNotLockOutStopAndStopLatches) {
  Daemon d("lockout", "[control]\n", 30.0);
  // Replace the harness' [control] table with one that has two slots and the socket path.
  std::string config = ReadText(d.config);
  const std::string key = "[control]\nsocket_path";
  config.replace(config.find(key), key.size(), "[control]\nmax_clients = 2\nsocket_path");
  config.erase(config.rfind("[control]\n"));
  WriteText(d.config, config);
  ASSERT_TRUE(d.Start()) << d.process.Log();
  ASSERT_TRUE(tests::WaitForCommandMode(d.socket)) << d.process.Log();
  std::vector<int> idle;
  for (int i = 0; i < 8; ++i) {
    const int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un address{};
    address.sun_family = AF_UNIX;
    std::strncpy(address.sun_path, d.socket.c_str(), sizeof(address.sun_path) - 1);
    ASSERT_EQ(connect(fd, reinterpret_cast<const sockaddr*>(&address), sizeof(address)), 0);
    idle.push_back(fd);
  }
  std::this_thread::sleep_for(1200ms);
  for (int i = 0; i < 3; ++i) {
    std::string error;
    const std::string reply = ControlCall(d.socket, "stop", &error, 5.0);
    EXPECT_NE(reply.find("\"ok\":true"), std::string::npos) << i << " " << reply << error;
    EXPECT_NE(reply.find("\"stopped\":true"), std::string::npos) << reply;
  }
  const std::string refused = ControlCall(d.socket, "velocity 0.2 0");
  EXPECT_NE(refused.find("\"ok\":false"), std::string::npos) << refused;
  EXPECT_NE(refused.find("until `resume`"), std::string::npos) << refused;
  EXPECT_NE(ControlCall(d.socket, "resume").find("\"ok\":true"), std::string::npos);
  const std::string driven = ControlCall(d.socket, "velocity 0.2 0");
  EXPECT_NE(driven.find("\"ok\":true"), std::string::npos) << driven;
  for (const int fd : idle) close(fd);
  ASSERT_EQ(d.Stop(), 0) << d.process.Log();
}

// Promise: new-map keeps every generation, each its own, and cannot be stormed.
TEST(DaemonAttack, NewMapKeepsEachGenerationAndIsRateLimited) {
  Daemon d("new_map", "", 30.0);
  std::string config = ReadText(d.config);
  config.replace(config.find("[output]\n"), 9, "[output]\nnew_map_min_interval_s = 1.0\n");
  WriteText(d.config, config);
  ASSERT_TRUE(d.Start()) << d.process.Log();
  std::this_thread::sleep_for(1500ms);
  std::set<std::string> trajectories;
  for (int i = 0; i < 3; ++i) {
    const std::string reply = ControlCall(d.socket, "new-map");
    ASSERT_NE(reply.find("\"ok\":true"), std::string::npos) << reply;
    const std::string previous = tests::JsonString(reply, "previous");
    ASSERT_FALSE(previous.empty()) << reply;
    EXPECT_TRUE(WholePair(previous));
    trajectories.insert(ReadText(previous + "/trajectory.txt"));
    // A storm right after: refused, counted, nothing archived.
    for (int k = 0; k < 20; ++k) {
      const std::string storm = ControlCall(d.socket, "new-map");
      EXPECT_NE(storm.find("output.new_map_min_interval_s"), std::string::npos) << storm;
    }
    std::this_thread::sleep_for(1300ms);
  }
  EXPECT_EQ(Archives(d.out()).size(), 3u);
  EXPECT_EQ(trajectories.size(), 3u);  // three different generations, not one three times
  EXPECT_EQ(tests::JsonNumber(d.Status(), "new_maps_refused", "\"map\":{"), 60.0);
  ASSERT_EQ(d.Stop(), 0) << d.process.Log();
}

// Promise: SIGTERM is honoured within a second in every phase.
TEST(DaemonAttack, SigtermIsHonouredDuringStartUpAndWhileMapping) {
  Daemon d("sigterm");
  for (int delay_ms : {0, 50, 300, 600}) {
    ++d.runs;
    ASSERT_TRUE(d.process.Start(d.config, d.log_path()));
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
    const auto t0 = std::chrono::steady_clock::now();
    d.process.Signal(SIGTERM);
    const std::optional<int> code = d.process.Wait(10.0);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_TRUE(code.has_value()) << d.process.Log();
    // Early on, SIGTERM can come before the process has taken its signals (the loader, a
    // sanitizer's start-up): then it ends the process itself, which honours it too. Later the
    // daemon stops on its own path, with exit 0.
    if (delay_ms <= 50) {
      EXPECT_TRUE(*code == 0 || *code == 128 + SIGTERM) << *code << d.process.Log();
    } else {
      EXPECT_EQ(*code, 0) << d.process.Log();
      EXPECT_NE(d.process.Log().find("stopping"), std::string::npos) << d.process.Log();
    }
    EXPECT_LT(s, 1.5) << "SIGTERM " << delay_ms << " ms after the start: " << d.process.Log();
    std::printf("SIGTERM %d ms after the start: exit %d after %.3f s\n", delay_ms, *code, s);
  }
  ASSERT_TRUE(d.Start()) << d.process.Log();
  ASSERT_TRUE(d.WaitForSaves(1)) << d.process.Log();
  const auto t0 = std::chrono::steady_clock::now();
  d.process.Signal(SIGTERM);
  // Stopping begins at once; the final map takes what it takes.
  const std::optional<int> code = d.process.Wait(30.0);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 0);
  EXPECT_NE(d.process.Log().find("SIGTERM: stopping"), std::string::npos) << d.process.Log();
  std::printf("SIGTERM while mapping: exit %d after %.3f s (final map included)\n", *code, s);
}

}  // namespace
