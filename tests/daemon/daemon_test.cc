// End-to-end tests of `limo-mapper run` on the simulated robot: the daemon is a child process,
// driven through its control socket as teleop or a user would.

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>

#include "tests/daemon/daemon_harness.h"
#include "tests/support/run_limo_mapper.h"

namespace tests {
namespace {

using std::chrono::milliseconds;

constexpr double kLidarX = 0.10;

struct DriveResult {
  int reached = 0;
  int total = 0;
  int velocity_errors = 0;
  std::string last_status;
};

// Steers the robot through the world's waypoints with `velocity` requests at 20 Hz, on the
// daemon's own pose estimate (status), as someone with teleop would.
DriveResult DriveWaypoints(const std::string& socket, const sim::WorldFile& world,
                           double timeout_s) {
  DriveResult result;
  result.total = static_cast<int>(world.waypoints.size());
  app::ControlClient client;
  std::string error;
  if (!client.Connect(socket, 5'000'000'000, &error)) return result;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  std::size_t next = 0;
  while (next < world.waypoints.size() && std::chrono::steady_clock::now() < deadline) {
    std::string status;
    if (!client.Call("status", &status, 5'000'000'000, &error)) break;
    result.last_status = status;
    const sim::Pose2D local{JsonNumber(status, "x", "\"pose\":{"),
                            JsonNumber(status, "y", "\"pose\":{"),
                            JsonNumber(status, "theta", "\"pose\":{")};
    const sim::Pose2D pose = ComposePose(world.start, local);
    const sim::Vec2& target = world.waypoints[next];
    const double dx = target.x - pose.x;
    const double dy = target.y - pose.y;
    if (std::hypot(dx, dy) < 0.12) {
      ++next;
      ++result.reached;
      continue;
    }
    const double heading_error = std::remainder(std::atan2(dy, dx) - pose.theta, 2.0 * M_PI);
    double v = 0.0;
    double w = std::clamp(2.0 * heading_error, -0.8, 0.8);
    if (std::abs(heading_error) < 0.3) v = std::min(0.35, 0.8 * std::hypot(dx, dy) + 0.05);
    char line[64];
    std::snprintf(line, sizeof(line), "velocity %.3f %.3f", v, w);
    std::string reply;
    if (!client.Call(line, &reply, 5'000'000'000, &error) ||
        reply.find("\"ok\":true") == std::string::npos) {
      ++result.velocity_errors;
    }
    std::this_thread::sleep_for(milliseconds(50));
  }
  std::string reply;
  (void)client.Call("stop", &reply, 5'000'000'000, &error);
  return result;
}

std::vector<app::TrajectoryEntry> ReadTrajectory(const std::string& path) {
  std::vector<app::TrajectoryEntry> entries;
  std::string error;
  EXPECT_TRUE(app::ReadTrajectoryFile(path, &entries, &error)) << error;
  return entries;
}

struct TrajectoryErrors {
  double rms_m = 0.0;
  double max_m = 0.0;
};

sim::Pose2D InversePose(const sim::Pose2D& p) {
  const double c = std::cos(p.theta);
  const double s = std::sin(p.theta);
  return {-(c * p.x + s * p.y), s * p.x - c * p.y, -p.theta};
}

// The rigid transform that maps the trajectory's positions best (least squares) onto the
// truth's (Horn 1987, in 2D).
sim::Pose2D AlignTrajectories(const std::vector<app::TrajectoryEntry>& local,
                              const std::vector<app::TrajectoryEntry>& truth) {
  double lx = 0.0, ly = 0.0, tx = 0.0, ty = 0.0;
  const double n = static_cast<double>(local.size());
  for (std::size_t i = 0; i < local.size(); ++i) {
    lx += local[i].x_m / n;
    ly += local[i].y_m / n;
    tx += truth[i].x_m / n;
    ty += truth[i].y_m / n;
  }
  double sin_sum = 0.0;
  double cos_sum = 0.0;
  for (std::size_t i = 0; i < local.size(); ++i) {
    const double px = local[i].x_m - lx;
    const double py = local[i].y_m - ly;
    const double qx = truth[i].x_m - tx;
    const double qy = truth[i].y_m - ty;
    sin_sum += px * qy - py * qx;
    cos_sum += px * qx + py * qy;
  }
  const double theta = std::atan2(sin_sum, cos_sum);
  const double c = std::cos(theta);
  const double s = std::sin(theta);
  return {tx - (c * lx - s * ly), ty - (s * lx + c * ly), theta};
}

TrajectoryErrors CompareTrajectories(const std::vector<app::TrajectoryEntry>& local,
                                     const std::vector<app::TrajectoryEntry>& truth,
                                     const sim::Pose2D& world_from_local) {
  TrajectoryErrors errors;
  double sum2 = 0.0;
  for (std::size_t i = 0; i < local.size(); ++i) {
    const sim::Pose2D w =
        ComposePose(world_from_local, {local[i].x_m, local[i].y_m, local[i].theta_rad});
    const double e = std::hypot(w.x - truth[i].x_m, w.y - truth[i].y_m);
    errors.max_m = std::max(errors.max_m, e);
    sum2 += e * e;
  }
  errors.rms_m = std::sqrt(sum2 / static_cast<double>(local.size()));
  return errors;
}

std::string FinalDigest(const std::string& log) {
  const std::string needle = "pose digest ";
  const std::size_t at = log.rfind(needle);
  if (at == std::string::npos) return "";
  return log.substr(at + needle.size(), 16);
}

// The end-to-end test: map the furnished room along a scripted path, stop with
// SIGTERM, check the map against the walls and the trajectory against the truth, then replay
// the recording to the same trajectory.
TEST(DaemonTest, MapsTheFurnishedRoomAndItsRecordingReplaysToTheSameTrajectory) {
  const std::string dir = DaemonTestDir("e2e");
  const std::string config = WriteDaemonConfig(dir, "", 3.0, /*record=*/true);
  std::string error;
  const std::optional<sim::WorldFile> world = sim::LoadWorldFile(FurnishedRoomPath(), &error);
  ASSERT_TRUE(world.has_value()) << error;

  DaemonProcess daemon;
  ASSERT_TRUE(daemon.Start(config, dir + "/daemon.log"));
  ASSERT_TRUE(WaitForDaemon(DaemonSocketPath(dir), daemon)) << daemon.Log();
  ASSERT_TRUE(WaitForCommandMode(DaemonSocketPath(dir)))
      << ControlCall(DaemonSocketPath(dir), "status");
  std::this_thread::sleep_for(milliseconds(1500));  // a few scans standing still

  const DriveResult drive = DriveWaypoints(DaemonSocketPath(dir), *world, 120.0);
  EXPECT_EQ(drive.reached, drive.total) << drive.last_status;
  EXPECT_EQ(drive.velocity_errors, 0);
  std::this_thread::sleep_for(milliseconds(1000));

  const std::string status = ControlCall(DaemonSocketPath(dir), "status");
  EXPECT_EQ(JsonString(status, "state"), "mapping") << status;
  EXPECT_GT(JsonNumber(status, "scans"), 100.0) << status;
  EXPECT_EQ(JsonNumber(status, "checksum_errors"), 0.0) << status;
  EXPECT_EQ(JsonNumber(status, "scans_dropped"), 0.0) << status;
  EXPECT_GT(JsonNumber(status, "battery_v"), 5.0) << status;
  EXPECT_GT(JsonNumber(status, "records"), 100.0) << status;
  // Global SLAM runs behind the loop (the config's defaults): nodes, optimizations.
  EXPECT_GT(JsonNumber(status, "nodes", "\"global_slam\":{"), 50.0) << status;
  EXPECT_GT(JsonNumber(status, "optimizations", "\"global_slam\":{"), 0.0) << status;
  // A save judges the map against global SLAM's nodes: the verdict is in the reply and in
  // the status's map object, and the simulated room's map is consistent.
  const std::string saved = ControlCall(DaemonSocketPath(dir), "save-map");
  EXPECT_NE(saved.find("\"verdict\":{\"consistent\": true"), std::string::npos) << saved;
  const std::string after = ControlCall(DaemonSocketPath(dir), "status");
  const std::size_t map_object = after.find("\"map\":{");
  ASSERT_NE(map_object, std::string::npos) << after;
  EXPECT_NE(after.find("\"verdict\":{\"consistent\": true", map_object), std::string::npos)
      << after;
  // Closures the loss down-weights and rejects, counted after the last optimization.
  EXPECT_GE(JsonNumber(status, "loop_closures_downweighted", "\"global_slam\":{"), 0.0) << status;
  EXPECT_GE(JsonNumber(status, "loop_closures_rejected", "\"global_slam\":{"), 0.0) << status;

  daemon.Signal(SIGTERM);
  const std::optional<int> code = daemon.Wait(30.0);
  ASSERT_TRUE(code.has_value()) << "the daemon did not stop on SIGTERM\n" << daemon.Log();
  EXPECT_EQ(*code, 0) << daemon.Log();
  const std::string log = daemon.Log();
  EXPECT_NE(log.find("final map written"), std::string::npos) << log;
  // The room's map is consistent, so map.png rings no place: it is the greyscale image (PNG
  // colour type 0, byte 25 of the file; a map with places is RGB, type 2).
  std::ifstream png(dir + "/out/map.png", std::ios::binary);
  std::string head(26, '\0');
  ASSERT_TRUE(png.read(head.data(), 26)) << dir;
  EXPECT_EQ(static_cast<int>(head[25]), 0);

  // The trajectory against the truth: the absolute trajectory error after the best rigid
  // alignment of the local frame to the world (Horn's method in 2D, as the TUM benchmark
  // computes ATE); the error with the frames joined at the first pose is printed too.
  const std::vector<app::TrajectoryEntry> trajectory = ReadTrajectory(dir + "/out/trajectory.txt");
  const std::vector<app::TrajectoryEntry> truth = ReadTrajectory(dir + "/out/truth.txt");
  ASSERT_GT(trajectory.size(), 200u);
  ASSERT_EQ(trajectory.size(), truth.size());
  const sim::Pose2D world_from_local = AlignTrajectories(trajectory, truth);
  const TrajectoryErrors aligned = CompareTrajectories(trajectory, truth, world_from_local);
  const TrajectoryErrors first_pose = CompareTrajectories(
      trajectory, truth,
      ComposePose({truth[0].x_m, truth[0].y_m, truth[0].theta_rad},
                  InversePose({trajectory[0].x_m, trajectory[0].y_m, trajectory[0].theta_rad})));
  for (std::size_t i = 0; i < trajectory.size(); ++i) {
    EXPECT_DOUBLE_EQ(trajectory[i].time_s, truth[i].time_s);
  }
  std::printf(
      "trajectory: %zu poses; ATE (aligned) rms %.4f m, max %.4f m; joined at the first pose: "
      "rms %.4f m, max %.4f m\n",
      trajectory.size(), aligned.rms_m, aligned.max_m, first_pose.rms_m, first_pose.max_m);
  EXPECT_LT(aligned.max_m, 0.05);
  EXPECT_LT(first_pose.rms_m, 0.05);

  // The map against the walls.
  const std::optional<app::RosMap> map = app::ReadRosMap(dir + "/out/map.yaml", &error);
  ASSERT_TRUE(map.has_value()) << error;
  const MapScore score = ScoreMap(*map, world->world, world_from_local, truth, kLidarX, 12.0);
  std::printf("map: %d occupied cells, precision %.3f, recall %.3f of %d seen wall samples\n",
              score.occupied, score.precision, score.recall, score.visible_samples);
  EXPECT_GT(score.visible_samples, 500);
  EXPECT_GE(score.precision, 0.9);
  EXPECT_GE(score.recall, 0.9);
  EXPECT_TRUE(std::filesystem::exists(dir + "/out/map.png"));

  // The recording replays to the same poses, bit for bit (the digest covers the doubles).
  std::vector<std::string> recordings;
  for (const auto& entry : std::filesystem::directory_iterator(dir + "/out")) {
    if (entry.path().extension() == ".lmlog") recordings.push_back(entry.path().string());
  }
  std::sort(recordings.begin(), recordings.end());
  ASSERT_FALSE(recordings.empty());
  const CommandOutcome replay =
      RunLimoMapper("replay " + recordings.front() + " --out " + dir + "/replay --json");
  ASSERT_EQ(replay.exit_code, 0) << replay.output;
  const std::string digest = FinalDigest(log);
  ASSERT_EQ(digest.size(), 16u) << log;
  // The live run must have kept the time order for this to hold (slam_stream.h): its counters.
  EXPECT_EQ(JsonString(replay.output, "pose_digest"), digest)
      << replay.output << "\nlive: odometry_late " << JsonNumber(status, "odometry_late")
      << ", scans_not_held " << JsonNumber(status, "scans_not_held") << ", scans_dropped "
      << JsonNumber(status, "scans_dropped") << ", records dropped "
      << JsonNumber(status, "dropped", "\"recording\":{");
  const std::vector<app::TrajectoryEntry> replayed = ReadTrajectory(dir + "/replay/trajectory.txt");
  ASSERT_EQ(replayed.size(), trajectory.size());
  for (std::size_t i = 0; i < replayed.size(); ++i) {
    EXPECT_EQ(replayed[i].time_s, trajectory[i].time_s) << i;
    EXPECT_EQ(replayed[i].x_m, trajectory[i].x_m) << i;
    EXPECT_EQ(replayed[i].y_m, trajectory[i].y_m) << i;
    EXPECT_EQ(replayed[i].theta_rad, trajectory[i].theta_rad) << i;
  }
}

// SIGKILL while maps are being written leaves a whole previous map; the next start removes
// the temporary files.
TEST(DaemonTest, SigkillDuringMapWritesLeavesTheMapReadable) {
  const std::string dir = DaemonTestDir("sigkill");
  const std::string config = WriteDaemonConfig(dir, "", 1.0);
  std::mt19937 random(5);
  for (int round = 0; round < 3; ++round) {
    DaemonProcess daemon;
    ASSERT_TRUE(daemon.Start(config, dir + "/daemon.log"));
    ASSERT_TRUE(WaitForDaemon(DaemonSocketPath(dir), daemon)) << daemon.Log();
    for (int i = 0; i < 100 && !std::filesystem::exists(dir + "/out/map.yaml"); ++i) {
      std::this_thread::sleep_for(milliseconds(50));
    }
    ASSERT_EQ(ControlCall(DaemonSocketPath(dir), "save-map").find("\"ok\":true"), 1u);
    // Saves back to back, killed at a random moment among them.
    app::ControlClient client;
    std::string error;
    ASSERT_TRUE(client.Connect(DaemonSocketPath(dir), 2'000'000'000, &error)) << error;
    for (int k = 0; k < 5; ++k) ASSERT_TRUE(client.SendOnly("save-map", &error)) << error;
    std::this_thread::sleep_for(milliseconds(std::uniform_int_distribution<int>(0, 40)(random)));
    daemon.Signal(SIGKILL);
    ASSERT_EQ(daemon.Wait(10.0), std::optional<int>(128 + SIGKILL));
    const std::optional<app::RosMap> map = app::ReadRosMap(dir + "/out/map.yaml", &error);
    ASSERT_TRUE(map.has_value()) << "round " << round << ": " << error;
    EXPECT_GT(map->width, 10);
    std::vector<app::TrajectoryEntry> entries;
    EXPECT_TRUE(app::ReadTrajectoryFile(dir + "/out/trajectory.txt", &entries, &error)) << error;
  }
  // A clean start removes the leftovers of the interrupted writes.
  DaemonProcess daemon;
  ASSERT_TRUE(daemon.Start(config, dir + "/daemon.log"));
  ASSERT_TRUE(WaitForDaemon(DaemonSocketPath(dir), daemon)) << daemon.Log();
  for (const auto& entry : std::filesystem::directory_iterator(dir + "/out")) {
    const std::string name = entry.path().filename().string();
    EXPECT_EQ(name.find(".tmp"), std::string::npos) << name;
  }
  daemon.Signal(SIGTERM);
  EXPECT_EQ(daemon.Wait(30.0), std::optional<int>(0)) << daemon.Log();
}

TEST(DaemonTest, MalformedRequestsGetErrorsAndTheDaemonGoesOn) {
  const std::string dir = DaemonTestDir("malformed");
  const std::string config = WriteDaemonConfig(dir);
  DaemonProcess daemon;
  ASSERT_TRUE(daemon.Start(config, dir + "/daemon.log"));
  const std::string socket = DaemonSocketPath(dir);
  ASSERT_TRUE(WaitForDaemon(socket, daemon)) << daemon.Log();
  ASSERT_TRUE(WaitForCommandMode(socket)) << ControlCall(socket, "status");
  const std::vector<std::string> bad = {"fly",
                                        "velocity",
                                        "velocity 0.2",
                                        "velocity a b",
                                        "velocity nan 0",
                                        "velocity 1 2 3",
                                        "save-map now",
                                        std::string(1000, 'x'),
                                        std::string("\x01\x02\xff\xfe", 4),
                                        "STATUS"};
  for (const std::string& request : bad) {
    const std::string reply = ControlCall(socket, request);
    EXPECT_NE(reply.find("\"ok\":false"), std::string::npos) << request << " -> " << reply;
    EXPECT_NE(reply.find("\"error\":"), std::string::npos) << reply;
  }
  // A client that sends half a line and vanishes, and one that floods garbage.
  {
    app::ControlClient client;
    std::string error;
    ASSERT_TRUE(client.Connect(socket, 2'000'000'000, &error));
    ASSERT_EQ(::send(client.fd(), "veloc", 5, MSG_NOSIGNAL), 5);
  }
  {
    app::ControlClient client;
    std::string error;
    ASSERT_TRUE(client.Connect(socket, 2'000'000'000, &error));
    std::string garbage(64 * 1024, '\0');
    std::mt19937 random(1);
    for (char& ch : garbage) ch = static_cast<char>(random());
    (void)::send(client.fd(), garbage.data(), garbage.size(), MSG_NOSIGNAL);
  }
  const std::string status = ControlCall(socket, "status");
  EXPECT_NE(status.find("\"ok\":true"), std::string::npos) << status;
  EXPECT_EQ(JsonString(status, "state"), "mapping") << status;
  EXPECT_NE(ControlCall(socket, "velocity 0.1 0").find("\"ok\":true"), std::string::npos);
  EXPECT_NE(ControlCall(socket, "stop").find("\"ok\":true"), std::string::npos);
  daemon.Signal(SIGTERM);
  EXPECT_EQ(daemon.Wait(30.0), std::optional<int>(0)) << daemon.Log();
}

// teleop sends at 20 Hz; when it dies, the chassis deadman zeroes the command within 250 ms.
TEST(DaemonTest, TeleopDrivesAndTheDeadmanStopsTheRobotWhenItDies) {
  const std::string dir = DaemonTestDir("teleop");
  const std::string config = WriteDaemonConfig(dir);
  DaemonProcess daemon;
  ASSERT_TRUE(daemon.Start(config, dir + "/daemon.log"));
  const std::string socket = DaemonSocketPath(dir);
  ASSERT_TRUE(WaitForDaemon(socket, daemon)) << daemon.Log();
  ASSERT_TRUE(WaitForCommandMode(socket)) << ControlCall(socket, "status");
  // teleop reading keys from a pipe that stays open: "w" (forward) and nothing more.
  const std::string fifo = dir + "/keys";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const pid_t teleop = ::fork();
  if (teleop == 0) {
    const int in = ::open(fifo.c_str(), O_RDONLY);
    ::dup2(in, 0);
    const int null = ::open("/dev/null", O_WRONLY);
    ::dup2(null, 1);
    ::dup2(null, 2);
    ::execl(LIMO_MAPPER_BIN, LIMO_MAPPER_BIN, "teleop", "--socket", socket.c_str(), nullptr);
    ::_exit(127);
  }
  const int keys = ::open(fifo.c_str(), O_WRONLY);
  ASSERT_GE(keys, 0);
  ASSERT_EQ(::write(keys, "w", 1), 1);
  double commanded = 0.0;
  for (int i = 0; i < 60 && commanded <= 0.05; ++i) {
    std::this_thread::sleep_for(milliseconds(50));
    commanded = JsonNumber(ControlCall(socket, "status"), "commanded_linear_mps");
  }
  EXPECT_GT(commanded, 0.05) << "teleop's forward key did not move the robot";
  ::kill(teleop, SIGKILL);
  int status = 0;
  ::waitpid(teleop, &status, 0);
  const auto killed = std::chrono::steady_clock::now();
  bool stopped = false;
  double stop_ms = 0.0;
  while (!stopped && std::chrono::steady_clock::now() - killed < std::chrono::seconds(2)) {
    const std::string s = ControlCall(socket, "status");
    stopped = JsonNumber(s, "commanded_linear_mps") == 0.0 &&
              s.find("\"deadman_active\":true") != std::string::npos;
    stop_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - killed)
                  .count();
    if (!stopped) std::this_thread::sleep_for(milliseconds(10));
  }
  ::close(keys);
  EXPECT_TRUE(stopped);
  // 250 ms deadman, a 20 ms command period and the polling; generous for loaded machines.
  EXPECT_LT(stop_ms, 250.0 + 20.0 + 150.0);
  std::printf("the deadman stopped the robot %.0f ms after teleop was killed\n", stop_ms);
  daemon.Signal(SIGTERM);
  EXPECT_EQ(daemon.Wait(30.0), std::optional<int>(0)) << daemon.Log();
}

TEST(DaemonTest, ConfigErrorsStopStartUpNamingTheKey) {
  const std::string dir = DaemonTestDir("config");
  struct Case {
    std::string extra;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {"[realtime]\nslam_priority = 120\n", "realtime.slam_priority"},
      {"[realtime]\nslam_prority = 3\n", "slam_prority"},
      {"[lidar]\nsource = \"simulted\"\n", "simulted"},
      {"[gpio]\nenabled = true\n", "gpio"},
      {"[trajectory_builder_2d.ceres_scan_matcher]\ntranslation_weight = -1\n",
       "translation_weight"},
      {"[realtime]\nlock_memory = 7\n", "realtime.lock_memory"},
      {"[[broken\n", "limo-mapper.toml"},
  };
  for (const Case& c : cases) {
    const std::string config = WriteDaemonConfig(dir, c.extra);
    const CommandOutcome outcome = RunLimoMapper("run --config " + config);
    EXPECT_EQ(outcome.exit_code, 2) << c.extra << outcome.output;
    EXPECT_NE(outcome.output.find(c.expected), std::string::npos) << c.extra << outcome.output;
    EXPECT_FALSE(std::filesystem::exists(DaemonSocketPath(dir)));
  }
  const CommandOutcome missing = RunLimoMapper("run --config " + dir + "/nope.toml");
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.output.find("nope.toml"), std::string::npos) << missing.output;
  // A real device that is not there fails start-up with its path.
  const std::string absent =
      WriteDaemonConfig(dir, "[lidar]\nsource = \"real\"\ndevice = \"" + dir + "/no-such-tty\"\n");
  const CommandOutcome no_device = RunLimoMapper("run --config " + absent);
  EXPECT_EQ(no_device.exit_code, 1) << no_device.output;
  EXPECT_NE(no_device.output.find("no-such-tty"), std::string::npos) << no_device.output;
}

// systemd: READY=1 once up, STATUS= lines, WATCHDOG=1 while the SLAM loop beats, STOPPING=1.
TEST(DaemonTest, TellsSystemdReadyStatusWatchdogAndStopping) {
  const std::string dir = DaemonTestDir("notify");
  const std::string config = WriteDaemonConfig(dir);
  const std::string notify_path = ShortSocketPath(dir + "/notify");
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  ASSERT_GE(fd, 0);
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  std::snprintf(address.sun_path, sizeof(address.sun_path), "%s", notify_path.c_str());
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)), 0);
  DaemonProcess daemon;
  ASSERT_TRUE(daemon.Start(config, dir + "/daemon.log",
                           {"NOTIFY_SOCKET=" + notify_path, "WATCHDOG_USEC=400000"}));
  std::vector<std::string> messages;
  auto receive_for = [&](double seconds) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < end) {
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      char buffer[512];
      const ssize_t n = ::recv(fd, buffer, sizeof(buffer), 0);
      if (n > 0) messages.emplace_back(buffer, static_cast<std::size_t>(n));
    }
  };
  auto count = [&](const std::string& prefix) {
    int n = 0;
    for (const std::string& m : messages) n += m.rfind(prefix, 0) == 0 ? 1 : 0;
    return n;
  };
  receive_for(0.1);
  for (int i = 0; i < 300 && count("READY=1") == 0; ++i) receive_for(0.1);
  ASSERT_EQ(count("READY=1"), 1) << daemon.Log();
  receive_for(2.5);
  EXPECT_GE(count("WATCHDOG=1"), 5);  // every 200 ms
  EXPECT_GE(count("STATUS=mapping"), 1);
  bool status_has_scans = false;
  for (const std::string& m : messages) {
    status_has_scans |= m.rfind("STATUS=mapping: ", 0) == 0 &&
                        m.find(" scans, ") != std::string::npos &&
                        m.find(" V") != std::string::npos;
  }
  EXPECT_TRUE(status_has_scans);
  daemon.Signal(SIGTERM);
  EXPECT_EQ(daemon.Wait(30.0), std::optional<int>(0)) << daemon.Log();
  receive_for(0.2);
  EXPECT_GE(count("STOPPING=1"), 1);
  ::close(fd);
}

// new-map keeps the finished map in out/maps/ and starts from nothing; real-time priorities
// are applied, or refused with a warning that says why.
TEST(DaemonTest, NewMapKeepsThePreviousMapAndRealtimePrioritiesAreAppliedOrWarned) {
  const std::string dir = DaemonTestDir("new-map");
  const std::string config = WriteDaemonConfig(
      dir, "[realtime]\nslam_priority = 5\nlidar_priority = 5\nchassis_priority = 5\n");
  DaemonProcess daemon;
  ASSERT_TRUE(daemon.Start(config, dir + "/daemon.log"));
  const std::string socket = DaemonSocketPath(dir);
  ASSERT_TRUE(WaitForDaemon(socket, daemon)) << daemon.Log();
  ASSERT_TRUE(WaitForCommandMode(socket)) << ControlCall(socket, "status");
  std::this_thread::sleep_for(milliseconds(1500));
  const std::string before = ControlCall(socket, "status");
  const double scans_before = JsonNumber(before, "scans");
  EXPECT_GT(scans_before, 5.0) << before;
  EXPECT_EQ(JsonNumber(before, "map_generation"), 0.0);
  const bool permitted = before.find("\"slam_realtime\":true") != std::string::npos;
  if (!permitted) {
    EXPECT_NE(before.find("SCHED_FIFO priority 5 for the SLAM thread is not permitted"),
              std::string::npos)
        << before;
  } else {
    EXPECT_EQ(before.find("SCHED_FIFO"), std::string::npos) << before;
  }
  const std::string reply = ControlCall(socket, "new-map");
  ASSERT_NE(reply.find("\"ok\":true"), std::string::npos) << reply;
  const std::string previous = JsonString(reply, "previous");
  ASSERT_FALSE(previous.empty()) << reply;
  std::string error;
  EXPECT_TRUE(app::ReadRosMap(previous + "/map.yaml", &error).has_value()) << error;
  std::vector<app::TrajectoryEntry> old_entries;
  ASSERT_TRUE(app::ReadTrajectoryFile(previous + "/trajectory.txt", &old_entries, &error)) << error;
  EXPECT_GE(static_cast<double>(old_entries.size()), scans_before);
  const std::string after = ControlCall(socket, "status");
  EXPECT_EQ(JsonNumber(after, "map_generation"), 1.0) << after;
  EXPECT_LT(JsonNumber(after, "scans"), scans_before) << after;
  std::this_thread::sleep_for(milliseconds(1000));
  EXPECT_GT(JsonNumber(ControlCall(socket, "status"), "scans"), 3.0);
  daemon.Signal(SIGTERM);
  EXPECT_EQ(daemon.Wait(30.0), std::optional<int>(0)) << daemon.Log();
  // The final map is the new one: its trajectory starts after the old one ended.
  std::vector<app::TrajectoryEntry> new_entries;
  ASSERT_TRUE(app::ReadTrajectoryFile(dir + "/out/trajectory.txt", &new_entries, &error)) << error;
  ASSERT_FALSE(new_entries.empty());
  EXPECT_GT(new_entries.front().time_s, old_entries.back().time_s);
}

}  // namespace
}  // namespace tests
