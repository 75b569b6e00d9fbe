// Wrong loop closures injected into the Intel graph (../shared/data; skips, saying so, where
// the log is absent). Intel is replayed once with config/freiburg.toml and the
// loop-closure loss set to dynamic covariance scaling (pose_graph.optimization_problem.
// loop_closure_robust_kernel = "dcs"); the final graph's optimization problem is taken out
// (core::PoseGraph2D::CopyOptimizationProblem) and solved again, from its optimum, with 10, 30
// and 50 % of its loop closures added as wrong ones: each between a submap and a node drawn at
// random, 1 to 10 m off in a random direction with a random angle (fixed seed). With DCS the
// trajectory (every node) stays within 5 cm (max) of the clean one (measured: under 0.1 mm)
// and at least every wrong closure is rejected (weight under 1 %); with Huber, Cartographer's
// loss, the same graph solved from the same poses moves by more than 20 cm (measured: 24, 53
// and 35 cm max; 13, 29 and 13 cm RMS) and by more than 100 times what DCS moves. The solves
// start from the clean optimum, as the graph is when closures arrive between optimizations.

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "app/replay.h"
#include "app/slam_config.h"
#include "core/internal/shared_data_test_support.h"
#include "core/pose_graph_2d.h"
#include "solvers/pose_graph/internal/synthetic_graph_2d.h"
#include "solvers/pose_graph/sparse_pose_adjustment_2d.h"

namespace {

namespace fs = std::filesystem;
using solvers::Pose2D;
using solvers::pose_graph::Constraint2D;
using solvers::pose_graph::RobustKernel2D;
using solvers::pose_graph::SpaOptions;
using solvers::pose_graph::SpaStatus;
using solvers::pose_graph::SpaSummary;

const std::string kIntel = std::string(LIMO_SHARED_DATA_DIR) + "/intel/intel.clf.bz2";
const std::string kConfig = std::string(LIMO_SOURCE_DIR) + "/config/freiburg.toml";

struct Difference {
  double max = 0.0;  // metres, over the nodes
  double rms = 0.0;
};

Difference NodeDifference(const std::vector<Pose2D>& a, const std::vector<Pose2D>& b,
                          int first_node) {
  Difference d;
  double sum = 0.0;
  for (size_t i = static_cast<size_t>(first_node); i < a.size(); ++i) {
    const double t = std::hypot(a[i].x - b[i].x, a[i].y - b[i].y);
    d.max = std::max(d.max, t);
    sum += t * t;
  }
  d.rms = std::sqrt(sum / static_cast<double>(a.size() - static_cast<size_t>(first_node)));
  return d;
}

TEST(LoopClosureOutliersTest, DcsKeepsTheIntelTrajectoryUnderWrongClosures) {
  if (!fs::exists(kIntel)) {
    LIMO_SKIP_WITHOUT_SHARED_DATA(kIntel << " is not here");
  }
  app::SlamOptions slam;
  std::string error;
  ASSERT_TRUE(app::LoadSlamOptions(kConfig, &slam, &error)) << error;
  slam.pose_graph.optimization_problem.loop_closure_robust_kernel = core::LoopClosureKernel2D::kDcs;
  app::ReplayOptions options;
  options.log_path = kIntel;
  options.slam = slam.local;
  options.pose_graph = slam.pose_graph;
  app::ReplayResult result;
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(app::RunReplay(options, &result, &error)) << error;
  ASSERT_NE(result.pose_graph, nullptr);
  std::printf("Intel replayed in %.1f s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());

  std::vector<Pose2D> clean;
  std::vector<uint8_t> fixed;
  std::vector<Constraint2D> constraints;
  SpaOptions dcs;
  result.pose_graph->CopyOptimizationProblem(&clean, &fixed, &constraints, &dcs);
  ASSERT_EQ(dcs.robust_kernel, RobustKernel2D::kDcs);
  SpaOptions huber = dcs;
  huber.robust_kernel = RobustKernel2D::kHuber;
  const int num_submaps = result.pose_graph->num_submaps();
  const int num_nodes = result.pose_graph->num_nodes();
  ASSERT_EQ(static_cast<int>(clean.size()), num_submaps + num_nodes);
  int num_loops = 0;
  for (const Constraint2D& c : constraints) num_loops += c.use_huber ? 1 : 0;
  ASSERT_GT(num_loops, 100);

  const int extra = num_loops / 2 + 1;
  solvers::pose_graph::SparsePoseAdjustment2D spa(static_cast<int>(clean.size()),
                                                  static_cast<int>(constraints.size()) + extra);
  const auto solve = [&](const std::vector<Constraint2D>& cs, const std::vector<Pose2D>& from,
                         const SpaOptions& o, SpaSummary* summary) {
    std::vector<Pose2D> poses = from;
    const SpaStatus status = spa.Solve(poses, fixed, cs, o, summary);
    EXPECT_TRUE(status == SpaStatus::kConverged || status == SpaStatus::kMaxIterations)
        << solvers::pose_graph::ToString(status);
    return poses;
  };
  // The clean references: the replay's DCS optimum, and Huber from there.
  SpaSummary summary;
  const std::vector<Pose2D> clean_dcs = solve(constraints, clean, dcs, &summary);
  const int clean_rejected = summary.robust_rejected;
  const std::vector<Pose2D> clean_huber = solve(constraints, clean, huber, &summary);
  const Difference resolve = NodeDifference(clean_dcs, clean, num_submaps);
  std::printf("%d nodes, %d submaps, %d loop closures (%d rejected by DCS); re-solved: %.6f m\n",
              num_nodes, num_submaps, num_loops, clean_rejected, resolve.max);
  EXPECT_LT(resolve.max, 0.01);

  std::mt19937 rng(2691);
  std::uniform_int_distribution<int> pick_submap(0, num_submaps - 1);
  std::uniform_int_distribution<int> pick_node(0, num_nodes - 1);
  std::uniform_real_distribution<double> distance(1.0, 10.0);
  std::uniform_real_distribution<double> angle(-std::numbers::pi, std::numbers::pi);
  const Constraint2D* loop = nullptr;
  for (const Constraint2D& c : constraints) {
    if (c.use_huber) loop = &c;
  }
  for (const int percent : {10, 30, 50}) {
    std::vector<Constraint2D> cs = constraints;
    const int num_wrong = num_loops * percent / 100;
    for (int k = 0; k < num_wrong; ++k) {
      Constraint2D bad = *loop;  // the loop-closure weights
      bad.start = pick_submap(rng);
      bad.end = num_submaps + pick_node(rng);
      bad.relative = solvers::pose_graph::internal::Between(clean[bad.start], clean[bad.end]);
      const double d = distance(rng);
      const double direction = angle(rng);
      bad.relative.x += d * std::cos(direction);
      bad.relative.y += d * std::sin(direction);
      bad.relative.theta =
          solvers::pose_graph::NormalizeAngleDifference(bad.relative.theta + angle(rng));
      cs.push_back(bad);
    }
    const std::vector<Pose2D> with_dcs = solve(cs, clean, dcs, &summary);
    const int rejected = summary.robust_rejected;
    const std::vector<Pose2D> with_huber = solve(cs, clean, huber, &summary);
    const Difference d = NodeDifference(with_dcs, clean_dcs, num_submaps);
    const Difference h = NodeDifference(with_huber, clean_huber, num_submaps);
    std::printf(
        "%d %% wrong (%d): DCS max %.6f m, RMS %.6f m, %d of %d rejected; Huber max %.3f m, "
        "RMS %.3f m\n",
        percent, num_wrong, d.max, d.rms, rejected, num_loops + num_wrong, h.max, h.rms);
    EXPECT_LT(d.max, 0.05) << percent;
    EXPECT_GE(rejected, clean_rejected + num_wrong) << percent;
    EXPECT_GT(h.max, 0.1) << percent;  // the wrong closures do bend a Huber graph
    EXPECT_GT(h.max, 100.0 * d.max) << percent;
  }
}

}  // namespace
