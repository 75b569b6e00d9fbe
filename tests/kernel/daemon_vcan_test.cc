// `limo-mapper run` with its chassis on SocketCAN (vcan0, in the QEMU guest of
// scripts/kernel-tests): sim::LimoBaseModel is the robot's base on vcan0 in this process,
// the lidar is simulated. The daemon brings the base up, reports it in `status`, maps, drives
// it on `velocity`, and writes its map and trajectory on SIGTERM. Skips on a kernel without
// AF_CAN.

#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "tests/kernel/vcan_support.h"

namespace tests {

// Where the guest's harness puts things (the environment); a host run with vcan0 falls
// back to the build's own paths.
inline const char* EnvOr(const char* name, const char* fallback) {
  const char* value = std::getenv(name);
  return value != nullptr && value[0] != '\0' ? value : fallback;
}
inline const char* KernelTestMapperBin() { return EnvOr("LIMO_MAPPER_BIN", LIMO_HOST_MAPPER_BIN); }
inline const char* KernelTestRoot() { return EnvOr("LIMO_GUEST_ROOT", LIMO_HOST_SOURCE_DIR); }
inline const char* KernelTestTmp() { return EnvOr("TMPDIR", "/tmp"); }

}  // namespace tests

// daemon_harness.h takes these from the build in the host tests.
#define LIMO_MAPPER_BIN ::tests::KernelTestMapperBin()
#define LIMO_SOURCE_DIR ::tests::KernelTestRoot()
#define LIMO_TEST_TMP_DIR ::tests::KernelTestTmp()
#include "app/map_files.h"
#include "app/trajectory_file.h"
#include "hal/clock.h"
#include "hal/linux/socket_can_bus.h"
#include "sim_hal/limo_base_model.h"
#include "tests/daemon/daemon_harness.h"

namespace tests {
namespace {

using std::chrono::milliseconds;

bool LinkOk(const std::string& status) {
  return status.find("\"link_ok\":true") != std::string::npos;
}

// The link is up and the daemon has put the base in command mode (0x211 D1 = 0x01).
bool CommandMode(const std::string& status) {
  return LinkOk(status) && JsonNumber(status, "control_mode", "\"chassis\":{") == 1.0;
}

TEST(DaemonVcanTest, RunsWithItsChassisOnSocketCanAndWritesItsOutputs) {
  LIMO_REQUIRE_VCAN();
  ASSERT_TRUE(SetVcanLink(true));
  ASSERT_TRUE(std::filesystem::exists(FurnishedRoomPath())) << FurnishedRoomPath();

  hal::MonotonicClock clock;
  hal::SocketCanBus base_bus;
  ASSERT_EQ(base_bus.Open(kVcan), hal::CanStatus::kOk);
  sim::LimoBaseModelOptions model_options;
  model_options.battery_v = 11.9;
  sim::LimoBaseModel model(base_bus, model_options);
  ASSERT_TRUE(model.StartThread(clock));

  const std::string dir = DaemonTestDir("vcan");
  // The simulated lidar stands still (the base on vcan0 does not move it), so every scan is
  // inserted (the motion filter would insert one per 5 s) to give the short run a map.
  const std::string config = WriteDaemonConfig(
      dir,
      "[chassis]\nsource = \"real\"\ntransport = \"socketcan\"\ninterface = \"vcan0\"\n"
      "[trajectory_builder_2d.motion_filter]\nmax_time_seconds = 0.05\n",
      /*save_period_s=*/2.0);
  const std::string socket = DaemonSocketPath(dir);
  DaemonProcess daemon;
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(daemon.Start(config, dir + "/daemon.log")) << KernelTestMapperBin();
  ASSERT_TRUE(WaitForDaemon(socket, daemon, 30.0)) << daemon.Log();
  const double up_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  // The chassis link: the base's state frames over vcan0 (battery from the model).
  std::string status;
  for (int i = 0; i < 200; ++i) {
    status = ControlCall(socket, "status");
    if (CommandMode(status)) break;
    std::this_thread::sleep_for(milliseconds(50));
  }
  ASSERT_TRUE(LinkOk(status)) << status << "\n" << daemon.Log();
  EXPECT_NEAR(JsonNumber(status, "battery_v", "\"chassis\":{"), 11.9, 0.051) << status;
  EXPECT_EQ(JsonNumber(status, "control_mode", "\"chassis\":{"), 1.0) << status;
  EXPECT_EQ(model.control_mode(), 0x01) << "the daemon did not put the base in command mode";
  const double scans_before = JsonNumber(status, "scans");

  // `velocity 0.2 0` for a second (10 Hz, inside the 250 ms deadman): the base moves.
  const double x_before = model.truth().x_m;
  int velocity_errors = 0;
  const auto drive_start = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - drive_start < milliseconds(1000)) {
    const std::string reply = ControlCall(socket, "velocity 0.2 0");
    if (reply.find("\"ok\":true") == std::string::npos) {
      ++velocity_errors;
      ADD_FAILURE() << "velocity: " << reply;
    }
    std::this_thread::sleep_for(milliseconds(100));
  }
  const sim::LimoBaseTruth moving = model.truth();
  std::this_thread::sleep_for(milliseconds(800));  // the deadman stops it
  status = ControlCall(socket, "status");
  const sim::LimoBaseTruth stopped = model.truth();
  const double scans_after = JsonNumber(status, "scans");
  std::printf(
      "daemon on vcan0: up in %.2f s; base moved %.3f m (speed %.3f m/s at the last "
      "request); scans %.0f -> %.0f; chassis commands %.0f\n",
      up_s, stopped.x_m - x_before, moving.linear_mps, scans_before, scans_after,
      JsonNumber(status, "commands_sent"));
  EXPECT_EQ(velocity_errors, 0);
  EXPECT_GT(moving.linear_mps, 0.15);
  EXPECT_GT(stopped.x_m - x_before, 0.1);
  EXPECT_LT(stopped.x_m - x_before, 0.35);
  EXPECT_EQ(stopped.linear_mps, 0.0) << "the deadman did not stop the base";
  EXPECT_GT(scans_after, scans_before) << status;
  EXPECT_GT(scans_after, 5.0) << status;
  EXPECT_TRUE(LinkOk(status)) << status;
  EXPECT_EQ(JsonNumber(status, "command_send_errors"), 0.0) << status;

  daemon.Signal(SIGTERM);
  const std::optional<int> code = daemon.Wait(30.0);
  model.StopThread();
  ASSERT_TRUE(code.has_value()) << "the daemon did not stop on SIGTERM\n" << daemon.Log();
  EXPECT_EQ(*code, 0) << daemon.Log();

  std::string error;
  const std::optional<app::RosMap> map = app::ReadRosMap(dir + "/out/map.yaml", &error);
  ASSERT_TRUE(map.has_value()) << error;
  int occupied = 0;
  for (int row = 0; row < map->height; ++row) {
    for (int col = 0; col < map->width; ++col)
      occupied += map->At(col, row) == app::kRosOccupiedValue;
  }
  EXPECT_GT(occupied, 50) << "the map shows no walls";
  EXPECT_TRUE(std::filesystem::exists(dir + "/out/map.pgm"));
  std::vector<app::TrajectoryEntry> trajectory;
  ASSERT_TRUE(app::ReadTrajectoryFile(dir + "/out/trajectory.txt", &trajectory, &error)) << error;
  EXPECT_GE(static_cast<double>(trajectory.size()), scans_before);
  std::printf("outputs: map %dx%d (%d occupied cells), trajectory %zu poses\n", map->width,
              map->height, occupied, trajectory.size());
}

}  // namespace
}  // namespace tests
