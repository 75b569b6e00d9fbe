#include "core/local_slam_2d.h"

#include <cmath>

#include "core/check.h"

namespace core {
namespace {

bool InRange(double value, double low, double high) { return value >= low && value <= high; }

struct Rigid2f {
  Eigen::Matrix2f rotation;
  Eigen::Vector2f translation;
  Eigen::Vector2f operator*(const Eigen::Vector2f& p) const { return rotation * p + translation; }
};

Rigid2f ToRigid(const solvers::Pose2D& pose) {
  Rigid2f rigid;
  const float theta = static_cast<float>(pose.theta);
  rigid.rotation << std::cos(theta), -std::sin(theta), std::sin(theta), std::cos(theta);
  rigid.translation = Eigen::Vector2f(static_cast<float>(pose.x), static_cast<float>(pose.y));
  return rigid;
}

solvers::Pose2D Compose(const solvers::Pose2D& a, const SensorMounting2D& b) {
  const double c = std::cos(a.theta);
  const double s = std::sin(a.theta);
  return {a.x + c * b.x - s * b.y, a.y + s * b.x + c * b.y, a.theta + b.yaw};
}

}  // namespace

std::string_view ValidateLocalSlamOptions2D(const LocalSlamOptions2D& o) {
  if (!InRange(o.min_range, 0.0, 1e4)) return "trajectory_builder_2d.min_range must be in [0, 1e4]";
  if (!InRange(o.max_range, o.min_range, 1e4) || o.max_range <= 0.0) {
    return "trajectory_builder_2d.max_range must be positive, >= min_range and <= 1e4";
  }
  if (!InRange(o.missing_data_ray_length, 0.0, 1e4)) {
    return "trajectory_builder_2d.missing_data_ray_length must be in [0, 1e4]";
  }
  if (!(o.voxel_filter_size > 0.0 && o.voxel_filter_size <= 100.0)) {
    return "trajectory_builder_2d.voxel_filter_size must be in (0, 100]";
  }
  if (!InRange(o.laser_mounting.x, -100.0, 100.0) || !InRange(o.laser_mounting.y, -100.0, 100.0) ||
      !InRange(o.laser_mounting.yaw, -10.0, 10.0)) {
    return "trajectory_builder_2d.laser_mounting must be finite (|x|, |y| <= 100 m, |yaw| <= 10)";
  }
  for (const std::string_view error :
       {ValidateAdaptiveVoxelFilterOptions(o.adaptive_voxel_filter),
        ValidateRealTimeCorrelativeScanMatcherOptions2D(o.real_time_correlative_scan_matcher),
        ValidateCeresScanMatcherOptions2D(o.ceres_scan_matcher),
        ValidateMotionFilterOptions(o.motion_filter),
        ValidatePoseExtrapolatorOptions2D(o.pose_extrapolator),
        ValidateSubmapsOptions2D(o.submaps)}) {
    if (!error.empty()) return error;
  }
  return {};
}

struct LocalSlam2D::Work {
  RangeData2D unwarped;       // local frame, then tracking frame at the scan's time
  RangeData2D filtered;       // voxel filtered, tracking frame
  PointSet2D matched_points;  // adaptive voxel filtered returns, tracking frame
  RangeData2D in_local;       // the filtered range data at the matched pose
  VoxelFilter2D voxel_filter;
  AdaptiveVoxelFilter2D adaptive_filter;
  explicit Work(const AdaptiveVoxelFilterOptions& options) : adaptive_filter(options) {}
};

LocalSlam2D::LocalSlam2D(const LocalSlamOptions2D& options)
    : options_(options),
      extrapolator_(options.pose_extrapolator),
      motion_filter_(options.motion_filter) {
  LIMO_CHECK(ValidateLocalSlamOptions2D(options).empty());
  submaps_ = std::make_unique<ActiveSubmaps2D>(options.submaps);
  scan_matcher_ = std::make_unique<ScanMatcher2D>(options.ceres_scan_matcher,
                                                  static_cast<int>(kMaxRangeDataPoints));
  if (options.use_online_correlative_scan_matching) {
    correlative_matcher_ = std::make_unique<RealTimeCorrelativeScanMatcher2D>(
        options.real_time_correlative_scan_matcher, static_cast<int>(kMaxRangeDataPoints));
  }
  work_ = std::make_unique<Work>(options.adaptive_voxel_filter);
}

LocalSlam2D::~LocalSlam2D() = default;

void LocalSlam2D::AddOdometry(const OdometrySample& sample) {
  if (!options_.use_odometry) return;
  ++counters_.odometry_samples;
  extrapolator_.AddOdometry(sample);
}

void LocalSlam2D::AddImu(const ImuSample& sample) {
  if (!options_.use_imu_data) return;
  ++counters_.imu_samples;
  have_imu_ = true;
  extrapolator_.AddImu(sample);
}

LocalSlam2D::ScanResult LocalSlam2D::AddRangeScan(const LaserScan& scan) {
  ++counters_.scans;
  ScanResult result;
  result.label_time_s = scan.label_time_s;
  if (scan.beams.empty()) {
    ++counters_.dropped_empty;
    result.status = ScanStatus::kDroppedEmpty;
    return result;
  }
  const int64_t time_ns = scan.beams.back().time_ns;
  result.time_ns = time_ns;
  if (options_.use_imu_data && !have_imu_) {
    ++counters_.dropped_no_imu;
    result.status = ScanStatus::kDroppedNoImu;
    return result;
  }
  if (!extrapolator_.initialized()) {
    extrapolator_.AddPose(scan.beams.front().time_ns, solvers::Pose2D{});
  }
  if (scan.beams.front().time_ns < extrapolator_.last_pose_time_ns()) {
    ++counters_.dropped_early;
    result.status = ScanStatus::kDroppedEarly;
    return result;
  }

  // 1. Unwarp into the local frame, splitting returns and misses.
  Work& w = *work_;
  w.unwarped.returns.clear();
  w.unwarped.misses.clear();
  const float min_range = static_cast<float>(options_.min_range);
  const float max_range = static_cast<float>(options_.max_range);
  const float miss_length = static_cast<float>(options_.missing_data_ray_length);
  int64_t pose_time = -1;
  Rigid2f sensor_in_local = ToRigid(solvers::Pose2D{});
  for (const LaserBeam& beam : scan.beams) {
    if (!std::isfinite(beam.angle_rad) || !std::isfinite(beam.range_m) || beam.range_m < 0.0f) {
      ++counters_.invalid_beams;
      continue;
    }
    if (beam.time_ns != pose_time || pose_time < 0) {
      pose_time = beam.time_ns;
      sensor_in_local =
          ToRigid(Compose(extrapolator_.ExtrapolatePose(pose_time), options_.laser_mounting));
    }
    const Eigen::Vector2f direction(std::cos(beam.angle_rad), std::sin(beam.angle_rad));
    const Eigen::Vector2f origin = sensor_in_local.translation;
    if (beam.range_m == 0.0f || beam.range_m > max_range) {
      w.unwarped.misses.push_back(origin + sensor_in_local.rotation * (miss_length * direction));
    } else if (beam.range_m >= min_range) {
      w.unwarped.returns.push_back(sensor_in_local * (beam.range_m * direction));
    }
  }
  // 2. Into the tracking frame at the scan's time (the last beam's).
  const solvers::Pose2D last_pose = extrapolator_.ExtrapolatePose(time_ns);
  const Rigid2f to_tracking = [&] {
    const Rigid2f local = ToRigid(last_pose);
    Rigid2f inverse;
    inverse.rotation = local.rotation.transpose();
    inverse.translation = -(inverse.rotation * local.translation);
    return inverse;
  }();
  for (Eigen::Vector2f& p : w.unwarped.returns) p = to_tracking * p;
  for (Eigen::Vector2f& p : w.unwarped.misses) p = to_tracking * p;
  const float voxel = static_cast<float>(options_.voxel_filter_size);
  if (w.voxel_filter.Filter(AsSpan(w.unwarped.returns), voxel, &w.filtered.returns) !=
          VoxelFilterStatus::kOk ||
      w.voxel_filter.Filter(AsSpan(w.unwarped.misses), voxel, &w.filtered.misses) !=
          VoxelFilterStatus::kOk) {
    ++counters_.dropped_bad_scan;
    result.status = ScanStatus::kDroppedBadScan;
    return result;
  }
  if (w.filtered.returns.empty()) {
    ++counters_.dropped_empty;
    result.status = ScanStatus::kDroppedEmpty;
    return result;
  }

  // 3. Predict, filter for matching, match.
  const solvers::Pose2D prediction = last_pose;
  if (w.adaptive_filter.Filter(AsSpan(w.filtered.returns), &w.matched_points) !=
          VoxelFilterStatus::kOk ||
      w.matched_points.empty()) {
    ++counters_.dropped_empty;
    result.status = ScanStatus::kDroppedEmpty;
    return result;
  }
  result.num_filtered_points = static_cast<int>(w.matched_points.size());
  solvers::Pose2D pose = prediction;
  if (submaps_->num_active() == 0) {
    result.status = ScanStatus::kFirstScan;
  } else {
    const ProbabilityGrid2D& grid = submaps_->matching_grid();
    solvers::Pose2D initial = prediction;
    if (correlative_matcher_ != nullptr) {
      result.correlative_score =
          correlative_matcher_->Match(prediction, AsSpan(w.matched_points), grid, &initial);
    }
    // The correlative search above reads the grid as Cartographer's; the gradient matcher
    // and the information ratio read a young submap's unknown cells as its freest free space.
    solvers::GridView2D view = grid.view();
    if (options_.unknown_cost_follows_free_space) {
      view.unknown_cost = grid.UnknownCostFromFreeSpace();
    }
    ScanMatcher2D::Summary summary;
    const ScanMatcher2D::Status status =
        scan_matcher_->Match(Eigen::Vector2d(prediction.x, prediction.y), initial,
                             AsSpan(w.matched_points), view, &pose, &summary);
    result.solver_iterations = summary.iterations;
    const bool finite = std::isfinite(pose.x) && std::isfinite(pose.y) && std::isfinite(pose.theta);
    if (status == ScanMatcher2D::Status::kOk && finite) {
      result.status = ScanStatus::kMatched;
      result.translation_information_ratio =
          TranslationInformationRatio2D(AsSpan(w.matched_points), view, pose);
      ++counters_.matched;
    } else {
      pose = prediction;
      result.status = ScanStatus::kMatchFailed;
      ++counters_.match_failures;
    }
  }
  extrapolator_.AddPose(time_ns, pose, result.translation_information_ratio);
  result.pose = pose;

  // 4. Insert when the robot moved enough.
  if (!motion_filter_.IsSimilar(time_ns, pose)) {
    const Rigid2f to_local = ToRigid(pose);
    w.in_local.origin = to_local.translation;
    w.in_local.returns.clear();
    w.in_local.misses.clear();
    for (const Eigen::Vector2f& p : w.filtered.returns) w.in_local.returns.push_back(to_local * p);
    for (const Eigen::Vector2f& p : w.filtered.misses) w.in_local.misses.push_back(to_local * p);
    const int finished_before =
        submaps_->num_finished_kept() + static_cast<int>(submaps_->finished_submaps_dropped());
    submaps_->InsertRangeData(w.in_local);
    result.inserted = true;
    result.num_insertion_submaps = submaps_->num_active();
    for (int i = 0; i < result.num_insertion_submaps && i < 2; ++i) {
      result.insertion_submaps[i] = submaps_->active_index(i);
    }
    if (submaps_->num_finished_kept() + static_cast<int>(submaps_->finished_submaps_dropped()) !=
        finished_before) {
      result.finished_submap = result.insertion_submaps[0];
    }
    if (extrapolator_.EstimatesScale()) {
      result.has_odometry_pose = extrapolator_.CorrectedOdometry(&result.odometry_pose);
      if (result.has_odometry_pose) {
        const uint64_t epoch = extrapolator_.corrected_odometry_epoch();
        // A new frame: this pose starts the next chain of odometry constraints.
        if (inserted_with_odometry_ && epoch != inserted_odometry_epoch_) {
          result.has_odometry_pose = false;
        }
        inserted_odometry_epoch_ = epoch;
        inserted_with_odometry_ = true;
      }
    } else {
      result.has_odometry_pose = extrapolator_.InterpolateOdometry(time_ns, &result.odometry_pose);
    }
    ++counters_.inserted;
  }
  return result;
}

std::span<const Eigen::Vector2f> LocalSlam2D::last_matched_points() const {
  return AsSpan(work_->matched_points);
}

}  // namespace core
