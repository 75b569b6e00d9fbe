// `limo-mapper lidar capture` against the device model, then the built binary's
// `lidar decode` on that capture: the points against the ray-cast truth, and the counters.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "app/cmd_lidar.h"
#include "app/commands.h"
#include "sim_hal/sim_clock.h"
#include "sim_hal/sim_serial_port.h"
#include "sim_hal/tmini_pro_model.h"
#include "sim_hal/world_2d.h"

namespace {

namespace fs = std::filesystem;

std::string ReadFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The value of "key": N in a one-line JSON object.
long long JsonValue(const std::string& text, const std::string& key) {
  const std::string needle = "\"" + key + "\": ";
  const auto pos = text.rfind(needle);
  if (pos == std::string::npos) return -1;
  return std::stoll(text.substr(pos + needle.size()));
}

struct Sim {
  explicit Sim(sim::TminiProModelOptions options = {})
      : trajectory(pose),
        model(link.device(), world, trajectory, options),
        port(link, model, clock),
        stepped(clock) {
    world.AddBox(0.0, 0.0, 6.0, 5.0, 0.9);
    world.AddBox(4.0, 3.0, 5.0, 4.0, 0.4);
  }
  sim::Pose2D pose{2.0, 1.5, 0.0};
  sim::World2D world;
  sim::SimSerialLink link;
  sim::SimClock clock;
  sim::StaticTrajectory2D trajectory;
  sim::TminiProModel model;
  sim::SteppedSerialPort port;
  sim::SteppedClock stepped;
};

fs::path TmpDir() {
  fs::path dir = fs::path(LIMO_TEST_TMP_DIR) / "lidar_cli_test";
  fs::create_directories(dir);
  return dir;
}

int RunShell(const std::string& command) {
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(LidarCliTest, CaptureFromTheModelThenDecodeWithTheBinary) {
  sim::TminiProModelOptions mo;
  mo.range_noise_m = 0.0;
  Sim s(mo);
  const fs::path dir = TmpDir();
  const fs::path capture = dir / "capture.bin";
  const fs::path capture_log = dir / "capture.log";
  app::LidarCaptureArgs args;
  args.device = "/dev/ttyUSB0";
  args.seconds = 2.05;
  args.out = capture.string();
  std::FILE* log = std::fopen(capture_log.c_str(), "w");
  ASSERT_NE(log, nullptr);
  ASSERT_EQ(app::RunLidarCapture(args, s.port, s.stepped, log), app::kExitOk);
  std::fclose(log);
  const std::string capture_text = ReadFile(capture_log);
  EXPECT_NE(capture_text.find("T-mini Pro (model 150)"), std::string::npos) << capture_text;
  EXPECT_FALSE(s.model.scanning());            // stopped at the end
  EXPECT_GT(fs::file_size(capture), 20'000u);  // about 13 kB/s

  const fs::path points = dir / "points.csv";
  const fs::path counters = dir / "counters.json";
  ASSERT_EQ(RunShell("\"" LIMO_MAPPER_BIN "\" lidar decode \"" + capture.string() + "\" > \"" +
                     points.string() + "\" 2> \"" + counters.string() + "\""),
            0);
  const std::string json = ReadFile(counters);
  std::ifstream in(points);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "revolution,angle_deg,range_m,intensity,flag");
  std::map<long long, int> per_revolution;
  int points_total = 0;
  int wrong = 0;
  while (std::getline(in, line)) {
    long long rev = 0;
    double angle = 0.0, range = 0.0;
    unsigned intensity = 0, flag = 0;
    ASSERT_EQ(
        std::sscanf(line.c_str(), "%lld,%lf,%lf,%u,%u", &rev, &angle, &range, &intensity, &flag), 5)
        << line;
    ++per_revolution[rev];
    ++points_total;
    const auto hit =
        s.world.CastRay({s.pose.x, s.pose.y}, s.pose.theta - angle * M_PI / 180.0, 12.0);
    ASSERT_TRUE(hit.has_value());
    if (std::abs(hit->range - range) > 0.0011 || flag != 2 || intensity == 0) ++wrong;
  }
  EXPECT_EQ(wrong, 0);
  // 2 s at 10 Hz: about 20 revolutions of 400 points (the last may be cut by the stop).
  ASSERT_GE(per_revolution.size(), 19u);
  for (const auto& [rev, n] : per_revolution) {
    if (rev >= 0 && rev + 1 < static_cast<long long>(per_revolution.size()) - 1) {
      EXPECT_EQ(n, 400) << "revolution " << rev;
    }
  }
  EXPECT_EQ(per_revolution.count(-1), 0u);  // the capture starts at the scan start
  // The counters agree with the driver's during the capture.
  EXPECT_EQ(JsonValue(json, "packets"), JsonValue(capture_text, "packets")) << json;
  EXPECT_EQ(JsonValue(json, "checksum_errors"), 0);
  EXPECT_EQ(JsonValue(json, "resyncs"), 0);
  EXPECT_EQ(JsonValue(json, "revolutions"), JsonValue(capture_text, "revolutions"));
  EXPECT_GE(JsonValue(json, "revolutions"), 19);
  // The reply frames of the bring-up are the only bytes no packet claims.
  EXPECT_GT(JsonValue(json, "bytes_discarded"), 20);
  EXPECT_LT(JsonValue(json, "bytes_discarded"), 200);
}

TEST(LidarCliTest, DecodeCountsCorruptionAndJsonLines) {
  Sim s;
  const fs::path dir = TmpDir();
  const fs::path capture = dir / "corrupt.bin";
  s.link.SetCorruptProbability(sim::Direction::kDeviceToHost, 0.003);
  app::LidarCaptureArgs args;
  args.device = "/dev/ttyUSB0";
  args.seconds = 1.0;
  args.out = capture.string();
  std::FILE* log = std::tmpfile();
  ASSERT_EQ(app::RunLidarCapture(args, s.port, s.stepped, log), app::kExitOk);
  std::fclose(log);
  const fs::path points = dir / "points.jsonl";
  const fs::path counters = dir / "corrupt.json";
  ASSERT_EQ(RunShell("\"" LIMO_MAPPER_BIN "\" lidar decode --format jsonl \"" + capture.string() +
                     "\" > \"" + points.string() + "\" 2> \"" + counters.string() + "\""),
            0);
  const std::string json = ReadFile(counters);
  EXPECT_GT(JsonValue(json, "checksum_errors"), 5) << json;
  EXPECT_GT(JsonValue(json, "resyncs"), 5);
  EXPECT_GT(JsonValue(json, "bytes_discarded"), 100);
  std::ifstream in(points);
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_EQ(line.rfind("{\"revolution\": ", 0), 0u) << line;
  EXPECT_NE(line.find("\"angle_deg\": "), std::string::npos);
  EXPECT_NE(line.find("\"flag\": "), std::string::npos);
}

TEST(LidarCliTest, CaptureReportsAnUnknownModelAndLeavesNoFile) {
  sim::TminiProModelOptions mo;
  mo.model_code = 9;
  Sim s(mo);
  const fs::path out = TmpDir() / "unknown.bin";
  fs::remove(out);
  app::LidarCaptureArgs args;
  args.device = "/dev/ttyUSB0";
  args.seconds = 1.0;
  args.out = out.string();
  const fs::path log_path = TmpDir() / "unknown.log";
  std::FILE* log = std::fopen(log_path.c_str(), "w");
  EXPECT_EQ(app::RunLidarCapture(args, s.port, s.stepped, log), app::kExitFailure);
  std::fclose(log);
  EXPECT_NE(ReadFile(log_path).find("unknown model code 9 (expected 150, T-mini Pro)"),
            std::string::npos)
      << ReadFile(log_path);
  EXPECT_FALSE(fs::exists(out));
}

TEST(LidarCliTest, DecodeRejectsMissingAndGarbageFiles) {
  const fs::path dir = TmpDir();
  const fs::path err = dir / "err.txt";
  EXPECT_EQ(RunShell("\"" LIMO_MAPPER_BIN "\" lidar decode \"" + (dir / "missing.bin").string() +
                     "\" > /dev/null 2> \"" + err.string() + "\""),
            app::kExitFailure);
  EXPECT_NE(ReadFile(err).find("cannot open"), std::string::npos);
  const fs::path garbage = dir / "garbage.bin";
  {
    std::ofstream g(garbage, std::ios::binary);
    for (int i = 0; i < 5000; ++i) g.put(static_cast<char>((i * 7919) & 0xFF));
  }
  EXPECT_EQ(RunShell("\"" LIMO_MAPPER_BIN "\" lidar decode \"" + garbage.string() +
                     "\" > /dev/null 2> \"" + err.string() + "\""),
            app::kExitFailure);
  const std::string text = ReadFile(err);
  EXPECT_NE(text.find("no valid T-mini Pro packet in 5000 bytes"), std::string::npos) << text;
  EXPECT_EQ(JsonValue(text, "packets"), 0);
}

}  // namespace
