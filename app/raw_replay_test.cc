// A raw recording replays to the live run's trajectory bit for bit, without the daemon: the
// real drivers run over the simulated T-mini Pro and LIMO base (on the shipped apartment
// world) while a sim::RawLogWriter records every lidar chunk, decoder reset and CAN frame,
// and local SLAM is fed live in app/slam_stream.h's order; then app::RunRawReplay replays
// the recording (several rotated files) and must give the same PoseDigest and trajectory;
// a copy torn in its last record replays up to its last complete record.

#include "app/raw_replay.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <string>
#include <vector>

#include "app/demo_sim.h"
#include "app/slam_config.h"
#include "app/slam_stream.h"
#include "drivers/limo_base_can/chassis.h"
#include "drivers/tmini_lidar/driver.h"
#include "sim_hal/limo_base_model.h"
#include "sim_hal/raw_log.h"
#include "sim_hal/sim_can_bus.h"
#include "sim_hal/sim_clock.h"
#include "sim_hal/sim_serial_port.h"
#include "sim_hal/tmini_pro_model.h"
#include "sim_hal/world_file.h"

namespace app {
namespace {

namespace fs = std::filesystem;

constexpr int64_t kMs = 1'000'000;

// The daemon's config file as it would be recorded: daemon tables beside the SLAM options.
constexpr std::string_view kConfig = R"toml(
[lidar]
source = "simulated"

[chassis]
source = "simulated"
transport = "socketcan"

[output]
record = true

[trajectory_builder_2d]
min_range = 0.05
max_range = 12.0
missing_data_ray_length = 5.0
use_odometry = true

[trajectory_builder_2d.laser_mounting]
x = 0.10
y = 0.0
yaw = 0.0
)toml";

// The base's true pose over time (the lidar model ray-casts from it), linearly interpolated.
class TruthHistory final : public sim::Trajectory2D {
 public:
  void Add(int64_t t, const sim::Pose2D& p) {
    times_.push_back(t);
    poses_.push_back(p);
  }
  [[nodiscard]] sim::Pose2D PoseAt(int64_t t) const override {
    if (t <= times_.front()) return poses_.front();
    if (t >= times_.back()) return poses_.back();
    const auto it = std::upper_bound(times_.begin(), times_.end(), t);
    const std::size_t i = static_cast<std::size_t>(it - times_.begin());
    const double f =
        static_cast<double>(t - times_[i - 1]) / static_cast<double>(times_[i] - times_[i - 1]);
    const sim::Pose2D& a = poses_[i - 1];
    const sim::Pose2D& b = poses_[i];
    return {a.x + f * (b.x - a.x), a.y + f * (b.y - a.y), a.theta + f * (b.theta - a.theta)};
  }

 private:
  std::vector<int64_t> times_;
  std::vector<sim::Pose2D> poses_;
};

// What the daemon's LidarTap does: the driver's chunks and resets into the recording.
class LidarRecorder final : public tmini::ByteObserver {
 public:
  explicit LidarRecorder(sim::RawLogWriter& writer) : writer_(writer) {}
  void OnBytes(std::span<const uint8_t> bytes, int64_t time_ns) override {
    writer_.AppendLidarBytes(bytes, time_ns);
  }
  void OnDecoderReset(int64_t time_ns) override {
    writer_.AppendLidarReset(time_ns);
    ++resets;
  }
  int resets = 0;

 private:
  sim::RawLogWriter& writer_;
};

// What the daemon's RecordingCanBus does: every frame received and sent into the recording.
class RecordingBus final : public hal::CanBus {
 public:
  RecordingBus(hal::CanBus& inner, sim::RawLogWriter& writer, const hal::Clock& clock)
      : inner_(inner), writer_(writer), clock_(clock) {}
  hal::CanStatus Send(const hal::CanFrame& frame) override {
    const hal::CanStatus s = inner_.Send(frame);
    if (s == hal::CanStatus::kOk) writer_.AppendCanFrame(frame, true, clock_.NowNs());
    return s;
  }
  hal::CanStatus Receive(hal::CanFrame* frame, int64_t timeout_ns) override {
    const hal::CanStatus s = inner_.Receive(frame, timeout_ns);
    if (s == hal::CanStatus::kOk) writer_.AppendCanFrame(*frame, false);
    return s;
  }
  hal::CanStatus SetFilters(std::span<const hal::CanFilter> filters) override {
    return inner_.SetFilters(filters);
  }
  [[nodiscard]] hal::CanBusState state() const override { return inner_.state(); }
  [[nodiscard]] hal::CanCounters counters() const override { return inner_.counters(); }

 private:
  hal::CanBus& inner_;
  sim::RawLogWriter& writer_;
  const hal::Clock& clock_;
};

void ExpectSameEntry(const TrajectoryEntry& a, const TrajectoryEntry& b, std::size_t i) {
  ASSERT_EQ(a.time_s, b.time_s) << i;
  ASSERT_EQ(a.x_m, b.x_m) << i;
  ASSERT_EQ(a.y_m, b.y_m) << i;
  ASSERT_EQ(a.theta_rad, b.theta_rad) << i;
}

struct LiveRun {
  std::vector<TrajectoryEntry> trajectory;
  uint64_t digest = 0;
  uint64_t poses = 0;
  uint64_t scans = 0;
  uint64_t odometry = 0;
  int resets = 0;
  std::string first_file;
  std::string last_file;
  uint64_t files = 0;
  uint64_t watchdog_restarts = 0;
};

// Drives the simulated LIMO for `drive_s` seconds (a gentle curve) while recording. With
// stall_at_s >= 0 the lidar stops sending packets that long into the drive, so that the
// driver's watchdog restarts it (stop and start commands, decoder resets).
void RunLive(const fs::path& dir, double drive_s, double stall_at_s, LiveRun* live) {
  std::string error;
  const std::optional<sim::WorldFile> world =
      sim::LoadWorldFile(std::string(LIMO_SOURCE_DIR) + "/config/worlds/apartment.world", &error);
  ASSERT_TRUE(world.has_value()) << error;
  core::LocalSlamOptions2D slam_options;
  ASSERT_TRUE(ParseLocalSlamOptions(kConfig, "config", &slam_options, &error)) << error;

  sim::RawLogWriter writer;
  sim::RawLogWriterOptions record_options;
  record_options.directory = dir.string();
  record_options.prefix = "recording";
  record_options.config_text = std::string(kConfig);
  record_options.max_file_bytes = 48 << 10;  // rotates every few seconds
  record_options.sync_on_flush = false;
  ASSERT_TRUE(writer.Open(record_options, &error)) << error;
  live->first_file = std::string(writer.path());

  sim::SimClock clock;  // manual
  TruthHistory truth;
  truth.Add(0, world->start);
  sim::SimSerialLink lidar_link(sim::SimSerialLink::Options{16384, 1});
  sim::TminiProModel lidar_model(lidar_link.device(), world->world, truth,
                                 DefaultDemoLidarOptions());
  sim::SteppedSerialPort lidar_port(lidar_link, lidar_model, clock);
  sim::SteppedClock stepped_clock(clock);
  ASSERT_EQ(lidar_port.Open("/dev/ttyUSB0", tmini::kBaudRate), hal::SerialStatus::kOk);
  tmini::Driver lidar(lidar_port, stepped_clock, tmini::DriverOptions{});
  LidarRecorder lidar_recorder(writer);
  lidar.set_observer(&lidar_recorder);

  sim::SimCanBus bus(clock, sim::SimCanBus::Options{4, 1024});
  sim::LimoBaseModel base(bus.AddEndpoint(), DefaultDemoBaseOptions());
  RecordingBus host_bus(bus.AddEndpoint(), writer, clock);
  limo::Chassis chassis(host_bus, limo::ChassisOptions{});
  core::LocalSlam2D slam(slam_options);
  PoseDigest digest;

  ASSERT_EQ(lidar.BringUp().status, tmini::BringUpStatus::kOk);
  base.Step(clock.NowNs());
  ASSERT_EQ(chassis.Start(clock.NowNs()), hal::CanStatus::kOk);

  // The SLAM side: odometry waits for the scan it precedes (all odometry up to `now` has
  // arrived when the lidar is polled at `now`, so a scan needs no hold here).
  std::deque<core::OdometrySample> odometry;
  auto give_scan = [&](const core::LaserScan& scan) {
    while (!odometry.empty() && OdometryFirst(odometry.front().time_ns, scan.end_time_ns)) {
      slam.AddOdometry(odometry.front());
      odometry.pop_front();
      ++live->odometry;
    }
    const core::LocalSlam2D::ScanResult r = slam.AddRangeScan(scan);
    ++live->scans;
    if (HasPose(r.status)) {
      live->trajectory.push_back(MakeTrajectoryEntry(r));
      digest.Add(r);
    }
  };

  const int64_t begin_ns = clock.NowNs();
  const int64_t drive_ns = begin_ns + 1'000 * kMs;
  const int64_t end_ns = drive_ns + static_cast<int64_t>(drive_s * 1e9);
  int64_t next_flush_ns = begin_ns + 1'000 * kMs;
  const int64_t stall_ns =
      stall_at_s >= 0.0 ? drive_ns + static_cast<int64_t>(stall_at_s * 1e9) : -1;
  bool stalled = false;
  core::LaserScan scan;
  while (clock.NowNs() < end_ns) {
    const int64_t now = (clock.NowNs() / kMs + 1) * kMs;
    clock.SetNs(now);
    base.Step(now);
    const sim::LimoBaseTruth t = base.truth();
    const sim::Pose2D& s = world->start;
    const double c = std::cos(s.theta);
    const double sn = std::sin(s.theta);
    truth.Add(
        now, {s.x + c * t.x_m - sn * t.y_m, s.y + sn * t.x_m + c * t.y_m, s.theta + t.heading_rad});
    chassis.Step(now);
    core::OdometrySample sample;
    while (chassis.PopOdometry(&sample)) odometry.push_back(sample);
    if (now >= drive_ns && now % (20 * kMs) == 0) {
      (void)chassis.RequestVelocity(0.25, 0.25, 0.0, now);
    }
    if (stall_ns >= 0 && !stalled && now >= stall_ns) {
      lidar_model.StallScan();
      stalled = true;
    }
    if (lidar.Poll(&scan, 0) == tmini::PollStatus::kScan) give_scan(scan);
    if (now >= next_flush_ns) {
      writer.Flush();
      next_flush_ns += 1'000 * kMs;
    }
  }
  chassis.Shutdown(clock.NowNs());
  live->last_file = std::string(writer.path());
  writer.Close();
  live->files = writer.counters().files;
  EXPECT_EQ(writer.counters().write_errors, 0u);
  EXPECT_EQ(writer.counters().records_dropped, 0u);
  live->digest = digest.value();
  live->poses = digest.count();
  live->resets = lidar_recorder.resets;
  live->watchdog_restarts = lidar.counters().watchdog_restarts;
}

// Replays `live`'s recording and expects its local SLAM poses bit for bit (the live run here
// has no global SLAM; with it, the digest still covers the local poses).
void ExpectSameReplay(const LiveRun& live, const std::string& path) {
  RawReplayOptions options;
  options.log_path = path;
  options.no_loop_closure = true;
  ReplayResult result;
  std::string error;
  ASSERT_TRUE(RunRawReplay(options, &result, &error)) << error;
  EXPECT_EQ(result.pose_digest, live.digest) << path;
  EXPECT_EQ(result.pose_count, live.poses);
  EXPECT_EQ(result.scans, live.scans);
  ASSERT_EQ(result.trajectory.size(), live.trajectory.size());
  for (std::size_t i = 0; i < live.trajectory.size(); ++i) {
    ExpectSameEntry(result.trajectory[i], live.trajectory[i], i);
  }
  // The recorded config gave the mounting.
  EXPECT_EQ(result.mounting.x, 0.10);
  EXPECT_NE(result.log_summary.find("0 corrupt stretches"), std::string::npos)
      << result.log_summary;
}

TEST(RawReplayTest, RecordingReplaysToTheLiveTrajectoryBitForBit) {
  const fs::path dir = fs::path(LIMO_TEST_TMP_DIR) / "raw_replay_test";
  fs::remove_all(dir);
  LiveRun live;
  ASSERT_NO_FATAL_FAILURE(RunLive(dir, 9.0, -1.0, &live));
  ASSERT_GE(live.poses, 80u);
  ASSERT_GE(live.files, 3u);                   // the session spans rotated files
  EXPECT_GE(live.resets, 2);                   // bring-up, and the stream's start
  ASSERT_GT(live.trajectory.back().x_m, 0.5);  // it did drive (local frame: forward = +x)
  std::printf(
      "live: %llu scans, %llu poses, %llu odometry samples, %llu files, %d resets, "
      "digest %016llx\n",
      static_cast<unsigned long long>(live.scans), static_cast<unsigned long long>(live.poses),
      static_cast<unsigned long long>(live.odometry), static_cast<unsigned long long>(live.files),
      live.resets, static_cast<unsigned long long>(live.digest));

  // From the first file, and from the last one: the whole session.
  ASSERT_NO_FATAL_FAILURE(ExpectSameReplay(live, live.first_file));
  ASSERT_NO_FATAL_FAILURE(ExpectSameReplay(live, live.last_file));

  // Other SLAM options (--config) give another trajectory: the digest tells them apart.
  RawReplayOptions other;
  other.log_path = live.first_file;
  other.slam = DefaultDemoSlamOptions();
  other.slam->ceres_scan_matcher.translation_weight *= 3.0;
  ReplayResult other_result;
  std::string error;
  ASSERT_TRUE(RunRawReplay(other, &other_result, &error)) << error;
  EXPECT_NE(other_result.pose_digest, live.digest);

  // A copy torn in the middle of its last record replays up to its last complete record.
  const fs::path torn = dir / "torn";
  fs::create_directories(torn);
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() == ".lmlog") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  ASSERT_EQ(files.size(), live.files);
  for (const fs::path& f : files) fs::copy_file(f, torn / f.filename());
  const fs::path last = torn / files.back().filename();
  fs::resize_file(last, fs::file_size(last) - 7);
  RawReplayOptions cut;
  cut.no_loop_closure = true;
  cut.log_path = (torn / files.front().filename()).string();
  ReplayResult cut_result;
  ASSERT_TRUE(RunRawReplay(cut, &cut_result, &error)) << error;
  EXPECT_NE(cut_result.log_summary.find("1 torn file tails"), std::string::npos)
      << cut_result.log_summary;
  std::printf("torn copy: %zu of %zu poses\n%s", cut_result.trajectory.size(),
              live.trajectory.size(), cut_result.log_summary.c_str());
  ASSERT_LE(cut_result.trajectory.size(), live.trajectory.size());
  ASSERT_GE(cut_result.trajectory.size() + 3, live.trajectory.size());
  // Every pose but the last few (which may see less odometry than live) is the same.
  for (std::size_t i = 0; i + 3 < cut_result.trajectory.size(); ++i) {
    ExpectSameEntry(cut_result.trajectory[i], live.trajectory[i], i);
  }

  // A damaged header is an error naming the file.
  const fs::path bad = dir / "bad.lmlog";
  fs::copy_file(files.front(), bad);
  {
    std::FILE* f = std::fopen(bad.c_str(), "r+b");
    ASSERT_NE(f, nullptr);
    std::fseek(f, 8, SEEK_SET);
    std::fputc(9, f);  // version 9
    std::fclose(f);
  }
  RawReplayOptions broken;
  broken.log_path = bad.string();
  ReplayResult broken_result;
  EXPECT_FALSE(RunRawReplay(broken, &broken_result, &error));
  EXPECT_NE(error.find("bad.lmlog"), std::string::npos) << error;
  EXPECT_NE(error.find("version 9"), std::string::npos) << error;
}

TEST(RawReplayTest, RecordingWithAWatchdogRestartReplaysBitForBit) {
  const fs::path dir = fs::path(LIMO_TEST_TMP_DIR) / "raw_replay_test_restart";
  fs::remove_all(dir);
  LiveRun live;
  ASSERT_NO_FATAL_FAILURE(RunLive(dir, 5.0, 1.5, &live));
  ASSERT_EQ(live.watchdog_restarts, 1u);
  EXPECT_GE(live.resets, 4);  // bring-up and its stream's start, the restart and its start
  ASSERT_GE(live.poses, 30u);
  ASSERT_NO_FATAL_FAILURE(ExpectSameReplay(live, live.first_file));
}

}  // namespace
}  // namespace app
