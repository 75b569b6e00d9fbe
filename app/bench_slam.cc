#include "app/bench_slam.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <system_error>
#include <unordered_map>

#include "app/atomic_file.h"
#include "app/demo_sim.h"
#include "app/map_verdict.h"
#include "app/relations_metric.h"
#include "app/replay.h"
#include "app/replay_outputs.h"
#include "core/map_verdict_2d.h"
#include "core/rigid_2d.h"
#include "sim_hal/laser_log_simulator.h"
#include "sim_hal/office_generator.h"

namespace app {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

solvers::Pose2D ToPose(const sim::Pose2D& p) { return {p.x, p.y, p.theta}; }

// Relations from the truth, in the relations file's form: pairs `gap` scans apart every
// `stride` scans, for each gap.
void AddTruthRelations(std::span<const double> times_s, std::span<const solvers::Pose2D> truth,
                       std::span<const int> gaps, int stride, std::vector<Relation>* out) {
  for (const int gap : gaps) {
    for (std::size_t i = 0; i + static_cast<std::size_t>(gap) < truth.size(); i += stride) {
      const std::size_t j = i + static_cast<std::size_t>(gap);
      const solvers::Pose2D r = core::Between2D(truth[i], truth[j]);
      out->push_back({times_s[i], times_s[j], r.x, r.y, r.theta, 0});
    }
  }
}

// Pairs where the path comes back: for every `stride`-th scan, the first scan at least
// `min_gap` later within 2 m and 45 degrees of it (the Freiburg relations' loop pairs).
void AddReturnRelations(std::span<const double> times_s, std::span<const solvers::Pose2D> truth,
                        int min_gap, int stride, std::vector<Relation>* out) {
  for (std::size_t i = 0; i < truth.size(); i += stride) {
    for (std::size_t j = i + static_cast<std::size_t>(min_gap); j < truth.size(); ++j) {
      const solvers::Pose2D r = core::Between2D(truth[i], truth[j]);
      if (std::hypot(r.x, r.y) < 2.0 && std::abs(core::NormalizeAngle2D(r.theta)) < M_PI / 4.0) {
        out->push_back({times_s[i], times_s[j], r.x, r.y, r.theta, 0});
        break;
      }
    }
  }
}

// Both compositions' mean errors of `trajectory` over `relations`.
bool ScoreRelations(std::span<const Relation> relations,
                    std::span<const TrajectoryEntry> trajectory, BuildingFigures* f,
                    std::string* error) {
  RelationsMetricOptions options;
  options.composition = RelationsComposition::kCartographer;
  const std::optional<RelationsMetricResult> c =
      ComputeRelationsMetric(relations, trajectory, options, error);
  options.composition = RelationsComposition::kKuemmerle;
  const std::optional<RelationsMetricResult> k =
      ComputeRelationsMetric(relations, trajectory, options, error);
  if (!c || !k) return false;
  f->relative_trans_m = c->trans_abs_m.mean;
  f->relative_rot_deg = c->rot_abs_deg.mean;
  f->relative_trans_kuemmerle_m = k->trans_abs_m.mean;
  f->relations = static_cast<int>(c->used);
  return true;
}

// ATE after AlignRigid2D, and the walls with the map moved the same way (world_from_local
// places the unaligned local frame).
void AlignedFigures(std::span<const solvers::Pose2D> estimate,
                    std::span<const solvers::Pose2D> truth, const core::OccupancyGrid2D& map,
                    const sim::World2D& world, const sim::Pose2D& world_from_local,
                    const WallSamples& samples, BuildingFigures* f) {
  const solvers::Pose2D a = AlignRigid2D(estimate, truth);
  double sum_sq = 0.0;
  for (std::size_t i = 0; i < estimate.size(); ++i) {
    const solvers::Pose2D e = core::Compose2D(a, estimate[i]);
    sum_sq += (e.x - truth[i].x) * (e.x - truth[i].x) + (e.y - truth[i].y) * (e.y - truth[i].y);
  }
  f->ate_aligned_rms_m = estimate.empty() ? 0.0 : std::sqrt(sum_sq / estimate.size());
  const solvers::Pose2D w =
      core::Compose2D({world_from_local.x, world_from_local.y, world_from_local.theta}, a);
  f->walls_within_aligned =
      ComputeWallMatch(map, world, {w.x, w.y, w.theta}, samples).fraction_within;
}

bool WriteText(const std::string& path, const std::string& text, std::string* error) {
  return WriteFileAtomically(
      path,
      [&text](std::FILE* f) { return std::fwrite(text.data(), 1, text.size(), f) == text.size(); },
      error);
}

std::string RelationsText(std::span<const Relation> relations) {
  std::string text;
  char line[160];
  for (const Relation& r : relations) {
    std::snprintf(line, sizeof(line), "%.6f %.6f %.6f %.6f 0.000000 0.000000 0.000000 %.6f\n",
                  r.t1_s, r.t2_s, r.x_m, r.y_m, r.yaw_rad);
    text += line;
  }
  return text;
}

using TruthByTime = std::unordered_map<int64_t, solvers::Pose2D>;

std::function<std::optional<solvers::Pose2D>(int64_t)> TruthLookup(const TruthByTime& truth) {
  return [&truth](int64_t t) -> std::optional<solvers::Pose2D> {
    const auto it = truth.find(t);
    if (it == truth.end()) return std::nullopt;
    return it->second;
  };
}

void SetVerdict(const core::MapVerdict2D& verdict, BuildingFigures* f) {
  f->judged = true;
  f->consistent = verdict.consistent;
  f->disagreeing_places = static_cast<int>(verdict.places.size());
  f->disagreeing_share = verdict.disagreeing_share;
}

// The graph's nodes: their times, local poses and points (node k's at offsets[k] ..
// offsets[k + 1]). After Finish().
struct GraphNodes {
  std::vector<int64_t> times;
  std::vector<solvers::Pose2D> local;
  std::vector<uint32_t> offsets{0};
  std::vector<Eigen::Vector2f> points;

  explicit GraphNodes(const core::PoseGraph2D& graph) {
    graph.CopyNodes(&times, &local, &offsets, &points);
  }
  std::size_t size() const { return std::min(times.size(), offsets.size() - 1); }
  std::span<const Eigen::Vector2f> points_of(std::size_t k) const {
    return {points.data() + offsets[k], offsets[k + 1] - offsets[k]};
  }
};

// The verdict as the daemon gives it: the graph's nodes at their optimized poses against the
// rendered map. After Finish().
void JudgeGraph(const core::PoseGraph2D& graph, const core::OccupancyGrid2D& map,
                BuildingFigures* f) {
  const GraphNodes nodes(graph);
  std::vector<core::MapVerdictScan2D> scans;
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    scans.push_back({graph.node_global_pose(static_cast<int>(k)), nodes.points_of(k)});
  }
  core::MapVerdict2D verdict;
  if (core::ComputeMapVerdict2D(map, scans, core::MapVerdictOptions2D{}, &verdict) ==
      core::MapVerdictStatus::kJudged) {
    SetVerdict(verdict, f);
  }
}

void FillOffice(const sim::GeneratedOffice& office, uint64_t seed, BuildingFigures* f) {
  f->seed = seed;
  f->length_m = office.length;
  f->width_m = office.width;
  f->cross_corridor = office.cross_corridor;
}

// A map judged twice, from the graph's nodes (after Finish()), with its second half moved
// by `motion` (identity: the map as it is; else broken on purpose, as a wrong loop closure
// breaks it: from the node halfway along the path on, every node and every submap begun at
// or after it moved by one rigid motion in that node's frame, the map rendered again from the
// submaps so placed): against the whole map (the daemon's verdict) and against the other
// passes (JudgeAgainstOtherPasses).
struct TwoVerdicts {
  bool judged = false;
  core::MapVerdict2D whole;
  core::MapVerdict2D other_passes;
};

// `grids` (none null) with `submap_indices` their graph indices and `corrections` their
// local-to-global corrections, as the map was rendered.
TwoVerdicts JudgeMapTwice(const core::PoseGraph2D& graph,
                          std::span<const core::ProbabilityGrid2D* const> grids,
                          std::span<const int> submap_indices,
                          std::span<const solvers::Pose2D> corrections,
                          const solvers::Pose2D& motion) {
  TwoVerdicts out;
  const int num_nodes = graph.num_nodes();
  const int num_submaps = graph.num_submaps();
  if (num_nodes < 4 || grids.empty() || submap_indices.size() != grids.size() ||
      corrections.size() != grids.size()) {
    return out;
  }
  const int pivot_node = num_nodes / 2;
  const solvers::Pose2D pivot = graph.node_global_pose(pivot_node);
  const solvers::Pose2D moved =
      core::Compose2D(core::Compose2D(pivot, motion), core::Inverse2D(pivot));
  // Each submap's first node and each node's first submap (intra-submap constraints).
  std::vector<int> first_node(static_cast<std::size_t>(num_submaps), num_nodes);
  std::vector<int> first_submap(static_cast<std::size_t>(num_nodes), -1);
  for (const core::PoseGraph2D::Constraint& c : graph.constraints()) {
    if (c.tag != core::PoseGraph2D::ConstraintTag::kIntraSubmap) continue;
    if (c.submap_or_node < 0 || c.submap_or_node >= num_submaps || c.node < 0 ||
        c.node >= num_nodes) {
      continue;
    }
    int& node = first_node[static_cast<std::size_t>(c.submap_or_node)];
    node = std::min(node, c.node);
    int& submap = first_submap[static_cast<std::size_t>(c.node)];
    submap = submap < 0 ? c.submap_or_node : std::min(submap, c.submap_or_node);
  }
  std::vector<core::PlacedSubmap2D> placed;
  for (std::size_t i = 0; i < grids.size(); ++i) {
    const int index = submap_indices[i];
    const bool after = index >= 0 && index < num_submaps &&
                       first_node[static_cast<std::size_t>(index)] >= pivot_node;
    placed.push_back({grids[i], after ? core::Compose2D(moved, corrections[i]) : corrections[i]});
  }
  core::OccupancyGrid2D map;
  core::MapRenderer2D renderer;
  if (renderer.Render(std::span<const core::PlacedSubmap2D>(placed), &map) !=
      core::RenderStatus::kRendered) {
    return out;
  }
  const GraphNodes nodes(graph);
  std::vector<core::MapVerdictScan2D> scans;
  std::vector<int> scan_submaps;
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    const solvers::Pose2D pose = graph.node_global_pose(static_cast<int>(k));
    scans.push_back({static_cast<int>(k) >= pivot_node ? core::Compose2D(moved, pose) : pose,
                     nodes.points_of(k), 0});
    scan_submaps.push_back(k < first_submap.size() ? first_submap[k] : -1);
  }
  out.judged = core::ComputeMapVerdict2D(map, scans, core::MapVerdictOptions2D{}, &out.whole) ==
               core::MapVerdictStatus::kJudged;
  (void)JudgeAgainstOtherPasses(placed, submap_indices, scans, scan_submaps, &out.other_passes);
  return out;
}

// The map as it is against its other passes, and its copies broken on purpose (kBreaks).
void JudgeAsIsAndBroken(const core::PoseGraph2D& graph,
                        std::span<const core::ProbabilityGrid2D* const> grids,
                        std::span<const int> submap_indices,
                        std::span<const solvers::Pose2D> corrections, BuildingFigures* f) {
  const TwoVerdicts as_is =
      JudgeMapTwice(graph, grids, submap_indices, corrections, solvers::Pose2D{});
  if (as_is.judged) {
    f->other_passes_consistent = as_is.other_passes.consistent;
    f->other_passes_places = static_cast<int>(as_is.other_passes.places.size());
    f->other_passes_mean_agreement = as_is.other_passes.mean_agreement;
  }
  for (const solvers::Pose2D& motion : kBreaks) {
    const TwoVerdicts broken = JudgeMapTwice(graph, grids, submap_indices, corrections, motion);
    if (!broken.judged) continue;
    ++f->broken_judged;
    f->broken_flagged += broken.whole.consistent ? 0 : 1;
    f->broken_flagged_other_passes +=
        broken.whole.consistent && broken.other_passes.consistent ? 0 : 1;
  }
}

bool RunTminiBuilding(const sim::GeneratedOffice& office, const std::string& name,
                      const BenchSlamOptions& options, BuildingFigures* figures,
                      std::string* error) {
  DemoOptions demo = DefaultDemoOptions(name);
  demo.world_text = office.text;
  if (options.tmini_slam) {
    demo.slam = options.tmini_slam->local;
    demo.pose_graph = options.tmini_slam->pose_graph;
  }
  demo.pose_graph.enabled = demo.pose_graph.enabled && options.loop_closure;
  if (options.hand_placed) demo.placement_seed = figures->seed;
  DemoResult r;
  if (!RunDemoSimulation(demo, &r, error)) return false;
  BuildingFigures& f = *figures;
  f.path_m = r.path_length_m;
  f.sim_seconds = r.sim_seconds;
  f.wall_seconds = r.wall_seconds;
  f.path_completed = r.path_completed;
  f.scans = static_cast<int>(r.scans.size());
  f.ate_rms_m = r.slam_error.translation_rms_m;
  f.ate_max_m = r.slam_error.translation_max_m;
  f.rotation_rms_deg = r.slam_error.rotation_rms_deg;
  f.odometry_ate_rms_m = r.odometry_error.translation_rms_m;
  std::vector<double> times;
  std::vector<solvers::Pose2D> truth;
  std::vector<TrajectoryEntry> trajectory;
  TruthByTime truth_by_time;
  for (const DemoScanRecord& s : r.scans) {
    times.push_back(static_cast<double>(s.time_ns) * 1e-9);
    truth.push_back(ToPose(s.truth));
    trajectory.push_back({times.back(), s.slam.x, s.slam.y, s.slam.theta});
    truth_by_time[s.time_ns] = truth.back();
  }
  std::vector<Relation> relations;
  const int gaps[] = {100};  // 10 s at the T-mini Pro's 10 Hz
  AddTruthRelations(times, truth, gaps, 10, &relations);
  if (!ScoreRelations(relations, trajectory, &f, error)) return false;
  f.walls_within = r.wall_match.fraction_within;
  std::vector<solvers::Pose2D> estimate;
  for (const DemoScanRecord& s : r.scans) estimate.push_back(ToPose(s.slam));
  AlignedFigures(estimate, truth, r.map, r.world.world, r.world_from_local, r.wall_samples, &f);
  if (r.pose_graph != nullptr) {
    f.loop_closures = r.pose_graph->counters().loop_constraints;
    f.truth_closures = CountClosuresAgainstTruth(*r.pose_graph, TruthLookup(truth_by_time));
    JudgeGraph(*r.pose_graph, r.map, &f);
    std::vector<const core::ProbabilityGrid2D*> grids;
    for (const auto& grid : r.submap_grids) grids.push_back(grid.get());
    JudgeAsIsAndBroken(*r.pose_graph, grids, r.submap_indices, r.submap_corrections, &f);
  }
  f.weak_share = WeakConstraintShare(r);
  return true;
}

bool RunLaserBuilding(const sim::GeneratedOffice& office, const std::string& name,
                      const BenchSlamOptions& options, BuildingFigures* figures,
                      std::string* error) {
  const std::optional<sim::WorldFile> world = sim::ParseWorldText(office.text, name, error);
  if (!world) return false;
  sim::LaserLogOptions log_options;
  log_options.seed = figures->seed;
  log_options.people = options.people;
  log_options.spurious_return_share = options.spurious_return_share;
  sim::SimulatedLaserLog log;
  if (!sim::SimulateLaserLog(*world, log_options, &log, error)) return false;

  std::vector<double> times;
  std::vector<solvers::Pose2D> truth;
  for (const sim::LaserLogScan& s : log.scans) {
    times.push_back(s.time_s);
    truth.push_back(ToPose(s.truth));
  }
  std::vector<Relation> relations;
  const int gaps[] = {5, 25};  // 1 s and 5 s at 5 Hz
  AddTruthRelations(times, truth, gaps, 5, &relations);
  AddReturnRelations(times, truth, 300, 10, &relations);

  // The log goes to --out, or to a temporary folder removed afterwards.
  std::string dir = options.out;
  bool temporary = false;
  if (dir.empty()) {
    const char* tmp = std::getenv("TMPDIR");
    std::string pattern =
        std::string(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") + "/limo-bench-slam-XXXXXX";
    if (mkdtemp(pattern.data()) == nullptr) {
      *error = "cannot create a temporary folder for the simulated log: " +
               std::string(std::strerror(errno));
      return false;
    }
    dir = pattern;
    temporary = true;
  }
  const std::string stem = dir + "/office-" + std::to_string(figures->seed);
  const bool written = WriteText(stem + ".clf", log.clf, error) &&
                       WriteText(stem + ".relations", RelationsText(relations), error);
  ReplayOptions replay;
  replay.log_path = stem + ".clf";
  replay.slam = options.laser_slam.local;
  replay.pose_graph = options.laser_slam.pose_graph;
  replay.pose_graph.enabled = replay.pose_graph.enabled && options.loop_closure;
  ReplayResult result;
  const bool replayed = written && RunReplay(replay, &result, error);
  if (temporary) {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
  if (!replayed) return false;

  BuildingFigures& f = *figures;
  f.path_m = log.path_m;
  f.sim_seconds = result.data_seconds;
  f.wall_seconds = result.wall_seconds;
  f.path_completed = log.path_completed;
  f.scans = static_cast<int>(result.trajectory.size());
  if (!ScoreRelations(relations, result.trajectory, &f, error)) return false;

  // ATE and truth by time: the trajectory's labels are the log's times, the scans' poses
  // start at the first scan's (the local frame).
  std::unordered_map<int64_t, std::size_t> scan_of_time;
  for (std::size_t i = 0; i < times.size(); ++i) scan_of_time[TimeKeyMicroseconds(times[i])] = i;
  const solvers::Pose2D origin_inverse = core::Inverse2D(truth.front());
  double sum_sq = 0.0;
  double sum_rot_sq = 0.0;
  double sum_odo_sq = 0.0;
  int n = 0;
  TruthByTime truth_by_time;
  std::vector<solvers::Pose2D> aligned_estimate;
  std::vector<solvers::Pose2D> aligned_truth;
  const sim::Pose2D odo0 = log.scans.front().odometry;
  const solvers::Pose2D odo_origin_inverse = core::Inverse2D(ToPose(odo0));
  for (std::size_t k = 0; k < result.trajectory.size(); ++k) {
    const TrajectoryEntry& e = result.trajectory[k];
    const auto it = scan_of_time.find(TimeKeyMicroseconds(e.time_s));
    if (it == scan_of_time.end()) continue;
    const solvers::Pose2D t = core::Compose2D(origin_inverse, truth[it->second]);
    aligned_estimate.push_back({e.x_m, e.y_m, e.theta_rad});
    aligned_truth.push_back(t);
    if (k < result.trajectory_time_ns.size()) truth_by_time[result.trajectory_time_ns[k]] = t;
    const double d = std::hypot(e.x_m - t.x, e.y_m - t.y);
    sum_sq += d * d;
    f.ate_max_m = std::max(f.ate_max_m, d);
    const double a = core::NormalizeAngle2D(e.theta_rad - t.theta);
    sum_rot_sq += a * a;
    const solvers::Pose2D o =
        core::Compose2D(odo_origin_inverse, ToPose(log.scans[it->second].odometry));
    sum_odo_sq += (o.x - t.x) * (o.x - t.x) + (o.y - t.y) * (o.y - t.y);
    ++n;
  }
  if (n == 0) {
    *error = "no scan of the replay has a true pose";
    return false;
  }
  f.ate_rms_m = std::sqrt(sum_sq / n);
  f.rotation_rms_deg = std::sqrt(sum_rot_sq / n) * kRadToDeg;
  f.odometry_ate_rms_m = std::sqrt(sum_odo_sq / n);
  f.weak_share = SummarizeConstraints(result.constraint_ratios).weak_share;

  core::OccupancyGrid2D map;
  if (!RenderMap(*result.slam, result.pose_graph.get(), &map, error)) return false;
  const sim::Pose2D world_from_local = log.scans.front().truth;
  const WallSamples samples = MakeWallSamples(world->world);
  f.walls_within = ComputeWallMatch(map, world->world, world_from_local, samples).fraction_within;
  AlignedFigures(aligned_estimate, aligned_truth, map, world->world, world_from_local, samples, &f);
  core::MapVerdict2D verdict;
  if (ComputeReplayVerdict(result, map, &verdict) == core::MapVerdictStatus::kJudged) {
    SetVerdict(verdict, &f);
  }
  if (result.pose_graph != nullptr) {
    f.loop_closures = result.pose_graph->counters().loop_constraints;
    f.truth_closures = CountClosuresAgainstTruth(*result.pose_graph, TruthLookup(truth_by_time));
    // The graph's nodes against the submaps as RenderMap placed them.
    const core::ActiveSubmaps2D& submaps = result.slam->submaps();
    const std::vector<std::unique_ptr<core::ProbabilityGrid2D>> copies = CopySubmapGrids(submaps);
    std::vector<solvers::Pose2D> by_index(static_cast<std::size_t>(submaps.num_submaps_created()));
    (void)result.pose_graph->CopySubmapCorrections(by_index);
    std::vector<const core::ProbabilityGrid2D*> grids;
    std::vector<int> indices;
    std::vector<solvers::Pose2D> corrections;
    for (int i = 0; i < submaps.num_views() && i < static_cast<int>(copies.size()); ++i) {
      grids.push_back(copies[static_cast<std::size_t>(i)].get());
      indices.push_back(submaps.view(i).index);
      corrections.push_back(by_index[static_cast<std::size_t>(indices.back())]);
    }
    JudgeAsIsAndBroken(*result.pose_graph, grids, indices, corrections, &f);
  }
  return true;
}

}  // namespace

solvers::Pose2D AlignRigid2D(std::span<const solvers::Pose2D> estimate,
                             std::span<const solvers::Pose2D> truth) {
  const std::size_t n = std::min(estimate.size(), truth.size());
  if (n == 0) return {};
  double ex = 0.0, ey = 0.0, tx = 0.0, ty = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    ex += estimate[i].x;
    ey += estimate[i].y;
    tx += truth[i].x;
    ty += truth[i].y;
  }
  ex /= n;
  ey /= n;
  tx /= n;
  ty /= n;
  double dot = 0.0;
  double cross = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double ax = estimate[i].x - ex;
    const double ay = estimate[i].y - ey;
    const double bx = truth[i].x - tx;
    const double by = truth[i].y - ty;
    dot += ax * bx + ay * by;
    cross += ax * by - ay * bx;
  }
  const double angle = std::atan2(cross, dot);
  const double c = std::cos(angle);
  const double sn = std::sin(angle);
  return {tx - (c * ex - sn * ey), ty - (sn * ex + c * ey), angle};
}

TruthClosures CountClosuresAgainstTruth(
    const core::PoseGraph2D& graph,
    const std::function<std::optional<solvers::Pose2D>(int64_t time_ns)>& truth) {
  using Tag = core::PoseGraph2D::ConstraintTag;
  const std::span<const core::PoseGraph2D::Constraint> constraints = graph.constraints();
  // Per submap: its intra-submap constraint to its first node.
  std::unordered_map<int, const core::PoseGraph2D::Constraint*> first;
  for (const core::PoseGraph2D::Constraint& c : constraints) {
    if (c.tag != Tag::kIntraSubmap) continue;
    const auto it = first.find(c.submap_or_node);
    if (it == first.end() || c.node < it->second->node) first[c.submap_or_node] = &c;
  }
  TruthClosures out;
  for (const core::PoseGraph2D::Constraint& c : constraints) {
    if (c.tag != Tag::kLoopClosure) continue;
    const auto it = first.find(c.submap_or_node);
    const std::optional<solvers::Pose2D> tj = truth(graph.node_time_ns(c.node));
    if (it == first.end() || !tj) {
      ++out.unknown;
      continue;
    }
    const std::optional<solvers::Pose2D> tk = truth(graph.node_time_ns(it->second->node));
    if (!tk) {
      ++out.unknown;
      continue;
    }
    const solvers::Pose2D measured =
        core::Compose2D(core::Inverse2D(it->second->relative), c.relative);
    const solvers::Pose2D optimized =
        core::Between2D(graph.node_global_pose(it->second->node), graph.node_global_pose(c.node));
    switch (JudgeClosureAgainstTruth(measured, optimized, core::Between2D(*tk, *tj))) {
      case ClosureAgainstTruth::kRight:
        ++out.right;
        break;
      case ClosureAgainstTruth::kWrongKept:
        ++out.wrong_kept;
        [[fallthrough]];
      case ClosureAgainstTruth::kWrongSatisfied:
        ++out.wrong_satisfied;
        [[fallthrough]];
      case ClosureAgainstTruth::kWrong:
        ++out.wrong;
        break;
    }
  }
  return out;
}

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
    if (!WriteText(options.out + "/" + name, office.text, error)) return false;
  }
  *figures = BuildingFigures{};
  FillOffice(office, seed, figures);
  const bool ok = options.sensor == BenchSensor::kLaser180
                      ? RunLaserBuilding(office, name, options, figures, error)
                      : RunTminiBuilding(office, name, options, figures, error);
  if (!ok) *error = name + ": " + *error;
  return ok;
}

}  // namespace app
