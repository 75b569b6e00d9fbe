#include "sim_hal/laser_log_simulator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>

#include "sim_hal/split_mix64.h"

namespace sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kStepSeconds = 0.01;

double Wrap(double a) { return std::remainder(a, 2.0 * kPi); }

// Moves `value` towards `target` by at most `max_change`.
double Approach(double value, double target, double max_change) {
  return value + std::clamp(target - value, -max_change, max_change);
}

bool CheckOptions(const LaserLogOptions& o, std::string* error) {
  const auto positive = [error](double v, const char* name) {
    if (std::isfinite(v) && v > 0.0) return true;
    *error =
        std::string("laser log: ") + name + " must be positive and finite, is " + std::to_string(v);
    return false;
  };
  const auto non_negative = [error](double v, const char* name) {
    if (std::isfinite(v) && v >= 0.0) return true;
    *error =
        std::string("laser log: ") + name + " must be >= 0 and finite, is " + std::to_string(v);
    return false;
  };
  if (o.beams < 2 || o.beams > 1440) {
    *error = "laser log: beams must be in [2, 1440], is " + std::to_string(o.beams);
    return false;
  }
  if (o.people < 0 || o.people > 1000) {
    *error = "laser log: people must be in [0, 1000], is " + std::to_string(o.people);
    return false;
  }
  if (!(o.spurious_return_share >= 0.0 && o.spurious_return_share <= 0.5)) {
    *error = "laser log: spurious_return_share must be in [0, 0.5], is " +
             std::to_string(o.spurious_return_share);
    return false;
  }
  return positive(o.rate_hz, "rate_hz") && positive(o.max_range_m, "max_range_m") &&
         non_negative(o.range_noise_m, "range_noise_m") &&
         non_negative(o.min_incidence_cos, "min_incidence_cos") &&
         positive(o.no_return_range_m, "no_return_range_m") &&
         positive(o.linear_mps, "linear_mps") && positive(o.angular_radps, "angular_radps") &&
         positive(o.linear_accel_mps2, "linear_accel_mps2") &&
         positive(o.angular_accel_radps2, "angular_accel_radps2") &&
         positive(o.waypoint_tolerance_m, "waypoint_tolerance_m") &&
         non_negative(o.max_translation_scale_error, "max_translation_scale_error") &&
         non_negative(o.max_heading_drift_rad_per_m, "max_heading_drift_rad_per_m") &&
         non_negative(o.translation_noise_per_sqrt_m, "translation_noise_per_sqrt_m") &&
         non_negative(o.lateral_noise_per_sqrt_m, "lateral_noise_per_sqrt_m") &&
         non_negative(o.heading_noise_per_sqrt_m, "heading_noise_per_sqrt_m") &&
         non_negative(o.heading_noise_per_sqrt_rad, "heading_noise_per_sqrt_rad") &&
         non_negative(o.start_time_s, "start_time_s") &&
         non_negative(o.settle_seconds, "settle_seconds") &&
         non_negative(o.max_seconds, "max_seconds");
}

constexpr double kPersonRadius = 0.25;
// Nearer than this to the laser a person has stepped aside (the robot would stop).
constexpr double kPersonClearance = 0.6;

// People walking to and fro along the path's legs (from the start through every waypoint).
class People {
 public:
  People(const WorldFile& world, int count, uint64_t seed) : rng_(seed * 0x94d049bb133111ebULL) {
    Vec2 from{world.start.x, world.start.y};
    for (const Vec2& w : world.waypoints) {
      const double length = std::hypot(w.x - from.x, w.y - from.y);
      if (length > 1.0) legs_.push_back({from, w, length});
      from = w;
    }
    if (legs_.empty()) return;
    for (int i = 0; i < count; ++i) {
      Person p;
      p.leg = static_cast<std::size_t>(rng_.Between(0.0, static_cast<double>(legs_.size())));
      p.leg = std::min(p.leg, legs_.size() - 1);
      p.phase_m = rng_.Between(0.0, 2.0 * legs_[p.leg].length);
      p.speed_mps = rng_.Between(0.5, 1.3);
      p.offset_m = rng_.Between(-0.5, 0.5);  // beside the leg's line
      people_.push_back(p);
    }
  }

  // The nearest person the ray from `origin` along `angle` meets within `max_range`.
  std::optional<double> Hit(double time_s, const Vec2& origin, double angle,
                            double max_range) const {
    std::optional<double> nearest;
    const double dx = std::cos(angle);
    const double dy = std::sin(angle);
    for (const Person& p : people_) {
      const Vec2 c = Where(p, time_s);
      const double ox = c.x - origin.x;
      const double oy = c.y - origin.y;
      if (std::hypot(ox, oy) < kPersonClearance) continue;
      const double along = ox * dx + oy * dy;
      const double across2 = ox * ox + oy * oy - along * along;
      const double r2 = kPersonRadius * kPersonRadius;
      if (along <= 0.0 || across2 > r2) continue;
      const double range = along - std::sqrt(r2 - across2);
      if (range > 0.0 && range <= max_range && (!nearest || range < *nearest)) nearest = range;
    }
    return nearest;
  }

 private:
  struct Leg {
    Vec2 from, to;
    double length;
  };
  struct Person {
    std::size_t leg = 0;
    double phase_m = 0.0;
    double speed_mps = 1.0;
    double offset_m = 0.0;
  };

  Vec2 Where(const Person& p, double time_s) const {
    const Leg& leg = legs_[p.leg];
    // Back and forth: a triangle wave over twice the leg's length.
    const double s = std::fmod(p.phase_m + p.speed_mps * time_s, 2.0 * leg.length);
    const double f = (s <= leg.length ? s : 2.0 * leg.length - s) / leg.length;
    const double ux = (leg.to.x - leg.from.x) / leg.length;
    const double uy = (leg.to.y - leg.from.y) / leg.length;
    return {leg.from.x + f * (leg.to.x - leg.from.x) - uy * p.offset_m,
            leg.from.y + f * (leg.to.y - leg.from.y) + ux * p.offset_m};
  }

  SplitMix64 rng_;
  std::vector<Leg> legs_;
  std::vector<Person> people_;
};

class LogWriter {
 public:
  LogWriter(const WorldFile& world, const LaserLogOptions& options, SimulatedLaserLog* log)
      : world_(world),
        options_(options),
        log_(log),
        noise_(options.seed * 0x9e3779b97f4a7c15ULL + 7),
        clutter_(options.seed * 0xbf58476d1ce4e5b9ULL + 11),
        people_(world, options.people, options.seed) {
    log_->clf += "# limo-mapper simulated 180-degree laser log (sim::SimulateLaserLog)\n";
  }

  void Scan(double time_s, const Pose2D& truth, const Pose2D& odometry) {
    std::string& out = log_->clf;
    char number[32];
    std::snprintf(number, sizeof(number), "FLASER %d", options_.beams);
    out += number;
    const double step = kPi / options_.beams;
    for (int i = 0; i < options_.beams; ++i) {
      const double angle = truth.theta - kPi / 2.0 + step * i;
      double range = options_.no_return_range_m;
      const std::optional<RayHit2D> hit =
          world_.world.CastRay({truth.x, truth.y}, angle, options_.max_range_m);
      const bool wall =
          hit && hit->reflectivity > 0.0 && hit->incidence_cos >= options_.min_incidence_cos;
      if (wall) {
        range = std::max(0.001, hit->range + options_.range_noise_m * noise_.Gaussian());
      }
      if (options_.people > 0) {
        const std::optional<double> person =
            people_.Hit(time_s - options_.start_time_s, {truth.x, truth.y}, angle,
                        hit ? hit->range : options_.max_range_m);
        if (person) {
          range = std::max(0.001, *person + options_.range_noise_m * noise_.Gaussian());
          ++log_->people_returns;
        }
      }
      if (options_.spurious_return_share > 0.0 &&
          clutter_.Unit() < options_.spurious_return_share) {
        const double reach = range < options_.no_return_range_m ? range : options_.max_range_m;
        range = std::max(0.001, clutter_.Between(0.0, reach));
        ++log_->spurious_returns;
      }
      if (range >= options_.no_return_range_m) ++log_->no_returns;
      std::snprintf(number, sizeof(number), " %.3f", range);
      out += number;
    }
    char tail[256];
    // The laser sits on the robot's centre: laser pose = odometry pose.
    std::snprintf(tail, sizeof(tail), " %.6f %.6f %.6f %.6f %.6f %.6f %.6f sim %.6f\n", odometry.x,
                  odometry.y, odometry.theta, odometry.x, odometry.y, odometry.theta, time_s,
                  time_s);
    out += tail;
    log_->scans.push_back({time_s, truth, odometry});
  }

 private:
  const WorldFile& world_;
  const LaserLogOptions& options_;
  SimulatedLaserLog* log_;
  SplitMix64 noise_;
  SplitMix64 clutter_;
  People people_;
};

}  // namespace

bool SimulateLaserLog(const WorldFile& world, const LaserLogOptions& options,
                      SimulatedLaserLog* log, std::string* error) {
  if (!CheckOptions(options, error)) return false;
  if (world.waypoints.empty()) {
    *error = "laser log: the world has no waypoints";
    return false;
  }
  *log = SimulatedLaserLog{};
  SplitMix64 rng(options.seed * 0xd1342543de82ef95ULL + 3);
  log->translation_scale_error =
      rng.Between(-options.max_translation_scale_error, options.max_translation_scale_error);
  log->heading_drift_rad_per_m =
      rng.Between(-options.max_heading_drift_rad_per_m, options.max_heading_drift_rad_per_m);

  double needed = 0.0;
  Vec2 from{world.start.x, world.start.y};
  for (const Vec2& w : world.waypoints) {
    needed +=
        std::hypot(w.x - from.x, w.y - from.y) / options.linear_mps + kPi / options.angular_radps;
    from = w;
  }
  const double limit = options.max_seconds > 0.0 ? options.max_seconds : 3.0 * needed + 60.0;

  LogWriter writer(world, options, log);
  Pose2D truth = world.start;
  Pose2D odometry{};  // the odometry frame starts at the robot's start
  double v = 0.0;
  double w = 0.0;
  std::size_t next = 0;
  bool turning = true;
  const double scan_period = 1.0 / options.rate_hz;
  double next_scan = 0.0;
  double settle_end = -1.0;  // after the last waypoint: stand still until then
  const int steps_per_second = static_cast<int>(std::lround(1.0 / kStepSeconds));
  for (int64_t k = 0;; ++k) {
    const double t = static_cast<double>(k) / steps_per_second;
    if (t + 1e-9 >= next_scan) {
      writer.Scan(options.start_time_s + t, truth, odometry);
      next_scan += scan_period;
    }
    if (settle_end >= 0.0 && t >= settle_end) break;
    if (t > limit + 2.0 * options.settle_seconds) break;
    double v_target = 0.0;
    double w_target = 0.0;
    if (t >= options.settle_seconds && next < world.waypoints.size()) {
      const Vec2& goal = world.waypoints[next];
      const double dx = goal.x - truth.x;
      const double dy = goal.y - truth.y;
      const double distance = std::hypot(dx, dy);
      const double bearing = Wrap(std::atan2(dy, dx) - truth.theta);
      if (distance < options.waypoint_tolerance_m) {
        ++next;
        turning = true;
        if (next == world.waypoints.size()) {
          log->path_completed = true;
          settle_end = t + options.settle_seconds;
        }
      } else if (turning) {
        // Turn on the spot, slowing near the heading (the speed a stop within the angle allows).
        const double stop = std::sqrt(2.0 * options.angular_accel_radps2 * std::abs(bearing));
        w_target = std::copysign(std::min(options.angular_radps, stop), bearing);
        if (std::abs(bearing) < 0.01 && std::abs(w) < 0.05) turning = false;
      } else {
        const double stop = std::sqrt(2.0 * options.linear_accel_mps2 * distance);
        v_target = std::min(options.linear_mps, stop);
        w_target = std::clamp(2.0 * bearing, -options.angular_radps, options.angular_radps);
        if (std::abs(bearing) > 0.5 && distance > 0.3) turning = true;
      }
    }
    if (settle_end < 0.0 && t > limit) settle_end = t + options.settle_seconds;
    v = Approach(v, v_target, options.linear_accel_mps2 * kStepSeconds);
    w = Approach(w, w_target, options.angular_accel_radps2 * kStepSeconds);
    // The true motion of this step, in the robot frame (midpoint heading).
    const double ds = v * kStepSeconds;
    const double dtheta = w * kStepSeconds;
    const double mid = truth.theta + 0.5 * dtheta;
    truth.x += ds * std::cos(mid);
    truth.y += ds * std::sin(mid);
    truth.theta = Wrap(truth.theta + dtheta);
    log->path_m += std::abs(ds);
    // What the wheels report for it.
    const double d = std::abs(ds);
    const double along = ds * (1.0 + log->translation_scale_error) +
                         options.translation_noise_per_sqrt_m * std::sqrt(d) * rng.Gaussian();
    const double across = options.lateral_noise_per_sqrt_m * std::sqrt(d) * rng.Gaussian();
    const double turn =
        dtheta + log->heading_drift_rad_per_m * d +
        options.heading_noise_per_sqrt_m * std::sqrt(d) * rng.Gaussian() +
        options.heading_noise_per_sqrt_rad * std::sqrt(std::abs(dtheta)) * rng.Gaussian();
    const double omid = odometry.theta + 0.5 * turn;
    odometry.x += along * std::cos(omid) - across * std::sin(omid);
    odometry.y += along * std::sin(omid) + across * std::cos(omid);
    odometry.theta = Wrap(odometry.theta + turn);
    log->seconds = t;
  }
  return true;
}

}  // namespace sim
