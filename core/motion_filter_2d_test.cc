#include "core/motion_filter_2d.h"

#include <gtest/gtest.h>

namespace core {
namespace {

constexpr int64_t kNsPerSecond = 1000000000;

MotionFilterOptions TestOptions() {  // Cartographer's motion_filter_test.cc
  MotionFilterOptions options;
  options.max_time_seconds = 0.5;
  options.max_distance_meters = 0.2;
  options.max_angle_radians = 2.0;
  return options;
}

const Eigen::Quaterniond kIdentity = Eigen::Quaterniond::Identity();

Eigen::Quaterniond AboutY(double angle) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitY()));
}

TEST(MotionFilter2DTest, NotInitialized) {
  MotionFilter2D filter(TestOptions());
  EXPECT_FALSE(filter.IsSimilar(0, Eigen::Vector3d::Zero(), kIdentity));
}

TEST(MotionFilter2DTest, NoChange) {
  MotionFilter2D filter(TestOptions());
  EXPECT_FALSE(filter.IsSimilar(42 * kNsPerSecond, Eigen::Vector3d::Zero(), kIdentity));
  EXPECT_TRUE(filter.IsSimilar(42 * kNsPerSecond, Eigen::Vector3d::Zero(), kIdentity));
}

TEST(MotionFilter2DTest, TimeElapsed) {
  MotionFilter2D filter(TestOptions());
  EXPECT_FALSE(filter.IsSimilar(42 * kNsPerSecond, Eigen::Vector3d::Zero(), kIdentity));
  EXPECT_FALSE(filter.IsSimilar(43 * kNsPerSecond, Eigen::Vector3d::Zero(), kIdentity));
  EXPECT_TRUE(filter.IsSimilar(43 * kNsPerSecond, Eigen::Vector3d::Zero(), kIdentity));
}

TEST(MotionFilter2DTest, LinearMotion) {
  MotionFilter2D filter(TestOptions());
  const int64_t t = 42 * kNsPerSecond;
  EXPECT_FALSE(filter.IsSimilar(t, Eigen::Vector3d::Zero(), kIdentity));
  EXPECT_FALSE(filter.IsSimilar(t, Eigen::Vector3d(0.3, 0., 0.), kIdentity));
  EXPECT_TRUE(filter.IsSimilar(t, Eigen::Vector3d(0.45, 0., 0.), kIdentity));
  EXPECT_FALSE(filter.IsSimilar(t, Eigen::Vector3d(0.6, 0., 0.), kIdentity));
  EXPECT_TRUE(filter.IsSimilar(t, Eigen::Vector3d(0.6, 0.15, 0.), kIdentity));
  EXPECT_EQ(filter.num_total(), 5u);
  EXPECT_EQ(filter.num_different(), 3u);
}

TEST(MotionFilter2DTest, RotationalMotion) {
  MotionFilter2D filter(TestOptions());
  const int64_t t = 42 * kNsPerSecond;
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  EXPECT_FALSE(filter.IsSimilar(t, zero, kIdentity));
  EXPECT_TRUE(filter.IsSimilar(t, zero, AboutY(1.9)));
  EXPECT_FALSE(filter.IsSimilar(t, zero, AboutY(2.1)));
  EXPECT_TRUE(filter.IsSimilar(t, zero, AboutY(4.0)));
  EXPECT_FALSE(filter.IsSimilar(t, zero, AboutY(5.9)));
  EXPECT_TRUE(filter.IsSimilar(t, zero, kIdentity));
}

TEST(MotionFilter2DTest, PlanarPosesWithDefaults) {
  const MotionFilterOptions defaults;
  EXPECT_EQ(defaults.max_time_seconds, 5.0);
  EXPECT_EQ(defaults.max_distance_meters, 0.2);
  EXPECT_NEAR(defaults.max_angle_radians, 0.017453, 1e-6);
  MotionFilter2D filter(defaults);
  EXPECT_FALSE(filter.IsSimilar(0, solvers::Pose2D{0., 0., 0.}));
  EXPECT_TRUE(filter.IsSimilar(kNsPerSecond, solvers::Pose2D{0.1, 0.1, 0.015}));
  EXPECT_FALSE(filter.IsSimilar(kNsPerSecond, solvers::Pose2D{0.1, 0.1, 0.02}));  // > 1 degree
  // Angles wrap: 2 pi - 0.01 from the reference 0.02 is 0.03 rad away, beyond 1 degree;
  // 0.02 + 2 pi is the same heading.
  EXPECT_TRUE(filter.IsSimilar(2 * kNsPerSecond, solvers::Pose2D{0.1, 0.1, 0.02 + 2 * M_PI}));
  EXPECT_FALSE(filter.IsSimilar(2 * kNsPerSecond, solvers::Pose2D{0.1, 0.1, 2 * M_PI - 0.01}));
  EXPECT_FALSE(filter.IsSimilar(8 * kNsPerSecond, solvers::Pose2D{0.1, 0.1, 2 * M_PI - 0.01}));
  EXPECT_FALSE(filter.IsSimilar(8 * kNsPerSecond, solvers::Pose2D{0.1, 0.31, 2 * M_PI - 0.01}));
}

TEST(MotionFilter2DTest, Validation) {
  EXPECT_TRUE(ValidateMotionFilterOptions(MotionFilterOptions{}).empty());
  EXPECT_NE(ValidateMotionFilterOptions({-1.0, 0.2, 0.1}).find("max_time_seconds"),
            std::string_view::npos);
  EXPECT_NE(ValidateMotionFilterOptions({5.0, NAN, 0.1}).find("max_distance_meters"),
            std::string_view::npos);
  EXPECT_NE(ValidateMotionFilterOptions({5.0, 0.2, -0.1}).find("max_angle_radians"),
            std::string_view::npos);
}

}  // namespace
}  // namespace core
