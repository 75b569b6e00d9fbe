#ifndef LIMO_TESTS_DAEMON_DAEMON_HARNESS_H_
#define LIMO_TESTS_DAEMON_DAEMON_HARNESS_H_

// Test support for the daemon's host tests: a config for the simulated robot in a test
// folder, `limo-mapper run` as a child process (its stderr in a file), control-socket calls,
// a few JSON field readers, and the comparison of maps and trajectories with a world file.
// Test code only: allocates freely, aborts the test (gtest) on setup failures.

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "app/control_socket.h"
#include "app/map_files.h"
#include "app/trajectory_file.h"
#include "sim_hal/world_file.h"
#include "tests/support/socket_path.h"

extern char** environ;

namespace tests {

inline std::string DaemonTestDir(const std::string& name) {
  const std::string dir = std::string(LIMO_TEST_TMP_DIR) + "/daemon/" + name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

inline std::string FurnishedRoomPath() {
  return std::string(LIMO_SOURCE_DIR) + "/tests/daemon/furnished_room.world";
}

// The control socket of the daemon whose test folder is `dir` (short: sun_path is 107 bytes).
inline std::string DaemonSocketPath(const std::string& dir) {
  return ShortSocketPathFor(dir + "/ctl");
}

// A config for the simulated robot in `dir` (output dir/out, socket DaemonSocketPath(dir)); `extra`
// is appended (TOML tables the test adds or overrides must not repeat a table given here,
// so the sections below are opened only when `extra` does not name them).
inline std::string WriteDaemonConfig(const std::string& dir, const std::string& extra = "",
                                     double save_period_s = 2.0, bool record = false) {
  std::ostringstream o;
  const bool own_lidar = extra.find("[lidar]") == std::string::npos;
  const bool own_chassis = extra.find("[chassis]") == std::string::npos;
  // A queue of 32 scans (3 s): the sanitizer build's SLAM thread, sharing two cores with
  // global SLAM's worker, can fall a few scans behind; a dropped scan would change the
  // trajectory the recording is checked against.
  if (own_lidar) {
    o << "[lidar]\nsource = \"simulated\"\ndevice = \"/dev/sim-lidar\"\nqueue_capacity = 32\n";
  }
  if (own_chassis) {
    o << "[chassis]\nsource = \"simulated\"\ntransport = \"uart\"\ndevice = \"/dev/sim-base\"\n";
  }
  o << "[output]\ndirectory = \"" << dir << "/out\"\nmap_save_period_s = " << save_period_s
    << "\nrecord = " << (record ? "true" : "false") << "\n";
  o << "[control]\nsocket_path = \"" << ShortSocketPath(dir + "/ctl") << "\"\n";
  o << "[sim]\nworld = \"" << FurnishedRoomPath() << "\"\nseed = 3\n";
  o << "[trajectory_builder_2d]\nmin_range = 0.05\nmax_range = 12.0\n"
       "missing_data_ray_length = 5.0\nuse_odometry = true\n"
       "[trajectory_builder_2d.laser_mounting]\nx = 0.10\n";
  o << extra;
  const std::string path = dir + "/limo-mapper.toml";
  std::ofstream(path) << o.str();
  return path;
}

// `limo-mapper run --config PATH` as a child process; stderr and stdout go to `log_path`.
class DaemonProcess {
 public:
  DaemonProcess() = default;
  DaemonProcess(const DaemonProcess&) = delete;
  DaemonProcess& operator=(const DaemonProcess&) = delete;
  ~DaemonProcess() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      int status = 0;
      ::waitpid(pid_, &status, 0);
    }
  }

  // `env` entries ("NAME=value") are added to the child's environment.
  bool Start(const std::string& config_path, const std::string& log_path,
             const std::vector<std::string>& env = {}) {
    log_path_ = log_path;
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                     0644);
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
    std::vector<std::string> args = {LIMO_MAPPER_BIN, "run", "--config", config_path};
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    std::vector<std::string> env_strings;
    for (char** e = environ; *e != nullptr; ++e) env_strings.emplace_back(*e);
    for (const std::string& e : env) env_strings.push_back(e);
    std::vector<char*> envp;
    for (std::string& e : env_strings) envp.push_back(e.data());
    envp.push_back(nullptr);
    const int rc = posix_spawn(&pid_, LIMO_MAPPER_BIN, &actions, nullptr, argv.data(), envp.data());
    posix_spawn_file_actions_destroy(&actions);
    if (rc != 0) pid_ = -1;
    return rc == 0;
  }

  void Signal(int sig) const {
    if (pid_ > 0) ::kill(pid_, sig);
  }

  // Waits for the exit; the exit code, 128 + signal for a signal, nullopt on timeout.
  std::optional<int> Wait(double timeout_s) {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (pid_ > 0) {
      int status = 0;
      const pid_t r = ::waitpid(pid_, &status, WNOHANG);
      if (r == pid_) {
        pid_ = -1;
        if (WIFEXITED(status)) return WEXITSTATUS(status);
        if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
        return -1;
      }
      if (std::chrono::steady_clock::now() > deadline) return std::nullopt;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return std::nullopt;
  }

  bool running() const { return pid_ > 0; }
  pid_t pid() const { return pid_; }

  std::string Log() const {
    std::ifstream in(log_path_);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }

 private:
  pid_t pid_ = -1;
  std::string log_path_;
};

// One request over a fresh connection; the reply line, or "" on failure (*error says why).
inline std::string ControlCall(const std::string& socket_path, const std::string& line,
                               std::string* error = nullptr, double timeout_s = 25.0) {
  app::ControlClient client;
  std::string why;
  std::string reply;
  const auto timeout = static_cast<int64_t>(timeout_s * 1e9);
  if (!client.Connect(socket_path, timeout, &why) || !client.Call(line, &reply, timeout, &why)) {
    if (error != nullptr) *error = why;
    return "";
  }
  return reply;
}

// Polls `status` until it answers (the daemon is up) or `timeout_s` passes.
inline bool WaitForDaemon(const std::string& socket_path, DaemonProcess& daemon,
                          double timeout_s = 30.0) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    if (!daemon.running()) return false;
    if (std::filesystem::exists(socket_path)) {
      const std::string reply = ControlCall(socket_path, "status", nullptr, 2.0);
      if (reply.find("\"ok\":true") != std::string::npos) return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

// Polls `status` until the chassis reports command mode (control_mode 1: velocity requests
// are accepted) or `timeout_s` passes.
inline bool WaitForCommandMode(const std::string& socket_path, double timeout_s = 10.0);

// The number after `"key":` at its first occurrence after `after` (a path prefix such as
// "\"pose\":{"), NaN when absent.
inline double JsonNumber(const std::string& json, const std::string& key,
                         const std::string& after = "") {
  std::size_t start = 0;
  if (!after.empty()) {
    start = json.find(after);
    if (start == std::string::npos) return std::nan("");
  }
  const std::string needle = "\"" + key + "\":";
  const std::size_t at = json.find(needle, start);
  if (at == std::string::npos) return std::nan("");
  return std::strtod(json.c_str() + at + needle.size(), nullptr);
}

// The string after `"key":` (blanks allowed after the colon), "" when absent.
inline std::string JsonString(const std::string& json, const std::string& key) {
  const std::string needle = "\"" + key + "\":";
  std::size_t at = json.find(needle);
  if (at == std::string::npos) return "";
  at += needle.size();
  while (at < json.size() && json[at] == ' ') ++at;
  if (at >= json.size() || json[at] != '"') return "";
  const std::size_t end = json.find('"', at + 1);
  return json.substr(at + 1, end - at - 1);
}

inline sim::Pose2D ComposePose(const sim::Pose2D& a, const sim::Pose2D& b) {
  const double c = std::cos(a.theta);
  const double s = std::sin(a.theta);
  return {a.x + c * b.x - s * b.y, a.y + s * b.x + c * b.y, a.theta + b.theta};
}

inline double DistanceToSegment(double px, double py, const sim::Segment2D& seg) {
  const double dx = seg.b.x - seg.a.x;
  const double dy = seg.b.y - seg.a.y;
  const double len2 = dx * dx + dy * dy;
  double t = len2 > 0.0 ? ((px - seg.a.x) * dx + (py - seg.a.y) * dy) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return std::hypot(px - (seg.a.x + t * dx), py - (seg.a.y + t * dy));
}

inline bool WaitForCommandMode(const std::string& socket_path, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    if (JsonNumber(ControlCall(socket_path, "status", nullptr, 2.0), "control_mode") == 1.0) {
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

struct MapScore {
  int occupied = 0;
  double precision = 0.0;  // occupied cells within the tolerance of a wall
  int visible_samples = 0;
  double recall = 0.0;  // seen wall samples with an occupied cell within the tolerance
};

// Scores a map_server map (local frame) against the world. `world_from_local` places the
// map; `truth` (world frame, per scan) gives where the lidar looked from, for which wall
// samples (every 2.5 cm) were seen at all. The tolerance is one cell: a cell matches a wall
// that passes within one cell of the cell's centre square (1.5 cells from its centre).
inline MapScore ScoreMap(const app::RosMap& map, const sim::World2D& world,
                         const sim::Pose2D& world_from_local,
                         const std::vector<app::TrajectoryEntry>& truth, double lidar_x_m,
                         double max_range_m) {
  MapScore score;
  const double res = map.resolution;
  const double tolerance = 1.5 * res;
  std::vector<std::pair<double, double>> occupied;  // world positions of occupied cells
  for (int row = 0; row < map.height; ++row) {
    for (int col = 0; col < map.width; ++col) {
      if (map.At(col, row) != app::kRosOccupiedValue) continue;
      const double lx = map.origin[0] + (col + 0.5) * res;
      const double ly = map.origin[1] + (map.height - 1 - row + 0.5) * res;
      const sim::Pose2D w = ComposePose(world_from_local, {lx, ly, 0.0});
      occupied.emplace_back(w.x, w.y);
    }
  }
  score.occupied = static_cast<int>(occupied.size());
  int near = 0;
  for (const auto& [x, y] : occupied) {
    for (const sim::Segment2D& seg : world.segments()) {
      if (DistanceToSegment(x, y, seg) <= tolerance) {
        ++near;
        break;
      }
    }
  }
  score.precision = occupied.empty() ? 0.0 : static_cast<double>(near) / occupied.size();
  // Wall samples seen from some truth pose (every 10th scan is plenty).
  int seen = 0;
  int covered = 0;
  for (const sim::Segment2D& seg : world.segments()) {
    const double len = std::hypot(seg.b.x - seg.a.x, seg.b.y - seg.a.y);
    const int n = std::max(1, static_cast<int>(len / 0.025));
    for (int k = 0; k <= n; ++k) {
      const double t = static_cast<double>(k) / n;
      const double sx = seg.a.x + t * (seg.b.x - seg.a.x);
      const double sy = seg.a.y + t * (seg.b.y - seg.a.y);
      bool visible = false;
      for (std::size_t i = 0; i < truth.size() && !visible; i += 10) {
        const sim::Pose2D lidar =
            ComposePose({truth[i].x_m, truth[i].y_m, truth[i].theta_rad}, {lidar_x_m, 0.0, 0.0});
        const double range = std::hypot(sx - lidar.x, sy - lidar.y);
        if (range > max_range_m - 0.5 || range < 0.2) continue;
        const std::optional<sim::RayHit2D> hit =
            world.CastRay({lidar.x, lidar.y}, std::atan2(sy - lidar.y, sx - lidar.x), max_range_m);
        // Seen when the ray ends at the sample, not at a grazing angle.
        visible =
            hit.has_value() && std::abs(hit->range - range) < 0.01 && hit->incidence_cos > 0.3;
      }
      if (!visible) continue;
      ++seen;
      for (const auto& [x, y] : occupied) {
        if (std::abs(x - sx) <= tolerance && std::abs(y - sy) <= tolerance &&
            std::hypot(x - sx, y - sy) <= tolerance) {
          ++covered;
          break;
        }
      }
    }
  }
  score.visible_samples = seen;
  score.recall = seen == 0 ? 0.0 : static_cast<double>(covered) / seen;
  return score;
}

}  // namespace tests

#endif  // LIMO_TESTS_DAEMON_DAEMON_HARNESS_H_
