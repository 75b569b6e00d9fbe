#ifndef LIMO_CORE_LOCAL_SLAM_2D_H_
#define LIMO_CORE_LOCAL_SLAM_2D_H_

// core::LocalSlam2D: Cartographer's 2D local trajectory builder
// (mapping/internal/2d/local_trajectory_builder_2d.cc; reference cartographer_2d.md section
// 4) with fixed memory. Per scan (AddRangeScan):
//   1. unwarp: every beam is placed with the pose extrapolated to its own time, through the
//      lidar's mounting transform; readings below min_range are dropped, readings above
//      max_range and no-return readings (range 0) become misses at missing_data_ray_length;
//   2. the range data is brought into the tracking frame at the last beam's time and voxel
//      filtered (returns and misses separately);
//   3. the pose prediction is extrapolated to that time, the returns are adaptive-voxel
//      filtered, [optionally matched by the real-time correlative matcher,] and matched
//      against the older active submap by the scan matcher (static LM or Ceres);
//   4. the matched pose goes to the extrapolator; if the motion filter says the robot moved,
//      the range data is inserted into the active submaps.
//
// Options carry Cartographer's names (trajectory_builder_2d.*) and its 2D defaults, except
// where noted (use_imu_data is false here: the LIMO's base has no IMU on our bus). Odometry
// and IMU samples may arrive at any time; they must come in time order per source.
//
// Units: nanoseconds of the monotonic clock, metres, radians; the local frame starts at the
// tracking frame's pose at the first scan. Owns every buffer. Not thread safe: one thread
// calls everything. Allocates: constructor only with the static LM backend; the Ceres
// backend allocates in every match.

#include <cstdint>
#include <memory>
#include <span>
#include <string_view>

#include "core/laser_scan.h"
#include "core/motion_filter_2d.h"
#include "core/odometry_sample.h"
#include "core/pose_extrapolator_2d.h"
#include "core/probability_grid_2d.h"
#include "core/range_data_2d.h"
#include "core/range_data_inserter_2d.h"
#include "core/real_time_correlative_scan_matcher_2d.h"
#include "core/scan_matcher_2d.h"
#include "core/submaps_2d.h"
#include "core/voxel_filter_2d.h"
#include "solvers/scan_match_problem.h"

namespace core {

// Where the lidar sits on the robot: its pose in the tracking frame.
struct SensorMounting2D {
  double x = 0.0;    // metres forward
  double y = 0.0;    // metres left
  double yaw = 0.0;  // radians, counter-clockwise
};

// trajectory_builder_2d.*
struct LocalSlamOptions2D {
  bool use_imu_data = false;  // Cartographer's default is true
  double min_range = 0.0;
  double max_range = 30.0;
  double missing_data_ray_length = 5.0;
  double voxel_filter_size = 0.025;
  AdaptiveVoxelFilterOptions adaptive_voxel_filter;
  bool use_online_correlative_scan_matching = false;
  RealTimeCorrelativeScanMatcherOptions2D real_time_correlative_scan_matcher;
  CeresScanMatcherOptions2D ceres_scan_matcher;  // its `solver` picks the backend
  // Ours (trajectory_builder_2d.ceres_scan_matcher.unknown_cost_follows_free_space): the
  // matching submap's unknown cells cost the gradient matcher and the information ratio no
  // more than its freest known cell (ProbabilityGrid2D::UnknownCostFromFreeSpace; a young
  // submap's frontier does not pull the match); false: always 0.9, Cartographer's. The
  // correlative search reads the grid as Cartographer's either way. Loop closure matches
  // finished submaps, whose freest cells are at the bound, so it has no such option.
  bool unknown_cost_follows_free_space = true;
  MotionFilterOptions motion_filter;
  PoseExtrapolatorOptions2D pose_extrapolator;
  SubmapsOptions2D submaps;
  // Ours (ROS takes these from TF and the node options).
  SensorMounting2D laser_mounting;
  bool use_odometry = true;
};

// Empty when the options are valid, otherwise a message naming the bad value.
[[nodiscard]] std::string_view ValidateLocalSlamOptions2D(const LocalSlamOptions2D& options);

class LocalSlam2D {
 public:
  enum class ScanStatus {
    kMatched,         // matched against a submap
    kFirstScan,       // no submap yet: the prediction is the pose
    kDroppedEarly,    // the scan starts before the last matched pose (out of order)
    kDroppedEmpty,    // no return left after filtering
    kDroppedNoImu,    // use_imu_data and no IMU sample yet
    kDroppedBadScan,  // non-finite values or more beams than fit
    kMatchFailed,     // the scan matcher failed; the prediction is used
  };

  struct ScanResult {
    ScanStatus status = ScanStatus::kDroppedEmpty;
    int64_t time_ns = 0;        // the last beam's time
    double label_time_s = 0.0;  // copied from the scan
    solvers::Pose2D pose;       // tracking frame in the local frame (valid unless dropped)
    bool inserted = false;      // passed the motion filter and went into the submaps
    int num_filtered_points = 0;
    int solver_iterations = 0;
    double correlative_score = 0.0;  // 0 unless the correlative matcher ran
    // How well the matched scan holds the translation: TranslationInformationRatio2D of its
    // points at the matched pose on the matching grid (near 0: a corridor, the scan slides
    // along it and the prediction decides there; near 1: held in every direction). 0 unless
    // matched.
    double translation_information_ratio = 0.0;
    // When inserted: the submaps the range data went into (indices, older first), and the
    // submap this insertion finished (-1 if none; it is then the newest in the pool).
    int num_insertion_submaps = 0;
    int insertion_submaps[2] = {-1, -1};
    int finished_submap = -1;
    // When inserted and odometry covers the scan's time: the odometry pose then (odometry
    // frame; with pose_extrapolator.estimate_odometry_scale the scale-corrected odometry,
    // and false for the first inserted scan after that restarted, so that no odometry
    // constraint spans two of its frames), for global SLAM's odometry constraints.
    bool has_odometry_pose = false;
    solvers::Pose2D odometry_pose;
  };

  struct Counters {
    uint64_t scans = 0;
    uint64_t matched = 0;
    uint64_t inserted = 0;
    uint64_t dropped_early = 0;
    uint64_t dropped_empty = 0;
    uint64_t dropped_no_imu = 0;
    uint64_t dropped_bad_scan = 0;
    uint64_t invalid_beams = 0;  // non-finite angle or range, or a negative range: skipped
    uint64_t match_failures = 0;
    uint64_t odometry_samples = 0;
    uint64_t imu_samples = 0;
  };

  // The options must be valid (ValidateLocalSlamOptions2D).
  explicit LocalSlam2D(const LocalSlamOptions2D& options);
  ~LocalSlam2D();
  LocalSlam2D(const LocalSlam2D&) = delete;
  LocalSlam2D& operator=(const LocalSlam2D&) = delete;

  ScanResult AddRangeScan(const LaserScan& scan);
  // Ignored unless use_odometry.
  void AddOdometry(const OdometrySample& sample);
  // Ignored unless use_imu_data.
  void AddImu(const ImuSample& sample);

  const LocalSlamOptions2D& options() const { return options_; }
  const ActiveSubmaps2D& submaps() const { return *submaps_; }
  const Counters& counters() const { return counters_; }
  const PoseExtrapolator2D& extrapolator() const { return extrapolator_; }
  // The returns the last scan was matched with (adaptive voxel filtered, tracking frame, at
  // the scan's time): the cloud global SLAM matches against finished submaps. Valid until the
  // next AddRangeScan.
  std::span<const Eigen::Vector2f> last_matched_points() const;

 private:
  struct Work;  // range data and filter buffers (large; kept off the stack)

  const LocalSlamOptions2D options_;
  PoseExtrapolator2D extrapolator_;
  // The corrected-odometry epoch of the last inserted scan that had an odometry pose.
  uint64_t inserted_odometry_epoch_ = 0;
  bool inserted_with_odometry_ = false;
  MotionFilter2D motion_filter_;
  std::unique_ptr<ActiveSubmaps2D> submaps_;
  std::unique_ptr<ScanMatcher2D> scan_matcher_;
  std::unique_ptr<RealTimeCorrelativeScanMatcher2D> correlative_matcher_;
  std::unique_ptr<Work> work_;
  bool have_imu_ = false;
  Counters counters_;
};

}  // namespace core

#endif  // LIMO_CORE_LOCAL_SLAM_2D_H_
