// The relations metric (app/relations_metric.h).

#include "app/relations_metric.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

namespace app {
namespace {

// Times beyond this (about 31700 years) cannot be keys in int64 microseconds with margin.
constexpr double kMaxAbsTimeS = 1e12;
constexpr double kPlanarTolerance = 1e-9;

struct Pose2D {
  double x = 0.0;
  double y = 0.0;
  double theta = 0.0;
};

double NormalizeAngle(double a) { return std::remainder(a, 2.0 * std::numbers::pi); }

Pose2D Compose(const Pose2D& a, const Pose2D& b) {
  const double c = std::cos(a.theta);
  const double s = std::sin(a.theta);
  return {a.x + c * b.x - s * b.y, a.y + s * b.x + c * b.y, NormalizeAngle(a.theta + b.theta)};
}

Pose2D Inverse(const Pose2D& a) {
  const double c = std::cos(a.theta);
  const double s = std::sin(a.theta);
  return {-c * a.x - s * a.y, s * a.x - c * a.y, NormalizeAngle(-a.theta)};
}

// A trajectory entry in time order, with its position in the file.
struct TimedPose {
  int64_t key_us = 0;
  Pose2D pose;
  int64_t scan_index = 0;
};

struct Lookup {
  Pose2D pose;
  int64_t scan_index = 0;
  bool interpolated = false;
};

// The pose at `key_us` from `sorted` (by key, one entry per key), or nullopt outside its span.
std::optional<Lookup> PoseAt(std::span<const TimedPose> sorted, int64_t key_us) {
  const auto it = std::lower_bound(sorted.begin(), sorted.end(), key_us,
                                   [](const TimedPose& p, int64_t k) { return p.key_us < k; });
  if (it != sorted.end() && it->key_us == key_us) return Lookup{it->pose, it->scan_index, false};
  if (it == sorted.begin() || it == sorted.end()) return std::nullopt;
  const TimedPose& before = *(it - 1);
  const TimedPose& after = *it;
  const double span_us = static_cast<double>(after.key_us - before.key_us);
  const double f = static_cast<double>(key_us - before.key_us) / span_us;
  Lookup out;
  out.pose.x = before.pose.x + f * (after.pose.x - before.pose.x);
  out.pose.y = before.pose.y + f * (after.pose.y - before.pose.y);
  out.pose.theta =
      NormalizeAngle(before.pose.theta + f * NormalizeAngle(after.pose.theta - before.pose.theta));
  out.scan_index =
      (key_us - before.key_us) <= (after.key_us - key_us) ? before.scan_index : after.scan_index;
  out.interpolated = true;
  return out;
}

std::string FormatTime(double t) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.6f", t);
  return buf;
}

}  // namespace

int64_t TimeKeyMicroseconds(double time_s) { return std::llround(time_s * 1e6); }

std::string_view ToString(RelationsComposition c) {
  switch (c) {
    case RelationsComposition::kCartographer:
      return "cartographer";
    case RelationsComposition::kKuemmerle:
      return "kuemmerle";
  }
  return "unknown";
}

std::optional<RelationsComposition> ParseRelationsComposition(std::string_view s) {
  if (s == "cartographer") return RelationsComposition::kCartographer;
  if (s == "kuemmerle") return RelationsComposition::kKuemmerle;
  return std::nullopt;
}

bool ReadRelationsFile(const std::string& path, std::vector<Relation>* relations,
                       std::string* error) {
  relations->clear();
  return ForEachDataLine(
      path,
      [&](int line_number, std::string_view text, std::string* e) {
        std::array<double, 8> v{};
        std::string why;
        const std::string where = path + ":" + std::to_string(line_number) + ": ";
        if (!ParseNumbers(text, v, &why)) {
          *e = where + why + " (a relations line is 't1 t2 x y z roll pitch yaw')";
          return false;
        }
        static constexpr std::array<const char*, 3> kPlanarNames = {"z", "roll", "pitch"};
        for (int i = 0; i < 3; ++i) {
          if (std::abs(v[4 + i]) > kPlanarTolerance) {
            *e = where + kPlanarNames[i] + " is " + std::to_string(v[4 + i]) +
                 ", not 0: the metric is planar";
            return false;
          }
        }
        relations->push_back({v[0], v[1], v[2], v[3], v[7], line_number});
        return true;
      },
      error);
}

MeanStd ComputeMeanStd(std::span<const double> values) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (values.empty()) return {nan, nan};
  double sum = 0.0;
  for (double v : values) sum += v;
  const double mean = sum / static_cast<double>(values.size());
  if (values.size() < 2) return {mean, nan};
  double sum_sq = 0.0;
  for (double v : values) sum_sq += (v - mean) * (v - mean);
  return {mean, std::sqrt(sum_sq / static_cast<double>(values.size() - 1))};
}

std::optional<RelationsMetricResult> ComputeRelationsMetric(
    std::span<const Relation> relations, std::span<const TrajectoryEntry> trajectory,
    const RelationsMetricOptions& options, std::string* error) {
  if (trajectory.empty()) {
    *error = "the trajectory has no entries";
    return std::nullopt;
  }
  if (options.max_scan_gap && *options.max_scan_gap < 0) {
    *error = "max_scan_gap is " + std::to_string(*options.max_scan_gap) + ", must be >= 0";
    return std::nullopt;
  }
  RelationsMetricResult result;
  result.relations_in_file = relations.size();

  std::vector<TimedPose> sorted;
  sorted.reserve(trajectory.size());
  for (std::size_t i = 0; i < trajectory.size(); ++i) {
    const TrajectoryEntry& e = trajectory[i];
    if (!(std::abs(e.time_s) <= kMaxAbsTimeS)) {
      *error = "trajectory entry " + std::to_string(i) + ": time " + std::to_string(e.time_s) +
               " is out of range";
      return std::nullopt;
    }
    sorted.push_back(
        {TimeKeyMicroseconds(e.time_s), {e.x_m, e.y_m, e.theta_rad}, static_cast<int64_t>(i)});
  }
  // Stable: among equal times the first in file order stays first, and is the one kept.
  std::stable_sort(sorted.begin(), sorted.end(),
                   [](const TimedPose& a, const TimedPose& b) { return a.key_us < b.key_us; });
  const auto last =
      std::unique(sorted.begin(), sorted.end(),
                  [](const TimedPose& a, const TimedPose& b) { return a.key_us == b.key_us; });
  result.duplicate_times = static_cast<std::size_t>(sorted.end() - last);
  sorted.erase(last, sorted.end());

  std::vector<double> trans_abs, trans_sq, rot_abs_deg, rot_sq_deg2;
  for (std::size_t r = 0; r < relations.size(); ++r) {
    const Relation& rel = relations[r];
    if (!(std::abs(rel.t1_s) <= kMaxAbsTimeS) || !(std::abs(rel.t2_s) <= kMaxAbsTimeS)) {
      *error = "relation " + std::to_string(r) +
               (rel.line ? " (line " + std::to_string(rel.line) + ")" : "") + ": time out of range";
      return std::nullopt;
    }
    const std::optional<Lookup> a = PoseAt(sorted, TimeKeyMicroseconds(rel.t1_s));
    const std::optional<Lookup> b = PoseAt(sorted, TimeKeyMicroseconds(rel.t2_s));
    if (!a || !b) {
      ++result.dropped;
      continue;
    }
    if (options.max_scan_gap && std::abs(a->scan_index - b->scan_index) > *options.max_scan_gap) {
      ++result.beyond_max_scan_gap;
      continue;
    }
    if (a->interpolated || b->interpolated) ++result.interpolated;
    const Pose2D estimated = Compose(Inverse(a->pose), b->pose);
    const Pose2D truth{rel.x_m, rel.y_m, NormalizeAngle(rel.yaw_rad)};
    const Pose2D e = options.composition == RelationsComposition::kCartographer
                         ? Compose(estimated, Inverse(truth))
                         : Compose(Inverse(truth), estimated);
    const double t = std::hypot(e.x, e.y);
    const double angle = NormalizeAngle(e.theta);
    const double deg = std::abs(angle) * 180.0 / std::numbers::pi;
    result.errors.push_back({r, t, angle});
    trans_abs.push_back(t);
    trans_sq.push_back(t * t);
    rot_abs_deg.push_back(deg);
    rot_sq_deg2.push_back(deg * deg);
  }
  result.used = result.errors.size();
  if (result.used == 0) {
    *error = "no relation matched the trajectory (" + std::to_string(relations.size()) +
             " relations: " + std::to_string(result.dropped) + " outside the trajectory's span " +
             FormatTime(static_cast<double>(sorted.front().key_us) * 1e-6) + " .. " +
             FormatTime(static_cast<double>(sorted.back().key_us) * 1e-6) + ", " +
             std::to_string(result.beyond_max_scan_gap) + " beyond max_scan_gap)";
    return std::nullopt;
  }
  result.trans_abs_m = ComputeMeanStd(trans_abs);
  result.trans_sq_m2 = ComputeMeanStd(trans_sq);
  result.rot_abs_deg = ComputeMeanStd(rot_abs_deg);
  result.rot_sq_deg2 = ComputeMeanStd(rot_sq_deg2);
  return result;
}

}  // namespace app
