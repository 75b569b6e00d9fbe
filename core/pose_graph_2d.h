#ifndef LIMO_CORE_POSE_GRAPH_2D_H_
#define LIMO_CORE_POSE_GRAPH_2D_H_

// core::PoseGraph2D: Cartographer's 2D global SLAM (PoseGraph2D, ConstraintBuilder2D and
// OptimizationProblem2D; reference cartographer_2d.md section 5) behind local SLAM, with
// bounded memory and one background thread.
//
// Nodes are the scans local SLAM inserted; submaps are local SLAM's submaps (same indices).
// Per node, in node order, the worker
//   * gives new submaps a global pose chained from the previous submap's, and the node the
//     global pose of its first insertion submap times its pose in that submap;
//   * adds an INTRA_SUBMAP constraint to each insertion submap (matcher weights), a local
//     SLAM constraint to the previous node (local_slam_pose weights) and, when both nodes
//     have an odometry pose, an odometry constraint (odometry weights);
//   * searches loop closures: against every finished submap the node is not in and, if the
//     node finished a submap, every earlier node against that submap. A pair is tried when
//     the initial relative pose is within max_constraint_distance and the submap's
//     FixedRatioSampler pulses; the fast correlative matcher (branch and bound over the
//     submap's precomputed grids) must score above min_score, the static LM scan matcher
//     refines the pose (constraint_builder.ceres_scan_matcher), the match must be well
//     conditioned in translation (min_translation_information_ratio, ours), and the
//     constraint goes in with the loop-closure weights and a robust loss (Huber, or dynamic
//     covariance scaling: optimization_problem.loop_closure_robust_kernel);
//   * after more than optimize_every_n_nodes nodes, solves the sparse pose adjustment
//     (solvers::pose_graph; the first submap fixed) and publishes the poses.
// Finish() drains the work and optimizes once more with max_num_final_iterations.
//
// Real time: the local SLAM thread calls AddNode(), which copies the node (and a finished
// submap's cells) into storage sized at construction and returns; it never waits unless
// AddNodeOptions::wait_for_room says so (replay, where determinism beats latency). All graph
// work runs on the worker, in node order, so the graph is a function of the nodes alone: the
// same log gives the same result. The worker runs 10 nice levels below its creator (Linux),
// so a busy CPU serves local SLAM first. LocalToGlobal() and the Copy*/Correct* calls read the
// poses published by the last optimization under a mutex held for copies only.
//
// Capacities (PoseGraphOptions2D): nodes, submaps, points per node, constraints and pending
// finished submaps. At a capacity the graph stops growing in that respect, counts it and
// reports the first occurrence in warnings(): nodes beyond max_num_nodes are not added (their
// poses are corrected by the last transform); loop constraints beyond max_num_constraints are
// not added; a finished submap with no free hand-over slot gets no loop closure search.
//
// Units: nanoseconds, metres, radians; poses are solvers::Pose2D. Owns everything it stores.
// Allocates: the constructor (node and point storage, hand-over slots) and the worker (each
// finished submap's grid and precomputed grids, the optimizer), bounded by the capacities;
// AddNode() never.

#include <Eigen/Core>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "core/fast_correlative_scan_matcher_2d.h"
#include "core/local_slam_2d.h"
#include "core/map_limits_2d.h"
#include "core/scan_matcher_2d.h"
#include "core/submaps_2d.h"
#include "solvers/pose_graph/sparse_pose_adjustment_2d.h"
#include "solvers/scan_match_problem.h"

namespace core {

// The loss on loop-closure constraints in the optimization (ours; Cartographer: Huber).
//   kHuber: ceres::HuberLoss(optimization_problem.huber_scale), Cartographer's;
//   kDcs:   dynamic covariance scaling (Agarwal et al., ICRA 2013): a closure's weights are
//           scaled by min(1, 2 phi / (phi + chi2)) squared, chi2 its current squared error in
//           its own weights, at every linearisation of the optimization; a closure that the
//           rest of the graph (local SLAM, odometry, the other closures) contradicts stops
//           pulling. See solvers::pose_graph::RobustKernel2D.
enum class LoopClosureKernel2D { kHuber, kDcs };
[[nodiscard]] std::optional<LoopClosureKernel2D> ParseLoopClosureKernel2D(std::string_view name);
std::string_view LoopClosureKernel2DName(LoopClosureKernel2D kernel);  // "huber", "dcs"

// pose_graph.* (configuration_files/pose_graph.lua), 2D defaults; the capacities are ours.
struct PoseGraphOptions2D {
  bool enabled = true;              // ours: whether global SLAM runs behind local SLAM at all
  int optimize_every_n_nodes = 90;  // 0: never optimize
  struct ConstraintBuilder {
    double sampling_ratio = 0.3;
    double max_constraint_distance = 15.0;  // metres
    double min_score = 0.55;
    // Ours: a refined loop closure is kept only if the smaller eigenvalue of its translation
    // information (J^T J of the occupied-space residuals at the refined pose, 2 x 2) is at
    // least this share of the larger one. A scan in a corridor fits the submap as well a few
    // metres along it; such matches, well scored but ambiguous, are refused. 0: keep all.
    double min_translation_information_ratio = 0.0;
    // Ours: a loop closure's translation pulls in proportion to how well its match holds each
    // direction. Its residual is shaped by the square root of the match's translation
    // information (TranslationInformation2D at the refined pose) over its larger eigenvalue
    // (InformationShape2D): the full loop_closure_translation_weight along the best-held
    // direction, sqrt(ratio) of it across (along a corridor). False: Cartographer's isotropic
    // weight.
    bool weigh_loop_closures_by_information = true;
    double loop_closure_translation_weight = 1.1e4;
    double loop_closure_rotation_weight = 1e5;
    // Ours: the search grows with the uncertainty. With d the path between the node and the
    // submap (metres travelled along the local SLAM poses from the submap's first node to the
    // node), shortened where accepted loop closures join its parts, a pair is a candidate
    // within max_constraint_distance + linear_search_window_growth * d, and the fast matcher
    // searches linear_search_window + linear_search_window_growth * d and
    // angular_search_window + angular_search_window_growth * d, at most
    // max_linear_search_window and max_angular_search_window (the candidate distance grows by
    // as much as the linear window). The growths are local SLAM's drift rates (metres and
    // radians of pose error per metre travelled); 0 and 0: fixed windows.
    double linear_search_window_growth = 0.0;   // m per m
    double angular_search_window_growth = 0.0;  // rad per m
    double max_linear_search_window = 30.0;     // metres
    double max_angular_search_window = M_PI;    // radians
    FastCorrelativeScanMatcherOptions2D fast_correlative_scan_matcher;
    CeresScanMatcherOptions2D ceres_scan_matcher = {
        20.0, 10.0, 1.0, {true, 10, 1}, ScanMatchSolver::kStaticLm};
  } constraint_builder;
  double matcher_translation_weight = 5e2;
  double matcher_rotation_weight = 1.6e3;
  struct OptimizationProblem {
    double huber_scale = 1e1;
    double local_slam_pose_translation_weight = 1e5;
    double local_slam_pose_rotation_weight = 1e5;
    // Between consecutive nodes that both have an odometry pose; 0 and 0: none. Ours: a
    // tenth of the local SLAM pose's (Cartographer: equal, 1e5). Between two nodes the scan
    // match is the better measurement wherever the scan holds: the wheels slip, the heading
    // rate has a bias, and in real time each CAN frame is integrated over its reception
    // interval, which load makes uneven. At equal weights the graph splits every such error
    // with local SLAM, node after node. Where the scan does not hold (a corridor), local
    // SLAM's pose along it comes from the same odometry (integrate_odometry), so there the
    // weight does not decide.
    double odometry_translation_weight = 1e4;
    double odometry_rotation_weight = 1e4;
    int max_num_iterations = 50;  // ceres_solver_options.max_num_iterations
    // Ours: the loss on loop closures and DCS's phi, in the units of the closure's squared
    // weighted error |r|^2 (r = weight * error). 3e5 is where a closure one 5 cm grid cell
    // off in translation, with the loop_closure_translation_weight 1.1e4, starts to be
    // scaled ((1.1e4 * 0.05)^2 = 3.0e5; in rotation 5.5 mrad with the weight 1e5).
    LoopClosureKernel2D loop_closure_robust_kernel = LoopClosureKernel2D::kHuber;
    double loop_closure_dcs_phi = 3e5;
  } optimization_problem;
  int max_num_final_iterations = 200;
  // Ours: capacities.
  int max_num_nodes = 20000;
  int max_num_submaps = 1024;
  int max_points_per_node = 1024;  // more are thinned evenly (counted)
  int max_num_constraints = 200000;
  int max_pending_finished_submaps = 8;  // hand-over slots for finished submaps' cells
};

// Empty when the options are valid, otherwise a message naming the bad value.
[[nodiscard]] std::string_view ValidatePoseGraphOptions2D(const PoseGraphOptions2D& options);

// One node as local SLAM gives it (see MakeNodeInput2D).
struct NodeInput2D {
  int64_t time_ns = 0;
  solvers::Pose2D local_pose;               // tracking frame in the local frame
  std::span<const Eigen::Vector2f> points;  // matched returns, tracking frame
  int num_insertion_submaps = 0;
  int insertion_submaps[2] = {-1, -1};
  Eigen::Vector2f insertion_origins[2];  // the submaps' origins (their local poses)
  // The submap this insertion finished (-1: none) and its cropped cells.
  int finished_submap = -1;
  MapLimits2D finished_limits;
  std::span<const uint16_t> finished_cells;
  bool has_odometry_pose = false;
  solvers::Pose2D odometry_pose;  // odometry frame, at time_ns
};

enum class AddNodeStatus {
  kAdded,
  kNodeCapacity,    // max_num_nodes reached: not added
  kSubmapCapacity,  // a submap index beyond max_num_submaps: not added
  kInvalid,         // not finite, no points, or submap indices out of order: not added
  kStopped,         // Finish() was called
};

class PoseGraph2D {
 public:
  struct AddNodeOptions {
    // Wait for the worker when no hand-over slot is free (replay), instead of skipping the
    // loop closure search of that submap (real time).
    bool wait_for_room = false;
  };

  struct Counters {
    uint64_t nodes = 0;           // added
    uint64_t nodes_dropped = 0;   // refused at a capacity or as invalid
    uint64_t points_thinned = 0;  // points left out above max_points_per_node
    uint64_t submaps = 0;
    uint64_t finished_submaps = 0;
    uint64_t submaps_unmatchable = 0;  // finished with no free hand-over slot
    uint64_t nodes_processed = 0;      // by the worker
    uint64_t intra_constraints = 0;
    uint64_t loop_candidates = 0;           // pairs within max_constraint_distance
    uint64_t loop_searches = 0;             // pairs the sampler let through (matched)
    uint64_t loop_constraints = 0;          // found and added
    uint64_t loop_constraints_dropped = 0;  // found, but max_num_constraints reached
    uint64_t loop_ambiguous = 0;            // found, refused by min_translation_information_ratio
    // Closures a grown window found across a path longer than max_constraint_distance, held
    // until another agrees with where they put their node: held and not confirmed (yet),
    // confirmed (added), and expired unconfirmed.
    uint64_t loop_held = 0;
    uint64_t loop_confirmed = 0;
    uint64_t loop_unconfirmed = 0;
    double max_search_path = 0.0;  // metres: the largest d a search was grown for
    // After the last optimization: loop constraints its robust kernel gives less than their
    // full weight (rho' < 1), and those it gives less than 1 % (rejected: the rest of the
    // graph contradicts them). Under Huber most closures beyond 1 mm count as down-weighted.
    uint64_t loop_downweighted = 0;
    uint64_t loop_rejected = 0;
    uint64_t optimizations = 0;
    uint64_t optimization_failures = 0;
    uint64_t wait_for_room = 0;         // AddNode calls that waited for a slot
    double optimization_seconds = 0.0;  // total
    double max_optimization_seconds = 0.0;
    double matching_seconds = 0.0;  // total in the fast matcher and refinement
    double precompute_seconds = 0.0;
    int last_optimization_iterations = 0;
  };

  enum class ConstraintTag : uint8_t { kIntraSubmap, kLocalSlam, kOdometry, kLoopClosure };
  struct Constraint {
    int submap_or_node = 0;  // start: a submap for intra/loop, a node for local SLAM/odometry
    int node = 0;            // end: a node index
    solvers::Pose2D relative;
    ConstraintTag tag = ConstraintTag::kIntraSubmap;
    float score = 0.f;  // loop closures: the fast matcher's score
    // Loop closures with weigh_loop_closures_by_information: the translation residual's shape
    // in the submap's frame (solvers::pose_graph::Constraint2D::shape_*); else the identity.
    float shape_xx = 1.f;
    float shape_xy = 0.f;
    float shape_yy = 1.f;
  };

  // The options must be valid. `submaps` gives the hand-over slots their size (a full grid).
  // Starts the worker.
  PoseGraph2D(const PoseGraphOptions2D& options, const SubmapsOptions2D& submaps);
  ~PoseGraph2D();  // stops the worker (without the final optimization)
  PoseGraph2D(const PoseGraph2D&) = delete;
  PoseGraph2D& operator=(const PoseGraph2D&) = delete;

  // Local SLAM's thread, after each inserted scan. Allocates: never.
  AddNodeStatus AddNode(const NodeInput2D& node, const AddNodeOptions& add_options);
  AddNodeStatus AddNode(const NodeInput2D& node) { return AddNode(node, AddNodeOptions{}); }

  // Waits until the worker has processed every node added, then optimizes with
  // max_num_final_iterations and stops taking nodes. Blocks the caller (end of a replay,
  // daemon shutdown or a map save); `progress` (optional) is called now and then with the
  // nodes processed and added.
  void Finish(const std::function<void(int processed, int added)>& progress = {});
  // Waits until every node added has been processed (no final optimization).
  void WaitUntilIdle();

  // The latest local-to-global correction: global(submap) * local(submap)^-1 of the newest
  // optimized submap (identity before the first optimization).
  solvers::Pose2D LocalToGlobal() const;
  // local-to-global corrections of submaps 0..out.size()-1 as last published (identity for
  // submaps not yet in the graph); returns how many submaps were in the graph.
  int CopySubmapCorrections(std::span<solvers::Pose2D> out) const;
  // Global poses of the local poses `poses` taken at `times_ns` (ascending not required):
  // each gets the correction of the nodes around its time, interpolated, as last published;
  // times after the last optimized node get LocalToGlobal().
  void CorrectPoses(std::span<const int64_t> times_ns, std::span<solvers::Pose2D> poses) const;

  // After Finish() or WaitUntilIdle() (the worker is idle): the graph as it stands.
  int num_nodes() const;
  int num_submaps() const;
  solvers::Pose2D node_global_pose(int node) const;
  solvers::Pose2D node_local_pose(int node) const;
  int64_t node_time_ns(int node) const;
  solvers::Pose2D submap_global_pose(int submap) const;
  std::span<const Constraint> constraints() const;
  // Loop-closure constraints violated, after the last optimization, by less than
  // `max_translation` metres and `max_rotation` radians (Hess et al.'s count).
  int CountSatisfiedLoopConstraints(double max_translation, double max_rotation) const;

  // Any thread: appends the nodes added after the first `out_times_ns->size()` ones (their
  // time, local pose and matched points, tracking frame, at
  // (*out_offsets)[k] .. (*out_offsets)[k + 1]; *out_offsets starts with 0). A node's slot and
  // points never change once added, so this reads them without a lock. For the map verdict.
  // Allocates: the output vectors grow.
  void CopyNodes(std::vector<int64_t>* out_times_ns, std::vector<solvers::Pose2D>* out_local_poses,
                 std::vector<uint32_t>* out_offsets,
                 std::vector<Eigen::Vector2f>* out_points) const;

  // After Finish() or WaitUntilIdle(): the sparse pose adjustment problem the next
  // optimization would solve (submaps first, then nodes, at their current global poses; the
  // constraints in the order of constraints(); the options with max_num_final_iterations),
  // so that tests can solve it again, with other options or extra constraints. Uses the
  // worker's scratch storage (allocates as an optimization does).
  void CopyOptimizationProblem(std::vector<solvers::Pose2D>* poses, std::vector<uint8_t>* fixed,
                               std::vector<solvers::pose_graph::Constraint2D>* constraints,
                               solvers::pose_graph::SpaOptions* options);

  Counters counters() const;
  // One line per kind of capacity or fault met (first occurrence), for the log/status.
  std::string warnings() const;
  const PoseGraphOptions2D& options() const { return options_; }

 private:
  struct NodeSlot;
  struct SubmapSlot;
  struct HandOver;
  struct Worker;
  struct LoopCandidate;

  void Run();
  void ProcessNode(int node);
  void AddSubmapIfNew(int submap, const Eigen::Vector2f& origin);
  void PrepareFinishedSubmap(int submap, int slot);
  void MaybeAddLoopConstraint(int node, int submap);
  // A closure a grown window found across a long path: added once another one agrees with
  // where it puts its node, else held (counted unconfirmed when it expires).
  void HoldOrConfirm(const LoopCandidate& closure);
  void AddLoopClosure(const LoopCandidate& closure);
  // The path between a node and a submap (their travel), shortened by the closures.
  double PathBetween(double node_travel, double submap_travel) const;
  void Optimize(int max_num_iterations);
  // Fills the worker's poses, fixed flags and SPA constraints from the graph.
  void BuildProblem(int max_num_iterations, solvers::pose_graph::SpaOptions* options);
  void Publish();
  // Records a kind of warning (any thread; never allocates).
  void Warn(uint32_t bit);
  static constexpr uint32_t kWarnNodeCapacity = 1u << 0;
  static constexpr uint32_t kWarnSubmapCapacity = 1u << 1;
  static constexpr uint32_t kWarnNoHandOverSlot = 1u << 2;
  static constexpr uint32_t kWarnCellsDoNotFit = 1u << 3;
  static constexpr uint32_t kWarnConstraintCapacity = 1u << 4;
  static constexpr uint32_t kWarnOptimizationFailed = 1u << 5;

  const PoseGraphOptions2D options_;
  const int handover_capacity_cells_;

  // Written by AddNode (one thread), read by the worker below published_nodes_.
  std::vector<NodeSlot> nodes_;
  // max_num_nodes * max_points_per_node, left uninitialised (the pages are touched as nodes
  // arrive); AddNode writes past num_points_, the worker reads below published nodes' ends.
  std::unique_ptr<Eigen::Vector2f[]> points_;
  int64_t num_points_ = 0;
  std::vector<HandOver> handovers_;
  std::atomic<int> published_nodes_{0};
  std::atomic<int> free_handovers_mask_{0};  // bit i: slot i free
  int next_submap_ = 0;                      // AddNode's view: submaps seen so far

  // The worker's.
  std::unique_ptr<Worker> worker_;

  // Published by the worker after each optimization.
  mutable std::mutex published_mutex_;
  std::vector<solvers::Pose2D> published_submap_corrections_;
  std::vector<solvers::Pose2D> published_node_corrections_;
  int published_num_submaps_ = 0;
  int published_num_nodes_ = 0;
  solvers::Pose2D published_local_to_global_;
  Counters published_counters_;
  std::atomic<uint32_t> warning_bits_{0};

  std::mutex wake_mutex_;
  std::condition_variable wake_;
  std::condition_variable idle_;
  bool stop_ = false;
  std::atomic<bool> stop_requested_{false};  // stop_, readable without the mutex
  bool stopped_adding_ = false;
  int processed_nodes_ = 0;  // under wake_mutex_
  int pending_finish_ = 0;   // Finish requests not yet served
  // AddNode's counters (its thread writes, any thread reads).
  std::atomic<uint64_t> added_nodes_{0};
  std::atomic<uint64_t> dropped_nodes_{0};
  std::atomic<uint64_t> thinned_points_{0};
  std::atomic<uint64_t> unmatchable_submaps_{0};
  std::atomic<uint64_t> waits_for_room_{0};
  int64_t last_time_ns_ = INT64_MIN;
  std::thread thread_;
};

// The node of an inserted scan (scan.inserted): its time, pose, matched points and insertion
// submaps, and the finished submap's cells (from `slam`'s pool) when this insertion finished
// one. Refers to slam's storage: valid until slam's next AddRangeScan.
NodeInput2D MakeNodeInput2D(const LocalSlam2D& slam, const LocalSlam2D::ScanResult& scan);

}  // namespace core

#endif  // LIMO_CORE_POSE_GRAPH_2D_H_
