#include "drivers/limo_base_can/chassis_odometry.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace limo {
namespace {

constexpr double kNsToS = 1e-9;
// Gyro readings above this are never taken for bias, whatever the wheels say (the base
// reports its motion a frame late when it starts to turn).
constexpr double kMaxBiasSampleRadps = 0.1;

double NormalizeAngle(double a) {
  a = std::remainder(a, 2.0 * std::numbers::pi);
  return a <= -std::numbers::pi ? a + 2.0 * std::numbers::pi : a;
}

}  // namespace

std::string_view ToString(OdometrySource s) {
  switch (s) {
    case OdometrySource::kAuto:
      return "auto";
    case OdometrySource::kWheelDistance:
      return "wheel_distance";
    case OdometrySource::kMotionState:
      return "motion_state";
  }
  return "unknown";
}

std::string_view ToString(HeadingSource s) {
  switch (s) {
    case HeadingSource::kAuto:
      return "auto";
    case HeadingSource::kAngularVelocity:
      return "angular_velocity";
    case HeadingSource::kGyro:
      return "gyro";
  }
  return "unknown";
}

ChassisOdometry::ChassisOdometry(const ChassisOdometryOptions& options) : options_(options) {}

bool ChassisOdometry::using_wheel_distance(int64_t now_ns) const {
  switch (options_.distance_source) {
    case OdometrySource::kWheelDistance:
      return true;
    case OdometrySource::kMotionState:
      return false;
    case OdometrySource::kAuto:
      break;
  }
  return have_wheels_ && now_ns - wheel_time_ns_ <= options_.source_timeout_ns;
}

bool ChassisOdometry::using_gyro(int64_t now_ns) const {
  switch (options_.heading_source) {
    case HeadingSource::kGyro:
      return true;
    case HeadingSource::kAngularVelocity:
      return false;
    case HeadingSource::kAuto:
      break;
  }
  return have_gyro_ && now_ns - gyro_time_ns_ <= options_.source_timeout_ns;
}

double ChassisOdometry::HeadingAt(int64_t time_ns) const {
  if (heading_time_ns_ == 0 || time_ns <= heading_time_ns_) return heading_;
  const int64_t dt = time_ns - heading_time_ns_;
  if (dt > options_.max_interval_ns) return heading_;
  return heading_ + heading_rate_ * static_cast<double>(dt) * kNsToS;
}

void ChassisOdometry::AdvanceHeading(double rate_prev, double rate_now, int64_t from_ns,
                                     int64_t to_ns) {
  const int64_t dt = to_ns - from_ns;
  if (from_ns != 0 && dt > 0 && dt <= options_.max_interval_ns) {
    heading_ += 0.5 * (rate_prev + rate_now) * static_cast<double>(dt) * kNsToS;
  } else if (from_ns != 0 && dt > options_.max_interval_ns) {
    ++counters_.gaps;
  }
  heading_time_ns_ = to_ns;
  heading_rate_ = rate_now;
}

void ChassisOdometry::Move(double ds, double dlateral, double heading_mid) {
  const double c = std::cos(heading_mid);
  const double s = std::sin(heading_mid);
  x_ += c * ds - s * dlateral;
  y_ += s * ds + c * dlateral;
}

bool ChassisOdometry::Plausible(bool plausible, int* run) {
  if (plausible) {
    *run = 0;
    return true;
  }
  if (++*run >= options_.outlier_run) {
    *run = 0;
    return true;  // persistent: the base really says so (or restarted its counters)
  }
  ++counters_.implausible;
  return false;
}

bool ChassisOdometry::OnMotionState(const MotionState& m, int64_t time_ns) {
  ++counters_.motion_states;
  if (have_motion_ && time_ns < motion_time_ns_) {
    ++counters_.out_of_order;
    return false;
  }
  const bool plausible = std::abs(m.linear_mps) <= options_.max_plausible_speed_mps &&
                         std::abs(m.lateral_mps) <= options_.max_plausible_speed_mps &&
                         std::abs(m.angular_radps) <= options_.max_plausible_rate_radps;
  if (!Plausible(plausible, &motion_outliers_)) return false;
  const bool gyro = using_gyro(time_ns);
  if (gyro != last_heading_gyro_) ++counters_.source_switches;
  last_heading_gyro_ = gyro;
  if (!gyro) {
    // The previous rate is the last 0x221 angular velocity (or, after a switch, the last
    // gyro rate): the trapezoid bridges them.
    AdvanceHeading(heading_time_ns_ == 0 ? m.angular_radps : heading_rate_, m.angular_radps,
                   heading_time_ns_, time_ns);
  }
  const double heading_now = HeadingAt(time_ns);
  const bool wheels = using_wheel_distance(time_ns);
  if (wheels != last_distance_wheels_) ++counters_.source_switches;
  last_distance_wheels_ = wheels;
  bool moved = false;
  if (!wheels && have_motion_) {
    const int64_t dt = time_ns - motion_time_ns_;
    if (dt <= options_.max_interval_ns) {
      const double dts = static_cast<double>(dt) * kNsToS;
      const double ds = 0.5 * (motion_.linear_mps + m.linear_mps) * dts;
      const double dl = 0.5 * (motion_.lateral_mps + m.lateral_mps) * dts;
      Move(ds, dl, 0.5 * (motion_heading_ + heading_now));
      moved = ds != 0.0 || dl != 0.0;
    } else {
      ++counters_.gaps;
    }
  }
  motion_ = m;
  motion_time_ns_ = time_ns;
  motion_heading_ = heading_now;
  have_motion_ = true;
  have_pose_ = true;
  pose_time_ns_ = std::max(pose_time_ns_, time_ns);
  return moved || !gyro;
}

bool ChassisOdometry::OnWheelOdometry(const WheelOdometry& w, int64_t time_ns) {
  ++counters_.wheel_odometry;
  if (have_wheels_ && time_ns < wheel_time_ns_) {
    ++counters_.out_of_order;
    return false;
  }
  if (have_wheels_ && time_ns > wheel_time_ns_) {
    const double dt = static_cast<double>(time_ns - wheel_time_ns_) * kNsToS;
    const double limit = options_.max_plausible_speed_mps * std::max(dt, 0.02);
    const bool plausible = std::abs(w.left_m - wheels_.left_m) <= limit &&
                           std::abs(w.right_m - wheels_.right_m) <= limit;
    if (!Plausible(plausible, &wheel_outliers_)) return false;
  }
  const double heading_now = HeadingAt(time_ns);
  bool moved = false;
  // Integrates when this is the distance source and the previous frame is recent (after a
  // gap, or when 0x311 starts, this frame only becomes the reference).
  const bool recent = have_wheels_ && time_ns - wheel_time_ns_ <= options_.max_interval_ns;
  if (have_wheels_ && !recent) ++counters_.gaps;
  if (recent && options_.distance_source != OdometrySource::kMotionState) {
    const double dl = w.left_m - wheels_.left_m;
    const double dr = w.right_m - wheels_.right_m;
    const double ds = 0.5 * (dl + dr);
    Move(ds, 0.0, 0.5 * (wheel_heading_ + heading_now));
    wheels_moved_ = dl != 0.0 || dr != 0.0;
    const int64_t dt = time_ns - wheel_time_ns_;
    wheel_speed_ = dt > 0 ? ds / (static_cast<double>(dt) * kNsToS) : wheel_speed_;
    moved = ds != 0.0;
  }
  wheels_ = w;
  wheel_time_ns_ = time_ns;
  wheel_heading_ = heading_now;
  have_wheels_ = true;
  have_pose_ = have_pose_ || options_.distance_source != OdometrySource::kMotionState;
  pose_time_ns_ = std::max(pose_time_ns_, time_ns);
  return moved;
}

bool ChassisOdometry::OnGyro(const ImuGyro& g, int64_t time_ns) {
  ++counters_.gyro;
  if (have_gyro_ && time_ns < gyro_time_ns_) {
    ++counters_.out_of_order;
    return false;
  }
  const double raw = g.z_radps;
  const bool plausible =
      std::abs(raw) <= options_.max_plausible_rate_radps &&
      (!have_gyro_ || std::abs(raw - (gyro_rate_ + gyro_bias_)) <= options_.max_gyro_jump_radps);
  if (!Plausible(plausible, &gyro_outliers_)) return false;
  const bool standstill = have_motion_ && motion_.linear_mps == 0.0 &&
                          motion_.angular_radps == 0.0 && motion_.lateral_mps == 0.0 &&
                          !wheels_moved_ && std::abs(raw) < kMaxBiasSampleRadps;
  if (options_.estimate_gyro_bias && standstill) {
    if (bias_samples_ < options_.bias_window) ++bias_samples_;
    gyro_bias_ += (raw - gyro_bias_) / bias_samples_;
  }
  const double rate = raw - gyro_bias_;
  // A gyro frame makes the gyro present, so kAuto takes it as kGyro does.
  const bool gyro = options_.heading_source != HeadingSource::kAngularVelocity;
  if (gyro) {
    if (!last_heading_gyro_ && options_.heading_source == HeadingSource::kAuto) {
      ++counters_.source_switches;
    }
    last_heading_gyro_ = true;
    AdvanceHeading(heading_time_ns_ == 0 ? rate : heading_rate_, rate, heading_time_ns_, time_ns);
    pose_time_ns_ = std::max(pose_time_ns_, time_ns);
  }
  gyro_rate_ = rate;
  gyro_time_ns_ = time_ns;
  have_gyro_ = true;
  return gyro && have_pose_;
}

void ChassisOdometry::ResetPose(double x_m, double y_m, double heading_rad) {
  x_ = x_m;
  y_ = y_m;
  const double shift = heading_rad - heading_;
  heading_ = heading_rad;
  motion_heading_ += shift;
  wheel_heading_ += shift;
}

std::optional<core::OdometrySample> ChassisOdometry::sample() const {
  if (!have_pose_) return std::nullopt;
  core::OdometrySample s;
  s.time_ns = pose_time_ns_;
  s.x_m = x_;
  s.y_m = y_;
  s.heading_rad = NormalizeAngle(HeadingAt(pose_time_ns_));
  const bool wheels = using_wheel_distance(pose_time_ns_) && have_wheels_;
  s.linear_velocity_mps = wheels ? wheel_speed_ : motion_.linear_mps;
  s.lateral_velocity_mps = motion_.lateral_mps;
  s.angular_velocity_radps = heading_rate_;
  return s;
}

}  // namespace limo
