#include "sim_hal/laser_log_simulator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>

#include "sim_hal/carmen_log.h"
#include "sim_hal/office_generator.h"
#include "sim_hal/world_file.h"

namespace sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

WorldFile Parse(const std::string& text) {
  std::string error;
  std::optional<WorldFile> world = ParseWorldText(text, "test", &error);
  EXPECT_TRUE(world.has_value()) << error;
  return world.has_value() ? std::move(*world) : WorldFile{};
}

// A 20 m x 6 m box with a glass pane on part of its top wall, driven 16 m along it and back.
const char kCorridor[] =
    "wall 0 0 20 0\n"
    "wall 20 0 20 6\n"
    "wall 0 6 8 6\n"
    "wall 12 6 20 6\n"
    "wall 0 0 0 6\n"
    "reflectivity 0\n"
    "wall 8 6 12 6\n"
    "start 2 3 0\n"
    "waypoint 18 3\n"
    "waypoint 2 3\n";

LaserLogOptions Exact() {
  LaserLogOptions o;
  o.range_noise_m = 0.0;
  o.max_translation_scale_error = 0.0;
  o.max_heading_drift_rad_per_m = 0.0;
  o.translation_noise_per_sqrt_m = 0.0;
  o.lateral_noise_per_sqrt_m = 0.0;
  o.heading_noise_per_sqrt_m = 0.0;
  o.heading_noise_per_sqrt_rad = 0.0;
  return o;
}

std::string WriteLog(const std::string& text, const std::string& name) {
  const std::filesystem::path dir = std::filesystem::path(LIMO_TEST_TMP_DIR) / "laser_log";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / name).string();
  std::FILE* f = std::fopen(path.c_str(), "wb");
  EXPECT_NE(f, nullptr);
  if (f != nullptr) {
    EXPECT_EQ(std::fwrite(text.data(), 1, text.size(), f), text.size());
    std::fclose(f);
  }
  return path;
}

// The log is what the CARMEN reader reads for the Freiburg logs: one FLASER line per scan,
// 180 beams from -90 degrees, 5 scans a second, and without noise every reading is the world's
// range along its beam at the true pose; the glass pane and the beams beyond the range give
// no return; the odometry is the truth.
TEST(LaserLogSimulatorTest, WritesTheWorldAsTheCarmenReaderReadsIt) {
  const WorldFile world = Parse(kCorridor);
  SimulatedLaserLog log;
  std::string error;
  ASSERT_TRUE(SimulateLaserLog(world, Exact(), &log, &error)) << error;
  EXPECT_TRUE(log.path_completed);
  EXPECT_NEAR(log.path_m, 32.0, 0.3);
  EXPECT_GT(log.no_returns, 0);
  ASSERT_GT(log.scans.size(), 100u);

  CarmenLogReader reader;
  ASSERT_EQ(reader.Open(WriteLog(log.clf, "exact.clf")), CarmenStatus::kOk);
  CarmenRecord record;
  std::size_t n = 0;
  int glass_beams = 0;
  while (reader.Next(&record) == CarmenStatus::kOk) {
    ASSERT_EQ(record.type, CarmenRecordType::kLaser);
    ASSERT_LT(n, log.scans.size());
    const LaserLogScan& s = log.scans[n];
    EXPECT_NEAR(record.label_time_s, 1000.0 + 0.2 * static_cast<double>(n), 1e-6);
    const core::LaserScan& scan = record.laser.scan;
    ASSERT_EQ(scan.beams.size(), 180u);
    // Odometry = truth relative to the start.
    const double c = std::cos(world.start.theta);
    const double sn = std::sin(world.start.theta);
    const double dx = s.truth.x - world.start.x;
    const double dy = s.truth.y - world.start.y;
    EXPECT_NEAR(record.laser.robot_pose.x, c * dx + sn * dy, 2e-6);
    EXPECT_NEAR(record.laser.robot_pose.y, -sn * dx + c * dy, 2e-6);
    for (std::size_t i = 0; i < scan.beams.size(); i += 7) {
      const double angle = scan.beams[i].angle_rad;
      EXPECT_NEAR(angle, -kPi / 2.0 + kPi / 180.0 * static_cast<double>(i), 1e-6);
      const std::optional<RayHit2D> hit =
          world.world.CastRay({s.truth.x, s.truth.y}, s.truth.theta + angle, 50.0);
      if (hit && hit->reflectivity > 0.0 && hit->incidence_cos >= 0.1) {
        EXPECT_NEAR(scan.beams[i].range_m, hit->range, 6e-4) << n << " beam " << i;
      } else {
        EXPECT_EQ(scan.beams[i].range_m, 0.0f) << n << " beam " << i;
        if (hit && hit->reflectivity == 0.0) ++glass_beams;
      }
    }
    ++n;
  }
  EXPECT_EQ(n, log.scans.size());
  EXPECT_GT(glass_beams, 0);
}

// The odometry drifts as the options say: over the straight legs the heading turns by the
// run's drift per metre, and the distance is off by the run's scale error.
TEST(LaserLogSimulatorTest, OdometryDriftsByTheRunsScaleAndHeadingDrift) {
  const WorldFile world = Parse(kCorridor);
  LaserLogOptions o = Exact();
  o.max_translation_scale_error = 0.05;
  o.max_heading_drift_rad_per_m = 0.02;
  SimulatedLaserLog log;
  std::string error;
  ASSERT_TRUE(SimulateLaserLog(world, o, &log, &error)) << error;
  EXPECT_NE(log.translation_scale_error, 0.0);
  EXPECT_LE(std::abs(log.translation_scale_error), 0.05);
  EXPECT_LE(std::abs(log.heading_drift_rad_per_m), 0.02);
  // The first leg is straight along x (no turn at the start): the odometry's heading after
  // it is drift * distance.
  std::size_t end_of_leg = 0;
  for (std::size_t i = 0; i < log.scans.size(); ++i) {
    if (log.scans[i].truth.x > 17.5) {
      end_of_leg = i;
      break;
    }
  }
  ASSERT_GT(end_of_leg, 0u);
  const LaserLogScan& s = log.scans[end_of_leg];
  const double travelled = s.truth.x - world.start.x;
  EXPECT_NEAR(s.odometry.theta, log.heading_drift_rad_per_m * travelled, 1e-6);
  const double odometry_distance = std::hypot(s.odometry.x, s.odometry.y);
  EXPECT_NEAR(odometry_distance, travelled * (1.0 + log.translation_scale_error),
              0.01 + std::abs(log.heading_drift_rad_per_m) * travelled * travelled * 0.1);
}

// The same seed gives the same log byte for byte; another seed another one.
TEST(LaserLogSimulatorTest, TheSeedDecidesTheLog) {
  const GeneratedOffice office = GenerateOfficeWorld(3);
  const WorldFile world = Parse(office.text);
  LaserLogOptions o;
  o.seed = 5;
  SimulatedLaserLog a;
  SimulatedLaserLog b;
  SimulatedLaserLog c;
  std::string error;
  ASSERT_TRUE(SimulateLaserLog(world, o, &a, &error)) << error;
  ASSERT_TRUE(SimulateLaserLog(world, o, &b, &error)) << error;
  o.seed = 6;
  ASSERT_TRUE(SimulateLaserLog(world, o, &c, &error)) << error;
  EXPECT_TRUE(a.path_completed);
  EXPECT_EQ(a.clf, b.clf);
  EXPECT_NE(a.clf, c.clf);
}

// People and spurious returns only ever shorten a reading: without noise every reading is the
// world's range or shorter (a no-return may become a return), the changed ones are what the
// log counts, and the options' bounds are named.
TEST(LaserLogSimulatorTest, PeopleAndSpuriousReturnsShortenReadingsAsCounted) {
  const WorldFile world = Parse(kCorridor);
  LaserLogOptions o = Exact();
  SimulatedLaserLog plain;
  std::string error;
  ASSERT_TRUE(SimulateLaserLog(world, o, &plain, &error)) << error;
  EXPECT_EQ(plain.people_returns, 0);
  EXPECT_EQ(plain.spurious_returns, 0);
  o.people = 4;
  o.spurious_return_share = 0.02;
  SimulatedLaserLog busy;
  ASSERT_TRUE(SimulateLaserLog(world, o, &busy, &error)) << error;
  ASSERT_EQ(busy.scans.size(), plain.scans.size());
  EXPECT_GT(busy.people_returns, 100);
  const int readings = static_cast<int>(plain.scans.size()) * o.beams;
  EXPECT_NEAR(busy.spurious_returns, 0.02 * readings, 0.005 * readings);

  CarmenLogReader plain_reader;
  CarmenLogReader busy_reader;
  ASSERT_EQ(plain_reader.Open(WriteLog(plain.clf, "plain.clf")), CarmenStatus::kOk);
  ASSERT_EQ(busy_reader.Open(WriteLog(busy.clf, "busy.clf")), CarmenStatus::kOk);
  CarmenRecord a;
  CarmenRecord b;
  int shorter = 0;
  int longer = 0;
  while (plain_reader.Next(&a) == CarmenStatus::kOk) {
    ASSERT_EQ(busy_reader.Next(&b), CarmenStatus::kOk);
    for (std::size_t i = 0; i < a.laser.scan.beams.size(); ++i) {
      const float world_range = a.laser.scan.beams[i].range_m;  // 0: no return
      const float range = b.laser.scan.beams[i].range_m;
      if (range == world_range) continue;
      if (world_range != 0.0f && (range == 0.0f || range > world_range + 1e-3f)) ++longer;
      ++shorter;
    }
  }
  EXPECT_EQ(longer, 0);
  // Every changed reading is counted; a few counted ones land on the same range by chance.
  EXPECT_LE(shorter, busy.people_returns + busy.spurious_returns);
  EXPECT_GT(shorter, (busy.people_returns + busy.spurious_returns) * 9 / 10);
  o.people = -1;
  EXPECT_FALSE(SimulateLaserLog(world, o, &busy, &error));
  EXPECT_NE(error.find("people"), std::string::npos) << error;
  o.people = 0;
  o.spurious_return_share = 0.9;
  EXPECT_FALSE(SimulateLaserLog(world, o, &busy, &error));
  EXPECT_NE(error.find("spurious_return_share"), std::string::npos) << error;
}

TEST(LaserLogSimulatorTest, BadOptionsAreNamed) {
  const WorldFile world = Parse(kCorridor);
  SimulatedLaserLog log;
  std::string error;
  LaserLogOptions o;
  o.rate_hz = 0.0;
  EXPECT_FALSE(SimulateLaserLog(world, o, &log, &error));
  EXPECT_NE(error.find("rate_hz"), std::string::npos) << error;
  o = LaserLogOptions{};
  o.beams = 1;
  EXPECT_FALSE(SimulateLaserLog(world, o, &log, &error));
  EXPECT_NE(error.find("beams"), std::string::npos) << error;
  o = LaserLogOptions{};
  o.heading_noise_per_sqrt_rad = std::nan("");
  EXPECT_FALSE(SimulateLaserLog(world, o, &log, &error));
  EXPECT_NE(error.find("heading_noise_per_sqrt_rad"), std::string::npos) << error;
  WorldFile empty = Parse("wall 0 0 1 0\n");
  EXPECT_FALSE(SimulateLaserLog(empty, LaserLogOptions{}, &log, &error));
  EXPECT_NE(error.find("waypoints"), std::string::npos) << error;
}

}  // namespace
}  // namespace sim
