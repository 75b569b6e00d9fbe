#include "app/bench_slam.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <system_error>

#include "app/atomic_file.h"
#include "app/demo_sim.h"
#include "core/rigid_2d.h"
#include "sim_hal/office_generator.h"

namespace app {
namespace {

constexpr int kRelationGapScans = 100;  // 10 s at the T-mini Pro's 10 Hz
constexpr int kRelationStride = 10;

solvers::Pose2D ToPose(const sim::Pose2D& p) { return {p.x, p.y, p.theta}; }

// The mean relative error over pairs kRelationGapScans apart, in the composition of
// Cartographer's compute_relations_metrics: (estimate_i^-1 estimate_j) (truth_i^-1 truth_j)^-1.
void RelativeError(const std::vector<DemoScanRecord>& scans, double* trans_m, double* rot_deg) {
  double sum_t = 0.0;
  double sum_r = 0.0;
  int n = 0;
  for (std::size_t i = 0; i + kRelationGapScans < scans.size(); i += kRelationStride) {
    const DemoScanRecord& a = scans[i];
    const DemoScanRecord& b = scans[i + kRelationGapScans];
    const solvers::Pose2D estimate = core::Between2D(ToPose(a.slam), ToPose(b.slam));
    const solvers::Pose2D truth = core::Between2D(ToPose(a.truth), ToPose(b.truth));
    const solvers::Pose2D error = core::Compose2D(estimate, core::Inverse2D(truth));
    sum_t += std::hypot(error.x, error.y);
    sum_r += std::abs(core::NormalizeAngle2D(error.theta)) * 180.0 / M_PI;
    ++n;
  }
  *trans_m = n > 0 ? sum_t / n : 0.0;
  *rot_deg = n > 0 ? sum_r / n : 0.0;
}

}  // namespace

bool RunBenchBuilding(uint64_t seed, const BenchSlamOptions& options, BuildingFigures* figures,
                      std::string* error) {
  const sim::GeneratedOffice office = sim::GenerateOfficeWorld(seed);
  const std::string name = "office-" + std::to_string(seed) + ".world";
  if (!options.out.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(options.out, ec);
    if (ec) {
      *error = "cannot create " + options.out + ": " + ec.message();
      return false;
    }
    if (!WriteFileAtomically(
            options.out + "/" + name,
            [&office](std::FILE* f) {
              return std::fwrite(office.text.data(), 1, office.text.size(), f) ==
                     office.text.size();
            },
            error)) {
      return false;
    }
  }
  DemoOptions demo = DefaultDemoOptions(name);
  demo.world_text = office.text;
  demo.pose_graph.enabled = options.loop_closure;
  DemoResult r;
  if (!RunDemoSimulation(demo, &r, error)) {
    *error = name + ": " + *error;
    return false;
  }
  BuildingFigures& f = *figures;
  f.seed = seed;
  f.length_m = office.length;
  f.width_m = office.width;
  f.cross_corridor = office.cross_corridor;
  f.path_m = r.path_length_m;
  f.sim_seconds = r.sim_seconds;
  f.wall_seconds = r.wall_seconds;
  f.path_completed = r.path_completed;
  f.scans = static_cast<int>(r.scans.size());
  f.ate_rms_m = r.slam_error.translation_rms_m;
  f.ate_max_m = r.slam_error.translation_max_m;
  f.rotation_rms_deg = r.slam_error.rotation_rms_deg;
  f.odometry_ate_rms_m = r.odometry_error.translation_rms_m;
  RelativeError(r.scans, &f.relative_trans_m, &f.relative_rot_deg);
  f.walls_within = r.wall_match.fraction_within;
  f.loop_closures = r.pose_graph != nullptr ? r.pose_graph->counters().loop_constraints : 0;
  f.weak_share = WeakConstraintShare(r);
  return true;
}

}  // namespace app
