#include "core/pose_graph_2d.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include "core/rigid_2d.h"
#include "core/submaps_2d.h"

namespace core {
namespace {

// A room of 16 m x 10 m with four pillars, so that places differ.
struct Segment {
  double x0, y0, x1, y1;
};
std::vector<Segment> World() {
  std::vector<Segment> w = {{-8, -5, 8, -5}, {8, -5, 8, 5}, {8, 5, -8, 5}, {-8, 5, -8, -5}};
  const std::array<std::array<double, 4>, 4> boxes = {{{-4.5, -1.0, 0.6, 0.6},
                                                       {0.5, 1.2, 1.0, 0.4},
                                                       {4.0, -1.5, 0.4, 1.2},
                                                       {-1.0, -2.8, 0.8, 0.3}}};
  for (const auto& b : boxes) {
    const double x = b[0], y = b[1], hx = b[2], hy = b[3];
    w.push_back({x - hx, y - hy, x + hx, y - hy});
    w.push_back({x + hx, y - hy, x + hx, y + hy});
    w.push_back({x + hx, y + hy, x - hx, y + hy});
    w.push_back({x - hx, y + hy, x - hx, y - hy});
  }
  return w;
}

// Returns in the sensor frame, one per degree, at the true pose.
std::vector<Eigen::Vector2f> Scan(const std::vector<Segment>& world, const solvers::Pose2D& pose) {
  std::vector<Eigen::Vector2f> points;
  for (int k = 0; k < 360; ++k) {
    const double a = pose.theta + k * M_PI / 180.0;
    const double dx = std::cos(a), dy = std::sin(a);
    double best = 15.0;
    for (const Segment& s : world) {
      const double ex = s.x1 - s.x0, ey = s.y1 - s.y0;
      const double den = dx * ey - dy * ex;
      if (std::abs(den) < 1e-12) continue;
      const double t = ((s.x0 - pose.x) * ey - (s.y0 - pose.y) * ex) / den;
      const double u = ((s.x0 - pose.x) * dy - (s.y0 - pose.y) * dx) / den;
      if (t > 0.05 && u >= 0.0 && u <= 1.0) best = std::min(best, t);
    }
    if (best < 15.0) {
      const double r = best;
      const double lx = r * std::cos(k * M_PI / 180.0), ly = r * std::sin(k * M_PI / 180.0);
      points.emplace_back(static_cast<float>(lx), static_cast<float>(ly));
    }
  }
  return points;
}

void AddBox(double x, double y, double hx, double hy, std::vector<Segment>* w) {
  w->push_back({x - hx, y - hy, x + hx, y - hy});
  w->push_back({x + hx, y - hy, x + hx, y + hy});
  w->push_back({x + hx, y + hy, x - hx, y + hy});
  w->push_back({x - hx, y + hy, x - hx, y - hy});
}

// A ring corridor 2 m wide round a 26 m x 10 m block (centre line 80 m long), with cabinets
// along its walls at uneven spacing: from one side the others are out of sight, so the loop
// can be closed only when the robot comes back.
std::vector<Segment> RingCorridor() {
  std::vector<Segment> w = {{-15, -7, 15, -7}, {15, -7, 15, 7}, {15, 7, -15, 7}, {-15, 7, -15, -7},
                            {-13, -5, 13, -5}, {13, -5, 13, 5}, {13, 5, -13, 5}, {-13, 5, -13, -5}};
  // Cabinets 0.4 m deep: centre x, y and half sizes.
  const double boxes[][4] = {
      {-9.0, -6.8, 0.4, 0.2}, {-2.5, -5.2, 0.8, 0.2}, {4.0, -6.8, 0.5, 0.2},
      {9.5, -5.2, 0.6, 0.2},  {14.8, -2.0, 0.2, 0.7}, {13.2, 2.5, 0.2, 0.4},
      {8.0, 6.8, 0.9, 0.2},   {1.0, 5.2, 0.3, 0.2},   {-6.0, 6.8, 0.7, 0.2},
      {-11.0, 5.2, 0.5, 0.2}, {-14.8, 1.5, 0.2, 0.5}, {-13.2, -3.0, 0.2, 0.8},
  };
  for (const auto& b : boxes) AddBox(b[0], b[1], b[2], b[3], &w);
  return w;
}

// A path along `corners` (legs, wrapping), 0.1 m steps, turning in place at corners.
std::vector<solvers::Pose2D> PathAlong(const std::vector<std::array<double, 2>>& corners,
                                       int legs) {
  std::vector<solvers::Pose2D> path;
  for (int leg = 0; leg < legs; ++leg) {
    const auto& a = corners[static_cast<std::size_t>(leg) % corners.size()];
    const auto& b = corners[static_cast<std::size_t>(leg + 1) % corners.size()];
    const double heading = std::atan2(b[1] - a[1], b[0] - a[0]);
    const double length = std::hypot(b[0] - a[0], b[1] - a[1]);
    const int steps = static_cast<int>(length / 0.1);
    for (int i = 0; i < steps; ++i) {
      const double f = static_cast<double>(i) / steps;
      path.push_back({a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), heading});
    }
  }
  return path;
}

// The true path in the room: 1.3 laps of a 10 m x 5 m rectangle.
std::vector<solvers::Pose2D> TruePath() {
  return PathAlong({{-5, -2.5}, {5, -2.5}, {5, 2.5}, {-5, 2.5}}, 6);
}

// Local SLAM's view: the true motion with a heading drift (0.15 degrees per metre).
std::vector<solvers::Pose2D> DriftedPath(const std::vector<solvers::Pose2D>& truth,
                                         double drift_deg_per_m) {
  std::vector<solvers::Pose2D> local = {truth[0]};
  for (std::size_t i = 1; i < truth.size(); ++i) {
    solvers::Pose2D step = Between2D(truth[i - 1], truth[i]);
    step.theta += drift_deg_per_m * M_PI / 180.0 * std::hypot(step.x, step.y);
    local.push_back(Compose2D(local.back(), step));
  }
  return local;
}

PoseGraphOptions2D TestOptions() {
  PoseGraphOptions2D o;
  o.optimize_every_n_nodes = 30;
  o.constraint_builder.sampling_ratio = 0.1;
  // The room is a rectangle: scores below this alias along its walls.
  o.constraint_builder.min_score = 0.65;
  o.constraint_builder.fast_correlative_scan_matcher.linear_search_window = 3.0;
  o.constraint_builder.fast_correlative_scan_matcher.angular_search_window = 10.0 * M_PI / 180.0;
  o.max_num_nodes = 2000;
  o.max_num_submaps = 64;
  o.max_points_per_node = 120;
  o.max_pending_finished_submaps = 4;
  return o;
}

SubmapsOptions2D TestSubmaps() {
  SubmapsOptions2D s;
  s.num_range_data = 20;
  s.grid_options_2d.num_x_cells = 480;
  s.grid_options_2d.num_y_cells = 480;
  s.max_num_finished_submaps = 64;
  return s;
}

struct RunResult {
  std::vector<solvers::Pose2D> truth;
  std::vector<solvers::Pose2D> local;
  std::vector<solvers::Pose2D> global;
  std::vector<AddNodeStatus> statuses;
  PoseGraph2D::Counters counters;
  int satisfied = 0;
  std::string warnings;
  // CopyOptimizationProblem after Finish().
  std::vector<solvers::Pose2D> problem_poses;
  std::vector<solvers::pose_graph::Constraint2D> problem_constraints;
  solvers::pose_graph::SpaOptions problem_options;
  int num_submaps = 0;
  int num_constraints = 0;
};

// Drives the path: submaps from the drifted poses, nodes to a pose graph.
struct Scene {
  std::vector<Segment> world;
  std::vector<solvers::Pose2D> path;
  double drift_deg_per_m = 0.15;
};

Scene Room() { return {World(), TruePath(), 0.15}; }

// 1.5 laps of the ring corridor's centre line (114 m).
Scene Ring() {
  return {RingCorridor(), PathAlong({{-14, -6}, {14, -6}, {14, 6}, {-14, 6}}, 6), 0.15};
}

RunResult Drive(const PoseGraphOptions2D& options, int limit_nodes = -1,
                const Scene& scene = Room()) {
  RunResult out;
  const std::vector<Segment>& world = scene.world;
  const double drift_deg_per_m = scene.drift_deg_per_m;
  out.truth = scene.path;
  out.local = DriftedPath(out.truth, drift_deg_per_m);
  const SubmapsOptions2D submap_options = TestSubmaps();
  ActiveSubmaps2D submaps(submap_options);
  PoseGraph2D graph(options, submap_options);
  const int n = limit_nodes < 0 ? static_cast<int>(out.truth.size()) : limit_nodes;
  for (int i = 0; i < n; ++i) {
    const std::vector<Eigen::Vector2f> points = Scan(world, out.truth[static_cast<std::size_t>(i)]);
    const solvers::Pose2D& pose = out.local[static_cast<std::size_t>(i)];
    RangeData2D range;
    range.origin = Eigen::Vector2f(static_cast<float>(pose.x), static_cast<float>(pose.y));
    for (const Eigen::Vector2f& p : points) {
      double x, y;
      TransformPoint2D(pose, p.x(), p.y(), &x, &y);
      range.returns.emplace_back(static_cast<float>(x), static_cast<float>(y));
    }
    const int finished_before =
        submaps.num_finished_kept() + static_cast<int>(submaps.finished_submaps_dropped());
    submaps.InsertRangeData(range);
    NodeInput2D node;
    node.time_ns = (i + 1) * 100'000'000LL;
    node.local_pose = pose;
    node.points = points;
    node.num_insertion_submaps = submaps.num_active();
    for (int k = 0; k < submaps.num_active(); ++k)
      node.insertion_submaps[k] = submaps.active_index(k);
    for (int v = 0; v < submaps.num_views(); ++v) {
      const SubmapView2D view = submaps.view(v);
      for (int k = 0; k < node.num_insertion_submaps; ++k) {
        if (view.index == node.insertion_submaps[k]) node.insertion_origins[k] = view.origin;
      }
    }
    if (submaps.num_finished_kept() + static_cast<int>(submaps.finished_submaps_dropped()) !=
        finished_before) {
      const SubmapView2D view = submaps.view(submaps.num_finished_kept() - 1);
      node.finished_submap = view.index;
      node.finished_limits = view.limits;
      node.finished_cells = view.cells;
    }
    PoseGraph2D::AddNodeOptions add;
    add.wait_for_room = true;
    out.statuses.push_back(graph.AddNode(node, add));
  }
  graph.Finish();
  out.counters = graph.counters();
  for (int i = 0; i < graph.num_nodes(); ++i) out.global.push_back(graph.node_global_pose(i));
  out.satisfied = graph.CountSatisfiedLoopConstraints(0.2, M_PI / 180.0);
  out.warnings = graph.warnings();
  std::vector<uint8_t> fixed;
  graph.CopyOptimizationProblem(&out.problem_poses, &fixed, &out.problem_constraints,
                                &out.problem_options);
  out.num_submaps = graph.num_submaps();
  out.num_constraints = static_cast<int>(graph.constraints().size());
  return out;
}

double MaxError(const std::vector<solvers::Pose2D>& a, const std::vector<solvers::Pose2D>& b) {
  double worst = 0.0;
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i) {
    worst = std::max(worst, std::hypot(a[i].x - b[i].x, a[i].y - b[i].y));
  }
  return worst;
}

TEST(PoseGraph2DTest, LoopClosureRemovesDrift) {
  const RunResult r = Drive(TestOptions());
  ASSERT_EQ(r.global.size(), r.truth.size());
  const double local_error = MaxError(r.local, r.truth);
  const double global_error = MaxError(r.global, r.truth);
  std::printf(
      "max position error: local %.3f m, global %.3f m; %llu searches, %llu loops, "
      "%d satisfied\n",
      local_error, global_error, static_cast<unsigned long long>(r.counters.loop_searches),
      static_cast<unsigned long long>(r.counters.loop_constraints), r.satisfied);
  EXPECT_GT(local_error, 0.5);  // the drift is there
  EXPECT_LT(global_error, 0.10);
  EXPECT_GT(r.counters.loop_constraints, 10u);
  EXPECT_GT(r.counters.optimizations, 5u);
  // Loop closures are right: nearly all agree with the optimized graph.
  EXPECT_GE(r.satisfied, static_cast<int>(r.counters.loop_constraints * 9 / 10));
  EXPECT_EQ(r.counters.loop_ambiguous, 0u);  // no ratio test by default
  EXPECT_TRUE(r.warnings.empty()) << r.warnings;
}

// Dynamic covariance scaling on the loop closures: the drift goes as with Huber, the closures
// it rejects are at most those the graph does not satisfy, and the problem taken out is the
// graph's (its poses, every constraint, DCS on the loop closures).
TEST(PoseGraph2DTest, DcsLoopClosureRemovesDriftAndCountsRejections) {
  PoseGraphOptions2D options = TestOptions();
  options.optimization_problem.loop_closure_robust_kernel = LoopClosureKernel2D::kDcs;
  const RunResult r = Drive(options);
  ASSERT_EQ(r.global.size(), r.truth.size());
  const double global_error = MaxError(r.global, r.truth);
  std::printf("DCS: max position error %.3f m; %llu loops, %d satisfied, %llu rejected\n",
              global_error, static_cast<unsigned long long>(r.counters.loop_constraints),
              r.satisfied, static_cast<unsigned long long>(r.counters.loop_rejected));
  EXPECT_LT(global_error, 0.10);
  EXPECT_GT(r.counters.loop_constraints, 10u);
  EXPECT_LE(r.counters.loop_rejected, r.counters.loop_constraints - r.satisfied);
  EXPECT_LE(r.counters.loop_rejected, r.counters.loop_downweighted);
  ASSERT_EQ(r.problem_poses.size(), static_cast<std::size_t>(r.num_submaps) + r.global.size());
  for (std::size_t i = 0; i < r.global.size(); ++i) {
    EXPECT_EQ(r.problem_poses[static_cast<std::size_t>(r.num_submaps) + i].x, r.global[i].x) << i;
  }
  EXPECT_EQ(static_cast<int>(r.problem_constraints.size()), r.num_constraints);
  EXPECT_EQ(r.problem_options.robust_kernel, solvers::pose_graph::RobustKernel2D::kDcs);
  EXPECT_EQ(r.problem_options.dcs_phi, options.optimization_problem.loop_closure_dcs_phi);
  EXPECT_EQ(r.problem_options.max_num_iterations, options.max_num_final_iterations);
  int loops = 0;
  for (const auto& c : r.problem_constraints) loops += c.use_huber ? 1 : 0;
  EXPECT_EQ(static_cast<uint64_t>(loops), r.counters.loop_constraints);
}

// The ring with a drift of 0.3 degrees per metre: back at the start after a lap (80 m) local
// SLAM is 24 degrees and 9 m off, beyond the fixed windows (+-10 degrees, 3 m). Corridor
// matches that slide along the walls are refused (min_translation_information_ratio 0.3).
// Measured: fixed windows 7.24 m max error (3.48 m RMS), grown 0.417 m (0.253 m), 129 of 139
// closures satisfied, 12 confirmed after waiting, 1 never.
PoseGraphOptions2D RingOptions(double linear_growth, double angular_growth) {
  PoseGraphOptions2D o = TestOptions();
  o.constraint_builder.min_translation_information_ratio = 0.3;
  o.constraint_builder.linear_search_window_growth = linear_growth;
  o.constraint_builder.angular_search_window_growth = angular_growth;
  // Half the room's search effort: the test runs under the sanitizers too.
  o.constraint_builder.sampling_ratio = 0.05;
  o.max_points_per_node = 60;
  return o;
}

double RmsError(const std::vector<solvers::Pose2D>& a, const std::vector<solvers::Pose2D>& b) {
  double sum = 0.0;
  const std::size_t n = std::min(a.size(), b.size());
  for (std::size_t i = 0; i < n; ++i) {
    sum += std::pow(a[i].x - b[i].x, 2) + std::pow(a[i].y - b[i].y, 2);
  }
  return n == 0 ? 0.0 : std::sqrt(sum / static_cast<double>(n));
}

// Windows that grow with the path between node and submap (0.1 m and 0.01 rad per metre)
// find the loop the fixed windows miss, and the drift goes; the closures across the loop were
// held until a second one agreed, and nearly every closure is right.
TEST(PoseGraph2DTest, GrowingWindowsCloseALoopBeyondTheFixedWindows) {
  Scene ring = Ring();
  ring.drift_deg_per_m = 0.3;
  const RunResult fixed = Drive(RingOptions(0.0, 0.0), -1, ring);
  const RunResult grown = Drive(RingOptions(0.1, 0.01), -1, ring);
  const double local_error = MaxError(fixed.local, fixed.truth);
  const double fixed_error = MaxError(fixed.global, fixed.truth);
  const double grown_error = MaxError(grown.global, grown.truth);
  const PoseGraph2D::Counters& c = grown.counters;
  std::printf(
      "ring, max (RMS) position error: local %.3f m, fixed windows %.3f m (%.3f), grown "
      "%.3f m (%.3f); grown: %llu loops (%d satisfied), path up to %.1f m, %llu held, %llu "
      "confirmed, %llu unconfirmed\n",
      local_error, fixed_error, RmsError(fixed.global, fixed.truth), grown_error,
      RmsError(grown.global, grown.truth), static_cast<unsigned long long>(c.loop_constraints),
      grown.satisfied, c.max_search_path, static_cast<unsigned long long>(c.loop_held),
      static_cast<unsigned long long>(c.loop_confirmed),
      static_cast<unsigned long long>(c.loop_unconfirmed));
  EXPECT_GT(local_error, 5.0);
  EXPECT_GT(fixed_error, 3.0);  // the loop stays open
  EXPECT_LT(grown_error, 0.5);
  EXPECT_LT(RmsError(grown.global, grown.truth), 0.3);
  EXPECT_GE(grown.satisfied, static_cast<int>(c.loop_constraints * 9 / 10));
  EXPECT_GT(c.max_search_path, 60.0);  // a lap, shortened by nothing before the loop closed
  EXPECT_GT(c.loop_confirmed, 0u);
  // Fixed windows hold nothing: only closures of grown windows wait for a second.
  EXPECT_EQ(fixed.counters.loop_held + fixed.counters.loop_confirmed, 0u);
}

TEST(PoseGraph2DTest, SameInputGivesTheSameGraph) {
  const RunResult a = Drive(TestOptions());
  const RunResult b = Drive(TestOptions());
  ASSERT_EQ(a.global.size(), b.global.size());
  for (std::size_t i = 0; i < a.global.size(); ++i) {
    ASSERT_EQ(std::bit_cast<uint64_t>(a.global[i].x), std::bit_cast<uint64_t>(b.global[i].x)) << i;
    ASSERT_EQ(std::bit_cast<uint64_t>(a.global[i].theta),
              std::bit_cast<uint64_t>(b.global[i].theta))
        << i;
  }
  EXPECT_EQ(a.counters.loop_constraints, b.counters.loop_constraints);
}

TEST(PoseGraph2DTest, NodeCapacityStopsTheGraphWithAWarning) {
  PoseGraphOptions2D o = TestOptions();
  o.max_num_nodes = 50;
  const RunResult r = Drive(o, 80);
  EXPECT_EQ(r.global.size(), 50u);
  EXPECT_EQ(r.counters.nodes, 50u);
  EXPECT_EQ(r.counters.nodes_dropped, 30u);
  EXPECT_EQ(r.statuses[49], AddNodeStatus::kAdded);
  EXPECT_EQ(r.statuses[50], AddNodeStatus::kNodeCapacity);
  EXPECT_NE(r.warnings.find("node capacity"), std::string::npos) << r.warnings;
}

TEST(PoseGraph2DTest, ConstraintCapacityStopsLoopClosures) {
  PoseGraphOptions2D o = TestOptions();
  o.max_num_constraints = 3;
  const RunResult r = Drive(o);
  EXPECT_EQ(r.counters.loop_constraints, 3u);
  EXPECT_GT(r.counters.loop_constraints_dropped, 0u);
  EXPECT_NE(r.warnings.find("loop constraint capacity"), std::string::npos) << r.warnings;
}

TEST(PoseGraph2DTest, BadNodesAreRefused) {
  const SubmapsOptions2D submap_options = TestSubmaps();
  PoseGraph2D graph(TestOptions(), submap_options);
  const std::vector<Eigen::Vector2f> points = {{1.f, 0.f}, {0.f, 1.f}};
  NodeInput2D node;
  node.time_ns = 1;
  node.points = points;
  node.num_insertion_submaps = 1;
  node.insertion_submaps[0] = 0;
  node.local_pose.x = std::nan("");
  EXPECT_EQ(graph.AddNode(node), AddNodeStatus::kInvalid);  // not finite
  node.local_pose.x = 0.0;
  node.insertion_submaps[0] = 5;
  EXPECT_EQ(graph.AddNode(node), AddNodeStatus::kInvalid);  // a submap out of order
  node.insertion_submaps[0] = 0;
  node.points = {};
  EXPECT_EQ(graph.AddNode(node), AddNodeStatus::kInvalid);  // no points
  node.points = points;
  EXPECT_EQ(graph.AddNode(node), AddNodeStatus::kAdded);
  EXPECT_EQ(graph.AddNode(node), AddNodeStatus::kInvalid);  // time did not advance
  node.time_ns = 2;
  node.insertion_submaps[0] = 100;  // beyond max_num_submaps = 64, but in order? no: refused
  EXPECT_NE(graph.AddNode(node), AddNodeStatus::kAdded);
  graph.Finish();
  EXPECT_EQ(graph.num_nodes(), 1);
  EXPECT_EQ(graph.AddNode(node), AddNodeStatus::kStopped);
  EXPECT_EQ(graph.counters().nodes_dropped, 5u);
}

// Odometry constraints join consecutive nodes that both carry an odometry pose, measured by
// the odometry's own motion; zero weights leave them out.
TEST(PoseGraph2DTest, OdometryConstraintsJoinNodesWithOdometry) {
  for (const double weight : {1e3, 0.0}) {
    PoseGraphOptions2D o = TestOptions();
    o.optimization_problem.odometry_translation_weight = weight;
    o.optimization_problem.odometry_rotation_weight = weight;
    PoseGraph2D graph(o, TestSubmaps());
    const std::vector<Eigen::Vector2f> points = {{1.f, 0.f}, {0.f, 1.f}, {-1.f, 0.f}};
    for (int i = 0; i < 4; ++i) {
      NodeInput2D node;
      node.time_ns = 1 + i;
      node.points = points;
      node.num_insertion_submaps = 1;
      node.insertion_submaps[0] = 0;
      node.local_pose = {0.1 * i, 0.0, 0.0};
      node.has_odometry_pose = i != 2;  // nodes 1-2 and 2-3 lack one end
      node.odometry_pose = {5.0 + 0.11 * i, 1.0, 0.5};
      ASSERT_EQ(graph.AddNode(node), AddNodeStatus::kAdded);
    }
    graph.WaitUntilIdle();
    std::vector<PoseGraph2D::Constraint> odometry;
    for (const PoseGraph2D::Constraint& c : graph.constraints()) {
      if (c.tag == PoseGraph2D::ConstraintTag::kOdometry) odometry.push_back(c);
    }
    if (weight == 0.0) {
      EXPECT_TRUE(odometry.empty());
      continue;
    }
    ASSERT_EQ(odometry.size(), 1u);
    EXPECT_EQ(odometry[0].submap_or_node, 0);
    EXPECT_EQ(odometry[0].node, 1);
    // 0.11 m along the odometry frame's heading of 0.5 rad, seen from the first node.
    EXPECT_NEAR(odometry[0].relative.x, 0.11 * std::cos(0.5), 1e-12);
    EXPECT_NEAR(odometry[0].relative.y, -0.11 * std::sin(0.5), 1e-12);
    EXPECT_NEAR(odometry[0].relative.theta, 0.0, 1e-12);
  }
}

// A 10 m x 10 m grid, free elsewhere, with walls at y = +-1 (a corridor) and, with end_walls,
// at x = +-3 (a room); points every 5 cm on those walls within x, y in [-3, 3], the scan of
// a robot at the origin.
struct WalledGrid {
  std::unique_ptr<ProbabilityGrid2D> grid;
  std::vector<Eigen::Vector2f> points;
};
WalledGrid MakeWalledGrid(bool end_walls) {
  WalledGrid g;
  g.grid = std::make_unique<ProbabilityGrid2D>(
      MapLimits2D(0.05, Eigen::Vector2d(5.0, 5.0), CellLimits2D{200, 200}));
  auto on_wall = [&](double x, double y) {
    // The corridor's walls run the grid's length, the room's end at its end walls.
    const bool side = std::abs(std::abs(y) - 1.0) < 0.03 && (!end_walls || std::abs(x) <= 3.0);
    const bool end = end_walls && std::abs(std::abs(x) - 3.0) < 0.03 && std::abs(y) <= 1.0;
    return side || end;
  };
  for (int cx = 0; cx < 200; ++cx) {
    for (int cy = 0; cy < 200; ++cy) {
      const Eigen::Array2i cell(cx, cy);
      const Eigen::Vector2f c = g.grid->limits().GetCellCenter(cell);
      EXPECT_EQ(g.grid->SetProbability(cell, on_wall(c.x(), c.y()) ? 0.9f : 0.1f),
                GridWriteStatus::kWritten);
    }
  }
  for (double t = -3.0; t <= 3.0; t += 0.05) {
    g.points.emplace_back(static_cast<float>(t), 1.0f);
    g.points.emplace_back(static_cast<float>(t), -1.0f);
    if (end_walls && std::abs(t) <= 1.0) {
      g.points.emplace_back(3.0f, static_cast<float>(t));
      g.points.emplace_back(-3.0f, static_cast<float>(t));
    }
  }
  return g;
}

TEST(PoseGraph2DTest, TranslationInformationRatioTellsACorridorFromARoom) {
  const WalledGrid corridor = MakeWalledGrid(false);
  const WalledGrid room = MakeWalledGrid(true);
  const solvers::Pose2D at{0.02, -0.01, 0.0};
  const double corridor_ratio =
      TranslationInformationRatio2D(corridor.points, corridor.grid->view(), at);
  const double room_ratio = TranslationInformationRatio2D(room.points, room.grid->view(), at);
  // Along the corridor nothing holds the scan; in the closed room the end walls do.
  EXPECT_LT(corridor_ratio, 0.02);
  EXPECT_GT(room_ratio, 0.2);
  EXPECT_LE(room_ratio, 1.0);
  // Nothing to match: no information at all.
  EXPECT_EQ(TranslationInformationRatio2D({}, room.grid->view(), at), 0.0);
}

// A loop closure's shape (weigh_loop_closures_by_information): the square root of its match's
// translation information over the larger eigenvalue, in the submap's frame. In the corridor
// (walls along x) it keeps the full weight across and nearly none along; in the room both
// directions keep most of it; turned by the submap's heading it turns with it.
TEST(PoseGraph2DTest, AClosuresShapeHoldsWhereItsMatchHolds) {
  const WalledGrid corridor = MakeWalledGrid(false);
  const WalledGrid room = MakeWalledGrid(true);
  const solvers::Pose2D at{0.02, -0.01, 0.0};
  const Eigen::Matrix2d information =
      TranslationInformation2D(corridor.points, corridor.grid->view(), at);
  EXPECT_NEAR(InformationRatio2D(information),
              TranslationInformationRatio2D(corridor.points, corridor.grid->view(), at), 1e-15);
  double xx = 0.0;
  double xy = 0.0;
  double yy = 0.0;
  ASSERT_TRUE(InformationShape2D(information, 0.0, &xx, &xy, &yy));
  Eigen::Matrix2d shape;
  shape << xx, xy, xy, yy;
  const double largest =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(information).eigenvalues()[1];
  EXPECT_LT((shape * shape - information / largest).norm(), 1e-9);
  EXPECT_LT((shape * Eigen::Vector2d::UnitX()).norm(), 0.15);         // along: sqrt(ratio < 0.02)
  EXPECT_NEAR((shape * Eigen::Vector2d::UnitY()).norm(), 1.0, 1e-3);  // across: the full weight
  // In a frame turned by 0.5 rad the corridor runs at -0.5 rad.
  ASSERT_TRUE(InformationShape2D(information, 0.5, &xx, &xy, &yy));
  Eigen::Matrix2d turned;
  turned << xx, xy, xy, yy;
  const Eigen::Matrix2d r = Eigen::Rotation2Dd(0.5).toRotationMatrix();
  EXPECT_LT((turned - r.transpose() * shape * r).norm(), 1e-9);
  EXPECT_LT((turned * Eigen::Vector2d(std::cos(-0.5), std::sin(-0.5))).norm(), 0.15);
  // The room holds both.
  ASSERT_TRUE(InformationShape2D(TranslationInformation2D(room.points, room.grid->view(), at), 0.0,
                                 &xx, &xy, &yy));
  shape << xx, xy, xy, yy;
  const Eigen::Vector2d eigen = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(shape).eigenvalues();
  EXPECT_GT(eigen[0], std::sqrt(0.2));
  EXPECT_NEAR(eigen[1], 1.0, 1e-9);
  // Nothing to match, or a bad frame: no shape, the outputs untouched.
  xx = 7.0;
  EXPECT_FALSE(
      InformationShape2D(TranslationInformation2D({}, room.grid->view(), at), 0.0, &xx, &xy, &yy));
  EXPECT_FALSE(InformationShape2D(information, std::nan(""), &xx, &xy, &yy));
  EXPECT_EQ(xx, 7.0);
}

// The ring's closures reach the optimization shaped by their matches: every shape has
// eigenvalue 1 along its best-held direction, the corridors' closures much less along the
// corridor (the ring's straights run along x and y), and with the option off every closure
// weighs the same in every direction, as in Cartographer.
TEST(PoseGraph2DTest, LoopClosuresAreShapedByTheirMatchesInformation) {
  PoseGraphOptions2D o = RingOptions(0.0, 0.0);
  o.constraint_builder.min_translation_information_ratio = 0.0;
  const RunResult shaped = Drive(o, -1, Ring());
  int closures = 0;
  int weak = 0;
  int weak_along_axis = 0;
  for (const solvers::pose_graph::Constraint2D& c : shaped.problem_constraints) {
    if (!c.use_huber) continue;
    ++closures;
    Eigen::Matrix2d shape;
    shape << c.shape_xx, c.shape_xy, c.shape_xy, c.shape_yy;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eigen(shape);
    EXPECT_NEAR(eigen.eigenvalues()[1], 1.0, 1e-5);
    EXPECT_GE(eigen.eigenvalues()[0], -1e-6);
    if (eigen.eigenvalues()[0] > 0.5) continue;
    ++weak;
    // The weak direction in the world: turned by the submap's global heading.
    const Eigen::Vector2d v = eigen.eigenvectors().col(0);
    const double angle =
        std::atan2(v.y(), v.x()) + shaped.problem_poses[static_cast<std::size_t>(c.start)].theta;
    const double off_axis = std::abs(std::remainder(angle, M_PI / 2));
    if (off_axis < 10.0 * M_PI / 180.0) ++weak_along_axis;
  }
  std::printf("ring: %d closures, %d weak in a direction (%d of them along a corridor)\n", closures,
              weak, weak_along_axis);
  EXPECT_GT(closures, 20);
  EXPECT_GT(weak, closures / 10);
  EXPECT_GE(weak_along_axis, weak * 9 / 10);
  o.constraint_builder.weigh_loop_closures_by_information = false;
  const RunResult plain = Drive(o, -1, Ring());
  for (const solvers::pose_graph::Constraint2D& c : plain.problem_constraints) {
    ASSERT_EQ(c.shape_xx, 1.0);
    ASSERT_EQ(c.shape_xy, 0.0);
    ASSERT_EQ(c.shape_yy, 1.0);
  }
}

// The room's matches are held in both directions (its far walls and pillars are in view), so
// a ratio test they pass refuses none and the drift goes; one no scan can pass refuses every
// loop closure, counted as ambiguous, and the drift stays.
TEST(PoseGraph2DTest, IllConditionedLoopClosuresAreRefused) {
  PoseGraphOptions2D o = TestOptions();
  o.constraint_builder.min_translation_information_ratio = 0.05;
  const RunResult room = Drive(o);
  EXPECT_EQ(room.counters.loop_ambiguous, 0u);
  EXPECT_GT(room.counters.loop_constraints, 10u);
  EXPECT_LT(MaxError(room.global, room.truth), 0.10);
  o.constraint_builder.min_translation_information_ratio = 1.0;
  const RunResult none = Drive(o);
  EXPECT_EQ(none.counters.loop_constraints, 0u);
  EXPECT_GT(none.counters.loop_ambiguous, 10u);
  EXPECT_GT(MaxError(none.global, none.truth), 0.5);
  EXPECT_TRUE(none.warnings.empty()) << none.warnings;
}

TEST(PoseGraph2DTest, OptionsAreValidated) {
  EXPECT_TRUE(ValidatePoseGraphOptions2D(PoseGraphOptions2D{}).empty());
  PoseGraphOptions2D o;
  o.constraint_builder.sampling_ratio = 1.5;
  EXPECT_NE(ValidatePoseGraphOptions2D(o).find("sampling_ratio"), std::string_view::npos);
  o = PoseGraphOptions2D{};
  o.max_num_nodes = 0;
  EXPECT_NE(ValidatePoseGraphOptions2D(o).find("max_num_nodes"), std::string_view::npos);
  o = PoseGraphOptions2D{};
  o.optimization_problem.huber_scale = std::nan("");
  EXPECT_NE(ValidatePoseGraphOptions2D(o).find("huber_scale"), std::string_view::npos);
  o = PoseGraphOptions2D{};
  o.optimization_problem.odometry_rotation_weight = -1.0;
  EXPECT_NE(ValidatePoseGraphOptions2D(o).find("odometry"), std::string_view::npos);
}

}  // namespace
}  // namespace core
