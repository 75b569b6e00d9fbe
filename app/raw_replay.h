#ifndef LIMO_APP_RAW_REPLAY_H_
#define LIMO_APP_RAW_REPLAY_H_

// app::RunRawReplay: local SLAM over a raw recording of `limo-mapper run`
// (docs/recording_format.md), reproducing the live run's poses bit for bit:
//
//   sim::RawLogReader -> sim::RawLogPlayer --lidar chunks at their times--> tmini::Driver
//        (decode-only: BeginDecoding, ResetDecoder where the recording says) -> scans
//                                          --received CAN frames--> limo::Chassis::HandleFrame
//        (PopOdometry after each frame) -> odometry samples
//   scans and odometry merged by app/slam_stream.h's rule (time order, odometry first on
//   equal times) -> core::LocalSlam2D -> trajectory entries (MakeTrajectoryEntry), PoseDigest.
//
// The merge holds each stream's items until the other stream has one with a later time, or
// until the recording has gone kMergeHoldNs past it (the two streams interleave in the file in
// the recorder's order, a little behind real time), or the recording ends.
//
// The SLAM options come from the recording's config text (the daemon's config file:
// [trajectory_builder_2d], its other tables skipped) unless options.slam is given. The lidar
// driver and chassis options are those the daemon uses (the defaults).
//
// Threads: runs on the caller's thread. Allocates: freely (an offline tool).

#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "app/replay.h"
#include "core/local_slam_2d.h"
#include "core/scan_matcher_2d.h"
#include "drivers/limo_base_can/chassis.h"
#include "drivers/tmini_lidar/driver.h"

namespace app {

inline constexpr int64_t kMergeHoldNs = 2'000'000'000;

struct RawReplayOptions {
  std::string log_path;  // any file of the session (the whole session is replayed)
  std::optional<core::LocalSlamOptions2D> slam;  // instead of the recording's config
  std::optional<core::ScanMatchSolver> solver;   // overrides the backend either way
  // Global SLAM's options instead of the recording's ([pose_graph] of its config).
  std::optional<core::PoseGraphOptions2D> pose_graph;
  bool no_loop_closure = false;  // local SLAM only, whatever the options say
  tmini::DriverOptions lidar;
  limo::ChassisOptions chassis;
  // Called now and then with the fraction of the recording read (0..1) and the scans.
  std::function<void(double fraction, uint64_t scans)> progress;
  std::function<void(int processed, int added)> global_progress;  // as ReplayOptions'
};

// False with *error (naming the file and the problem) when the recording cannot be read
// (bad magic, unsupported version, corrupt header, read error), its config does not parse,
// the options are invalid or it holds no scan. A torn tail is not an error (the records
// before it are replayed; the summary counts it), nor is a gap in the session (files
// missing or not of the session: the files around it are replayed, the lidar decoder
// starting afresh after it, and result->gaps names it).
[[nodiscard]] bool RunRawReplay(const RawReplayOptions& options, ReplayResult* result,
                                std::string* error);

}  // namespace app

#endif  // LIMO_APP_RAW_REPLAY_H_
