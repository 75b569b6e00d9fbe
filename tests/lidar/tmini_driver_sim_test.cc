// The T-mini Pro driver against the device model on a SimSerialLink, in virtual time:
// bring-up (including an unknown model, another model, a one-way device and an error
// health state), scans against the ray-cast truth, the frequency commands, the watchdog,
// reconnection and wire faults.

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <string>

#include "drivers/tmini_lidar/driver.h"
#include "sim_hal/sim_clock.h"
#include "sim_hal/sim_serial_port.h"
#include "sim_hal/tmini_pro_model.h"
#include "sim_hal/world_2d.h"

namespace {

constexpr int64_t kMs = 1'000'000;
constexpr int64_t kS = 1'000'000'000;

sim::World2D MakeWorld() {
  sim::World2D world;
  world.AddBox(0.0, 0.0, 8.0, 6.0, 0.9);  // the room
  world.AddBox(5.0, 1.0, 6.0, 2.5, 0.5);  // a cupboard
  const sim::Vec2 pillar[] = {{2.0, 4.0}, {2.4, 4.2}, {2.2, 4.6}};
  world.AddPolygon(pillar, 0.3);
  return world;
}

struct Rig {
  explicit Rig(sim::TminiProModelOptions model_options = {},
               tmini::DriverOptions driver_options = DefaultDriverOptions(),
               sim::Pose2D pose = {3.0, 2.0, 0.4})
      : world(MakeWorld()),
        trajectory(pose),
        model(link.device(), world, trajectory, model_options),
        port(link, model, clock),
        stepped_clock(clock),
        driver(port, stepped_clock, driver_options) {
    EXPECT_EQ(port.Open("/dev/ttyUSB0", tmini::kBaudRate), hal::SerialStatus::kOk);
  }

  static tmini::DriverOptions DefaultDriverOptions() {
    tmini::DriverOptions o;
    o.assembler.min_beams = 100;
    return o;
  }

  // Polls until a scan arrives or `budget_ns` of virtual time passes.
  bool NextScan(core::LaserScan* scan, int64_t budget_ns = 3 * kS) {
    const int64_t end = clock.NowNs() + budget_ns;
    while (clock.NowNs() < end) {
      if (driver.Poll(scan, 50 * kMs) == tmini::PollStatus::kScan) return true;
    }
    return false;
  }

  std::string Message() {
    char text[256];
    tmini::Describe(driver.last_bring_up(), text);
    return text;
  }

  sim::SimSerialLink link;
  sim::SimClock clock;
  sim::World2D world;
  sim::StaticTrajectory2D trajectory;
  sim::TminiProModel model;
  sim::SteppedSerialPort port;
  sim::SteppedClock stepped_clock;
  tmini::Driver driver;
};

// Fraction of returns within `tolerance_m` of the ray-cast truth; counts the returns.
double FractionWithin(const sim::World2D& world, const sim::Pose2D& pose,
                      const core::LaserScan& scan, double tolerance_m, int* returns) {
  int ok = 0;
  *returns = 0;
  for (const core::LaserBeam& b : scan.beams) {
    if (b.range_m <= 0.0f) continue;
    ++*returns;
    const auto hit = world.CastRay({pose.x, pose.y}, pose.theta + b.angle_rad, 12.0);
    if (hit && std::abs(hit->range - b.range_m) <= tolerance_m) ++ok;
  }
  return *returns > 0 ? static_cast<double>(ok) / *returns : 0.0;
}

TEST(TminiDriverSimTest, BringUpAndScansMatchTheRayCastTruth) {
  sim::TminiProModelOptions mo;
  mo.range_noise_m = 0.005;
  Rig rig(mo);
  const tmini::BringUpResult r = rig.driver.BringUp();
  ASSERT_EQ(r.status, tmini::BringUpStatus::kOk) << rig.Message();
  EXPECT_EQ(r.device_info.model, 150);
  EXPECT_STREQ(r.device_info.SerialString().data(), "2026121200000150");
  EXPECT_TRUE(rig.model.scanning());
  core::LaserScan scan;
  int64_t last_end = 0;
  for (int k = 0; k < 5; ++k) {
    ASSERT_TRUE(rig.NextScan(&scan)) << "scan " << k;
    EXPECT_EQ(scan.sequence, static_cast<uint32_t>(k));
    EXPECT_EQ(scan.beams.size(), 400u);  // 4000 samples/s at 10 Hz
    EXPECT_NEAR(scan.frequency_hz, 10.0f, 1e-4);
    int returns = 0;
    // The room is closed: every beam returns, within 5 sigma of the noise.
    EXPECT_GT(FractionWithin(rig.world, {3.0, 2.0, 0.4}, scan, 0.025, &returns), 0.999);
    EXPECT_EQ(returns, 400);
    // Beams 250 us apart, revolutions back to back.
    for (std::size_t i = 1; i < scan.beams.size(); ++i) {
      ASSERT_EQ(scan.beams[i].time_ns - scan.beams[i - 1].time_ns, 250'000) << i;
    }
    if (k > 0) {
      EXPECT_EQ(scan.start_time_ns - last_end, 250'000);
    }
    last_end = scan.end_time_ns;
  }
  const tmini::DriverCounters c = rig.driver.counters();
  EXPECT_EQ(c.checksum_errors, 0u);
  EXPECT_EQ(c.revolutions, 5u);
  EXPECT_GT(c.packets_ok, 5u * 10u);
}

TEST(TminiDriverSimTest, NoiseFreeRangesAreExactToTheMillimetre) {
  sim::TminiProModelOptions mo;
  mo.range_noise_m = 0.0;
  mo.frequency_hz = 12.0;
  mo.zero_angle_deg = 42.0;
  Rig rig(mo, Rig::DefaultDriverOptions(), {1.5, 4.5, -2.0});
  ASSERT_EQ(rig.driver.BringUp().status, tmini::BringUpStatus::kOk);
  core::LaserScan scan;
  ASSERT_TRUE(rig.NextScan(&scan));
  EXPECT_EQ(scan.beams.size(), 333u);
  int returns = 0;
  EXPECT_EQ(FractionWithin(rig.world, {1.5, 4.5, -2.0}, scan, 0.0006, &returns), 1.0);
  EXPECT_EQ(returns, 333);
  // The first beam is the zero packet's, at device angle 42 degrees (clockwise).
  EXPECT_NEAR(scan.beams[0].angle_rad, -42.0 * M_PI / 180.0, 1e-5);
}

TEST(TminiDriverSimTest, MountingCalibrationPutsBeamsInTheBodyFrame) {
  sim::TminiProModelOptions mo;
  mo.range_noise_m = 0.0;
  mo.mounting = {0.0, 0.0, M_PI};  // mounted facing backwards
  tmini::DriverOptions dopt = Rig::DefaultDriverOptions();
  dopt.assembler.angle_offset_rad = M_PI;
  Rig rig(mo, dopt);
  ASSERT_EQ(rig.driver.BringUp().status, tmini::BringUpStatus::kOk);
  core::LaserScan scan;
  ASSERT_TRUE(rig.NextScan(&scan));
  int returns = 0;
  EXPECT_EQ(FractionWithin(rig.world, {3.0, 2.0, 0.4}, scan, 0.0006, &returns), 1.0);
  // Without the offset the same scan would be wrong almost everywhere.
  core::LaserScan rotated = scan;
  for (auto& b : rotated.beams) b.angle_rad += static_cast<float>(M_PI);
  EXPECT_LT(FractionWithin(rig.world, {3.0, 2.0, 0.4}, rotated, 0.0006, &returns), 0.2);
}

TEST(TminiDriverSimTest, UnknownModelIsRefusedAndNamed) {
  sim::TminiProModelOptions mo;
  mo.model_code = 77;
  Rig rig(mo);
  const tmini::BringUpResult r = rig.driver.BringUp();
  EXPECT_EQ(r.status, tmini::BringUpStatus::kUnknownModel);
  EXPECT_EQ(r.device_info.model, 77);
  EXPECT_NE(rig.Message().find("unknown model code 77"), std::string::npos) << rig.Message();
  EXPECT_FALSE(rig.model.scanning());
  core::LaserScan scan;
  EXPECT_EQ(rig.driver.Poll(&scan, 0), tmini::PollStatus::kNotStarted);
}

TEST(TminiDriverSimTest, OtherYdlidarModelIsRefusedAndNamed) {
  sim::TminiProModelOptions mo;
  mo.model_code = 151;
  Rig rig(mo);
  EXPECT_EQ(rig.driver.BringUp().status, tmini::BringUpStatus::kWrongModel);
  EXPECT_NE(rig.Message().find("model 151 (T-mini Plus) is not a T-mini Pro"), std::string::npos)
      << rig.Message();
}

TEST(TminiDriverSimTest, OneWayLidarIsReported) {
  sim::TminiProModelOptions mo;
  mo.answers_commands = false;  // streams from power-on, never answers (like the X2L)
  Rig rig(mo);
  const int64_t t0 = rig.clock.NowNs();
  EXPECT_EQ(rig.driver.BringUp().status, tmini::BringUpStatus::kStreamsWithoutReply);
  EXPECT_NE(rig.Message().find("X2L"), std::string::npos);
  // Three device-info attempts, 500 ms each.
  EXPECT_GE(rig.clock.NowNs() - t0, 3 * 500 * kMs);
  EXPECT_LT(rig.clock.NowNs() - t0, 2 * kS);
}

// A device that never answers and never sends.
class SilentDevice : public sim::SteppedDevice {
 public:
  explicit SilentDevice(hal::SerialPort& port) : port_(port) {}
  void AdvanceTo(int64_t) override {
    std::array<uint8_t, 64> b{};
    while (port_.Read(b, 0).bytes > 0) ++commands_bytes;
  }
  int64_t NextEventNs() const override { return std::numeric_limits<int64_t>::max(); }
  int commands_bytes = 0;

 private:
  hal::SerialPort& port_;
};

TEST(TminiDriverSimTest, SilentDeviceRetriesDeviceInfoThenFails) {
  sim::SimSerialLink link;
  sim::SimClock clock;
  SilentDevice device(link.device());
  sim::SteppedSerialPort port(link, device, clock);
  sim::SteppedClock stepped(clock);
  tmini::DriverOptions o;
  o.device_info_attempts = 4;
  tmini::Driver driver(port, stepped, o);
  ASSERT_EQ(port.Open("/dev/ttyUSB0", tmini::kBaudRate), hal::SerialStatus::kOk);
  EXPECT_EQ(driver.BringUp().status, tmini::BringUpStatus::kNoReply);
  EXPECT_GE(clock.NowNs(), 4 * 500 * kMs);
  // A5 00, A5 00, A5 65 (stop), then four A5 90.
  EXPECT_EQ(device.commands_bytes > 0, true);
  EXPECT_EQ(link.host().counters().bytes_written, 2u * 3u + 2u * 4u);
}

TEST(TminiDriverSimTest, ErrorHealthRefusesToStartAndNamesTheCode) {
  sim::TminiProModelOptions mo;
  mo.health_status = 2;
  mo.health_error_code = 0x0102;
  Rig rig(mo);
  const tmini::BringUpResult r = rig.driver.BringUp();
  EXPECT_EQ(r.status, tmini::BringUpStatus::kHealthError);
  EXPECT_EQ(r.health.error_code, 0x0102);
  EXPECT_NE(rig.Message().find("error code 258 (0x0102)"), std::string::npos) << rig.Message();
  EXPECT_FALSE(rig.model.scanning());
  EXPECT_EQ(rig.model.counters().starts, 0u);
}

TEST(TminiDriverSimTest, WarningHealthStillStarts) {
  sim::TminiProModelOptions mo;
  mo.health_status = 1;
  Rig rig(mo);
  EXPECT_EQ(rig.driver.BringUp().status, tmini::BringUpStatus::kOk);
  EXPECT_EQ(rig.driver.last_bring_up().health.status, 1);
}

TEST(TminiDriverSimTest, SetsTheScanFrequency) {
  tmini::DriverOptions o = Rig::DefaultDriverOptions();
  o.target_frequency_hz = 7.3;
  Rig rig({}, o);
  const tmini::BringUpResult r = rig.driver.BringUp();
  ASSERT_EQ(r.status, tmini::BringUpStatus::kOk) << rig.Message();
  EXPECT_NEAR(r.frequency_hz, 7.3, 1e-9);
  EXPECT_NEAR(rig.model.frequency_hz(), 7.3, 1e-9);
  core::LaserScan scan;
  ASSERT_TRUE(rig.NextScan(&scan));
  EXPECT_EQ(scan.beams.size(), 548u);  // round(4000 / 7.3)
  EXPECT_NEAR(scan.frequency_hz, 7.3f, 1e-4);
}

TEST(TminiDriverSimTest, WatchdogRestartsAStalledScan) {
  Rig rig;
  ASSERT_EQ(rig.driver.BringUp().status, tmini::BringUpStatus::kOk);
  core::LaserScan scan;
  ASSERT_TRUE(rig.NextScan(&scan));
  rig.model.StallScan();
  const int64_t stalled_at = rig.clock.NowNs();
  int64_t restarted_at = -1;
  while (rig.clock.NowNs() < stalled_at + 3 * kS) {
    if (rig.driver.Poll(&scan, 50 * kMs) == tmini::PollStatus::kRestarted) {
      restarted_at = rig.clock.NowNs();
      break;
    }
  }
  ASSERT_GE(restarted_at, 0);
  EXPECT_GE(restarted_at - stalled_at, 1 * kS - 100 * kMs);
  EXPECT_LE(restarted_at - stalled_at, 1 * kS + 200 * kMs);
  EXPECT_EQ(rig.driver.counters().watchdog_restarts, 1u);
  EXPECT_EQ(rig.model.counters().starts, 2u);
  ASSERT_TRUE(rig.NextScan(&scan));  // scans again
  EXPECT_EQ(scan.beams.size(), 400u);
}

TEST(TminiDriverSimTest, DisconnectReopensWithBackoffAndScansAgain) {
  Rig rig;
  ASSERT_EQ(rig.driver.BringUp().status, tmini::BringUpStatus::kOk);
  core::LaserScan scan;
  ASSERT_TRUE(rig.NextScan(&scan));
  rig.link.Disconnect();
  EXPECT_EQ(rig.driver.Poll(&scan, 50 * kMs), tmini::PollStatus::kDisconnected);
  // Unplugged for 3 s: the driver keeps trying, further and further apart.
  const int64_t unplugged_at = rig.clock.NowNs();
  int polls = 0;
  while (rig.clock.NowNs() < unplugged_at + 3 * kS) {
    EXPECT_EQ(rig.driver.Poll(&scan, 50 * kMs), tmini::PollStatus::kDisconnected);
    ++polls;
  }
  EXPECT_EQ(rig.driver.counters().reopens, 0u);
  EXPECT_GT(polls, 5);
  rig.link.Reconnect();
  bool reconnected = false;
  const int64_t plugged_at = rig.clock.NowNs();
  while (rig.clock.NowNs() < plugged_at + 3 * kS && !reconnected) {
    reconnected = rig.driver.Poll(&scan, 50 * kMs) == tmini::PollStatus::kReconnected;
  }
  ASSERT_TRUE(reconnected);
  EXPECT_LE(rig.clock.NowNs() - plugged_at, 2 * kS + 100 * kMs);  // the backoff is capped
  EXPECT_EQ(rig.driver.counters().disconnects, 1u);
  EXPECT_EQ(rig.driver.counters().reopens, 1u);
  ASSERT_TRUE(rig.NextScan(&scan));
  EXPECT_EQ(scan.beams.size(), 400u);
}

TEST(TminiDriverSimTest, CorruptedSplitAndDroppedBytesNeverGiveWrongRanges) {
  sim::TminiProModelOptions mo;
  mo.range_noise_m = 0.0;
  Rig rig(mo);
  ASSERT_EQ(rig.driver.BringUp().status, tmini::BringUpStatus::kOk);
  rig.link.SetCorruptProbability(sim::Direction::kDeviceToHost, 0.002);
  rig.link.SetDropProbability(sim::Direction::kDeviceToHost, 0.0005);
  rig.link.SplitRandomly(sim::Direction::kDeviceToHost, 0.05);
  core::LaserScan scan;
  int scans = 0;
  int wrong = 0;
  int returns_total = 0;
  const int64_t end = rig.clock.NowNs() + 10 * kS;
  while (rig.clock.NowNs() < end) {
    if (rig.driver.Poll(&scan, 50 * kMs) != tmini::PollStatus::kScan) continue;
    ++scans;
    int returns = 0;
    const double f = FractionWithin(rig.world, {3.0, 2.0, 0.4}, scan, 0.0006, &returns);
    wrong += returns - static_cast<int>(std::lround(f * returns));
    returns_total += returns;
  }
  const auto faults = rig.link.fault_counters(sim::Direction::kDeviceToHost);
  EXPECT_GT(faults.corrupted_bytes, 50u);
  EXPECT_GT(rig.driver.counters().checksum_errors, 20u);
  EXPECT_GT(scans, 50);  // most revolutions survive (100 expected)
  EXPECT_EQ(wrong, 0) << "of " << returns_total;
  RecordProperty("scans", scans);
  RecordProperty("returns", returns_total);
  RecordProperty("checksum_errors", static_cast<int>(rig.driver.counters().checksum_errors));
  RecordProperty("corrupted_bytes", static_cast<int>(faults.corrupted_bytes));
}

TEST(TminiDriverSimTest, World2DRayCast) {
  sim::World2D world;
  world.AddBox(0.0, 0.0, 4.0, 2.0);
  auto hit = world.CastRay({1.0, 1.0}, 0.0, 10.0);
  ASSERT_TRUE(hit.has_value());
  EXPECT_NEAR(hit->range, 3.0, 1e-12);
  EXPECT_NEAR(hit->incidence_cos, 1.0, 1e-12);
  hit = world.CastRay({1.0, 1.0}, M_PI / 4.0, 10.0);
  ASSERT_TRUE(hit.has_value());
  EXPECT_NEAR(hit->range, std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(hit->incidence_cos, std::sqrt(0.5), 1e-12);
  EXPECT_FALSE(world.CastRay({1.0, 1.0}, 0.0, 2.5).has_value());  // beyond max range
  EXPECT_FALSE(world.CastRay({10.0, 10.0}, 0.0, 100.0).has_value());
  sim::ConstantVelocityTrajectory2D arc({0.0, 0.0, 0.0}, 1.0, M_PI / 2.0);
  const sim::Pose2D p = arc.PoseAt(kS);  // a quarter circle of radius 2/pi
  EXPECT_NEAR(p.x, 2.0 / M_PI, 1e-9);
  EXPECT_NEAR(p.y, 2.0 / M_PI, 1e-9);
  EXPECT_NEAR(p.theta, M_PI / 2.0, 1e-12);
}

}  // namespace
