#include "app/sim_robot.h"

#include <gtest/gtest.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <numbers>
#include <string>
#include <thread>
#include <vector>

#include "core/laser_scan.h"
#include "drivers/limo_base_can/chassis.h"
#include "drivers/limo_base_can/uart_can_bridge.h"
#include "drivers/tmini_lidar/driver.h"
#include "hal/clock.h"

namespace app {
namespace {

constexpr int64_t kMs = 1'000'000;
constexpr double kDeg = std::numbers::pi / 180.0;

// A 6 x 4 m room with a box in it; the robot starts at (1.5, 1) facing 30 degrees.
constexpr const char* kRoom =
    "wall 0 0 6 0\n"
    "wall 6 0 6 4\n"
    "wall 6 4 0 4\n"
    "wall 0 4 0 0\n"
    "box 4.5 2.5 0.6 0.6 0\n"
    "start 1.5 1.0 30\n";

// Writes `text` to a file of its own (ctest runs the tests in parallel).
std::string WriteWorld(const std::string& name, const std::string& text) {
  const std::string dir = LIMO_TEST_TMP_DIR;
  std::string command = "mkdir -p '" + dir + "'";
  EXPECT_EQ(std::system(command.c_str()), 0);
  const std::string path = dir + "/sim_robot_test_" + name + ".world";
  std::ofstream(path) << text;
  return path;
}

std::unique_ptr<SimRobot> StartRobot(SimRobotOptions options, const std::string& name) {
  options.world_path = WriteWorld(name, kRoom);
  std::string error;
  std::unique_ptr<SimRobot> robot = SimRobot::Create(options, &error);
  EXPECT_NE(robot, nullptr) << error;
  if (robot != nullptr && !robot->Start(&error)) {
    ADD_FAILURE() << error;
    return nullptr;
  }
  return robot;
}

sim::Pose2D Compose(const sim::Pose2D& a, const sim::Pose2D& b) {
  const double c = std::cos(a.theta);
  const double s = std::sin(a.theta);
  return {a.x + c * b.x - s * b.y, a.y + s * b.x + c * b.y, a.theta + b.theta};
}

sim::Pose2D Between(const sim::Pose2D& a, const sim::Pose2D& b) {
  const double c = std::cos(a.theta);
  const double s = std::sin(a.theta);
  const double dx = b.x - a.x;
  const double dy = b.y - a.y;
  return {c * dx + s * dy, -s * dx + c * dy,
          std::remainder(b.theta - a.theta, 2 * std::numbers::pi)};
}

void SleepMs(int ms) { std::this_thread::sleep_for(std::chrono::milliseconds(ms)); }

// The truth at `time_ns`, waiting (up to 500 ms) for the model thread to step past it: on a
// loaded machine it may run a few milliseconds behind the clock.
bool TruthAt(const SimRobot& robot, int64_t time_ns, sim::Pose2D* pose) {
  for (int i = 0; i < 500; ++i) {
    if (robot.TruePoseAt(time_ns, pose)) return true;
    SleepMs(1);
  }
  return false;
}

// Polls for `ns`; returns the scans.
int PollFor(tmini::Driver& driver, int64_t ns, core::LaserScan* scan) {
  hal::MonotonicClock clock;
  const int64_t deadline = clock.NowNs() + ns;
  int scans = 0;
  while (clock.NowNs() < deadline) {
    scans += driver.Poll(scan, 20 * kMs) == tmini::PollStatus::kScan ? 1 : 0;
  }
  return scans;
}

// Polls until `want` (or the deadline); true when it came.
bool PollUntil(tmini::Driver& driver, tmini::PollStatus want, int64_t within_ns,
               core::LaserScan* scan, int* scans_seen = nullptr) {
  hal::MonotonicClock clock;
  const int64_t deadline = clock.NowNs() + within_ns;
  while (clock.NowNs() < deadline) {
    const tmini::PollStatus s = driver.Poll(scan, 20 * kMs);
    if (s == tmini::PollStatus::kScan && scans_seen != nullptr) ++*scans_seen;
    if (s == want) return true;
  }
  return false;
}

// The lidar on its port, brought up.
struct LidarRig {
  explicit LidarRig(SimRobot& robot, const tmini::DriverOptions& options = {}) {
    port = robot.lidar_port();
    if (port == nullptr) {
      ADD_FAILURE() << "no lidar port";
      return;
    }
    EXPECT_EQ(port->Open("/dev/ttyUSB0", tmini::kBaudRate), hal::SerialStatus::kOk);
    driver = std::make_unique<tmini::Driver>(*port, clock, options);
    const tmini::BringUpResult r = driver->BringUp();
    char text[256];
    tmini::Describe(r, text);
    EXPECT_EQ(r.status, tmini::BringUpStatus::kOk) << text;
  }
  hal::MonotonicClock clock;
  hal::SerialPort* port = nullptr;
  std::unique_ptr<tmini::Driver> driver;
  core::LaserScan scan;
};

// The chassis driver on the robot's UART (through the bridge) or CAN bus, on its thread.
struct ChassisRig {
  ChassisRig(SimRobot& robot, bool uart) {
    if (uart) {
      EXPECT_EQ(robot.chassis_can_bus(), nullptr);
      hal::SerialPort* port = robot.chassis_uart_port();
      if (port == nullptr) {
        ADD_FAILURE() << "no chassis UART";
        return;
      }
      EXPECT_EQ(port->Open("/dev/ttyTHS1", 460800), hal::SerialStatus::kOk);
      bridge = std::make_unique<limo::UartCanBridge>(*port, clock);
      bus = bridge.get();
    } else {
      EXPECT_EQ(robot.chassis_uart_port(), nullptr);
      bus = robot.chassis_can_bus();
      if (bus == nullptr) {
        ADD_FAILURE() << "no chassis CAN bus";
        return;
      }
    }
    chassis = std::make_unique<limo::Chassis>(*bus, limo::ChassisOptions{});
    EXPECT_TRUE(chassis->StartThread(clock));
  }
  ~ChassisRig() {
    if (chassis) chassis->StopThread();
  }
  // Waits until the base takes commands.
  bool WaitForCommandMode() {
    const int64_t deadline = clock.NowNs() + 2000 * kMs;
    while (clock.NowNs() < deadline) {
      if (limo::Accepted(chassis->RequestVelocity(0.0, 0.0, 0.0, clock.NowNs()))) return true;
      SleepMs(10);
    }
    return false;
  }
  // Requests the velocity every 20 ms for `ms`; returns the time of the first request.
  int64_t Drive(double linear, double angular, int ms) {
    const int64_t start = clock.NowNs();
    const int64_t end = start + ms * kMs;
    while (clock.NowNs() < end) {
      (void)chassis->RequestVelocity(linear, angular, 0.0, clock.NowNs());
      SleepMs(20);
    }
    return start;
  }
  hal::MonotonicClock clock;
  std::unique_ptr<limo::UartCanBridge> bridge;
  hal::CanBus* bus = nullptr;
  std::unique_ptr<limo::Chassis> chassis;
};

TEST(SimRobot, CreateNamesTheFileAndLine) {
  std::string error;
  SimRobotOptions o;
  o.world_path = std::string(LIMO_TEST_TMP_DIR) + "/sim_robot_test_no_such.world";
  EXPECT_EQ(SimRobot::Create(o, &error), nullptr);
  EXPECT_NE(error.find("sim_robot_test_no_such.world"), std::string::npos) << error;

  o.world_path = WriteWorld("no_start", "wall 0 0 1 0\nwaypoint 1 1\n");
  error.clear();
  EXPECT_EQ(SimRobot::Create(o, &error), nullptr);
  EXPECT_NE(error.find("sim_robot_test_no_start.world"), std::string::npos) << error;
  EXPECT_NE(error.find("start"), std::string::npos) << error;

  o.world_path = WriteWorld("bad_line", "start 0 0 0\nwal 0 0 1 0\n");
  error.clear();
  EXPECT_EQ(SimRobot::Create(o, &error), nullptr);
  EXPECT_NE(error.find("sim_robot_test_bad_line.world:2:"), std::string::npos) << error;

  o.world_path = WriteWorld("options", kRoom);
  o.step_ns = 0;
  error.clear();
  EXPECT_EQ(SimRobot::Create(o, &error), nullptr);
  EXPECT_NE(error.find("step_ns"), std::string::npos) << error;
  o.step_ns = 1'000'000;
  o.lidar.frequency_hz = 20.0;
  error.clear();
  EXPECT_EQ(SimRobot::Create(o, &error), nullptr);
  EXPECT_NE(error.find("frequency_hz"), std::string::npos) << error;
  o.lidar = DefaultDemoLidarOptions();
  o.base.linear_slip = 1.5;
  error.clear();
  EXPECT_EQ(SimRobot::Create(o, &error), nullptr);
  EXPECT_NE(error.find("linear_slip"), std::string::npos) << error;
}

TEST(SimRobot, PortsExistForTheSimulatedDevicesOnly) {
  const std::string path = WriteWorld("ports", kRoom);
  std::string error;
  SimRobotOptions o;
  o.world_path = path;
  auto robot = SimRobot::Create(o, &error);
  ASSERT_NE(robot, nullptr) << error;
  EXPECT_NE(robot->lidar_port(), nullptr);
  EXPECT_NE(robot->chassis_uart_port(), nullptr);
  EXPECT_EQ(robot->chassis_can_bus(), nullptr);
  EXPECT_EQ(robot->world().world.segments().size(), 8u);
  // Before Start(): the world's start pose.
  EXPECT_DOUBLE_EQ(robot->TruePose().x, 1.5);
  EXPECT_DOUBLE_EQ(robot->TruePose().theta, 30 * kDeg);

  o.simulate_lidar = false;
  o.chassis_uart = false;
  robot = SimRobot::Create(o, &error);
  ASSERT_NE(robot, nullptr) << error;
  EXPECT_EQ(robot->lidar_port(), nullptr);
  EXPECT_EQ(robot->chassis_uart_port(), nullptr);
  EXPECT_NE(robot->chassis_can_bus(), nullptr);

  o.simulate_chassis = false;
  robot = SimRobot::Create(o, &error);
  ASSERT_NE(robot, nullptr) << error;
  EXPECT_EQ(robot->chassis_uart_port(), nullptr);
  EXPECT_EQ(robot->chassis_can_bus(), nullptr);
  ASSERT_TRUE(robot->Start(&error));
  EXPECT_FALSE(robot->Start(&error));
  EXPECT_FALSE(error.empty());
}

// The lidar alone (the base stands at the start without a chassis driver): bring-up, the
// revolution rate, ranges that match the world at the lidar's true pose, and the steps
// keep up with real time.
TEST(SimRobot, LidarScansTheWorldAtTheStartInRealTime) {
  SimRobotOptions o;
  o.simulate_chassis = false;
  auto robot = StartRobot(o, "lidar");
  ASSERT_NE(robot, nullptr);
  const hal::MonotonicClock clock;
  const int64_t t_start = clock.NowNs();
  sim::Pose2D pose;
  ASSERT_TRUE(TruthAt(*robot, t_start, &pose));  // the thread runs, and has caught up
  const SimRobot::Counters c0 = robot->counters();
  const int64_t t_c0 = clock.NowNs();
  LidarRig lidar(*robot);
  ASSERT_NE(lidar.driver, nullptr);
  std::vector<int64_t> starts;
  std::vector<int64_t> ends;
  std::vector<uint32_t> sequences;
  std::vector<std::size_t> sizes;
  int checked = 0;
  int matched = 0;
  int cardinal_checked = 0;
  const sim::World2D& world = robot->world().world;
  const sim::Pose2D& mounting = o.lidar.mounting;
  while (clock.NowNs() - t_start < 1600 * kMs) {
    if (lidar.driver->Poll(&lidar.scan, 20 * kMs) != tmini::PollStatus::kScan) continue;
    starts.push_back(lidar.scan.start_time_ns);
    ends.push_back(lidar.scan.end_time_ns);
    sequences.push_back(lidar.scan.sequence);
    sizes.push_back(lidar.scan.beams.size());
    for (const core::LaserBeam& beam : lidar.scan.beams) {
      if (!(beam.range_m > 0.0f)) continue;
      sim::Pose2D base;
      ASSERT_TRUE(TruthAt(*robot, beam.time_ns, &base));
      const sim::Pose2D at = Compose(base, mounting);
      const auto hit = world.CastRay({at.x, at.y}, at.theta + beam.angle_rad, 12.0);
      ASSERT_TRUE(hit.has_value());
      ++checked;
      matched += std::abs(hit->range - beam.range_m) < 0.04 ? 1 : 0;
      // A few beams in detail: forward, left, back, right.
      const double a = std::remainder(beam.angle_rad, std::numbers::pi / 2);
      if (std::abs(a) < 0.5 * kDeg) {
        EXPECT_NEAR(beam.range_m, hit->range, 0.04) << "beam at " << beam.angle_rad / kDeg;
        ++cardinal_checked;
      }
    }
  }
  const int64_t elapsed = clock.NowNs() - t_start;
  ASSERT_GE(starts.size(), 10u);
  // The median time between revolutions (arrival stamps: a loaded machine delays a few).
  std::vector<int64_t> periods;
  for (std::size_t k = 1; k < starts.size(); ++k) periods.push_back(starts[k] - starts[k - 1]);
  std::nth_element(periods.begin(), periods.begin() + periods.size() / 2, periods.end());
  const double rate = 1e9 / static_cast<double>(periods[periods.size() / 2]);
  EXPECT_NEAR(rate, 10.0, 0.2);
  // Delivery delay: the model measures the last beams of consecutive revolutions exactly
  // 100 ms apart, and the driver stamps them when their bytes arrive; so end_i - i * 100 ms,
  // less its minimum, is each revolution's delay beyond the quickest one.
  std::vector<int64_t> delays;
  for (std::size_t i = 1; i < ends.size(); ++i) {   // the first may be a partial revolution
    EXPECT_EQ(sequences[i], sequences[i - 1] + 1);  // consecutive revolutions
    delays.push_back(ends[i] - static_cast<int64_t>(i) * 100 * kMs);
  }
  const int64_t quickest = *std::min_element(delays.begin(), delays.end());
  for (int64_t& d : delays) d -= quickest;
  std::sort(delays.begin(), delays.end());
  const double delay_median_ms = static_cast<double>(delays[delays.size() / 2]) / 1e6;
  const double delay_max_ms = static_cast<double>(delays.back()) / 1e6;
  EXPECT_LT(delay_median_ms, 5.0);
  for (std::size_t k = 1; k < sizes.size(); ++k) EXPECT_NEAR(sizes[k], 400.0, 2.0);
  EXPECT_GT(checked, 3000);
  EXPECT_GT(cardinal_checked, 20);
  EXPECT_GT(matched, checked * 97 / 100) << matched << " of " << checked;
  // The robot stood at the start.
  EXPECT_NEAR(robot->TruePose().x, 1.5, 1e-9);
  EXPECT_NEAR(robot->TruePose().y, 1.0, 1e-9);
  // A step for every millisecond, none skipped: once the model has caught up with the clock
  // (a loaded machine wakes it late), the steps since c0 span the time since c0.
  const int64_t t_end = clock.NowNs();
  ASSERT_TRUE(TruthAt(*robot, t_end, &pose));
  const SimRobot::Counters c = robot->counters();
  const int64_t t_c = clock.NowNs();
  const double steps = static_cast<double>(c.steps - c0.steps);
  EXPECT_GE(steps, static_cast<double>(t_end - t_c0) / 1e6 - 1.0);
  EXPECT_LE(steps, static_cast<double>(t_c - t_start) / 1e6 + 1.0);
  // 4000 samples/s of 3 bytes, and the packet headers, from the bring-up on.
  EXPECT_GT(static_cast<double>(c.lidar_bytes),
            12000.0 * (static_cast<double>(elapsed) * 1e-9 - 0.2));
  EXPECT_LT(static_cast<double>(c.lidar_bytes),
            14000.0 * static_cast<double>(t_c - t_start) * 1e-9);
  std::printf(
      "revolutions %.3f Hz, delivery delay beyond the quickest: median %.2f ms, max %.2f ms, "
      "%d of %d ranges within 4 cm, steps %llu, late %llu, lidar bytes %llu\n",
      rate, delay_median_ms, delay_max_ms, matched, checked,
      static_cast<unsigned long long>(c.steps), static_cast<unsigned long long>(c.late_steps),
      static_cast<unsigned long long>(c.lidar_bytes));
}

TEST(SimRobot, TruePoseAtIsFalseOutsideItsHistory) {
  SimRobotOptions o;
  o.simulate_lidar = false;
  const hal::MonotonicClock clock;
  const int64_t before = clock.NowNs();
  SleepMs(2);
  auto robot = StartRobot(o, "history");
  ASSERT_NE(robot, nullptr);
  SleepMs(50);
  const int64_t now = clock.NowNs();
  sim::Pose2D pose;
  EXPECT_FALSE(robot->TruePoseAt(before, &pose));
  EXPECT_FALSE(robot->TruePoseAt(now + 1000 * kMs, &pose));
  ASSERT_TRUE(TruthAt(*robot, now - 10 * kMs, &pose));
  EXPECT_NEAR(pose.x, 1.5, 1e-9);
  EXPECT_NEAR(pose.theta, 30 * kDeg, 1e-9);
}

double ProcessCpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) * 1e-6;
}

// The model thread sleeps between its steps: with both devices running (the lidar scanning
// into its port) the process uses a small share of one core while this thread sleeps.
TEST(SimRobot, SleepsBetweenSteps) {
  auto robot = StartRobot(SimRobotOptions{}, "cpu");
  ASSERT_NE(robot, nullptr);
  LidarRig lidar(*robot);
  ASSERT_NE(lidar.driver, nullptr);
  const uint64_t bytes = robot->counters().lidar_bytes;
  const uint64_t steps = robot->counters().steps;
  const double cpu0 = ProcessCpuSeconds();
  SleepMs(1000);
  const double cpu = ProcessCpuSeconds() - cpu0;
  EXPECT_GT(robot->counters().lidar_bytes, bytes + 10000);  // it was scanning
  EXPECT_GT(robot->counters().steps, steps + 900);
  EXPECT_LT(cpu, 0.3);
  std::printf("model thread: %.1f %% of a core (lidar scanning, base running)\n", 100.0 * cpu);
}

class SimRobotChassis : public ::testing::TestWithParam<bool> {};

// 0.2 m/s for 1 s through the real chassis driver moves the base about 0.2 m along its
// heading; TruePoseAt follows, and the driver's odometry agrees with the truth.
TEST_P(SimRobotChassis, VelocityCommandsMoveTheBase) {
  SimRobotOptions o;
  o.simulate_lidar = false;
  o.chassis_uart = GetParam();
  auto robot = StartRobot(o, GetParam() ? "drive_uart" : "drive_can");
  ASSERT_NE(robot, nullptr);
  ChassisRig rig(*robot, GetParam());
  ASSERT_NE(rig.chassis, nullptr);
  ASSERT_TRUE(rig.WaitForCommandMode());
  SleepMs(100);
  const auto odometry0 = rig.chassis->odometry();
  ASSERT_TRUE(odometry0.has_value());
  const int64_t t0 = rig.clock.NowNs();
  sim::Pose2D truth0;
  ASSERT_TRUE(TruthAt(*robot, t0, &truth0));
  const int64_t go = rig.Drive(0.2, 0.0, 1000);
  const int64_t stop = rig.Drive(0.0, 0.0, 500);
  // The ramps up and down cancel; the body does 98 % of the wheels' motion (slip).
  const double expected = 0.2 * 0.98 * static_cast<double>(stop - go) * 1e-9;
  const int64_t t1 = rig.clock.NowNs();
  sim::Pose2D truth1;
  ASSERT_TRUE(TruthAt(*robot, t1, &truth1));
  const auto odometry1 = rig.chassis->odometry();
  ASSERT_TRUE(odometry1.has_value());

  const sim::Pose2D moved = Between(truth0, truth1);
  EXPECT_NEAR(moved.x, expected, 0.03);
  EXPECT_NEAR(moved.x, 0.2, 0.05);
  EXPECT_NEAR(moved.y, 0.0, 0.005);
  EXPECT_NEAR(moved.theta, 0.0, 0.005);
  EXPECT_NEAR(std::atan2(truth1.y - truth0.y, truth1.x - truth0.x), 30 * kDeg, 2 * kDeg);
  // Half-way the base was on its way.
  sim::Pose2D mid;
  ASSERT_TRUE(robot->TruePoseAt(t0 + 600 * kMs, &mid));
  const double mid_x = Between(truth0, mid).x;
  EXPECT_GT(mid_x, 0.05);
  EXPECT_LT(mid_x, moved.x - 0.03);
  // The odometry over the same motion.
  const sim::Pose2D odo = Between({odometry0->x_m, odometry0->y_m, odometry0->heading_rad},
                                  {odometry1->x_m, odometry1->y_m, odometry1->heading_rad});
  EXPECT_NEAR(odo.x, moved.x, 0.02);
  EXPECT_NEAR(odo.y, moved.y, 0.02);
  EXPECT_NEAR(odo.theta, moved.theta, 0.02);
  std::printf(
      "moved %.4f m (expected %.4f m, mid-way %.4f m), odometry %.4f m, heading %.5f rad; "
      "late steps %llu of %llu\n",
      moved.x, expected, mid_x, odo.x, odo.theta - moved.theta,
      static_cast<unsigned long long>(robot->counters().late_steps),
      static_cast<unsigned long long>(robot->counters().steps));
  EXPECT_GT(rig.chassis->counters().commands_sent, 50u);
  EXPECT_GT(robot->counters().chassis_frames, 300u);
}

// A silent base: no frames reach the driver and commands do nothing; then both resume.
TEST_P(SimRobotChassis, ASilentChassisSendsNothingThenResumes) {
  SimRobotOptions o;
  o.simulate_lidar = false;
  o.chassis_uart = GetParam();
  auto robot = StartRobot(o, GetParam() ? "silent_uart" : "silent_can");
  ASSERT_NE(robot, nullptr);
  ChassisRig rig(*robot, GetParam());
  ASSERT_NE(rig.chassis, nullptr);
  ASSERT_TRUE(rig.WaitForCommandMode());
  const uint64_t rx0 = rig.chassis->counters().rx_frames;
  SleepMs(100);
  EXPECT_GT(rig.chassis->counters().rx_frames, rx0 + 10);
  robot->SetChassisSilent(true);
  const uint64_t sent = robot->counters().chassis_frames;
  // The frames already on the wire reach the driver (a loaded machine may delay its thread).
  uint64_t rx1 = rig.chassis->counters().rx_frames;
  for (int i = 0; i < 20; ++i) {
    SleepMs(50);
    const uint64_t rx = rig.chassis->counters().rx_frames;
    if (rx == rx1) break;
    rx1 = rx;
  }
  const sim::Pose2D before = robot->TruePose();
  rig.Drive(0.3, 0.0, 300);
  SleepMs(300);  // the requests go stale (deadman) before the base listens again
  EXPECT_EQ(robot->counters().chassis_frames, sent);
  EXPECT_EQ(rig.chassis->counters().rx_frames, rx1);
  EXPECT_FALSE(rig.chassis->state(rig.clock.NowNs()).link_ok);
  const sim::Pose2D after = robot->TruePose();
  EXPECT_NEAR(after.x, before.x, 1e-9);
  EXPECT_NEAR(after.y, before.y, 1e-9);
  robot->SetChassisSilent(false);
  SleepMs(300);
  EXPECT_GT(rig.chassis->counters().rx_frames, rx1 + 10);
  EXPECT_TRUE(rig.chassis->state(rig.clock.NowNs()).link_ok);
  EXPECT_NEAR(robot->TruePose().x, before.x, 1e-9);
}

INSTANTIATE_TEST_SUITE_P(Transports, SimRobotChassis, ::testing::Bool(),
                         [](const ::testing::TestParamInfo<bool>& info) {
                           return info.param ? "Uart" : "Can";
                         });

TEST(SimRobot, UnpluggedLidarDisconnectsAndComesBack) {
  SimRobotOptions o;
  o.simulate_chassis = false;
  auto robot = StartRobot(o, "unplug");
  ASSERT_NE(robot, nullptr);
  tmini::DriverOptions d;
  d.reopen_backoff_min_ns = 50 * kMs;
  d.reopen_backoff_max_ns = 200 * kMs;
  LidarRig lidar(*robot, d);
  ASSERT_NE(lidar.driver, nullptr);
  ASSERT_TRUE(PollUntil(*lidar.driver, tmini::PollStatus::kScan, 1000 * kMs, &lidar.scan));
  robot->SetLidarUnplugged(true);
  ASSERT_TRUE(PollUntil(*lidar.driver, tmini::PollStatus::kDisconnected, 300 * kMs, &lidar.scan));
  // Unplugged it stays away.
  int scans = 0;
  EXPECT_FALSE(
      PollUntil(*lidar.driver, tmini::PollStatus::kReconnected, 300 * kMs, &lidar.scan, &scans));
  EXPECT_EQ(scans, 0);
  robot->SetLidarUnplugged(false);
  ASSERT_TRUE(PollUntil(*lidar.driver, tmini::PollStatus::kReconnected, 2000 * kMs, &lidar.scan));
  ASSERT_TRUE(PollUntil(*lidar.driver, tmini::PollStatus::kScan, 1000 * kMs, &lidar.scan));
  EXPECT_GT(lidar.scan.beams.size(), 390u);
  EXPECT_EQ(lidar.driver->counters().disconnects, 1u);
  EXPECT_EQ(lidar.driver->counters().reopens, 1u);
}

// A silent lidar: the driver's watchdog restarts it, and the restart brings the packets back.
TEST(SimRobot, SilentLidarIsRestartedByTheWatchdog) {
  SimRobotOptions o;
  o.simulate_chassis = false;
  auto robot = StartRobot(o, "silent_lidar");
  ASSERT_NE(robot, nullptr);
  tmini::DriverOptions d;
  d.watchdog_ns = 300 * kMs;
  LidarRig lidar(*robot, d);
  ASSERT_NE(lidar.driver, nullptr);
  ASSERT_TRUE(PollUntil(*lidar.driver, tmini::PollStatus::kScan, 1000 * kMs, &lidar.scan));
  const int64_t t0 = lidar.clock.NowNs();
  robot->SetLidarSilent(true);
  ASSERT_TRUE(PollUntil(*lidar.driver, tmini::PollStatus::kRestarted, 1500 * kMs, &lidar.scan));
  EXPECT_GT(lidar.clock.NowNs() - t0, 250 * kMs);
  ASSERT_TRUE(PollUntil(*lidar.driver, tmini::PollStatus::kScan, 1000 * kMs, &lidar.scan));
  EXPECT_EQ(lidar.driver->counters().watchdog_restarts, 1u);
  EXPECT_EQ(lidar.driver->counters().disconnects, 0u);
}

// Cleared before the watchdog fires, the packets resume by themselves.
TEST(SimRobot, SilentLidarResumesWhenCleared) {
  SimRobotOptions o;
  o.simulate_chassis = false;
  auto robot = StartRobot(o, "silent_clear");
  ASSERT_NE(robot, nullptr);
  tmini::DriverOptions d;
  d.watchdog_ns = 5000 * kMs;
  LidarRig lidar(*robot, d);
  ASSERT_NE(lidar.driver, nullptr);
  ASSERT_TRUE(PollUntil(*lidar.driver, tmini::PollStatus::kScan, 1000 * kMs, &lidar.scan));
  robot->SetLidarSilent(true);
  SleepMs(20);
  const uint64_t bytes = robot->counters().lidar_bytes;
  const int scans = PollFor(*lidar.driver, 400 * kMs, &lidar.scan);
  EXPECT_EQ(robot->counters().lidar_bytes, bytes);
  EXPECT_LE(scans, 1);  // at most the revolution that was on the wire
  robot->SetLidarSilent(false);
  ASSERT_TRUE(PollUntil(*lidar.driver, tmini::PollStatus::kScan, 500 * kMs, &lidar.scan));
  EXPECT_GT(robot->counters().lidar_bytes, bytes);
  EXPECT_EQ(lidar.driver->counters().watchdog_restarts, 0u);
}

}  // namespace
}  // namespace app
