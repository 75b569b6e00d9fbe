// `limo-mapper chassis decode` on candump logs and raw UART-bridge captures.

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "app/cmd_chassis.h"
#include "app/commands.h"
#include "sim_hal/limo_base_model.h"
#include "sim_hal/sim_can_bus.h"

namespace {

std::string Write(const std::string& name, const std::string& bytes) {
  std::filesystem::create_directories(LIMO_TEST_TMP_DIR);
  const std::string path = std::string(LIMO_TEST_TMP_DIR) + "/" + name;
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

std::string ReadAll(std::FILE* f) {
  std::rewind(f);
  std::string out;
  char buf[4096];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof(buf), f)) > 0) out.append(buf, n);
  return out;
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start < text.size()) {
    const std::size_t end = text.find('\n', start);
    out.push_back(text.substr(start, end - start));
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return out;
}

struct Result {
  int code = 0;
  std::vector<std::string> out;
  std::string err;
};

Result DecodeFile(const std::string& path, const std::string& format = "auto") {
  std::FILE* out = std::tmpfile();
  std::FILE* err = std::tmpfile();
  Result r;
  r.code = app::RunChassisDecode({path, format}, out, err);
  r.out = Lines(ReadAll(out));
  r.err = ReadAll(err);
  std::fclose(out);
  std::fclose(err);
  return r;
}

TEST(ChassisDecode, CandumpLogWithMalformedLinesAndUnknownIds) {
  const std::string log =
      "(1700000000.123456) can0 221#00C8000000000000\n"
      "this is not a candump line\n"
      "(1700000000.133456) can0 211#0001007B00020100\n"
      "(1700000000.140000) can0 5AA#0102\n"   // unknown id
      "(1700000000.150000) can0 221#00C8\n"   // wrong length
      "(1700000000.160000) can0 221#00C80\n"  // odd hex digits
      "(1700000000.170000) can0 2G1#0000000000000000\n"
      "\n"
      "(1700000000.180000) can0 311#FFFFFC187FFFFFFF\n"
      "(1700000000.190000) can0 323#EE6C0096FFE70000\n"
      "(1700000000.200000) can0 20000040#0000000000000000\n";  // an error frame
  const Result r = DecodeFile(Write("chassis_decode.log", log));
  EXPECT_EQ(r.code, app::kExitOk);
  ASSERT_EQ(r.out.size(), 4u);
  EXPECT_EQ(r.out[0],
            "{\"time\": 1700000000.123456, \"interface\": \"can0\", \"id\": \"0x221\", \"name\": "
            "\"motion_state\", \"linear_velocity_mps\": 0.2, \"angular_velocity_radps\": 0, "
            "\"lateral_velocity_mps\": 0, \"steering_raw\": 0}");
  EXPECT_NE(r.out[1].find("\"battery_voltage_v\": 12.3"), std::string::npos);
  EXPECT_NE(r.out[1].find("\"errors\": [\"battery_under_voltage_warning\"]"), std::string::npos);
  EXPECT_NE(r.out[1].find("\"motion_mode\": \"ackermann\""), std::string::npos);
  EXPECT_NE(r.out[2].find("\"left_m\": -1, \"right_m\": 2147483.647"), std::string::npos);
  EXPECT_NE(r.out[3].find("\"yaw_rad\": -0.7853981634"), std::string::npos);  // -45 deg
  EXPECT_EQ(r.err,
            "{\"format\": \"candump\", \"lines\": 10, \"decoded\": 4, \"malformed\": 3, "
            "\"unknown_id\": 1, \"wrong_length\": 1, \"not_standard\": 1}\n");
}

TEST(ChassisDecode, RawUartCaptureIsDetectedAndResynchronised) {
  // Garbage, the §7.4 motion state, a frame with a bad checksum, the §7.3 system state, and
  // a partial frame at the end.
  const std::string bytes(
      "\x00\x13"
      "\x55\x0E\x02\x21\x00\xC8\x01\xF4\x00\x00\x00\x00\x10\xBD"
      "\x55\x0E\x02\x21\x00\xC8\x01\xF4\x00\x00\x00\x00\x10\xBE"
      "\x55\x0E\x02\x11\x00\x01\x00\x7B\x00\x00\x00\x00\x2A\x7C"
      "\x55\x0E\x07\x77\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00"  // unknown id
      "\x55\x0E\x03",
      2 + 14 * 4 + 3);
  const std::string path = Write("chassis_decode.bin", bytes);
  const Result r = DecodeFile(path);
  EXPECT_EQ(r.code, app::kExitOk);
  ASSERT_EQ(r.out.size(), 2u);
  EXPECT_EQ(r.out[0],
            "{\"time\": null, \"offset\": 2, \"id\": \"0x221\", \"name\": \"motion_state\", "
            "\"linear_velocity_mps\": 0.2, \"angular_velocity_radps\": 0.5, "
            "\"lateral_velocity_mps\": 0, \"steering_raw\": 0}");
  EXPECT_NE(r.out[1].find("\"offset\": 30"), std::string::npos);
  EXPECT_NE(r.out[1].find("\"control_mode\": \"command\""), std::string::npos);
  EXPECT_NE(r.err.find("\"format\": \"uart\""), std::string::npos);
  EXPECT_NE(r.err.find("\"frames\": 3"), std::string::npos);
  EXPECT_NE(r.err.find("\"decoded\": 2"), std::string::npos);
  EXPECT_NE(r.err.find("\"unknown_id\": 1"), std::string::npos);
  EXPECT_NE(r.err.find("\"checksum_errors\": 1"), std::string::npos);
  EXPECT_NE(r.err.find("\"trailing_bytes\": 3"), std::string::npos);
  // Forcing the wrong format never crashes: the binary is one malformed "line" or more.
  const Result forced = DecodeFile(path, "candump");
  EXPECT_EQ(forced.code, app::kExitOk);
  EXPECT_TRUE(forced.out.empty());
  EXPECT_NE(forced.err.find("\"decoded\": 0"), std::string::npos);
}

TEST(ChassisDecode, FormatDetection) {
  EXPECT_EQ(app::DetectChassisCaptureFormat("(1700000000.1) can0 221#00\n"), "candump");
  EXPECT_EQ(app::DetectChassisCaptureFormat("  \n(1.0) vcan0 111#"), "candump");
  EXPECT_EQ(app::DetectChassisCaptureFormat(std::string_view("\x55\x0E\x02\x21", 4)), "uart");
  EXPECT_EQ(app::DetectChassisCaptureFormat(std::string_view("(\x55\x0E", 3)), "uart");
  EXPECT_EQ(app::DetectChassisCaptureFormat(""), "uart");
}

TEST(ChassisDecode, UnreadableFileIsAnErrorThatNamesIt) {
  const Result r = DecodeFile("/nonexistent/dir/capture.log");
  EXPECT_EQ(r.code, app::kExitFailure);
  EXPECT_NE(r.err.find("/nonexistent/dir/capture.log"), std::string::npos);
  EXPECT_TRUE(r.out.empty());
}

// The monitor on a simulated base (both on the real clock): it takes command mode, reports
// the state, and sends nothing when listening only.
TEST(ChassisMonitor, ReportsTheBaseStateAndOdometry) {
  for (const bool listen_only : {false, true}) {
    hal::MonotonicClock clock;
    sim::SimCanBus bus(clock, sim::SimCanBus::Options{8, 1024});
    auto& base_end = bus.AddEndpoint();
    auto& host_end = bus.AddEndpoint();
    sim::LimoBaseModel model(base_end, {});
    model.SetErrorCode(0x0004);
    ASSERT_TRUE(model.StartThread(clock));
    app::ChassisMonitorArgs args;
    args.can = "sim";
    args.seconds = 0.6;
    args.rate_hz = 10.0;
    args.listen_only = listen_only;
    std::FILE* out = std::tmpfile();
    std::FILE* err = std::tmpfile();
    const int code = app::RunChassisMonitor(args, host_end, clock, out, err);
    model.StopThread();
    const auto lines = Lines(ReadAll(out));
    const std::string counters = ReadAll(err);
    std::fclose(out);
    std::fclose(err);
    EXPECT_EQ(code, app::kExitOk);
    ASSERT_GE(lines.size(), 4u);
    EXPECT_LE(lines.size(), 7u);
    const std::string& last = lines.back();
    EXPECT_NE(last.find("\"link_ok\": true"), std::string::npos) << last;
    EXPECT_NE(last.find("\"battery_voltage_v\": 12.3"), std::string::npos) << last;
    EXPECT_NE(last.find("\"errors\": [\"remote_link_lost\"]"), std::string::npos) << last;
    EXPECT_NE(last.find("\"x_m\": 0"), std::string::npos) << last;
    if (listen_only) {
      EXPECT_NE(last.find("\"control\": \"standby\""), std::string::npos) << last;
      EXPECT_EQ(model.counters().frames_received, 0u);
      EXPECT_NE(counters.find("\"commands_sent\": 0,"), std::string::npos) << counters;
    } else {
      EXPECT_NE(last.find("\"control\": \"command\""), std::string::npos) << last;
      EXPECT_GE(model.counters().motion_commands, 20u);
      EXPECT_EQ(model.truth().x_m, 0.0);  // zero velocity only
    }
  }
}

TEST(ChassisMonitor, BadDevicesAndArgumentsAreErrorsThatNameThem) {
  CLI::App cli{"test"};
  int exit_code = app::kExitOk;
  app::AddChassisCommand(cli, &exit_code);
  testing::internal::CaptureStderr();
  cli.parse(std::vector<std::string>{"/nonexistent/ttyLIMO", "--uart", "monitor", "chassis"});
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(exit_code, app::kExitFailure);
  EXPECT_NE(err.find("/nonexistent/ttyLIMO"), std::string::npos) << err;

  CLI::App cli2{"test"};
  exit_code = app::kExitOk;
  app::AddChassisCommand(cli2, &exit_code);
  testing::internal::CaptureStderr();
  cli2.parse(std::vector<std::string>{"monitor", "chassis"});  // neither --uart nor --can
  const std::string err2 = testing::internal::GetCapturedStderr();
  EXPECT_EQ(exit_code, app::kExitUsage);
  EXPECT_NE(err2.find("--uart"), std::string::npos) << err2;
}

}  // namespace
