#include "core/pose_extrapolator_2d.h"

#include <gtest/gtest.h>

#include <cmath>

namespace core {
namespace {

constexpr int64_t kSecond = 1'000'000'000;

OdometrySample Odom(int64_t time_ns, double x, double y, double heading) {
  OdometrySample sample;
  sample.time_ns = time_ns;
  sample.x_m = x;
  sample.y_m = y;
  sample.heading_rad = heading;
  return sample;
}

// Cartographer's extrapolator: by the velocity, not the odometry's pose change (ours, on by
// default).
PoseExtrapolatorOptions2D Cartographers() {
  PoseExtrapolatorOptions2D options;
  options.integrate_odometry = false;
  options.estimate_odometry_scale = false;
  return options;
}

// Cartographer's ExtrapolateWithPoses in the plane: 5 poses at v = (0, 0.1) m/s and a yaw
// rate of 0.1 rad/s, queue 0.5 s; extrapolating 0.1 s matches within 1e-2.
TEST(PoseExtrapolator2DTest, ExtrapolatesFromPoses) {
  PoseExtrapolatorOptions2D options = Cartographers();
  options.constant_velocity.pose_queue_duration = 0.5;
  PoseExtrapolator2D extrapolator(options);
  for (int i = 0; i < 5; ++i) {
    const double t = 0.2 * i;
    extrapolator.AddPose(static_cast<int64_t>(t * kSecond), {0.0, 0.1 * t, 0.1 * t});
  }
  const solvers::Pose2D pose = extrapolator.ExtrapolatePose(static_cast<int64_t>(0.9 * kSecond));
  EXPECT_NEAR(pose.x, 0.0, 1e-2);
  EXPECT_NEAR(pose.y, 0.09, 1e-2);
  EXPECT_NEAR(pose.theta, 0.09, 1e-2);
  EXPECT_NEAR(pose.y, 0.09, 1e-9);
  EXPECT_NEAR(pose.theta, 0.09, 1e-9);
}

// With two odometry samples, the odometry's forward velocity (robot frame) is applied along
// the last pose's heading, not the pose queue's velocity.
TEST(PoseExtrapolator2DTest, OdometryVelocityReplacesPoseVelocity) {
  PoseExtrapolator2D extrapolator(Cartographers());
  extrapolator.AddPose(0, {1.0, 2.0, M_PI / 2});
  // The odometry frame differs from the local frame: only its motion matters.
  extrapolator.AddOdometry(Odom(0, 10.0, 0.0, 0.0));
  extrapolator.AddOdometry(Odom(kSecond / 2, 10.25, 0.0, 0.0));  // 0.5 m/s forward
  const solvers::Pose2D pose = extrapolator.ExtrapolatePose(kSecond);
  EXPECT_NEAR(pose.x, 1.0, 1e-9);
  EXPECT_NEAR(pose.y, 2.5, 1e-9);
  EXPECT_NEAR(pose.theta, M_PI / 2, 1e-9);
}

// On an arc, constant velocity cuts the corner; integrating the odometry follows it.
TEST(PoseExtrapolator2DTest, IntegratedOdometryFollowsAnArc) {
  const double radius = 2.0;
  const double rate = 1.0;  // rad/s
  auto on_arc = [&](double t) {
    return Odom(static_cast<int64_t>(t * kSecond), radius * std::sin(rate * t),
                radius * (1.0 - std::cos(rate * t)), rate * t);
  };
  for (const bool integrate : {false, true}) {
    PoseExtrapolatorOptions2D options = Cartographers();
    options.integrate_odometry = integrate;
    PoseExtrapolator2D extrapolator(options);
    extrapolator.AddPose(0, {0.0, 0.0, 0.0});
    for (int i = 0; i <= 10; ++i) extrapolator.AddOdometry(on_arc(0.1 * i));
    // Halfway: constant velocity lands on the chord's middle, inside the arc.
    const solvers::Pose2D pose = extrapolator.ExtrapolatePose(kSecond / 2);
    const OdometrySample truth = on_arc(0.5);
    const double error = std::hypot(pose.x - truth.x_m, pose.y - truth.y_m);
    if (integrate) {
      EXPECT_LT(error, 1e-9);
      EXPECT_NEAR(pose.theta, 0.5, 1e-9);
    } else {
      EXPECT_GT(error, 0.05);
    }
  }
}

// The chassis gives a sample per frame of two sources (motion state and gyro), so two samples
// can be microseconds apart, their headings a rounding apart. Beyond the newest sample the
// prediction extrapolates along at least kMinExtrapolationBaselineNs of the odometry, not
// along those two: turning at 0.5 rad/s, 4 ms beyond the newest sample it is within 0.02 deg
// of the turn (along the last two samples it was 4 deg off).
TEST(PoseExtrapolator2DTest, ExtrapolatesAlongABaselineNotAlongTwoCoincidentSamples) {
  constexpr double kRate = 0.5;  // rad/s
  PoseExtrapolatorOptions2D options;
  options.integrate_odometry = true;
  options.estimate_odometry_scale = false;
  PoseExtrapolator2D extrapolator(options);
  extrapolator.AddPose(0, {0.0, 0.0, 0.0});
  int64_t newest = 0;
  for (int i = 0; i <= 10; ++i) {
    const int64_t t = static_cast<int64_t>(i) * kSecond / 100;  // 100 Hz
    extrapolator.AddOdometry(Odom(t, 0.0, 0.0, kRate * static_cast<double>(t) / kSecond));
    // The other source's sample 10 us later, its heading 0.01 deg ahead.
    const int64_t u = t + 10'000;
    extrapolator.AddOdometry(
        Odom(u, 0.0, 0.0, kRate * static_cast<double>(u) / kSecond + 0.01 * M_PI / 180.0));
    newest = u;
  }
  const int64_t ahead = newest + 4'000'000;
  const double expected = kRate * static_cast<double>(ahead) / kSecond;
  // Within twice the newest sample's own 0.01 deg.
  EXPECT_NEAR(extrapolator.ExtrapolatePose(ahead).theta, expected, 0.02 * M_PI / 180.0);
  // Between the samples it interpolates as before.
  EXPECT_NEAR(extrapolator.ExtrapolatePose(kSecond / 20).theta, kRate * 0.05, 1e-9);
}

// Odometry that reports 5 % more than the robot drives (a wheel slip): with the scale
// estimate, poses matched in well-held scans (ratio 0.5) teach it the scale, and the
// prediction and the corrected odometry then follow the robot; from corridor-like scans
// (ratio 0.01) it learns nothing; without the option the odometry is taken as it is.
TEST(PoseExtrapolator2DTest, LearnsTheOdometryScaleWhereTheScansHoldTheTranslation) {
  constexpr double kOverReport = 1.05;
  constexpr double kSpeed = 0.4;  // m/s along x
  for (const double ratio : {0.5, 0.01}) {
    for (const bool estimate : {true, false}) {
      SCOPED_TRACE(::testing::Message() << "ratio " << ratio << " estimate " << estimate);
      PoseExtrapolatorOptions2D options;
      options.integrate_odometry = true;
      options.estimate_odometry_scale = estimate;
      PoseExtrapolator2D extrapolator(options);
      // 50 s: odometry at 50 Hz, matched poses (the truth) at 10 Hz, 20 m in all.
      solvers::Pose2D corrected;
      for (int k = 0; k <= 2500; ++k) {
        const double t = 0.02 * k;
        const int64_t time_ns = static_cast<int64_t>(std::llround(t * kSecond));
        extrapolator.AddOdometry(Odom(time_ns, kOverReport * kSpeed * t, 0.0, 0.0));
        if (k % 5 == 0) extrapolator.AddPose(time_ns, {kSpeed * t, 0.0, 0.0}, ratio);
      }
      ASSERT_TRUE(extrapolator.CorrectedOdometry(&corrected));
      const bool learns = estimate && ratio >= PoseExtrapolator2D::kScaleMinInformationRatio;
      const double scale = extrapolator.odometry_scale();
      EXPECT_NEAR(scale, learns ? 1.0 / kOverReport : 1.0, 1e-9);
      // One more odometry sample 0.1 s later, and the prediction there.
      const int64_t next_ns = 50 * kSecond + kSecond / 10;
      extrapolator.AddOdometry(Odom(next_ns, kOverReport * kSpeed * 50.1, 0.0, 0.0));
      const double predicted = extrapolator.ExtrapolatePose(next_ns).x;
      if (learns) {
        EXPECT_NEAR(predicted, kSpeed * 50.1, 1e-9);
        // The corrected odometry starts at the first pose's odometry (0) and is scaled from
        // kScaleMinMetres on: it ends within the first 5 m's excess of the truth.
        EXPECT_GT(corrected.x, kSpeed * 50.0);
        EXPECT_LT(corrected.x, kSpeed * 50.0 + 0.06 * PoseExtrapolator2D::kScaleMinMetres);
      } else {
        EXPECT_NEAR(predicted, kSpeed * 50.0 + kOverReport * kSpeed * 0.1, 1e-9);
        EXPECT_NEAR(corrected.x, kOverReport * kSpeed * 50.0, 1e-9);
      }
    }
  }
}

// In real time a scan is newer than the wheels' last report: the daemon gives the odometry
// up to the scan's time, then the scan. The scale is learnt there as well, along the last
// two samples (the corrected odometry's steps extrapolate the same way), but not from a
// newest sample older than kMaxCorrectedExtrapolationNs.
TEST(PoseExtrapolator2DTest, LearnsTheScaleWhenEveryScanIsNewerThanTheOdometry) {
  constexpr double kOverReport = 1.05;
  constexpr double kSpeed = 0.4;
  for (const int64_t behind_ns : {int64_t{7'000'000}, int64_t{150'000'000}}) {
    SCOPED_TRACE(::testing::Message() << "odometry behind the scans by " << behind_ns << " ns");
    PoseExtrapolatorOptions2D options;
    options.integrate_odometry = true;
    options.estimate_odometry_scale = true;
    PoseExtrapolator2D extrapolator(options);
    // Odometry at 50 Hz; each scan at 10 Hz comes behind_ns after the newest sample given.
    for (int k = 0; k <= 2500; ++k) {
      const int64_t time_ns = static_cast<int64_t>(k) * kSecond / 50;
      const double t = static_cast<double>(time_ns) / kSecond;
      extrapolator.AddOdometry(Odom(time_ns, kOverReport * kSpeed * t, 0.0, 0.0));
      if (k % 5 == 0) {
        const int64_t scan_ns = time_ns + behind_ns;
        const double scan_t = static_cast<double>(scan_ns) / kSecond;
        extrapolator.AddPose(scan_ns, {kSpeed * scan_t, 0.0, 0.0}, 0.5);
      }
    }
    if (behind_ns <= PoseExtrapolator2D::kMaxCorrectedExtrapolationNs) {
      EXPECT_NEAR(extrapolator.odometry_scale(), 1.0 / kOverReport, 1e-9);
      EXPECT_GT(extrapolator.odometry_scale_metres(), 15.0);
    } else {
      EXPECT_EQ(extrapolator.odometry_scale(), 1.0);
      EXPECT_EQ(extrapolator.odometry_scale_metres(), 0.0);
    }
  }
}

// Without integrate_odometry the scale option has no effect: nothing is learnt and the
// odometry poses handed out are the odometry's own.
TEST(PoseExtrapolator2DTest, TheScaleNeedsIntegratedOdometry) {
  PoseExtrapolatorOptions2D options;
  options.integrate_odometry = false;
  options.estimate_odometry_scale = true;
  PoseExtrapolator2D extrapolator(options);
  EXPECT_FALSE(extrapolator.EstimatesScale());
  for (int k = 0; k <= 1000; ++k) {
    const double t = 0.02 * k;
    const int64_t time_ns = static_cast<int64_t>(std::llround(t * kSecond));
    extrapolator.AddOdometry(Odom(time_ns, 1.05 * 0.4 * t, 0.0, 0.0));
    if (k % 5 == 0) extrapolator.AddPose(time_ns, {0.4 * t, 0.0, 0.0}, 0.5);
  }
  EXPECT_EQ(extrapolator.odometry_scale(), 1.0);
  solvers::Pose2D odometry;
  ASSERT_TRUE(extrapolator.CorrectedOdometry(&odometry));
  EXPECT_NEAR(odometry.x, 1.05 * 0.4 * 20.0, 1e-9);
}

// When the odometry stops covering the time between two poses (a gap in its samples), the
// corrected odometry starts again from the odometry's own pose, in another frame, and says
// so by a new epoch; while it covers them, the epoch stays.
TEST(PoseExtrapolator2DTest, CorrectedOdometryStartsANewEpochAfterAGap) {
  PoseExtrapolatorOptions2D options;
  options.integrate_odometry = true;
  options.estimate_odometry_scale = true;
  PoseExtrapolator2D extrapolator(options);
  const auto drive = [&extrapolator](double from_s, double to_s) {
    for (double t = from_s; t <= to_s + 1e-9; t += 0.02) {
      const int64_t time_ns = static_cast<int64_t>(std::llround(t * kSecond));
      extrapolator.AddOdometry(Odom(time_ns, 1.05 * 0.4 * t, 0.0, 0.0));
      if (std::llround(t * 50) % 5 == 0) extrapolator.AddPose(time_ns, {0.4 * t, 0.0, 0.0}, 0.5);
    }
  };
  drive(0.0, 20.0);
  const uint64_t epoch = extrapolator.corrected_odometry_epoch();
  EXPECT_EQ(epoch, 1u);
  solvers::Pose2D before;
  ASSERT_TRUE(extrapolator.CorrectedOdometry(&before));
  drive(20.02, 30.0);
  EXPECT_EQ(extrapolator.corrected_odometry_epoch(), epoch);
  // Poses for 5 s with no odometry after them, then the odometry again.
  for (int k = 1; k <= 50; ++k) {
    extrapolator.AddPose(30 * kSecond + k * kSecond / 10, {12.0 + 0.04 * k, 0.0, 0.0}, 0.5);
  }
  drive(35.02, 40.0);
  EXPECT_GT(extrapolator.corrected_odometry_epoch(), epoch);
  solvers::Pose2D after;
  ASSERT_TRUE(extrapolator.CorrectedOdometry(&after));
  // The new frame starts at the odometry's own pose: 5 % beyond the corrected one.
  EXPECT_NEAR(after.x, 1.05 * 0.4 * 40.0, 0.2);
}

TEST(PoseExtrapolator2DTest, GyroYawRateDrivesRotation) {
  PoseExtrapolator2D extrapolator(Cartographers());
  extrapolator.AddPose(0, {0.0, 0.0, 0.0});
  extrapolator.AddPose(kSecond, {0.0, 0.0, 0.5});  // the poses turn at 0.5 rad/s
  EXPECT_NEAR(extrapolator.ExtrapolatePose(2 * kSecond).theta, 1.0, 1e-9);
  ImuSample imu;
  imu.angular_velocity_radps[2] = -0.25;
  extrapolator.AddImu(imu);
  EXPECT_NEAR(extrapolator.ExtrapolatePose(2 * kSecond).theta, 0.25, 1e-9);
}

TEST(PoseExtrapolator2DTest, RefusesSamplesFromThePast) {
  PoseExtrapolator2D extrapolator(Cartographers());
  EXPECT_FALSE(extrapolator.initialized());
  extrapolator.AddPose(kSecond, {0.0, 0.0, 0.0});
  extrapolator.AddPose(kSecond / 2, {5.0, 0.0, 0.0});
  EXPECT_EQ(extrapolator.rejected_samples(), 1u);
  EXPECT_EQ(extrapolator.last_pose_time_ns(), kSecond);
  extrapolator.AddOdometry(Odom(2 * kSecond, 0, 0, 0));
  extrapolator.AddOdometry(Odom(kSecond, 0, 0, 0));
  extrapolator.AddOdometry(Odom(3 * kSecond, std::nan(""), 0, 0));
  EXPECT_EQ(extrapolator.rejected_samples(), 3u);
  // A time before the last pose extrapolates as the last pose.
  EXPECT_EQ(extrapolator.ExtrapolatePose(0).x, 0.0);
}

TEST(PoseExtrapolator2DTest, ValidatesOptions) {
  PoseExtrapolatorOptions2D options;
  options.constant_velocity.pose_queue_duration = -1.0;
  EXPECT_NE(ValidatePoseExtrapolatorOptions2D(options).find("pose_queue_duration"),
            std::string_view::npos);
  options = {};
  options.constant_velocity.imu_gravity_time_constant = 0.0;
  EXPECT_NE(ValidatePoseExtrapolatorOptions2D(options).find("imu_gravity_time_constant"),
            std::string_view::npos);
  EXPECT_TRUE(ValidatePoseExtrapolatorOptions2D({}).empty());
}

}  // namespace
}  // namespace core
