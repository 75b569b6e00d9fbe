#include "app/demo_sim.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <string_view>
#include <utility>

#include "core/laser_scan.h"
#include "core/odometry_sample.h"
#include "core/probability_grid_2d.h"
#include "core/probability_values.h"
#include "drivers/limo_base_can/chassis.h"
#include "drivers/limo_base_can/uart_can_bridge.h"
#include "drivers/tmini_lidar/driver.h"
#include "hal/can_bus.h"
#include "sim_hal/sim_can_bus.h"
#include "sim_hal/sim_clock.h"
#include "sim_hal/sim_serial_port.h"
#include "sim_hal/split_mix64.h"

namespace app {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr int64_t kMs = 1'000'000;
constexpr int64_t kControlPeriodNs = 20 * kMs;  // the follower's rate, as a teleop's

double WrapAngle(double a) { return std::remainder(a, 2.0 * kPi); }

sim::Pose2D Compose(const sim::Pose2D& a, const sim::Pose2D& b) {
  const double c = std::cos(a.theta);
  const double s = std::sin(a.theta);
  return {a.x + c * b.x - s * b.y, a.y + s * b.x + c * b.y, a.theta + b.theta};
}

sim::Pose2D Inverse(const sim::Pose2D& a) {
  const double c = std::cos(a.theta);
  const double s = std::sin(a.theta);
  return {-c * a.x - s * a.y, s * a.x - c * a.y, -a.theta};
}

// A pose history sampled in time order, interpolated linearly (angles unwrapped).
class PoseHistory {
 public:
  void Add(int64_t time_ns, const sim::Pose2D& pose) {
    if (!times_.empty() && time_ns <= times_.back()) {
      poses_.back() = pose;  // the same instant again: keep the newest
      return;
    }
    times_.push_back(time_ns);
    poses_.push_back(pose);
  }
  [[nodiscard]] bool empty() const { return times_.empty(); }
  // Clamped to the first and last entries outside the recorded span.
  [[nodiscard]] sim::Pose2D At(int64_t time_ns) const {
    if (time_ns <= times_.front()) return poses_.front();
    if (time_ns >= times_.back()) return poses_.back();
    const auto it = std::upper_bound(times_.begin(), times_.end(), time_ns);
    const std::size_t i = static_cast<std::size_t>(it - times_.begin());
    const double f = static_cast<double>(time_ns - times_[i - 1]) /
                     static_cast<double>(times_[i] - times_[i - 1]);
    const sim::Pose2D& a = poses_[i - 1];
    const sim::Pose2D& b = poses_[i];
    return {a.x + f * (b.x - a.x), a.y + f * (b.y - a.y), a.theta + f * (b.theta - a.theta)};
  }
  void Reserve(std::size_t n) {
    times_.reserve(n);
    poses_.reserve(n);
  }

 private:
  std::vector<int64_t> times_;
  std::vector<sim::Pose2D> poses_;
};

// The lidar model's trajectory: the base model's true pose, as recorded after each step.
class TruthTrajectory final : public sim::Trajectory2D {
 public:
  explicit TruthTrajectory(const PoseHistory& history) : history_(history) {}
  [[nodiscard]] sim::Pose2D PoseAt(int64_t time_ns) const override { return history_.At(time_ns); }

 private:
  const PoseHistory& history_;
};

// The base model's truth in the world: the model starts at its own origin, which the world
// file's start pose places.
sim::Pose2D TruthInWorld(const sim::Pose2D& start, const sim::LimoBaseTruth& t) {
  return Compose(start, {t.x_m, t.y_m, t.heading_rad});
}

TrajectoryError ErrorOf(const std::vector<DemoScanRecord>& scans, bool odometry) {
  TrajectoryError e;
  if (scans.empty()) return e;
  double sum_t2 = 0.0;
  double sum_r2 = 0.0;
  for (const DemoScanRecord& r : scans) {
    const sim::Pose2D& p = odometry ? r.odometry : r.slam;
    const double dt = std::hypot(p.x - r.truth.x, p.y - r.truth.y);
    const double dr = WrapAngle(p.theta - r.truth.theta);
    sum_t2 += dt * dt;
    sum_r2 += dr * dr;
    e.translation_max_m = std::max(e.translation_max_m, dt);
    e.translation_final_m = dt;
  }
  const double n = static_cast<double>(scans.size());
  e.translation_rms_m = std::sqrt(sum_t2 / n);
  e.rotation_rms_deg = std::sqrt(sum_r2 / n) * 180.0 / kPi;
  return e;
}

double PointSegmentDistance(const sim::Vec2& p, const sim::Segment2D& s) {
  const double ex = s.b.x - s.a.x;
  const double ey = s.b.y - s.a.y;
  const double len2 = ex * ex + ey * ey;
  const double t =
      len2 > 0.0 ? std::clamp(((p.x - s.a.x) * ex + (p.y - s.a.y) * ey) / len2, 0.0, 1.0) : 0.0;
  return std::hypot(p.x - (s.a.x + t * ex), p.y - (s.a.y + t * ey));
}

// Marks the wall sample nearest to where the ray of a return hits, when the return agrees
// with the world (within 5 cm of the ray-cast range).
void MarkSeen(const sim::World2D& world, const sim::Pose2D& lidar, const core::LaserBeam& beam,
              double max_range, WallSamples* samples) {
  if (!(beam.range_m > 0.0f) || beam.range_m > max_range) return;
  const double angle = lidar.theta + beam.angle_rad;
  const auto hit = world.CastRay({lidar.x, lidar.y}, angle, max_range + 0.1);
  if (!hit || std::abs(hit->range - beam.range_m) > 0.05) return;
  const sim::Segment2D& s = world.segments()[hit->segment];
  const double hx = lidar.x + hit->range * std::cos(angle);
  const double hy = lidar.y + hit->range * std::sin(angle);
  const double ex = s.b.x - s.a.x;
  const double ey = s.b.y - s.a.y;
  const double u =
      std::clamp(((hx - s.a.x) * ex + (hy - s.a.y) * ey) / (ex * ex + ey * ey), 0.0, 1.0);
  const uint32_t first = samples->first[hit->segment];
  const uint32_t count = samples->first[hit->segment + 1] - first;
  const uint32_t k = static_cast<uint32_t>(std::lround(u * (count - 1)));
  samples->seen[first + std::min(k, count - 1)] = 1;
}

// Every submap the pipeline holds as a grid the renderer takes (finished ones copied).
std::vector<std::unique_ptr<core::ProbabilityGrid2D>> SubmapGrids(
    const core::ActiveSubmaps2D& submaps) {
  std::vector<std::unique_ptr<core::ProbabilityGrid2D>> grids;
  for (int v = 0; v < submaps.num_views(); ++v) {
    const core::SubmapView2D view = submaps.view(v);
    auto grid = std::make_unique<core::ProbabilityGrid2D>(view.limits);
    const core::CellLimits2D& cl = view.limits.cell_limits();
    for (int j = 0; j < cl.num_y_cells; ++j) {
      for (int i = 0; i < cl.num_x_cells; ++i) {
        const uint16_t value =
            view.cells[static_cast<std::size_t>(j) * cl.num_x_cells + i] & ~core::kUpdateMarker;
        if (value == core::kUnknownCorrespondenceValue) continue;
        const float p = 1.f - core::ValueToCorrespondenceCost(value);
        (void)grid->SetProbability(Eigen::Array2i(i, j), p);
      }
    }
    grids.push_back(std::move(grid));
  }
  return grids;
}

// Turn-then-drive towards the next waypoint: rotate in place while the heading is more than
// 20 degrees off, else drive with a proportional heading correction, slowing down on the
// last half metre.
struct Command {
  double linear = 0.0;
  double angular = 0.0;
};
Command Follow(const sim::Pose2D& pose, const sim::Vec2& target, const DemoOptions& o) {
  const double dx = target.x - pose.x;
  const double dy = target.y - pose.y;
  const double distance = std::hypot(dx, dy);
  const double error = WrapAngle(std::atan2(dy, dx) - pose.theta);
  Command c;
  c.angular = std::clamp(2.0 * error, -o.max_angular_radps, o.max_angular_radps);
  if (std::abs(error) > 20.0 * kPi / 180.0) {
    // In place; at least 0.15 rad/s so that the last degrees do not take forever.
    if (std::abs(c.angular) < 0.15) c.angular = std::copysign(0.15, error);
    return c;
  }
  c.linear = std::min(o.max_linear_mps, 0.1 + 0.6 * distance);
  return c;
}

}  // namespace

core::LocalSlamOptions2D DefaultDemoSlamOptions() {
  core::LocalSlamOptions2D o;
  o.min_range = 0.05;
  o.max_range = 12.0;  // the T-mini Pro's range
  o.missing_data_ray_length = 5.0;
  o.laser_mounting = {0.10, 0.0, 0.0};
  o.use_odometry = true;
  // The LIMO's wheel odometry moves the prediction by its own pose change between scans
  // (not by a constant velocity): the base starts, stops and turns in place, and in a
  // corridor the prediction decides the pose along it (docs/benchmarks.md, "Generated office
  // floors").
  o.pose_extrapolator.integrate_odometry = true;
  // Its scale error (the base's wheel slip) is learnt where the scans hold the translation,
  // so the corridors the lidar cannot see the ends of come out as long as they are.
  o.pose_extrapolator.estimate_odometry_scale = true;
  return o;
}

sim::LimoBaseModelOptions DefaultDemoBaseOptions() {
  sim::LimoBaseModelOptions o;
  o.linear_slip = 0.02;
  o.angular_slip = 0.05;
  o.gyro_bias_radps = 0.003;
  o.gyro_noise_radps = 0.002;
  o.accel_noise_mps2 = 0.02;
  o.seed = 7;
  return o;
}

sim::TminiProModelOptions DefaultDemoLidarOptions() {
  sim::TminiProModelOptions o;
  o.frequency_hz = 10.0;
  o.range_noise_m = 0.01;
  o.max_range_m = 12.0;
  o.mounting = {0.10, 0.0, 0.0};
  o.seed = 11;
  return o;
}

sim::Pose2D PlacedStart(const sim::Pose2D& start, const DemoOptions& options) {
  if (options.placement_seed == 0) return start;
  sim::SplitMix64 rng(options.placement_seed);
  sim::Pose2D placed = start;
  placed.x += rng.Between(-1.0, 1.0) * options.placement_offset_m;
  placed.y += rng.Between(-1.0, 1.0) * options.placement_offset_m;
  placed.theta += rng.Between(-1.0, 1.0) * options.placement_heading_rad;
  return placed;
}

double DrivingLimitSeconds(const sim::WorldFile& world, std::size_t num_waypoints,
                           const DemoOptions& options) {
  double length = 0.0;
  sim::Vec2 from{world.start.x, world.start.y};
  const std::size_t n = std::min(num_waypoints, world.waypoints.size());
  for (std::size_t i = 0; i < n; ++i) {
    length += std::hypot(world.waypoints[i].x - from.x, world.waypoints[i].y - from.y);
    from = world.waypoints[i];
  }
  return 3.0 * length / options.max_linear_mps +
         3.0 * static_cast<double>(n) * std::numbers::pi / options.max_angular_radps + 60.0;
}

double WeakConstraintShare(const DemoResult& result) {
  int matched = 0;
  int weak = 0;
  for (const DemoScanRecord& s : result.scans) {
    if (s.status != core::LocalSlam2D::ScanStatus::kMatched) continue;
    ++matched;
    if (s.translation_information_ratio < core::kWeakConstraintRatio) ++weak;
  }
  return matched > 0 ? static_cast<double>(weak) / matched : 0.0;
}

DemoOptions DefaultDemoOptions(const std::string& world_path) {
  DemoOptions o;
  o.world_path = world_path;
  o.slam = DefaultDemoSlamOptions();
  o.base = DefaultDemoBaseOptions();
  o.lidar = DefaultDemoLidarOptions();
  return o;
}

WallSamples MakeWallSamples(const sim::World2D& world, double spacing_m) {
  WallSamples w;
  for (const sim::Segment2D& s : world.segments()) {
    w.first.push_back(static_cast<uint32_t>(w.points.size()));
    const double len = std::hypot(s.b.x - s.a.x, s.b.y - s.a.y);
    const int n = std::max(2, static_cast<int>(std::ceil(len / spacing_m)) + 1);
    for (int k = 0; k < n; ++k) {
      const double f = static_cast<double>(k) / (n - 1);
      w.points.push_back({s.a.x + f * (s.b.x - s.a.x), s.a.y + f * (s.b.y - s.a.y)});
    }
  }
  w.first.push_back(static_cast<uint32_t>(w.points.size()));
  w.seen.assign(w.points.size(), 0);
  return w;
}

WallMatch ComputeWallMatch(const core::OccupancyGrid2D& map, const sim::World2D& world,
                           const sim::Pose2D& world_from_local, const WallSamples& samples,
                           double tolerance_m, double occupied_threshold) {
  WallMatch m;
  const core::MapLimits2D& limits = map.limits;
  const int num_cells = limits.num_cells();
  if (num_cells == 0 || static_cast<int>(map.probability.size()) != num_cells) return m;
  const core::CellLimits2D& cl = limits.cell_limits();
  std::vector<uint8_t> occupied(static_cast<std::size_t>(num_cells), 0);
  std::vector<double> distances;
  for (int j = 0; j < cl.num_y_cells; ++j) {
    for (int i = 0; i < cl.num_x_cells; ++i) {
      const Eigen::Array2i index(i, j);
      const int flat = limits.ToFlatIndex(index);
      if (!(map.probability[flat] > occupied_threshold)) continue;
      occupied[flat] = 1;
      const Eigen::Vector2f c = limits.GetCellCenter(index);
      const sim::Pose2D w = Compose(world_from_local, {c.x(), c.y(), 0.0});
      double best = std::numeric_limits<double>::infinity();
      for (const sim::Segment2D& s : world.segments()) {
        best = std::min(best, PointSegmentDistance({w.x, w.y}, s));
      }
      distances.push_back(best);
    }
  }
  m.occupied_cells = static_cast<int>(distances.size());
  if (!distances.empty()) {
    int within = 0;
    double sum = 0.0;
    for (const double d : distances) {
      within += d <= tolerance_m ? 1 : 0;
      sum += d;
    }
    m.fraction_within = static_cast<double>(within) / distances.size();
    m.mean_distance_m = sum / distances.size();
    std::vector<double> sorted = distances;
    const std::size_t k = static_cast<std::size_t>(std::ceil(0.95 * sorted.size())) - 1;
    std::nth_element(sorted.begin(), sorted.begin() + k, sorted.end());
    m.p95_distance_m = sorted[k];
  }
  // Coverage: each seen wall sample, brought into the local frame, looks for an occupied
  // cell whose centre lies within the tolerance.
  const sim::Pose2D local_from_world = Inverse(world_from_local);
  const double res = limits.resolution();
  const int reach = static_cast<int>(std::ceil(tolerance_m / res)) + 1;
  int covered = 0;
  m.samples_total = static_cast<int>(samples.points.size());
  for (std::size_t k = 0; k < samples.points.size(); ++k) {
    if (!samples.seen[k]) continue;
    ++m.samples_seen;
    const sim::Pose2D p = Compose(local_from_world, {samples.points[k].x, samples.points[k].y, 0});
    const Eigen::Array2i centre =
        limits.GetCellIndex(Eigen::Vector2f(static_cast<float>(p.x), static_cast<float>(p.y)));
    bool found = false;
    for (int dj = -reach; dj <= reach && !found; ++dj) {
      for (int di = -reach; di <= reach && !found; ++di) {
        const Eigen::Array2i index(centre.x() + di, centre.y() + dj);
        if (!limits.Contains(index) || !occupied[limits.ToFlatIndex(index)]) continue;
        const Eigen::Vector2f c = limits.GetCellCenter(index);
        found = std::hypot(c.x() - p.x, c.y() - p.y) <= tolerance_m;
      }
    }
    covered += found ? 1 : 0;
  }
  m.coverage = m.samples_seen > 0 ? static_cast<double>(covered) / m.samples_seen : 0.0;
  return m;
}

bool RunDemoSimulation(const DemoOptions& options, DemoResult* result, std::string* error) {
  const auto wall_start = std::chrono::steady_clock::now();
  *result = DemoResult{};
  // Configure: the world, the options.
  std::optional<sim::WorldFile> world =
      options.world_text.empty()
          ? sim::LoadWorldFile(options.world_path, error)
          : sim::ParseWorldText(options.world_text, options.world_path, error);
  if (!world) return false;
  if (world->waypoints.empty()) {
    *error = options.world_path + ": no waypoints (the demo needs a path: 'waypoint x y' lines)";
    return false;
  }
  if (world->world.segments().empty()) {
    *error = options.world_path + ": no walls, boxes or circles (nothing to map)";
    return false;
  }
  result->world = std::move(*world);
  const sim::WorldFile& wf = result->world;
  if (const std::string_view why = core::ValidateLocalSlamOptions2D(options.slam); !why.empty()) {
    *error = "invalid SLAM options: " + std::string(why);
    return false;
  }
  if (const std::string_view why = sim::Validate(options.base); !why.empty()) {
    *error = "invalid base model options: " + std::string(why);
    return false;
  }
  if (!(options.max_linear_mps > 0.0 && options.max_linear_mps <= 1.0) ||
      !(options.max_angular_radps > 0.0 && options.max_angular_radps <= 2.4)) {
    *error = "demo speeds must be in (0, 1] m/s and (0, 2.4] rad/s";
    return false;
  }
  if (!(options.step_ns > 0 && options.step_ns <= 10 * kMs) ||
      !(options.max_sim_seconds >= 0.0 && options.max_sim_seconds <= 1e6) ||
      !(options.settle_seconds >= 0.0) || !(options.waypoint_tolerance_m > 0.0) ||
      options.max_waypoints < 0) {
    *error = "demo options out of range (step 1 ns..10 ms, positive durations and tolerance)";
    return false;
  }
  if (!(options.placement_offset_m >= 0.0 && options.placement_offset_m <= 1.0) ||
      !(options.placement_heading_rad >= 0.0 && options.placement_heading_rad <= kPi)) {
    *error = "demo placement out of range (offset 0..1 m, heading 0..pi rad)";
    return false;
  }
  if (options.pose_graph.enabled) {
    if (const std::string_view why = core::ValidatePoseGraphOptions2D(options.pose_graph);
        !why.empty()) {
      *error = "invalid pose graph options: " + std::string(why);
      return false;
    }
  }
  const std::size_t num_waypoints =
      options.max_waypoints > 0
          ? std::min<std::size_t>(wf.waypoints.size(),
                                  static_cast<std::size_t>(options.max_waypoints))
          : wf.waypoints.size();
  const double drive_limit_s = options.max_sim_seconds > 0.0
                                   ? options.max_sim_seconds
                                   : DrivingLimitSeconds(wf, num_waypoints, options);

  // Start: the devices on their simulated wires, the drivers, the pipeline.
  sim::SimClock clock;  // manual
  PoseHistory truth_history;
  truth_history.Reserve(
      static_cast<std::size_t>(std::min(drive_limit_s + 2 * options.settle_seconds + 10.0, 4000.0) *
                               1e9 / static_cast<double>(options.step_ns)));
  const sim::Pose2D start = PlacedStart(wf.start, options);
  result->placed_start = start;
  truth_history.Add(0, start);
  TruthTrajectory lidar_trajectory(truth_history);

  sim::SimSerialLink lidar_link(sim::SimSerialLink::Options{16384, 1});
  sim::TminiProModel lidar_model(lidar_link.device(), wf.world, lidar_trajectory, options.lidar);
  sim::SteppedSerialPort lidar_port(lidar_link, lidar_model, clock);
  sim::SteppedClock stepped_clock(clock);
  if (lidar_port.Open("/dev/ttyUSB0", tmini::kBaudRate) != hal::SerialStatus::kOk) {
    *error = "simulated lidar port did not open";
    return false;
  }
  tmini::DriverOptions driver_options;
  tmini::Driver lidar(lidar_port, stepped_clock, driver_options);

  sim::SimCanBus bus(clock, sim::SimCanBus::Options{4, 1024});
  sim::SimSerialLink chassis_link(sim::SimSerialLink::Options{16384, 2});
  std::unique_ptr<limo::UartCanBridge> bridge;
  std::unique_ptr<sim::LimoBaseModel> base;
  hal::CanBus* host_bus = nullptr;
  if (options.uart_bridge) {
    if (chassis_link.host().Open("/dev/ttyTHS1", 460800) != hal::SerialStatus::kOk) {
      *error = "simulated chassis UART did not open";
      return false;
    }
    bridge = std::make_unique<limo::UartCanBridge>(chassis_link.host(), clock);
    base = std::make_unique<sim::LimoBaseModel>(chassis_link.device(), options.base);
    host_bus = bridge.get();
  } else {
    sim::SimCanEndpoint& base_end = bus.AddEndpoint();
    host_bus = &bus.AddEndpoint();
    base = std::make_unique<sim::LimoBaseModel>(base_end, options.base);
  }
  limo::ChassisOptions chassis_options;
  limo::Chassis chassis(*host_bus, chassis_options);

  result->slam = std::make_unique<core::LocalSlam2D>(options.slam);
  core::LocalSlam2D& slam = *result->slam;
  if (options.pose_graph.enabled) {
    result->pose_graph =
        std::make_unique<core::PoseGraph2D>(options.pose_graph, options.slam.submaps);
  }
  std::vector<int64_t> pose_times_ns;  // per result->scans entry
  PoseHistory odometry_history;

  // Bring-up: the lidar (its sequence moves the clock through its replies), then the base.
  const tmini::BringUpResult bring_up = lidar.BringUp();
  if (bring_up.status != tmini::BringUpStatus::kOk) {
    char text[256];
    tmini::Describe(bring_up, text);
    *error = std::string("simulated lidar bring-up failed: ") + text;
    return false;
  }
  base->Step(clock.NowNs());
  if (chassis.Start(clock.NowNs()) != hal::CanStatus::kOk) {
    *error = "simulated chassis: the command-mode request could not be sent";
    return false;
  }

  // Run: one step moves the clock, the base (physics, frames), the chassis (frames,
  // commands), then the lidar (packets ray-cast at the recorded true poses) and SLAM.
  core::LaserScan scan;
  result->waypoints_total = static_cast<int>(num_waypoints);
  result->wall_samples = MakeWallSamples(wf.world);
  std::size_t next_waypoint = 0;
  const int64_t settle_ns = static_cast<int64_t>(options.settle_seconds * 1e9);
  const int64_t bring_up_end_ns = clock.NowNs();
  int64_t drive_start_ns = -1;  // once the base is in command mode and has settled
  int64_t path_done_ns = -1;
  int64_t next_control_ns = 0;
  int64_t next_progress_ns = 0;
  bool have_first = false;
  sim::Pose2D truth_first_inverse;
  sim::Pose2D odometry_first_inverse;
  int64_t first_scan_ns = 0;
  double start_path_length = 0.0;
  const int64_t hard_limit_ns =
      bring_up_end_ns +
      static_cast<int64_t>((drive_limit_s + 2 * options.settle_seconds + 10.0) * 1e9);
  for (;;) {
    const int64_t now = std::max(
        clock.NowNs(), clock.NowNs() / options.step_ns * options.step_ns + options.step_ns);
    clock.SetNs(now);
    base->Step(now);
    const sim::LimoBaseTruth truth = base->truth();
    const sim::Pose2D truth_world = TruthInWorld(start, truth);
    truth_history.Add(now, truth_world);
    chassis.Step(now);
    core::OdometrySample odometry;
    while (chassis.PopOdometry(&odometry)) {
      slam.AddOdometry(odometry);
      odometry_history.Add(odometry.time_ns, {odometry.x_m, odometry.y_m, odometry.heading_rad});
      ++result->odometry_samples;
    }

    // The follower.
    if (drive_start_ns < 0 && chassis.state(now).control == core::ChassisControl::kCommand &&
        now - bring_up_end_ns >= settle_ns) {
      drive_start_ns = now;
      start_path_length = truth.path_length_m;
    }
    if (drive_start_ns >= 0 && now >= next_control_ns) {
      next_control_ns = now + kControlPeriodNs;
      Command command;
      while (path_done_ns < 0 && next_waypoint < num_waypoints) {
        const sim::Vec2& target = wf.waypoints[next_waypoint];
        if (std::hypot(target.x - truth_world.x, target.y - truth_world.y) >
            options.waypoint_tolerance_m) {
          command = Follow(truth_world, target, options);
          break;
        }
        ++next_waypoint;
      }
      const bool out_of_time = static_cast<double>(now - drive_start_ns) * 1e-9 >= drive_limit_s;
      if (path_done_ns < 0 && (next_waypoint >= num_waypoints || out_of_time)) {
        path_done_ns = now;
        result->stopped_by_limit = next_waypoint < num_waypoints;
        command = Command{};
      }
      // Refusals (the base not in command mode) leave the base standing; counted by the chassis.
      (void)chassis.RequestVelocity(command.linear, command.angular, 0.0, now);
    }

    // The lidar and the pipeline.
    const tmini::PollStatus status = lidar.Poll(&scan, 0);
    if (status == tmini::PollStatus::kFailed) {
      *error = "simulated lidar failed after a reconnect";
      return false;
    }
    if (status == tmini::PollStatus::kScan && drive_start_ns >= 0) {
      const core::LocalSlam2D::ScanResult r = slam.AddRangeScan(scan);
      if (result->pose_graph != nullptr && r.inserted) {
        core::PoseGraph2D::AddNodeOptions add;
        add.wait_for_room = true;
        // A refused node (a capacity, counted and reported by the graph) keeps its pose.
        (void)result->pose_graph->AddNode(core::MakeNodeInput2D(slam, r), add);
      }
      for (const core::LaserBeam& beam : scan.beams) {
        const sim::Pose2D lidar_pose =
            Compose(truth_history.At(beam.time_ns), options.lidar.mounting);
        MarkSeen(wf.world, lidar_pose, beam, options.slam.max_range, &result->wall_samples);
      }
      const bool has_pose = r.status == core::LocalSlam2D::ScanStatus::kMatched ||
                            r.status == core::LocalSlam2D::ScanStatus::kFirstScan ||
                            r.status == core::LocalSlam2D::ScanStatus::kMatchFailed;
      if (has_pose && !odometry_history.empty()) {
        const sim::Pose2D truth_at = truth_history.At(r.time_ns);
        const sim::Pose2D odometry_at = odometry_history.At(r.time_ns);
        if (!have_first) {
          have_first = true;
          truth_first_inverse = Inverse(truth_at);
          odometry_first_inverse = Inverse(odometry_at);
          result->world_from_local = truth_at;
          first_scan_ns = r.time_ns;
        }
        DemoScanRecord record;
        record.time_ns = r.time_ns;
        record.status = r.status;
        record.slam = {r.pose.x, r.pose.y, r.pose.theta};
        record.truth = Compose(truth_first_inverse, truth_at);
        record.odometry = Compose(odometry_first_inverse, odometry_at);
        record.truth_world = truth_at;
        record.translation_information_ratio = r.translation_information_ratio;
        result->scans.push_back(record);
        pose_times_ns.push_back(r.time_ns);
      }
    }

    if (options.progress && now >= next_progress_ns) {
      next_progress_ns = now + 1'000'000'000;
      options.progress(static_cast<double>(now - bring_up_end_ns) * 1e-9, slam.counters().scans);
    }
    if (path_done_ns >= 0 && now - path_done_ns >= settle_ns) break;
    if (now >= hard_limit_ns) {
      *error = "the simulated base never took command mode";
      return false;
    }
  }
  chassis.Shutdown(clock.NowNs());
  lidar.Stop();
  // Global SLAM's last optimization, then the poses it corrects.
  std::vector<solvers::Pose2D> submap_corrections;
  if (result->pose_graph != nullptr) {
    result->pose_graph->Finish();
    std::vector<solvers::Pose2D> poses;
    poses.reserve(result->scans.size());
    for (const DemoScanRecord& s : result->scans)
      poses.push_back({s.slam.x, s.slam.y, s.slam.theta});
    result->pose_graph->CorrectPoses(pose_times_ns, poses);
    for (std::size_t i = 0; i < poses.size(); ++i) {
      result->scans[i].slam = {poses[i].x, poses[i].y, poses[i].theta};
    }
    std::vector<solvers::Pose2D> by_index(
        static_cast<std::size_t>(slam.submaps().num_submaps_created()));
    (void)result->pose_graph->CopySubmapCorrections(by_index);
    for (int v = 0; v < slam.submaps().num_views(); ++v) {
      submap_corrections.push_back(
          by_index[static_cast<std::size_t>(slam.submaps().view(v).index)]);
    }
  }

  // Metrics.
  result->waypoints_reached = static_cast<int>(next_waypoint);
  result->path_completed = next_waypoint >= num_waypoints;
  result->path_length_m = base->truth().path_length_m - start_path_length;
  result->sim_seconds = have_first ? static_cast<double>(clock.NowNs() - first_scan_ns) * 1e-9 : 0;
  result->slam_error = ErrorOf(result->scans, false);
  result->odometry_error = ErrorOf(result->scans, true);
  result->lidar_checksum_errors = lidar.counters().checksum_errors;
  result->lidar_revolutions = lidar.counters().revolutions;
  result->chassis_commands = chassis.counters().commands_sent;
  if (result->scans.empty()) {
    *error = "no scan was mapped";
    return false;
  }
  result->submap_grids = SubmapGrids(slam.submaps());
  const auto& grids = result->submap_grids;
  std::vector<core::PlacedSubmap2D> placed;
  for (std::size_t i = 0; i < grids.size(); ++i) {
    placed.push_back({grids[i].get(),
                      i < submap_corrections.size() ? submap_corrections[i] : solvers::Pose2D{}});
    result->submap_indices.push_back(slam.submaps().view(static_cast<int>(i)).index);
    result->submap_corrections.push_back(placed.back().local_to_global);
  }
  core::MapRenderer2D renderer;
  if (renderer.Render(std::span<const core::PlacedSubmap2D>(placed), &result->map) !=
      core::RenderStatus::kRendered) {
    *error = "the map could not be rendered (no known cells, or too large)";
    return false;
  }
  result->wall_match =
      ComputeWallMatch(result->map, wf.world, result->world_from_local, result->wall_samples);
  result->wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return true;
}

}  // namespace app
