#ifndef LIMO_APP_SLAM_STREAM_H_
#define LIMO_APP_SLAM_STREAM_H_

// The rule by which the daemon (`limo-mapper run`) and the replay of its recordings hand
// data to core::LocalSlam2D, so that a recording replays to the live run's poses bit for
// bit:
//
//   * odometry samples and lidar scans are given in time order, a sample keyed by its
//     time_ns, a scan by its last beam's time (end_time_ns); on equal keys the odometry
//     sample goes first;
//   * a scan has a trajectory entry when its status carries a pose (HasPose); the entry's
//     time is the scan's end time in seconds of the monotonic clock;
//   * PoseDigest folds every entry (time in nanoseconds and the three doubles, as stored) into
//     one 64-bit FNV-1a value, which both print, so "the same trajectory" is checked on the
//     exact values rather than on the 6 decimals of trajectory.txt.
//
// Threads: any. Allocates: never.

#include <bit>
#include <cstdint>

#include "app/trajectory_file.h"
#include "core/local_slam_2d.h"

namespace app {

[[nodiscard]] constexpr bool HasPose(core::LocalSlam2D::ScanStatus status) {
  using Status = core::LocalSlam2D::ScanStatus;
  return status == Status::kMatched || status == Status::kFirstScan ||
         status == Status::kMatchFailed;
}

// True when the odometry sample keyed `odometry_time_ns` goes before the scan keyed
// `scan_end_time_ns`.
[[nodiscard]] constexpr bool OdometryFirst(int64_t odometry_time_ns, int64_t scan_end_time_ns) {
  return odometry_time_ns <= scan_end_time_ns;
}

[[nodiscard]] inline TrajectoryEntry MakeTrajectoryEntry(
    const core::LocalSlam2D::ScanResult& result) {
  return TrajectoryEntry{static_cast<double>(result.time_ns) * 1e-9, result.pose.x, result.pose.y,
                         result.pose.theta};
}

class PoseDigest {
 public:
  void Add(const core::LocalSlam2D::ScanResult& result) {
    Mix(static_cast<uint64_t>(result.time_ns));
    Mix(std::bit_cast<uint64_t>(result.pose.x));
    Mix(std::bit_cast<uint64_t>(result.pose.y));
    Mix(std::bit_cast<uint64_t>(result.pose.theta));
    ++count_;
  }
  [[nodiscard]] uint64_t value() const { return hash_; }
  [[nodiscard]] uint64_t count() const { return count_; }

 private:
  void Mix(uint64_t word) {
    for (int i = 0; i < 8; ++i) {
      hash_ ^= (word >> (8 * i)) & 0xFFu;
      hash_ *= 0x100000001B3ull;
    }
  }
  uint64_t hash_ = 0xCBF29CE484222325ull;
  uint64_t count_ = 0;
};

}  // namespace app

#endif  // LIMO_APP_SLAM_STREAM_H_
