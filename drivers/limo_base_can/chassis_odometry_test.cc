#include "drivers/limo_base_can/chassis_odometry.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace limo {
namespace {

constexpr int64_t kMs = 1'000'000;

TEST(ChassisOdometry, NothingBeforeTheFirstMotionFrame) {
  ChassisOdometry odo({});
  EXPECT_FALSE(odo.sample().has_value());
  odo.OnMotionState({0.1, 0.0, 0.0, 0.0}, 5 * kMs);
  ASSERT_TRUE(odo.sample().has_value());
  EXPECT_EQ(odo.sample()->time_ns, 5 * kMs);
}

TEST(ChassisOdometry, IntegratesVelocitiesOverTheRealIntervals) {
  ChassisOdometry odo({});
  // Jittery intervals (10, 30, 10, 30 ms ...) over 2 s at 0.2 m/s: x = 0.4 m exactly.
  int64_t t = 1000 * kMs;
  odo.OnMotionState({0.2, 0.0, 0.0, 0.0}, t);
  for (int i = 0; i < 100; ++i) {
    t += (i % 2 ? 30 : 10) * kMs;
    odo.OnMotionState({0.2, 0.0, 0.0, 0.0}, t);
  }
  const auto s = odo.sample();
  ASSERT_TRUE(s);
  EXPECT_NEAR(s->x_m, 0.4, 1e-12);
  EXPECT_NEAR(s->y_m, 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(s->linear_velocity_mps, 0.2);
}

TEST(ChassisOdometry, AccelerationIsIntegratedByTrapezoid) {
  ChassisOdometry odo({});
  // v ramps 0 -> 1 m/s over 1 s (50 Hz): distance 0.5 m.
  for (int i = 0; i <= 50; ++i) {
    odo.OnMotionState({i / 50.0, 0.0, 0.0, 0.0}, (100 + 20 * i) * kMs);
  }
  EXPECT_NEAR(odo.sample()->x_m, 0.5, 1e-12);
}

TEST(ChassisOdometry, CircleFromAngularVelocityClosesOnItself) {
  ChassisOdometry odo({});
  const double v = 0.2;
  const double w = 0.5;
  const double period_s = 2.0 * std::numbers::pi / w;
  const int steps = static_cast<int>(std::round(period_s / 0.002));
  for (int i = 0; i <= steps; ++i) {
    odo.OnMotionState({v, w, 0.0, 0.0}, (1 + 2 * static_cast<int64_t>(i)) * kMs);
  }
  const auto s = odo.sample();
  // Radius 0.4 m; the discretisation leaves well under a millimetre.
  EXPECT_NEAR(s->x_m, 0.0, 2e-3);
  EXPECT_NEAR(s->y_m, 0.0, 2e-3);
  EXPECT_NEAR(std::abs(s->heading_rad), 0.0, 2e-3);
  EXPECT_DOUBLE_EQ(s->angular_velocity_radps, 0.5);
  // A quarter of the way round it was at (0.4, 0.4).
  ChassisOdometry q({});
  const int quarter = steps / 4;
  for (int i = 0; i <= quarter; ++i) {
    q.OnMotionState({v, w, 0.0, 0.0}, (1 + 2 * static_cast<int64_t>(i)) * kMs);
  }
  const double turned = w * quarter * 0.002;
  EXPECT_NEAR(q.sample()->x_m, 0.4 * std::sin(turned), 1e-5);
  EXPECT_NEAR(q.sample()->y_m, 0.4 * (1.0 - std::cos(turned)), 1e-5);
}

TEST(ChassisOdometry, WheelDistancesWinWhenTheBaseSendsThem) {
  ChassisOdometry odo({});
  // 0x221 says 0.5 m/s, the wheels 1.0 m in 1 s: the wheels win.
  for (int i = 0; i <= 50; ++i) {
    const int64_t t = (10 + 20 * i) * kMs;
    odo.OnMotionState({0.5, 0.0, 0.0, 0.0}, t);
    odo.OnWheelOdometry({0.02 * i, 0.02 * i}, t + kMs);
  }
  EXPECT_TRUE(odo.using_wheel_distance(1011 * kMs));
  EXPECT_NEAR(odo.sample()->x_m, 1.0, 1e-9);
  EXPECT_NEAR(odo.sample()->linear_velocity_mps, 1.0, 1e-9);

  // Forced to the velocities, the same frames give 0.5 m.
  ChassisOdometryOptions opt;
  opt.distance_source = OdometrySource::kMotionState;
  ChassisOdometry vel(opt);
  for (int i = 0; i <= 50; ++i) {
    const int64_t t = (10 + 20 * i) * kMs;
    vel.OnMotionState({0.5, 0.0, 0.0, 0.0}, t);
    vel.OnWheelOdometry({0.02 * i, 0.02 * i}, t + kMs);
  }
  EXPECT_NEAR(vel.sample()->x_m, 0.5, 1e-9);
}

TEST(ChassisOdometry, FallsBackToVelocitiesWhenWheelFramesStop) {
  ChassisOdometry odo({});
  int64_t t = 10 * kMs;
  odo.OnWheelOdometry({0.0, 0.0}, t);
  odo.OnMotionState({0.0, 0.0, 0.0, 0.0}, t);
  EXPECT_TRUE(odo.using_wheel_distance(t));
  // No more 0x311: after source_timeout_ns the velocities take over.
  for (int i = 1; i <= 100; ++i) {
    t += 20 * kMs;
    odo.OnMotionState({0.3, 0.0, 0.0, 0.0}, t);
  }
  EXPECT_FALSE(odo.using_wheel_distance(t));
  // The first 200 ms still count the (stale) wheels as the source: 1.8 s of 0.3 m/s remain,
  // less the half-ramp of the first interval.
  EXPECT_NEAR(odo.sample()->x_m, 0.3 * 1.8, 0.3 * 0.021);
  EXPECT_GE(odo.counters().source_switches, 1u);
}

TEST(ChassisOdometry, GyroGivesTheHeadingWhenPresent) {
  ChassisOdometry odo({});
  // The base's angular velocity is wrong (0.4); the gyro says 0.5 rad/s for 1 s.
  for (int i = 0; i <= 100; ++i) {
    const int64_t t = (10 + 10 * i) * kMs;
    if (i % 2 == 0) odo.OnMotionState({0.0, 0.4, 0.0, 0.0}, t);
    odo.OnGyro({0.0, 0.0, 0.5, 0}, t + kMs);
  }
  EXPECT_TRUE(odo.using_gyro(1011 * kMs));
  // The first millisecond (before the first gyro frame) turns at the base's 0.4 rad/s.
  EXPECT_NEAR(odo.sample()->heading_rad, 0.5, 1e-3);
  EXPECT_DOUBLE_EQ(odo.sample()->angular_velocity_radps, 0.5);

  ChassisOdometryOptions opt;
  opt.heading_source = HeadingSource::kAngularVelocity;
  ChassisOdometry w(opt);
  for (int i = 0; i <= 100; ++i) {
    const int64_t t = (10 + 10 * i) * kMs;
    if (i % 2 == 0) w.OnMotionState({0.0, 0.4, 0.0, 0.0}, t);
    w.OnGyro({0.0, 0.0, 0.5, 0}, t + kMs);
  }
  EXPECT_NEAR(w.sample()->heading_rad, 0.4, 1e-9);
}

TEST(ChassisOdometry, GyroBiasIsLearntAtStandstillAndRemoved) {
  ChassisOdometry odo({});
  const double bias = 0.01;  // rad/s
  int64_t t = 10 * kMs;
  // 3 s at rest, then 2 s turning at 0.3 rad/s (gyro reads 0.31).
  for (int i = 0; i < 300; ++i, t += 10 * kMs) {
    if (i % 2 == 0) odo.OnMotionState({0.0, 0.0, 0.0, 0.0}, t);
    odo.OnGyro({0.0, 0.0, bias, 0}, t);
  }
  EXPECT_NEAR(odo.gyro_bias_radps(), bias, 1e-12);
  const double rest_heading = odo.sample()->heading_rad;
  // While the bias was learnt the heading drifted by less than the raw bias would give.
  EXPECT_LT(std::abs(rest_heading), bias * 3.0 * 0.1);
  for (int i = 0; i <= 200; ++i, t += 10 * kMs) {
    if (i % 2 == 0) odo.OnMotionState({0.0, 0.3, 0.0, 0.0}, t);
    odo.OnGyro({0.0, 0.0, 0.3 + bias, 0}, t);
  }
  EXPECT_NEAR(odo.sample()->heading_rad - rest_heading, 0.3 * 2.0, 0.3 * 0.011);

  ChassisOdometryOptions opt;
  opt.estimate_gyro_bias = false;
  ChassisOdometry raw(opt);
  t = 10 * kMs;
  for (int i = 0; i < 300; ++i, t += 10 * kMs) {
    if (i % 2 == 0) raw.OnMotionState({0.0, 0.0, 0.0, 0.0}, t);
    raw.OnGyro({0.0, 0.0, bias, 0}, t);
  }
  EXPECT_NEAR(raw.sample()->heading_rad, bias * 2.99, 1e-6);
}

TEST(ChassisOdometry, GapsAreNotIntegratedAndOldFramesAreRefused) {
  ChassisOdometry odo({});
  odo.OnMotionState({1.0, 0.0, 0.0, 0.0}, 100 * kMs);
  odo.OnMotionState({1.0, 0.0, 0.0, 0.0}, 2100 * kMs);  // 2 s gap
  EXPECT_NEAR(odo.sample()->x_m, 0.0, 1e-12);
  EXPECT_GE(odo.counters().gaps, 1u);
  odo.OnMotionState({1.0, 0.0, 0.0, 0.0}, 2120 * kMs);
  EXPECT_NEAR(odo.sample()->x_m, 0.02, 1e-12);
  EXPECT_FALSE(odo.OnMotionState({1.0, 0.0, 0.0, 0.0}, 2000 * kMs));
  EXPECT_EQ(odo.counters().out_of_order, 1u);
  EXPECT_NEAR(odo.sample()->x_m, 0.02, 1e-12);
}

TEST(ChassisOdometry, LateralVelocityMovesSidewaysInTheRobotFrame) {
  ChassisOdometry odo({});
  odo.ResetPose(0.0, 0.0, std::numbers::pi / 2);  // facing +y
  for (int i = 0; i <= 50; ++i) odo.OnMotionState({0.0, 0.0, 0.2, 0.0}, (20 + 20 * i) * kMs);
  // Left of +y is -x.
  EXPECT_NEAR(odo.sample()->x_m, -0.2, 1e-9);
  EXPECT_NEAR(odo.sample()->y_m, 0.0, 1e-9);
  EXPECT_DOUBLE_EQ(odo.sample()->lateral_velocity_mps, 0.2);
}

// A corrupted id can make another message look like 0x311 or 0x322: single implausible
// frames are dropped and counted; a persistent change is taken as real.
TEST(ChassisOdometry, ImplausibleFramesAreDroppedUnlessTheyPersist) {
  ChassisOdometry odo({});
  odo.OnMotionState({0.0, 0.0, 0.0, 0.0}, 1 * kMs);
  odo.OnWheelOdometry({1.0, 1.0}, 10 * kMs);
  odo.OnWheelOdometry({1.01, 1.01}, 30 * kMs);
  EXPECT_FALSE(odo.OnWheelOdometry({123.0, 45.6}, 50 * kMs));  // 6 km/s
  EXPECT_EQ(odo.counters().implausible, 1u);
  odo.OnWheelOdometry({1.03, 1.03}, 70 * kMs);
  EXPECT_NEAR(odo.sample()->x_m, 0.03, 1e-9);
  // The base restarted its counters: after three frames in a row they are the reference.
  EXPECT_FALSE(odo.OnWheelOdometry({500.0, 500.0}, 90 * kMs));
  EXPECT_FALSE(odo.OnWheelOdometry({500.0, 500.0}, 110 * kMs));
  odo.OnWheelOdometry({500.0, 500.0}, 130 * kMs);
  odo.OnWheelOdometry({500.02, 500.02}, 150 * kMs);
  EXPECT_NEAR(odo.sample()->x_m, 0.03 + 0.02 + (500.0 - 1.03), 1e-6);  // taken as a move
  EXPECT_EQ(odo.counters().implausible, 3u);

  ChassisOdometry g({});
  g.OnMotionState({0.0, 0.0, 0.0, 0.0}, 1 * kMs);
  for (int i = 0; i < 10; ++i) g.OnGyro({0.0, 0.0, 0.0, 0}, (10 + 10 * i) * kMs);
  // An Euler frame read as gyro: yaw -45 deg as -45 deg/s.
  EXPECT_FALSE(g.OnGyro({0.0, 0.0, -0.785, 0}, 110 * kMs));
  g.OnGyro({0.0, 0.0, 0.0, 0}, 120 * kMs);
  EXPECT_NEAR(g.sample()->heading_rad, 0.0, 1e-12);
  EXPECT_EQ(g.counters().implausible, 1u);
  EXPECT_FALSE(g.OnMotionState({25.0, 0.0, 0.0, 0.0}, 130 * kMs));
  EXPECT_EQ(g.counters().implausible, 2u);
}

}  // namespace
}  // namespace limo
