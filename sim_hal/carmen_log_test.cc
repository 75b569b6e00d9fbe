#include "sim_hal/carmen_log.h"

#include <bzlib.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "core/internal/shared_data_test_support.h"

namespace sim {
namespace {

constexpr double kPi = std::numbers::pi;

std::string TempPath(const std::string& name) {
  const std::filesystem::path dir = std::filesystem::path(LIMO_TEST_TMP_DIR) / "carmen_log";
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

void WriteFile(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << path;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// Compresses `text` into `path` as one bzip2 stream (libbz2's writing API), or appends a
// further stream when `append`.
void WriteBzip2(const std::string& path, const std::string& text, bool append = false) {
  std::FILE* file = std::fopen(path.c_str(), append ? "ab" : "wb");
  ASSERT_NE(file, nullptr) << path;
  int error = BZ_OK;
  BZFILE* bz = BZ2_bzWriteOpen(&error, file, 9, 0, 0);
  ASSERT_EQ(error, BZ_OK);
  BZ2_bzWrite(&error, bz, const_cast<char*>(text.data()), static_cast<int>(text.size()));
  ASSERT_EQ(error, BZ_OK);
  BZ2_bzWriteClose(&error, bz, 0, nullptr, nullptr);
  ASSERT_EQ(error, BZ_OK);
  std::fclose(file);
}

std::string Readings(int n, double first, double step) {
  std::string out;
  char text[32];
  for (int k = 0; k < n; ++k) {
    std::snprintf(text, sizeof(text), " %.2f", first + step * k);
    out += text;
  }
  return out;
}

std::string FlaserLine(int n, const std::string& readings, const std::string& poses,
                       const std::string& ipc_timestamp) {
  return "FLASER " + std::to_string(n) + readings + " " + poses + " " + ipc_timestamp +
         " nohost 0.5\n";
}

std::string OdomLine(const std::string& fields, const std::string& ipc_timestamp) {
  return "ODOM " + fields + " " + ipc_timestamp + " nohost 0.25\n";
}

struct ReadResult {
  std::vector<CarmenRecord> records;  // laser records keep their scans: tests stay small
  CarmenStatus final_status = CarmenStatus::kOk;
  CarmenLogStats stats;
  std::string error;
};

ReadResult ReadAll(const std::string& path, const CarmenReaderOptions& options = {}) {
  ReadResult result;
  CarmenLogReader reader(options);
  const CarmenStatus open = reader.Open(path);
  if (open != CarmenStatus::kOk) {
    result.final_status = open;
    result.error = std::string(reader.error_message());
    return result;
  }
  auto record = std::make_unique<CarmenRecord>();
  CarmenStatus status;
  while ((status = reader.Next(record.get())) == CarmenStatus::kOk) {
    result.records.push_back(*record);
  }
  result.final_status = status;
  result.stats = reader.stats();
  result.error = std::string(reader.error_message());
  return result;
}

ReadResult ReadText(const std::string& name, const std::string& text,
                    const CarmenReaderOptions& options = {}) {
  const std::string path = TempPath(name);
  WriteFile(path, text);
  return ReadAll(path, options);
}

TEST(CarmenLogTest, Flaser180BeamsSpanHalfCircleFromMinus90) {
  const std::string line =
      FlaserLine(180, Readings(180, 1.0, 0.01), "1.5 -2.0 0.3 1.5 -2.0 0.3", "976052857.337284");
  const ReadResult r = ReadText("flaser180.clf", line);
  ASSERT_EQ(r.final_status, CarmenStatus::kEndOfLog) << r.error;
  ASSERT_EQ(r.records.size(), 1u);
  const CarmenRecord& rec = r.records[0];
  ASSERT_EQ(rec.type, CarmenRecordType::kLaser);
  EXPECT_EQ(rec.laser.format, CarmenLaserFormat::kFlaser);
  const core::LaserScan& scan = rec.laser.scan;
  ASSERT_EQ(scan.beams.size(), 180u);
  EXPECT_NEAR(scan.beams[0].angle_rad, -kPi / 2, 1e-6);
  EXPECT_NEAR(scan.beams[1].angle_rad - scan.beams[0].angle_rad, kPi / 180, 1e-6);
  EXPECT_NEAR(scan.beams[90].angle_rad, 0.0, 1e-6);
  EXPECT_NEAR(scan.beams[179].angle_rad, kPi / 2 - kPi / 180, 1e-6);
  EXPECT_FLOAT_EQ(scan.beams[0].range_m, 1.00f);
  EXPECT_FLOAT_EQ(scan.beams[179].range_m, 2.79f);
  EXPECT_EQ(scan.label_time_s, 976052857.337284);
  EXPECT_EQ(rec.label_time_s, 976052857.337284);
  EXPECT_EQ(scan.sequence, 0u);
  EXPECT_EQ(rec.time_ns, 0);
  EXPECT_EQ(rec.line_number, 1u);
  EXPECT_DOUBLE_EQ(rec.laser.laser_pose.x, 1.5);
  EXPECT_DOUBLE_EQ(rec.laser.robot_pose.y, -2.0);
  EXPECT_NEAR(rec.laser.laser_offset.x, 0.0, 1e-12);
  EXPECT_NEAR(rec.laser.laser_offset.theta, 0.0, 1e-12);
}

TEST(CarmenLogTest, Flaser361BeamsHaveOneAtEachEnd) {
  const std::string line =
      FlaserLine(361, Readings(361, 0.5, 0.01), "0 0 0 0 0 0", "1134864630.116000");
  const ReadResult r = ReadText("flaser361.clf", line);
  ASSERT_EQ(r.records.size(), 1u) << r.error;
  const core::LaserScan& scan = r.records[0].laser.scan;
  ASSERT_EQ(scan.beams.size(), 361u);
  EXPECT_NEAR(scan.beams[0].angle_rad, -kPi / 2, 1e-6);
  EXPECT_NEAR(scan.beams[1].angle_rad - scan.beams[0].angle_rad, kPi / 360, 1e-6);
  EXPECT_NEAR(scan.beams[180].angle_rad, 0.0, 1e-6);
  EXPECT_NEAR(scan.beams[360].angle_rad, kPi / 2, 1e-6);
  EXPECT_FLOAT_EQ(scan.beams[360].range_m, 4.10f);
}

TEST(CarmenLogTest, FlaserOffsetIsLaserPoseInOdometryFrame) {
  // Odometry pose (1, 2, 90 deg); the laser sits 0.1 m ahead and 0.05 m left, turned 0.2 rad:
  // in the world it is at (1 - 0.05, 2 + 0.1) with heading pi/2 + 0.2.
  const std::string poses = "0.950000 2.100000 1.770796 1.000000 2.000000 1.570796";
  const ReadResult r = ReadText("flaser_offset.clf", FlaserLine(4, " 1 2 3 4", poses, "10.000000"));
  ASSERT_EQ(r.records.size(), 1u) << r.error;
  const Pose2D& offset = r.records[0].laser.laser_offset;
  EXPECT_NEAR(offset.x, 0.1, 1e-6);
  EXPECT_NEAR(offset.y, 0.05, 1e-6);
  EXPECT_NEAR(offset.theta, 0.2, 1e-6);
  // Four beams (even): 45 degrees apart from -90.
  EXPECT_NEAR(r.records[0].laser.scan.beams[3].angle_rad, -kPi / 2 + 3 * kPi / 4, 1e-6);
}

TEST(CarmenLogTest, RobotLaser1UsesStartAngleResolutionAndOffset) {
  // 5 readings from -1.0 rad in 0.5 rad steps, max_range 30; two remissions; laser at
  // (2.22, 1, 0) on a robot at (2, 1, 0): 0.22 m ahead.
  const std::string line =
      "ROBOTLASER1 0 -1.000000 2.000000 0.500000 30.000000 0.010000 0 5 1.5 30.0 29.99 "
      "31.0 2.5 2 0.1 0.2 2.220000 1.000000 0.000000 2.000000 1.000000 0.000000 0.35 -0.05 "
      "0.1 0.2 0.3 1232658641.501290 zoidberg2 163.284797\n";
  const ReadResult r = ReadText("robotlaser1.clf", line);
  ASSERT_EQ(r.final_status, CarmenStatus::kEndOfLog) << r.error;
  ASSERT_EQ(r.records.size(), 1u) << FormatCarmenLogStats(r.stats);
  const CarmenLaserRecord& laser = r.records[0].laser;
  EXPECT_EQ(laser.format, CarmenLaserFormat::kRobotLaser1);
  ASSERT_EQ(laser.scan.beams.size(), 5u);
  for (int k = 0; k < 5; ++k) {
    EXPECT_NEAR(laser.scan.beams[k].angle_rad, -1.0 + 0.5 * k, 1e-6) << k;
  }
  EXPECT_FLOAT_EQ(laser.scan.beams[0].range_m, 1.5f);
  EXPECT_EQ(laser.scan.beams[1].range_m, 0.0f);  // == max_range: no return
  EXPECT_FLOAT_EQ(laser.scan.beams[2].range_m, 29.99f);
  EXPECT_EQ(laser.scan.beams[3].range_m, 0.0f);  // above max_range
  EXPECT_EQ(laser.no_return_beams, 2u);
  EXPECT_DOUBLE_EQ(laser.max_range_m, 30.0);
  EXPECT_NEAR(laser.laser_offset.x, 0.22, 1e-9);
  EXPECT_NEAR(laser.laser_offset.y, 0.0, 1e-9);
  EXPECT_DOUBLE_EQ(laser.linear_velocity_mps, 0.35);
  EXPECT_DOUBLE_EQ(laser.angular_velocity_radps, -0.05);
  EXPECT_EQ(r.records[0].label_time_s, 1232658641.501290);
  EXPECT_EQ(r.stats.robotlaser1_lines, 1u);
}

TEST(CarmenLogTest, NoReturnRulesAndOptions) {
  const std::string flaser =
      FlaserLine(6, " 81.83 80.00 79.99 50.00 50.01 0.00", "0 0 0 0 0 0", "1.0");
  const std::string robotlaser =
      "ROBOTLASER1 0 -1.5 3.0 1.0 0 0.01 0 3 50.000 81.91 12.5 0 0 0 0 0 0 0 0 0 0 0 0 "
      "2.0 host 0\n";
  const std::string text = flaser + robotlaser;
  {
    const ReadResult r = ReadText("no_return.clf", text);
    ASSERT_EQ(r.records.size(), 2u) << FormatCarmenLogStats(r.stats);
    const auto& f = r.records[0].laser.scan.beams;
    EXPECT_EQ(f[0].range_m, 0.0f);  // >= 80
    EXPECT_EQ(f[1].range_m, 0.0f);  // == 80
    EXPECT_FLOAT_EQ(f[2].range_m, 79.99f);
    EXPECT_EQ(f[3].range_m, 0.0f);  // FLASER saturation at exactly 50
    EXPECT_FLOAT_EQ(f[4].range_m, 50.01f);
    EXPECT_EQ(f[5].range_m, 0.0f);  // 0 stays a no-return
    EXPECT_EQ(r.records[0].laser.no_return_beams, 4u);
    // ROBOTLASER1 without a max range (0): 50.000 is a real reading; 81.91 is >= 80.
    const auto& b = r.records[1].laser.scan.beams;
    EXPECT_FLOAT_EQ(b[0].range_m, 50.0f);
    EXPECT_EQ(b[1].range_m, 0.0f);
    EXPECT_FLOAT_EQ(b[2].range_m, 12.5f);
    EXPECT_EQ(r.stats.no_return_beams, 5u);
  }
  {
    CarmenReaderOptions options;
    options.no_return_at_or_above_m = 100.0;
    options.flaser_saturation_m = 0.0;
    const ReadResult r = ReadText("no_return_options.clf", text, options);
    ASSERT_EQ(r.records.size(), 2u);
    const auto& f = r.records[0].laser.scan.beams;
    EXPECT_FLOAT_EQ(f[0].range_m, 81.83f);
    EXPECT_FLOAT_EQ(f[1].range_m, 80.0f);
    EXPECT_FLOAT_EQ(f[3].range_m, 50.0f);
    EXPECT_FLOAT_EQ(r.records[1].laser.scan.beams[1].range_m, 81.91f);
  }
}

TEST(CarmenLogTest, MaxRangeRuleCanBeTurnedOff) {
  const std::string line =
      "ROBOTLASER1 0 -1.5 3.0 1.0 30.0 0.01 0 2 30.5 10.0 0 0 0 0 0 0 0 0 0 0 0 0 2.0 h 0\n";
  CarmenReaderOptions options;
  options.max_range_is_no_return = false;
  const ReadResult on = ReadText("max_range_on.clf", line);
  const ReadResult off = ReadText("max_range_off.clf", line, options);
  ASSERT_EQ(on.records.size(), 1u);
  ASSERT_EQ(off.records.size(), 1u);
  EXPECT_EQ(on.records[0].laser.scan.beams[0].range_m, 0.0f);
  EXPECT_FLOAT_EQ(off.records[0].laser.scan.beams[0].range_m, 30.5f);
}

TEST(CarmenLogTest, BadOptionsAreRefusedByName) {
  CarmenReaderOptions options;
  options.no_return_at_or_above_m = -1.0;
  const ReadResult r = ReadText("bad_options.clf", OdomLine("0 0 0 0 0 0", "1.0"), options);
  EXPECT_EQ(r.final_status, CarmenStatus::kBadOptions);
  EXPECT_NE(r.error.find("no_return_at_or_above_m"), std::string::npos) << r.error;
  options = {};
  options.flaser_saturation_m = std::nan("");
  const ReadResult s = ReadText("bad_options2.clf", OdomLine("0 0 0 0 0 0", "1.0"), options);
  EXPECT_EQ(s.final_status, CarmenStatus::kBadOptions);
  EXPECT_NE(s.error.find("flaser_saturation_m"), std::string::npos) << s.error;
}

TEST(CarmenLogTest, OdometryFields) {
  const ReadResult r =
      ReadText("odom.clf", OdomLine("1.25 -0.5 3.0 0.4 -0.2 0.01", "976052857.337916"));
  ASSERT_EQ(r.records.size(), 1u) << r.error;
  const CarmenRecord& rec = r.records[0];
  ASSERT_EQ(rec.type, CarmenRecordType::kOdometry);
  EXPECT_DOUBLE_EQ(rec.odometry.x_m, 1.25);
  EXPECT_DOUBLE_EQ(rec.odometry.y_m, -0.5);
  EXPECT_DOUBLE_EQ(rec.odometry.heading_rad, 3.0);
  EXPECT_DOUBLE_EQ(rec.odometry.linear_velocity_mps, 0.4);
  EXPECT_DOUBLE_EQ(rec.odometry.angular_velocity_radps, -0.2);
  EXPECT_EQ(rec.odometry.lateral_velocity_mps, 0.0);
  EXPECT_EQ(rec.odometry.time_ns, 0);
  EXPECT_EQ(rec.label_time_s, 976052857.337916);
  EXPECT_EQ(r.stats.odom_lines, 1u);
}

TEST(CarmenLogTest, TimeIsMonotonicFromTheFirstRecordAndBackwardStepsAreCounted) {
  const std::string poses = "0 0 0 0 0 0";
  const std::string text = OdomLine("0 0 0 0 0 0", "976052857.000000") +       // t = 0
                           FlaserLine(2, " 1 2", poses, "976052857.200000") +  // 0.2 s
                           FlaserLine(2, " 1 2", poses, "976052856.950000") +  // back 0.25
                           OdomLine("0 0 0 0 0 0", "976052857.150000") +       // behind
                           FlaserLine(2, " 1 2", poses, "976052857.300001") +  // 0.300001
                           OdomLine("0 0 0 0 0 0", "976052857.300001");
  const ReadResult r = ReadText("monotonic.clf", text);
  ASSERT_EQ(r.records.size(), 6u) << r.error;
  const int64_t expected_ns[] = {0,           200'000'000, 200'000'000,
                                 200'000'000, 300'001'000, 300'001'000};
  for (std::size_t i = 0; i < 6; ++i) EXPECT_EQ(r.records[i].time_ns, expected_ns[i]) << i;
  // Labels keep the original time stamps; beams carry the record's time.
  EXPECT_EQ(r.records[2].label_time_s, 976052856.95);
  EXPECT_EQ(r.records[2].laser.scan.beams[1].time_ns, 200'000'000);
  EXPECT_EQ(r.records[2].laser.scan.start_time_ns, 200'000'000);
  EXPECT_EQ(r.records[4].laser.scan.sequence, 2u);
  EXPECT_EQ(r.stats.laser_backward_steps, 1u);
  EXPECT_NEAR(r.stats.laser_max_backward_s, 0.25, 1e-9);
  EXPECT_EQ(r.stats.odom_backward_steps, 0u);
  EXPECT_EQ(r.stats.records_behind_clock, 2u);  // the 56.95 laser and the 57.15 odom
  EXPECT_NEAR(r.stats.max_behind_clock_s, 0.25, 1e-9);
  EXPECT_EQ(r.stats.first_timestamp_s, 976052857.0);
  EXPECT_EQ(r.stats.last_timestamp_s, 976052857.300001);
  EXPECT_EQ(r.stats.max_timestamp_s, 976052857.300001);
}

TEST(CarmenLogTest, OtherTypesCommentsAndBlankLinesAreSkippedAndCounted) {
  const std::string text =
      "# message_name [message contents] ipc_timestamp ipc_hostname logger_timestamp\n"
      "PARAM robot_frontlaser_offset 0.0 nohost 0\n"
      "\n"
      "SYNC tag 1.0 nohost 0\n"
      "PARAM robot_rearlaser_offset 0.0 nohost 0\n"
      "TRUEPOS 0 0 0 0 0 0 1.0 nohost 0\n"
      "RLASER 2 1 2 0 0 0 0 0 0 1.0 nohost 0\n" +
      OdomLine("0 0 0 0 0 0", "1.0") + "   \t\r\n";
  const ReadResult r = ReadText("skipped.clf", text);
  ASSERT_EQ(r.records.size(), 1u);
  EXPECT_EQ(r.records[0].line_number, 8u);
  EXPECT_EQ(r.stats.lines, 9u);
  EXPECT_EQ(r.stats.comment_or_blank_lines, 3u);
  EXPECT_EQ(r.stats.skipped_lines, 5u);
  EXPECT_EQ(r.stats.malformed_lines, 0u);
  ASSERT_EQ(r.stats.skipped_by_type.size(), 4u);
  EXPECT_STREQ(r.stats.skipped_by_type[0].name.data(), "PARAM");
  EXPECT_EQ(r.stats.skipped_by_type[0].count, 2u);
  EXPECT_STREQ(r.stats.skipped_by_type[3].name.data(), "RLASER");
  EXPECT_NE(FormatCarmenLogStats(r.stats).find("PARAM 2"), std::string::npos);
}

TEST(CarmenLogTest, ManySkippedTypesOverflowTheTableIntoACounter) {
  std::string text;
  for (int i = 0; i < 20; ++i) text += "TYPE" + std::to_string(i) + " 1 2 3\n";
  const ReadResult r = ReadText("many_types.clf", text);
  EXPECT_EQ(r.stats.skipped_lines, 20u);
  EXPECT_EQ(r.stats.skipped_by_type.size(), CarmenLogStats::kMaxSkippedTypes);
  EXPECT_EQ(r.stats.skipped_untabled, 20u - CarmenLogStats::kMaxSkippedTypes);
}

TEST(CarmenLogTest, MalformedLinesAreSkippedCountedAndLocated) {
  const std::string poses = "0 0 0 0 0 0";
  const std::string good = FlaserLine(3, " 1 2 3", poses, "5.0");
  std::string too_many_beams =
      "FLASER 5000" + Readings(5000, 1.0, 0.0) + " " + poses + " 6.0 nohost 0\n";
  const std::string text = good +                                     // 1
                           FlaserLine(3, " 1 2", poses, "5.1") +      // 2: one reading short
                           FlaserLine(3, " 1 x 3", poses, "5.2") +    // 3: not a number
                           too_many_beams +                           // 4
                           FlaserLine(3, " 1 nan 3", poses, "5.3") +  // 5: NaN
                           OdomLine("0 0 0 0 0", "5.4") +             // 6: ODOM one short
                           FlaserLine(3, " 1 2 3 4", poses, "5.5") +  // 7: one reading extra
                           FlaserLine(-3, " 1 2 3", poses, "5.6") +   // 8: negative n
                           FlaserLine(3, " 1 -2 3", poses, "5.7") +   // 9: negative range
                           "FLASER 3 1 2 3 0 0 0 0 0 0 5.8\n" +       // 10: truncated tail
                           "\x01\x02garbage 1 2\n" +                  // 11: no message name
                           FlaserLine(3, " 1 2 3", poses, "1e300") +  // 12: time out of range
                           FlaserLine(3, " 1 2 3", "0 0 0 0 0 inf", "5.9") +  // 13: infinite pose
                           OdomLine("1 2 3 4 5 6", "6.0");                    // 14: good
  const ReadResult r = ReadText("malformed.clf", text);
  ASSERT_EQ(r.final_status, CarmenStatus::kEndOfLog) << r.error;
  ASSERT_EQ(r.records.size(), 2u) << FormatCarmenLogStats(r.stats);
  EXPECT_EQ(r.records[0].line_number, 1u);
  EXPECT_EQ(r.records[1].line_number, 14u);
  EXPECT_EQ(r.records[1].time_ns, 1'000'000'000);
  EXPECT_EQ(r.stats.lines, 14u);
  EXPECT_EQ(r.stats.malformed_lines, 12u);
  EXPECT_EQ(r.stats.laser_lines, 1u);
  EXPECT_EQ(r.stats.odom_lines, 1u);
  ASSERT_EQ(r.stats.first_malformed.size(), CarmenLogStats::kMaxKeptMalformed);
  const std::pair<uint64_t, CarmenMalformedReason> expected[] = {
      {2, CarmenMalformedReason::kTooFewFields},
      {3, CarmenMalformedReason::kNotANumber},
      {4, CarmenMalformedReason::kTooManyBeams},
      {5, CarmenMalformedReason::kNonFinite},
      {6, CarmenMalformedReason::kTooFewFields}};
  for (std::size_t i = 0; i < CarmenLogStats::kMaxKeptMalformed; ++i) {
    EXPECT_EQ(r.stats.first_malformed[i].line_number, expected[i].first) << i;
    EXPECT_EQ(r.stats.first_malformed[i].reason, expected[i].second) << i;
  }
  const std::string summary = FormatCarmenLogStats(r.stats);
  EXPECT_NE(summary.find("12 malformed"), std::string::npos) << summary;
  EXPECT_NE(summary.find("line 3 not a number"), std::string::npos) << summary;
}

TEST(CarmenLogTest, EachMalformedReasonIsNamed) {
  struct Case {
    std::string line;
    CarmenMalformedReason reason;
  };
  const std::string poses = "0 0 0 0 0 0";
  const Case cases[] = {
      {FlaserLine(3, " 1 2 3 4", poses, "5.5"), CarmenMalformedReason::kTooManyFields},
      {FlaserLine(-3, " 1 2 3", poses, "5.6"), CarmenMalformedReason::kBadBeamCount},
      {"FLASER 2.5 1 2 0 0 0 0 0 0 1 h 0\n", CarmenMalformedReason::kBadBeamCount},
      {"FLASER 0 0 0 0 0 0 0 1 h 0\n", CarmenMalformedReason::kBadBeamCount},
      {FlaserLine(3, " 1 -2 3", poses, "5.7"), CarmenMalformedReason::kNegativeRange},
      {"9LASER 1 2\n", CarmenMalformedReason::kBadMessageName},
      {FlaserLine(3, " 1 2 3", poses, "-5e9"), CarmenMalformedReason::kTimestampOutOfRange},
      {"ODOM 0 0 0 0 0 0 1.0 host 0 extra\n", CarmenMalformedReason::kTooManyFields},
      {"ROBOTLASER1 0 -1.5 3.0 1.0 30.0 0.01 0 2 1 2 3000 0 0 0 0 0 0 0 0 0 0 0 1 h 0\n",
       CarmenMalformedReason::kTooManyBeams},
  };
  for (const Case& c : cases) {
    const ReadResult r = ReadText("reason.clf", c.line);
    EXPECT_TRUE(r.records.empty()) << c.line;
    ASSERT_EQ(r.stats.malformed_lines, 1u) << c.line;
    EXPECT_EQ(r.stats.first_malformed[0].reason, c.reason)
        << c.line << " -> " << CarmenMalformedReasonName(r.stats.first_malformed[0].reason);
  }
}

TEST(CarmenLogTest, OverLongLineIsSkippedAndTheNextLineRead) {
  std::string text = "PARAM x";
  text.append(CarmenLogReader::kMaxLineBytes + 10, '7');
  text += '\n';
  text += OdomLine("0 0 0 0 0 0", "1.0");
  const ReadResult r = ReadText("long_line.clf", text);
  ASSERT_EQ(r.records.size(), 1u) << FormatCarmenLogStats(r.stats);
  EXPECT_EQ(r.records[0].line_number, 2u);
  EXPECT_EQ(r.stats.malformed_lines, 1u);
  EXPECT_EQ(r.stats.first_malformed[0].reason, CarmenMalformedReason::kLineTooLong);
  EXPECT_EQ(r.stats.lines, 2u);
}

TEST(CarmenLogTest, LineOfExactlyTheLimitIsAcceptedOneMoreIsNot) {
  const std::string head = "PARAM x ";
  std::string at_limit = head + std::string(CarmenLogReader::kMaxLineBytes - head.size(), '7');
  ASSERT_EQ(at_limit.size(), CarmenLogReader::kMaxLineBytes);
  std::string text = at_limit + "\n" + at_limit + "7\n";
  text += OdomLine("0 0 0 0 0 0", "1.0");
  const ReadResult r = ReadText("limit_line.clf", text);
  ASSERT_EQ(r.records.size(), 1u);
  EXPECT_EQ(r.stats.skipped_lines, 1u);
  EXPECT_EQ(r.stats.malformed_lines, 1u);
  EXPECT_EQ(r.stats.first_malformed[0].line_number, 2u);
  EXPECT_EQ(r.records[0].line_number, 3u);
}

TEST(CarmenLogTest, LinesAcrossBufferRefillsAreReadWhole) {
  // About 2.5 MB of lines of random lengths (runs of spaces inside), so that many lines
  // straddle the reader's buffer boundaries, plain and compressed.
  std::mt19937 random(3);
  std::string text;
  const int kLines = 2500;
  for (int i = 0; i < kLines; ++i) {
    text += "ODOM " + std::to_string(i) + std::string(random() % 2000 + 1, ' ') + "0 0 0 0 0 " +
            std::to_string(i) + ".5 nohost 0\n";
  }
  ASSERT_GT(text.size(), 2'000'000u);
  const std::string plain_path = TempPath("refills.clf");
  const std::string bz_path = TempPath("refills.clf.bz2");
  WriteFile(plain_path, text);
  WriteBzip2(bz_path, text);
  for (const std::string& path : {plain_path, bz_path}) {
    // Checked on the fly: a vector of 2500 records would hold 2500 scan buffers.
    CarmenLogReader reader;
    ASSERT_EQ(reader.Open(path), CarmenStatus::kOk);
    auto rec = std::make_unique<CarmenRecord>();
    int count = 0;
    std::size_t wrong = 0;
    CarmenStatus status;
    while ((status = reader.Next(rec.get())) == CarmenStatus::kOk) {
      if (rec->odometry.x_m != count || rec->label_time_s != count + 0.5 ||
          rec->line_number != static_cast<uint64_t>(count + 1)) {
        ++wrong;
      }
      ++count;
    }
    EXPECT_EQ(status, CarmenStatus::kEndOfLog) << reader.error_message();
    EXPECT_EQ(count, kLines) << FormatCarmenLogStats(reader.stats());
    EXPECT_EQ(wrong, 0u);
    EXPECT_EQ(reader.stats().bytes, text.size());
  }
}

TEST(CarmenLogTest, LastLineWithoutNewlineAndCrlfLinesAreRead) {
  const std::string text = "ODOM 0 0 0 0 0 0 1.0 nohost 0\r\nODOM 1 0 0 0 0 0 2.0 nohost 0";
  const ReadResult r = ReadText("crlf.clf", text);
  ASSERT_EQ(r.records.size(), 2u) << FormatCarmenLogStats(r.stats);
  EXPECT_DOUBLE_EQ(r.records[1].odometry.x_m, 1.0);
  EXPECT_EQ(r.records[1].time_ns, 1'000'000'000);
}

std::string SampleLog() {
  std::string text = "# a CARMEN log\nPARAM robot_frontlaser_offset 0.0 nohost 0\n";
  for (int i = 0; i < 200; ++i) {
    char stamp[32];
    std::snprintf(stamp, sizeof(stamp), "%.6f", 976052857.0 + 0.1 * i);
    text += OdomLine(std::to_string(0.01 * i) + " 0 0 0.1 0 0", stamp);
    text += FlaserLine(180, Readings(180, 1.0 + 0.001 * i, 0.02), "0.1 0.2 0.3 0.1 0.2 0.3", stamp);
  }
  return text;
}

void ExpectSameRecords(const ReadResult& a, const ReadResult& b) {
  ASSERT_EQ(a.records.size(), b.records.size());
  for (std::size_t i = 0; i < a.records.size(); ++i) {
    const CarmenRecord& x = a.records[i];
    const CarmenRecord& y = b.records[i];
    ASSERT_EQ(x.type, y.type) << i;
    EXPECT_EQ(x.time_ns, y.time_ns) << i;
    EXPECT_EQ(x.label_time_s, y.label_time_s) << i;
    EXPECT_EQ(x.line_number, y.line_number) << i;
    if (x.type == CarmenRecordType::kOdometry) {
      EXPECT_EQ(x.odometry.x_m, y.odometry.x_m) << i;
      continue;
    }
    ASSERT_EQ(x.laser.scan.beams.size(), y.laser.scan.beams.size()) << i;
    for (std::size_t k = 0; k < x.laser.scan.beams.size(); ++k) {
      EXPECT_EQ(x.laser.scan.beams[k].range_m, y.laser.scan.beams[k].range_m);
      EXPECT_EQ(x.laser.scan.beams[k].angle_rad, y.laser.scan.beams[k].angle_rad);
    }
  }
}

TEST(CarmenLogTest, Bzip2IsDetectedByMagicNotName) {
  const std::string text = SampleLog();
  // Plain text under a .bz2 name, bzip2 under a .clf name.
  const std::string plain_path = TempPath("plain_named.clf.bz2");
  const std::string bz_path = TempPath("compressed_named.clf");
  WriteFile(plain_path, text);
  WriteBzip2(bz_path, text);
  ASSERT_LT(ReadFile(bz_path).size(), text.size() / 2);  // really compressed
  const ReadResult plain = ReadAll(plain_path);
  const ReadResult bz = ReadAll(bz_path);
  ASSERT_EQ(plain.final_status, CarmenStatus::kEndOfLog) << plain.error;
  ASSERT_EQ(bz.final_status, CarmenStatus::kEndOfLog) << bz.error;
  ASSERT_EQ(plain.records.size(), 400u);
  ExpectSameRecords(plain, bz);
  EXPECT_EQ(bz.stats.bytes, text.size());
  EXPECT_EQ(plain.stats.bytes, text.size());
  EXPECT_EQ(bz.stats.lines, 402u);
  EXPECT_EQ(bz.records.back().time_ns, 19'900'000'000);

  CarmenLogReader reader;
  ASSERT_EQ(reader.Open(bz_path), CarmenStatus::kOk);
  EXPECT_TRUE(reader.compressed());
  ASSERT_EQ(reader.Open(plain_path), CarmenStatus::kOk);
  EXPECT_FALSE(reader.compressed());
}

TEST(CarmenLogTest, ConcatenatedBzip2StreamsAreReadToTheEnd) {
  const std::string text = SampleLog();
  const std::string path = TempPath("two_streams.clf.bz2");
  const std::size_t half = text.find('\n', text.size() / 2) + 1;
  WriteBzip2(path, text.substr(0, half));
  WriteBzip2(path, text.substr(half), /*append=*/true);
  const ReadResult two = ReadAll(path);
  ASSERT_EQ(two.final_status, CarmenStatus::kEndOfLog) << two.error;
  const ReadResult plain = ReadText("two_streams_plain.clf", text);
  ExpectSameRecords(plain, two);
  EXPECT_EQ(two.stats.bytes, text.size());
}

TEST(CarmenLogTest, TruncatedBzip2EndsWithAClearError) {
  const std::string full_path = TempPath("full.clf.bz2");
  WriteBzip2(full_path, SampleLog());
  const std::string compressed = ReadFile(full_path);
  for (const std::size_t keep : {compressed.size() - 1, compressed.size() / 2, std::size_t{20}}) {
    const std::string path = TempPath("truncated.clf.bz2");
    WriteFile(path, compressed.substr(0, keep));
    CarmenLogReader reader;
    ASSERT_EQ(reader.Open(path), CarmenStatus::kOk);
    auto record = std::make_unique<CarmenRecord>();
    CarmenStatus status;
    int records = 0;
    while ((status = reader.Next(record.get())) == CarmenStatus::kOk) ++records;
    EXPECT_EQ(status, CarmenStatus::kTruncatedBzip2) << keep << ": " << reader.error_message();
    EXPECT_NE(reader.error_message().find("truncated"), std::string::npos);
    EXPECT_NE(reader.error_message().find(path), std::string::npos);
    // One bzip2 block: cut inside it, nothing of it can be decoded.
    if (keep <= compressed.size() / 2) {
      EXPECT_EQ(records, 0) << keep;
    }
    EXPECT_EQ(reader.Next(record.get()), status);  // sticky
  }
}

TEST(CarmenLogTest, CorruptBzip2IsAnErrorNotACrash) {
  const std::string path = TempPath("corrupt_src.clf.bz2");
  WriteBzip2(path, SampleLog());
  const std::string good = ReadFile(path);
  // The first block's stored CRC ("BZh9", the 6-byte block magic, then the CRC): the block
  // decodes but fails its check.
  std::string bytes = good;
  bytes[11] ^= 0x01;
  const std::string corrupt = TempPath("corrupt.clf.bz2");
  WriteFile(corrupt, bytes);
  const ReadResult r = ReadAll(corrupt);
  EXPECT_EQ(r.final_status, CarmenStatus::kCorruptBzip2) << r.error;
  EXPECT_NE(r.error.find("corrupt"), std::string::npos) << r.error;

  // Bytes flipped inside the Huffman data: the decoder may see bad data or run past the
  // end of the input looking for the block's end; either way an error, never a clean end.
  std::mt19937 random(7);
  for (int trial = 0; trial < 20; ++trial) {
    bytes = good;
    for (int i = 0; i < 3; ++i) bytes[20 + random() % (bytes.size() - 40)] ^= 0x5a;
    WriteFile(corrupt, bytes);
    const ReadResult f = ReadAll(corrupt);
    EXPECT_TRUE(f.final_status == CarmenStatus::kCorruptBzip2 ||
                f.final_status == CarmenStatus::kTruncatedBzip2)
        << trial << ": " << CarmenStatusName(f.final_status) << " " << f.error;
  }

  // The magic followed by no bzip2 at all.
  const ReadResult fake = ReadText("fake.clf.bz2", "BZh this is not bzip2\n");
  EXPECT_EQ(fake.final_status, CarmenStatus::kCorruptBzip2) << fake.error;
  EXPECT_NE(fake.error.find("not bzip2"), std::string::npos) << fake.error;

  // A valid stream followed by garbage.
  const std::string trailing = TempPath("trailing.clf.bz2");
  WriteBzip2(trailing, OdomLine("0 0 0 0 0 0", "1.0"));
  WriteFile(trailing, ReadFile(trailing) + "garbage after the stream");
  const ReadResult t = ReadAll(trailing);
  EXPECT_EQ(t.records.size(), 1u);
  EXPECT_EQ(t.final_status, CarmenStatus::kCorruptBzip2) << t.error;
  EXPECT_NE(t.error.find("after bzip2 stream 1"), std::string::npos) << t.error;
}

TEST(CarmenLogTest, RandomGarbageIsCountedNeverACrash) {
  std::mt19937 random(42);
  std::string bytes(1 << 20, '\0');
  for (char& c : bytes) c = static_cast<char>(random() & 0xff);
  const ReadResult r = ReadText("garbage.bin", bytes);
  EXPECT_EQ(r.final_status, CarmenStatus::kEndOfLog) << r.error;
  EXPECT_TRUE(r.records.empty());
  const std::size_t newlines =
      static_cast<std::size_t>(std::count(bytes.begin(), bytes.end(), '\n'));
  EXPECT_EQ(r.stats.lines, newlines + (bytes.back() == '\n' ? 0 : 1));
  EXPECT_GT(r.stats.malformed_lines, r.stats.lines / 2);
  EXPECT_EQ(r.stats.bytes, bytes.size());

  // Garbage lines of plausible names and numbers mixed with good lines.
  std::string mixed;
  const char* pieces[] = {"FLASER", "ODOM", "ROBOTLASER1", "3",   "1.5", "nan",
                          "-",      "x",    "1e999",       "180", "\t",  "#"};
  for (int line = 0; line < 2000; ++line) {
    const int fields = static_cast<int>(random() % 30);
    for (int f = 0; f < fields; ++f) mixed += std::string(pieces[random() % 12]) + " ";
    mixed += "\n";
    if (line % 100 == 0) mixed += OdomLine("0 0 0 0 0 0", std::to_string(line) + ".0");
  }
  const ReadResult m = ReadText("mixed_garbage.clf", mixed);
  EXPECT_EQ(m.final_status, CarmenStatus::kEndOfLog);
  EXPECT_GE(m.stats.odom_lines, 20u);
  EXPECT_EQ(m.stats.lines, m.stats.comment_or_blank_lines + m.stats.skipped_lines +
                               m.stats.malformed_lines + m.stats.laser_lines + m.stats.odom_lines);
}

TEST(CarmenLogTest, EmptyFileEndsAtOnce) {
  const ReadResult r = ReadText("empty.clf", "");
  EXPECT_EQ(r.final_status, CarmenStatus::kEndOfLog) << r.error;
  EXPECT_TRUE(r.records.empty());
  EXPECT_EQ(r.stats.lines, 0u);
  EXPECT_FALSE(r.stats.has_records);
  // Shorter than the magic.
  const ReadResult two = ReadText("two_bytes.clf", "BZ");
  EXPECT_EQ(two.final_status, CarmenStatus::kEndOfLog);
  EXPECT_EQ(two.stats.malformed_lines, 0u);
  EXPECT_EQ(two.stats.skipped_lines, 1u);
}

TEST(CarmenLogTest, MissingFileAndDirectoryGiveErrorsNamingThePath) {
  const std::string missing = TempPath("no_such_log.clf.bz2");
  std::filesystem::remove(missing);
  const ReadResult r = ReadAll(missing);
  EXPECT_EQ(r.final_status, CarmenStatus::kOpenFailed);
  EXPECT_NE(r.error.find(missing), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("No such file"), std::string::npos) << r.error;

  const std::string dir = TempPath("a_directory");
  std::filesystem::create_directories(dir);
  const ReadResult d = ReadAll(dir);
  EXPECT_EQ(d.final_status, CarmenStatus::kOpenFailed);
  EXPECT_NE(d.error.find("directory"), std::string::npos) << d.error;

  CarmenLogReader reader;
  auto record = std::make_unique<CarmenRecord>();
  EXPECT_EQ(reader.Next(record.get()), CarmenStatus::kNotOpen);
}

// ---- The benchmark logs in ../shared/data (skipped when absent).

std::string DataPath(const std::string& relative) {
  return std::string(LIMO_SHARED_DATA_DIR) + "/" + relative;
}

struct LogSummary {
  CarmenStatus status = CarmenStatus::kOk;
  std::string error;
  CarmenLogStats stats;
  std::vector<double> laser_labels;  // sorted
  std::size_t beams_mismatch = 0;    // laser records whose beam count differs from `beams`
  std::size_t offsets_off = 0;       // laser records whose offset is not `offset_x`, 0, 0
  bool time_monotonic = true;
  int64_t first_time_ns = -1;
  int64_t last_time_ns = 0;
  float last_angle = 0.0f;
};

LogSummary Summarize(const std::string& path, std::size_t beams, double offset_x) {
  LogSummary summary;
  CarmenLogReader reader;
  summary.status = reader.Open(path);
  auto record = std::make_unique<CarmenRecord>();
  int64_t previous = 0;
  while (summary.status == CarmenStatus::kOk &&
         (summary.status = reader.Next(record.get())) == CarmenStatus::kOk) {
    if (summary.first_time_ns < 0) summary.first_time_ns = record->time_ns;
    if (record->time_ns < previous) summary.time_monotonic = false;
    previous = record->time_ns;
    if (record->type != CarmenRecordType::kLaser) continue;
    const CarmenLaserRecord& laser = record->laser;
    summary.laser_labels.push_back(laser.scan.label_time_s);
    if (beams != 0 && laser.scan.beams.size() != beams) ++summary.beams_mismatch;
    // The poses are printed to 1e-6: an offset from two of them is good to about 2e-6.
    if (std::abs(laser.laser_offset.x - offset_x) > 2e-6 || std::abs(laser.laser_offset.y) > 2e-6 ||
        std::abs(laser.laser_offset.theta) > 2e-6) {
      ++summary.offsets_off;
    }
    summary.last_angle = laser.scan.beams.back().angle_rad;
  }
  summary.last_time_ns = previous;
  summary.error = std::string(reader.error_message());
  summary.stats = reader.stats();
  std::sort(summary.laser_labels.begin(), summary.laser_labels.end());
  return summary;
}

// Every relation time stamp (both columns) equals some laser label exactly.
void ExpectRelationsMatchLabels(const std::string& relations_path,
                                const std::vector<double>& labels, std::size_t relations) {
  std::ifstream in(relations_path);
  ASSERT_TRUE(in.good()) << relations_path;
  std::string line;
  std::size_t count = 0;
  std::size_t unmatched = 0;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::string t1;
    std::string t2;
    if (!(fields >> t1 >> t2)) continue;
    ++count;
    for (const std::string& t : {t1, t2}) {
      const double stamp = std::strtod(t.c_str(), nullptr);
      if (!std::binary_search(labels.begin(), labels.end(), stamp)) {
        if (++unmatched <= 3) ADD_FAILURE() << "relation time " << t << " names no scan";
      }
    }
  }
  EXPECT_EQ(count, relations);
  EXPECT_EQ(unmatched, 0u);
}

class CarmenDataTest : public ::testing::Test {
 protected:
  static bool Present(const std::string& relative) {
    return std::filesystem::exists(DataPath(relative));
  }
};

TEST_F(CarmenDataTest, Intel) {
  if (!Present("intel/intel.clf.bz2")) {
    // The recorded logs are not part of the repository (../shared/data beside the checkout).
    LIMO_SKIP_WITHOUT_SHARED_DATA("no " << DataPath("intel/intel.clf.bz2")
                                        << " (LIMO_SHARED_DATA_DIR)");
  }
  const LogSummary s = Summarize(DataPath("intel/intel.clf.bz2"), 180, 0.0);
  ASSERT_EQ(s.status, CarmenStatus::kEndOfLog) << s.error;
  EXPECT_EQ(s.stats.flaser_lines, 13631u);
  EXPECT_EQ(s.stats.laser_lines, 13631u);
  EXPECT_EQ(s.stats.odom_lines, 26915u);
  EXPECT_EQ(s.stats.malformed_lines, 0u) << FormatCarmenLogStats(s.stats);
  EXPECT_EQ(s.stats.skipped_lines, 2u);  // two PARAM lines
  EXPECT_EQ(s.beams_mismatch, 0u);
  EXPECT_EQ(s.offsets_off, 0u);
  // README: laser time stamps go backwards in 631 places, by up to 0.9 s.
  EXPECT_EQ(s.stats.laser_backward_steps, 631u);
  EXPECT_GT(s.stats.laser_max_backward_s, 0.89);
  EXPECT_LT(s.stats.laser_max_backward_s, 0.90);
  EXPECT_EQ(s.stats.odom_backward_steps, 602u);
  EXPECT_EQ(s.stats.records_behind_clock, 2270u + 4024u);  // laser + odom lines
  EXPECT_LT(s.stats.max_behind_clock_s, 0.90);
  EXPECT_EQ(s.stats.no_return_beams, 68313u);  // the 81.83 readings
  EXPECT_EQ(s.stats.first_timestamp_s, 976052857.337284);
  EXPECT_TRUE(s.time_monotonic);
  EXPECT_EQ(s.first_time_ns, 0);
  EXPECT_NEAR(static_cast<double>(s.last_time_ns) * 1e-9, 2691.0, 1.0);  // README: 2691 s
  ExpectRelationsMatchLabels(DataPath("intel/intel.relations"), s.laser_labels, 2984);
}

TEST_F(CarmenDataTest, Aces) {
  if (!Present("aces/aces.clf.bz2")) {
    // The recorded logs are not part of the repository (../shared/data beside the checkout).
    LIMO_SKIP_WITHOUT_SHARED_DATA("no " << DataPath("aces/aces.clf.bz2")
                                        << " (LIMO_SHARED_DATA_DIR)");
  }
  const LogSummary s = Summarize(DataPath("aces/aces.clf.bz2"), 180, 0.0);
  ASSERT_EQ(s.status, CarmenStatus::kEndOfLog) << s.error;
  EXPECT_EQ(s.stats.flaser_lines, 7374u);
  EXPECT_EQ(s.stats.odom_lines, 7375u);
  EXPECT_EQ(s.stats.malformed_lines, 0u) << FormatCarmenLogStats(s.stats);
  EXPECT_EQ(s.stats.no_return_beams, 11139u);  // the readings of exactly 50.00
  EXPECT_EQ(s.stats.laser_backward_steps, 0u);
  EXPECT_TRUE(s.time_monotonic);
  ExpectRelationsMatchLabels(DataPath("aces/aces.relations"), s.laser_labels, 1279);
}

TEST_F(CarmenDataTest, MitCsail) {
  if (!Present("mit-csail/mit-csail.clf.bz2")) {
    // The recorded logs are not part of the repository (../shared/data beside the checkout).
    LIMO_SKIP_WITHOUT_SHARED_DATA("no " << DataPath("mit-csail/mit-csail.clf.bz2")
                                        << " (LIMO_SHARED_DATA_DIR)");
  }
  const LogSummary s = Summarize(DataPath("mit-csail/mit-csail.clf.bz2"), 361, 0.0);
  ASSERT_EQ(s.status, CarmenStatus::kEndOfLog) << s.error;
  EXPECT_EQ(s.stats.flaser_lines, 1988u);
  EXPECT_EQ(s.stats.odom_lines, 0u);
  EXPECT_EQ(s.beams_mismatch, 0u);
  EXPECT_EQ(s.stats.malformed_lines, 0u) << FormatCarmenLogStats(s.stats);
  EXPECT_EQ(s.stats.no_return_beams, 23711u);  // the 81.91 readings
  EXPECT_NEAR(s.last_angle, kPi / 2, 1e-6);
}

TEST_F(CarmenDataTest, FrClinic) {
  if (!Present("fr-clinic/fr-clinic_robotlaser.clf.bz2")) {
    // The recorded logs are not part of the repository (../shared/data beside the checkout).
    LIMO_SKIP_WITHOUT_SHARED_DATA("no " << DataPath("fr-clinic/fr-clinic_robotlaser.clf.bz2")
                                        << " (LIMO_SHARED_DATA_DIR)");
  }
  const LogSummary s = Summarize(DataPath("fr-clinic/fr-clinic_robotlaser.clf.bz2"), 0, 0.22);
  ASSERT_EQ(s.status, CarmenStatus::kEndOfLog) << s.error;
  EXPECT_EQ(s.stats.robotlaser1_lines, 6917u);
  EXPECT_EQ(s.stats.flaser_lines, 0u);
  EXPECT_EQ(s.stats.odom_lines, 0u);
  EXPECT_EQ(s.stats.malformed_lines, 0u) << FormatCarmenLogStats(s.stats);
  EXPECT_EQ(s.offsets_off, 0u);  // every line: laser 0.22 m ahead of the base
  // 81.91 (>= max_range 81.9) and 81.83 (>= 80); its 29 readings of 50.000 stay hits.
  EXPECT_EQ(s.stats.no_return_beams, 156462u);
  EXPECT_TRUE(s.time_monotonic);
}

}  // namespace
}  // namespace sim

namespace sim {
namespace {

// fraction_read() follows the file from the start to the end (for progress bars).
TEST(CarmenLogTest, FractionReadRunsFromZeroToOne) {
  std::string text;
  for (int i = 0; i < 40000; ++i) {  // about 1.6 MB, several read buffers
    text += OdomLine("1 2 0.5 0 0 0", std::to_string(100 + i) + ".000000");
  }
  const std::string path = TempPath("fraction.clf");
  WriteFile(path, text);
  CarmenLogReader reader;
  EXPECT_EQ(reader.fraction_read(), -1.0);
  ASSERT_EQ(reader.Open(path), CarmenStatus::kOk);
  auto record = std::make_unique<CarmenRecord>();
  ASSERT_EQ(reader.Next(record.get()), CarmenStatus::kOk);
  const double early = reader.fraction_read();
  EXPECT_GE(early, 0.0);
  EXPECT_LT(early, 1.0);
  while (reader.Next(record.get()) == CarmenStatus::kOk) {
  }
  EXPECT_EQ(reader.fraction_read(), 1.0);
}

}  // namespace
}  // namespace sim
