// The daemon in this process on the simulated robot, with faults injected into the robot:
// the lidar unplugged and back, the lidar silent, the chassis silent.

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <string>
#include <thread>

#include "app/daemon.h"
#include "app/daemon_config.h"
#include "app/sim_robot.h"
#include "tests/daemon/daemon_harness.h"

namespace tests {
namespace {

using std::chrono::milliseconds;

class DaemonFaultsTest : public ::testing::Test {
 protected:
  void StartDaemon(const std::string& name) {
    dir_ = DaemonTestDir(name);
    const std::string path = WriteDaemonConfig(dir_, "", 0.0);
    std::string error;
    ASSERT_TRUE(app::LoadDaemonConfig(path, &config_, &error)) << error;
    daemon_ = std::make_unique<app::Daemon>(config_);
    ASSERT_TRUE(daemon_->Start(&error)) << error;
    thread_ = std::thread([this] { exit_code_ = daemon_->Run(); });
    ASSERT_NE(daemon_->sim_robot(), nullptr);
  }
  void TearDown() override {
    if (daemon_ != nullptr) daemon_->RequestStop();
    if (thread_.joinable()) thread_.join();
    EXPECT_EQ(exit_code_, 0);
  }
  std::string Status() { return daemon_->Handle(app::ControlRequest{}); }
  double Scans() { return JsonNumber(Status(), "scans"); }
  // Polls the status until `done` holds or `seconds` pass; the last status.
  bool WaitFor(const std::function<bool(const std::string&)>& done, double seconds,
               std::string* last) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < end) {
      *last = Status();
      if (done(*last)) return true;
      std::this_thread::sleep_for(milliseconds(50));
    }
    return false;
  }

  std::string dir_;
  app::DaemonConfig config_;
  std::unique_ptr<app::Daemon> daemon_;
  std::thread thread_;
  int exit_code_ = -1;
};

TEST_F(DaemonFaultsTest, LidarUnpluggedIsReportedAndMappingResumesWhenItReturns) {
  StartDaemon("unplug");
  std::string s;
  ASSERT_TRUE(WaitFor([&](const std::string& j) { return JsonNumber(j, "scans") > 10; }, 10, &s))
      << s;
  daemon_->sim_robot()->SetLidarUnplugged(true);
  ASSERT_TRUE(WaitFor(
      [](const std::string& j) {
        return JsonString(j, "state") == "lidar-fault" &&
               j.find("\"lidar unplugged\"") != std::string::npos;
      },
      5, &s))
      << s;
  const double scans_while_out = Scans();
  std::this_thread::sleep_for(milliseconds(500));
  EXPECT_EQ(Scans(), scans_while_out);  // nothing is mapped from a missing lidar
  daemon_->sim_robot()->SetLidarUnplugged(false);
  ASSERT_TRUE(WaitFor(
      [&](const std::string& j) {
        return JsonString(j, "state") == "mapping" && JsonNumber(j, "scans") > scans_while_out + 10;
      },
      15, &s))
      << s;
  EXPECT_GE(JsonNumber(s, "disconnects"), 1.0) << s;
  EXPECT_GE(JsonNumber(s, "reopens"), 1.0) << s;
}

TEST_F(DaemonFaultsTest, SilentLidarIsRestartedAndReported) {
  StartDaemon("silent-lidar");
  std::string s;
  ASSERT_TRUE(WaitFor([&](const std::string& j) { return JsonNumber(j, "scans") > 10; }, 10, &s))
      << s;
  // The model stays silent until the driver's watchdog sends a start command.
  daemon_->sim_robot()->SetLidarSilent(true);
  ASSERT_TRUE(WaitFor(
      [](const std::string& j) {
        return JsonString(j, "state") == "lidar-fault" &&
               j.find("\"lidar silent\"") != std::string::npos;
      },
      3, &s))
      << s;
  const double scans = Scans();
  ASSERT_TRUE(WaitFor(
      [&](const std::string& j) {
        return JsonString(j, "state") == "mapping" && JsonNumber(j, "scans") > scans + 10;
      },
      10, &s))
      << s;
  EXPECT_GE(JsonNumber(s, "watchdog_restarts"), 1.0) << s;
}

TEST_F(DaemonFaultsTest, SilentChassisLeavesMappingOnTheLidarAlone) {
  StartDaemon("silent-chassis");
  std::string s;
  ASSERT_TRUE(WaitFor([&](const std::string& j) { return JsonNumber(j, "scans") > 10; }, 10, &s))
      << s;
  daemon_->sim_robot()->SetChassisSilent(true);
  ASSERT_TRUE(WaitFor(
      [](const std::string& j) {
        return JsonString(j, "state") == "degraded" &&
               j.find("chassis silent") != std::string::npos;
      },
      5, &s))
      << s;
  const double scans = Scans();
  ASSERT_TRUE(
      WaitFor([&](const std::string& j) { return JsonNumber(j, "scans") > scans + 20; }, 8, &s))
      << "mapping stopped with the chassis silent: " << s;
  daemon_->sim_robot()->SetChassisSilent(false);
  ASSERT_TRUE(
      WaitFor([](const std::string& j) { return JsonString(j, "state") == "mapping"; }, 5, &s))
      << s;
  // The map written at the stop holds what was mapped.
  daemon_->RequestStop();
  thread_.join();
  EXPECT_EQ(exit_code_, 0);
  std::string error;
  EXPECT_TRUE(app::ReadRosMap(dir_ + "/out/map.yaml", &error).has_value()) << error;
}

}  // namespace
}  // namespace tests
