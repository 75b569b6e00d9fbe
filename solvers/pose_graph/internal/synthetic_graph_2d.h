#ifndef LIMO_SOLVERS_POSE_GRAPH_INTERNAL_SYNTHETIC_GRAPH_2D_H_
#define LIMO_SOLVERS_POSE_GRAPH_INTERNAL_SYNTHETIC_GRAPH_2D_H_

// solvers::pose_graph::internal::MakeSyntheticGraph2D: a Cartographer-shaped 2D pose graph
// for tests and benchmarks. A robot drives laps of a circle whose radius wobbles from lap to
// lap; every nodes_per_submap nodes a submap starts (at its first node's pose); each node is
// linked to the submap it starts in and the one before (intra-submap constraints, weights
// 5e2 / 1.6e3, Cartographer's matcher weights) and to the previous node (local SLAM, 1e5 /
// 1e5); loop constraints (1.1e4 / 1e5, Huber) link nodes to submaps of earlier laps within
// 4 m. Every measurement is the true relative pose plus Gaussian noise; num_outliers loop
// constraints are replaced by wrong ones (metres and a radian off). The initial guess
// chains the local SLAM measurements from the first node (so it drifts). Poses are
// numbered in creation order (a submap just before its first node), so a graph cut after k
// nodes is a prefix of the poses. Pose 0 (the first submap) is fixed.
//
// Units: metres, radians. Plain data and free functions, any thread. Allocates: freely
// (test and benchmark code only).

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <span>
#include <vector>

#include "solvers/pose_graph/sparse_pose_adjustment_2d.h"

namespace solvers::pose_graph::internal {

struct SyntheticGraphOptions {
  int num_nodes = 7000;
  int nodes_per_submap = 35;
  double step_length = 0.2;     // metres between nodes
  double circle_radius = 16.0;  // metres (a lap of about 100 m)
  int num_loop_constraints = 3000;
  int num_outliers = 0;
  double sequential_translation_noise = 0.002;
  double sequential_rotation_noise = 0.0005;
  double intra_translation_noise = 0.01;
  double intra_rotation_noise = 0.002;
  double loop_translation_noise = 0.02;
  double loop_rotation_noise = 0.005;
  uint32_t seed = 1;
};

struct SyntheticGraph2D {
  std::vector<Pose2D> truth;
  std::vector<Pose2D> initial;
  std::vector<uint8_t> fixed;
  std::vector<Constraint2D> constraints;
  std::vector<int> node_pose;      // pose index of node i
  std::vector<int> submap_first;   // per pose: for a submap its first node's pose, else -1
  std::vector<int> sequential_of;  // per pose: for a node its local SLAM constraint, else -1
};

inline Pose2D Compose(const Pose2D& a, const Pose2D& b) {
  const double c = std::cos(a.theta);
  const double s = std::sin(a.theta);
  return Pose2D{a.x + c * b.x - s * b.y, a.y + s * b.x + c * b.y, a.theta + b.theta};
}

inline Pose2D Between(const Pose2D& a, const Pose2D& b) {
  const double c = std::cos(a.theta);
  const double s = std::sin(a.theta);
  const double dx = b.x - a.x;
  const double dy = b.y - a.y;
  return Pose2D{c * dx + s * dy, -s * dx + c * dy, NormalizeAngleDifference(b.theta - a.theta)};
}

// Sets poses[from ...] by chaining each node's local SLAM measurement from the node before
// (a submap takes its first node's pose). Poses before `from` are kept.
inline void ChainInitialGuess(const SyntheticGraph2D& graph, int from, std::span<Pose2D> poses) {
  const int n = static_cast<int>(poses.size());
  for (int p = std::max(from, 0); p < n; ++p) {
    const int k = graph.sequential_of[p];
    if (k < 0) continue;
    const Constraint2D& c = graph.constraints[k];
    poses[p] = Compose(poses[c.start], c.relative);
  }
  for (int p = std::max(from, 0); p < n; ++p) {
    const int first = graph.submap_first[p];
    if (first >= 0 && first < n) poses[p] = poses[first];
  }
}

inline SyntheticGraph2D MakeSyntheticGraph2D(const SyntheticGraphOptions& o) {
  SyntheticGraph2D g;
  std::mt19937 rng(o.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  const auto noisy = [&](Pose2D z, double st, double sr) {
    z.x += st * normal(rng);
    z.y += st * normal(rng);
    z.theta = NormalizeAngleDifference(z.theta + sr * normal(rng));
    return z;
  };
  const double lap = 2.0 * std::numbers::pi * o.circle_radius;
  std::vector<int> submap_pose;
  std::vector<int> submap_node;  // first node of each submap
  for (int i = 0; i < o.num_nodes; ++i) {
    const double u = i * o.step_length;
    const double angle = u / o.circle_radius;
    const double r = o.circle_radius + 1.5 * std::sin(0.7 * u / lap) + 0.3 * std::sin(angle * 3);
    const Pose2D node{r * std::cos(angle), r * std::sin(angle),
                      NormalizeAngleDifference(angle + std::numbers::pi / 2)};
    if (i % o.nodes_per_submap == 0) {
      submap_pose.push_back(static_cast<int>(g.truth.size()));
      submap_node.push_back(i);
      g.truth.push_back(node);
      g.submap_first.push_back(static_cast<int>(g.truth.size()));
      g.sequential_of.push_back(-1);
    }
    g.node_pose.push_back(static_cast<int>(g.truth.size()));
    g.truth.push_back(node);
    g.submap_first.push_back(-1);
    g.sequential_of.push_back(-1);
  }
  for (int i = 0; i < o.num_nodes; ++i) {
    const int p = g.node_pose[i];
    const int s = i / o.nodes_per_submap;
    for (int t = std::max(0, s - 1); t <= s; ++t) {
      Constraint2D c;
      c.start = submap_pose[t];
      c.end = p;
      c.relative = noisy(Between(g.truth[c.start], g.truth[c.end]), o.intra_translation_noise,
                         o.intra_rotation_noise);
      c.translation_weight = 5e2;
      c.rotation_weight = 1.6e3;
      g.constraints.push_back(c);
    }
    if (i > 0) {
      Constraint2D c;
      c.start = g.node_pose[i - 1];
      c.end = p;
      c.relative = noisy(Between(g.truth[c.start], g.truth[c.end]), o.sequential_translation_noise,
                         o.sequential_rotation_noise);
      c.translation_weight = 1e5;
      c.rotation_weight = 1e5;
      g.sequential_of[p] = static_cast<int>(g.constraints.size());
      g.constraints.push_back(c);
    }
  }
  // Loop constraints: a node and a submap of an earlier lap near it.
  const int lap_nodes = static_cast<int>(lap / o.step_length);
  std::uniform_int_distribution<int> pick_node(std::min(lap_nodes, o.num_nodes - 1),
                                               o.num_nodes - 1);
  std::vector<int> candidates;
  int made = 0;
  for (int attempt = 0; made < o.num_loop_constraints && attempt < 50 * o.num_loop_constraints;
       ++attempt) {
    const int i = pick_node(rng);
    const Pose2D& node = g.truth[g.node_pose[i]];
    candidates.clear();
    for (size_t s = 0; s < submap_pose.size(); ++s) {
      if (submap_node[s] + o.nodes_per_submap * 2 > i - lap_nodes / 2) break;
      const Pose2D& sm = g.truth[submap_pose[s]];
      if (std::hypot(sm.x - node.x, sm.y - node.y) < 4.0) candidates.push_back(submap_pose[s]);
    }
    if (candidates.empty()) continue;
    Constraint2D c;
    c.start = candidates[std::uniform_int_distribution<size_t>(0, candidates.size() - 1)(rng)];
    c.end = g.node_pose[i];
    c.relative = noisy(Between(g.truth[c.start], g.truth[c.end]), o.loop_translation_noise,
                       o.loop_rotation_noise);
    c.translation_weight = 1.1e4;
    c.rotation_weight = 1e5;
    c.use_huber = true;
    g.constraints.push_back(c);
    ++made;
  }
  // Outliers: loop constraints that are metres and a radian wrong.
  std::vector<int> loops;
  for (int k = 0; k < static_cast<int>(g.constraints.size()); ++k) {
    if (g.constraints[k].use_huber) loops.push_back(k);
  }
  std::shuffle(loops.begin(), loops.end(), rng);
  for (int k = 0; k < o.num_outliers && k < static_cast<int>(loops.size()); ++k) {
    Constraint2D& c = g.constraints[loops[k]];
    c.relative.x += 3.0;
    c.relative.y -= 2.0;
    c.relative.theta = NormalizeAngleDifference(c.relative.theta + 1.0);
  }
  g.fixed.assign(g.truth.size(), 0);
  g.fixed[0] = 1;
  g.initial.assign(g.truth.size(), Pose2D{});
  g.initial[0] = g.truth[0];
  g.initial[1] = g.truth[1];
  ChainInitialGuess(g, 2, g.initial);
  return g;
}

// The graph as it was after its first num_nodes nodes: a prefix of the poses and the
// constraints among them (their measurements unchanged).
inline SyntheticGraph2D PrefixGraph2D(const SyntheticGraph2D& g, int num_nodes) {
  SyntheticGraph2D out;
  const int num_poses = g.node_pose[num_nodes - 1] + 1;
  out.truth.assign(g.truth.begin(), g.truth.begin() + num_poses);
  out.initial.assign(g.initial.begin(), g.initial.begin() + num_poses);
  out.fixed.assign(g.fixed.begin(), g.fixed.begin() + num_poses);
  out.node_pose.assign(g.node_pose.begin(), g.node_pose.begin() + num_nodes);
  out.submap_first.assign(g.submap_first.begin(), g.submap_first.begin() + num_poses);
  out.sequential_of.assign(num_poses, -1);
  for (int k = 0; k < static_cast<int>(g.constraints.size()); ++k) {
    const Constraint2D& c = g.constraints[k];
    if (c.start >= num_poses || c.end >= num_poses) continue;
    if (g.sequential_of[c.end] == k) {
      out.sequential_of[c.end] = static_cast<int>(out.constraints.size());
    }
    out.constraints.push_back(c);
  }
  return out;
}

}  // namespace solvers::pose_graph::internal

#endif  // LIMO_SOLVERS_POSE_GRAPH_INTERNAL_SYNTHETIC_GRAPH_2D_H_
