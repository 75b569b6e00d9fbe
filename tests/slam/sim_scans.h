#ifndef LIMO_TESTS_SLAM_SIM_SCANS_H_
#define LIMO_TESTS_SLAM_SIM_SCANS_H_

// Test support: a small furnished room, a robot driving a circle in it, and lidar scans
// ray cast at each beam's own time (so that a fast robot's scans are warped as a real
// rotating lidar's are), plus odometry with a scale error.

#include <cmath>
#include <cstdint>

#include "core/laser_scan.h"
#include "core/odometry_sample.h"
#include "sim_hal/world_2d.h"

namespace tests::slam {

inline constexpr int64_t kSecond = 1'000'000'000;

inline sim::World2D MakeRoom() {
  sim::World2D world;
  world.AddBox(-4.0, -2.0, 5.0, 6.5);  // walls
  world.AddBox(3.0, 3.0, 4.0, 4.2);    // a cupboard
  world.AddBox(-3.5, 4.5, -2.2, 5.5);  // a table
  world.AddBox(0.4, -1.8, 1.6, -1.2);  // a bench
  world.AddBox(-0.2, 1.8, 0.2, 2.2);   // a pillar inside the circle
  return world;
}

// A robot pose (tracking frame) over time.
struct Motion {
  double radius = 2.0;      // metres; 0 turns on the spot
  double speed = 0.4;       // metres per second along the circle
  double spin_radps = 0.0;  // used when radius is 0
  sim::Pose2D PoseAt(int64_t time_ns) const {
    const double t = static_cast<double>(time_ns) / kSecond;
    if (radius == 0.0) return {0.0, 0.0, spin_radps * t};
    const double w = speed / radius;
    return {radius * std::sin(w * t), radius * (1.0 - std::cos(w * t)), w * t};
  }
};

struct LidarSpec {
  int beams = 360;
  double max_range = 12.0;
  double revolution_s = 0.1;  // beams spread over this time, the last at the scan's time
  sim::Pose2D mounting{0.0, 0.0, 0.0};
};

inline sim::Pose2D Compose(const sim::Pose2D& a, const sim::Pose2D& b) {
  const double c = std::cos(a.theta);
  const double s = std::sin(a.theta);
  return {a.x + c * b.x - s * b.y, a.y + s * b.x + c * b.y, a.theta + b.theta};
}

// The scan whose last beam is at `end_ns`.
inline void MakeScan(const sim::World2D& world, const Motion& motion, const LidarSpec& lidar,
                     int64_t end_ns, uint32_t sequence, core::LaserScan* scan) {
  scan->beams.clear();
  const int64_t span_ns = static_cast<int64_t>(lidar.revolution_s * kSecond);
  for (int k = 0; k < lidar.beams; ++k) {
    const int64_t t = end_ns - span_ns + span_ns * (k + 1) / lidar.beams;
    const sim::Pose2D sensor = Compose(motion.PoseAt(t), lidar.mounting);
    const double angle = -M_PI + 2.0 * M_PI * k / lidar.beams;
    core::LaserBeam beam;
    beam.angle_rad = static_cast<float>(angle);
    beam.time_ns = t;
    const auto hit = world.CastRay({sensor.x, sensor.y}, sensor.theta + angle, lidar.max_range);
    beam.range_m = hit.has_value() ? static_cast<float>(hit->range) : 0.0f;
    scan->beams.push_back(beam);
  }
  scan->start_time_ns = scan->beams.front().time_ns;
  scan->end_time_ns = end_ns;
  scan->sequence = sequence;
  scan->label_time_s = static_cast<double>(end_ns) / kSecond;
}

// Odometry that over-reports distance by `scale_error` and turning by `turn_error`.
inline core::OdometrySample MakeOdometry(const Motion& motion, int64_t time_ns, double scale_error,
                                         double turn_error) {
  const sim::Pose2D truth = motion.PoseAt(time_ns);
  const double t = static_cast<double>(time_ns) / kSecond;
  core::OdometrySample sample;
  sample.time_ns = time_ns;
  if (motion.radius == 0.0) {
    sample.heading_rad = truth.theta * (1.0 + turn_error);
    return sample;
  }
  const double w = motion.speed / motion.radius * (1.0 + turn_error);
  const double r = motion.radius * (1.0 + scale_error) / (1.0 + turn_error);
  sample.x_m = r * std::sin(w * t);
  sample.y_m = r * (1.0 - std::cos(w * t));
  sample.heading_rad = w * t;
  sample.linear_velocity_mps = motion.speed * (1.0 + scale_error);
  sample.angular_velocity_radps = w;
  return sample;
}

}  // namespace tests::slam

#endif  // LIMO_TESTS_SLAM_SIM_SCANS_H_
