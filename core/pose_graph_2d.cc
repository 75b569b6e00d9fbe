#include "core/pose_graph_2d.h"

#ifdef __linux__
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#endif

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "core/check.h"
#include "core/probability_grid_2d.h"
#include "core/rigid_2d.h"
#include "solvers/pose_graph/sparse_pose_adjustment_2d.h"

namespace core {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

bool Positive(double v) { return v > 0.0 && v < 1e30; }

solvers::Pose2D OriginPose(const Eigen::Vector2f& origin) {
  return {static_cast<double>(origin.x()), static_cast<double>(origin.y()), 0.0};
}

// Cartographer's FixedRatioSampler.
// Accepted closures closer than this (metres of travel, at both ends) to the last one kept
// add no shortcut of their own.
constexpr double kShortcutSpacing = 0.5;

// Held loop closures: at most this many, each confirmable by closures of nodes at most
// kConfirmTravel metres of travel away.
constexpr std::size_t kMaxHeldClosures = 64;
constexpr double kConfirmTravel = 20.0;

bool WindowsGrow(const PoseGraphOptions2D::ConstraintBuilder& cb) {
  return cb.linear_search_window_growth > 0.0 || cb.angular_search_window_growth > 0.0;
}

struct FixedRatioSampler {
  uint64_t pulses = 0;
  uint64_t samples = 0;
  bool Pulse(double ratio) {
    ++pulses;
    if (static_cast<double>(samples) / static_cast<double>(pulses) < ratio) {
      ++samples;
      return true;
    }
    return false;
  }
};

}  // namespace

std::optional<LoopClosureKernel2D> ParseLoopClosureKernel2D(std::string_view name) {
  if (name == "huber") return LoopClosureKernel2D::kHuber;
  if (name == "dcs") return LoopClosureKernel2D::kDcs;
  return std::nullopt;
}

std::string_view LoopClosureKernel2DName(LoopClosureKernel2D kernel) {
  return kernel == LoopClosureKernel2D::kDcs ? "dcs" : "huber";
}

std::string_view ValidatePoseGraphOptions2D(const PoseGraphOptions2D& o) {
  if (o.optimize_every_n_nodes < 0 || o.optimize_every_n_nodes > 1000000) {
    return "pose_graph.optimize_every_n_nodes must be in [0, 1000000]";
  }
  const auto& cb = o.constraint_builder;
  if (!(cb.sampling_ratio >= 0.0 && cb.sampling_ratio <= 1.0)) {
    return "pose_graph.constraint_builder.sampling_ratio must be in [0, 1]";
  }
  if (!(cb.max_constraint_distance >= 0.0 && cb.max_constraint_distance <= 1e4)) {
    return "pose_graph.constraint_builder.max_constraint_distance must be in [0, 1e4]";
  }
  if (!(cb.min_score >= 0.0 && cb.min_score < 1.0)) {
    return "pose_graph.constraint_builder.min_score must be in [0, 1)";
  }
  if (!(cb.min_translation_information_ratio >= 0.0 &&
        cb.min_translation_information_ratio <= 1.0)) {
    return "pose_graph.constraint_builder.min_translation_information_ratio must be in [0, 1]";
  }
  if (!Positive(cb.loop_closure_translation_weight) || !Positive(cb.loop_closure_rotation_weight)) {
    return "pose_graph.constraint_builder.loop_closure_*_weight must be positive";
  }
  if (!(cb.linear_search_window_growth >= 0.0 && cb.linear_search_window_growth <= 1.0)) {
    return "pose_graph.constraint_builder.linear_search_window_growth must be in [0, 1] (m per m)";
  }
  if (!(cb.angular_search_window_growth >= 0.0 && cb.angular_search_window_growth <= 1.0)) {
    return "pose_graph.constraint_builder.angular_search_window_growth must be in [0, 1] (rad per "
           "m)";
  }
  if (!(cb.max_linear_search_window >= cb.fast_correlative_scan_matcher.linear_search_window &&
        cb.max_linear_search_window <= kMaxFastLinearSearchWindow)) {
    return "pose_graph.constraint_builder.max_linear_search_window must be in "
           "[fast_correlative_scan_matcher.linear_search_window, 1e4]";
  }
  if (!(cb.max_angular_search_window >= cb.fast_correlative_scan_matcher.angular_search_window &&
        cb.max_angular_search_window <= M_PI)) {
    return "pose_graph.constraint_builder.max_angular_search_window must be in "
           "[fast_correlative_scan_matcher.angular_search_window, pi]";
  }
  if (const std::string_view e =
          ValidateFastCorrelativeScanMatcherOptions2D(cb.fast_correlative_scan_matcher);
      !e.empty()) {
    return e;
  }
  if (const std::string_view e = ValidateCeresScanMatcherOptions2D(cb.ceres_scan_matcher);
      !e.empty()) {
    return e;
  }
  if (!Positive(o.matcher_translation_weight) || !Positive(o.matcher_rotation_weight)) {
    return "pose_graph.matcher_*_weight must be positive";
  }
  const auto& op = o.optimization_problem;
  if (!Positive(op.huber_scale))
    return "pose_graph.optimization_problem.huber_scale must be positive";
  if (!Positive(op.local_slam_pose_translation_weight) ||
      !Positive(op.local_slam_pose_rotation_weight)) {
    return "pose_graph.optimization_problem.local_slam_pose_*_weight must be positive";
  }
  if (!(op.odometry_translation_weight >= 0.0 && op.odometry_translation_weight < 1e30) ||
      !(op.odometry_rotation_weight >= 0.0 && op.odometry_rotation_weight < 1e30)) {
    return "pose_graph.optimization_problem.odometry_*_weight must be >= 0 (0 and 0: none)";
  }
  if (op.loop_closure_robust_kernel != LoopClosureKernel2D::kHuber &&
      op.loop_closure_robust_kernel != LoopClosureKernel2D::kDcs) {
    return "pose_graph.optimization_problem.loop_closure_robust_kernel must be \"huber\" or "
           "\"dcs\"";
  }
  if (!Positive(op.loop_closure_dcs_phi)) {
    return "pose_graph.optimization_problem.loop_closure_dcs_phi must be positive";
  }
  if (op.max_num_iterations < 1 || op.max_num_iterations > 10000) {
    return "pose_graph.optimization_problem.max_num_iterations must be in [1, 10000]";
  }
  if (o.max_num_final_iterations < 1 || o.max_num_final_iterations > 10000) {
    return "pose_graph.max_num_final_iterations must be in [1, 10000]";
  }
  if (o.max_num_nodes < 1 || o.max_num_nodes > 10000000) {
    return "pose_graph.max_num_nodes must be in [1, 10000000]";
  }
  if (o.max_num_submaps < 1 || o.max_num_submaps > 100000) {
    return "pose_graph.max_num_submaps must be in [1, 100000]";
  }
  if (o.max_points_per_node < 1 || o.max_points_per_node > 16384) {
    return "pose_graph.max_points_per_node must be in [1, 16384]";
  }
  if (static_cast<int64_t>(o.max_num_nodes) * o.max_points_per_node > (int64_t{1} << 31)) {
    return "pose_graph.max_num_nodes * max_points_per_node must be at most 2^31";
  }
  if (o.max_num_constraints < 0 || o.max_num_constraints > 100000000) {
    return "pose_graph.max_num_constraints must be in [0, 1e8]";
  }
  if (o.max_pending_finished_submaps < 1 || o.max_pending_finished_submaps > 30) {
    return "pose_graph.max_pending_finished_submaps must be in [1, 30]";
  }
  return {};
}

struct PoseGraph2D::NodeSlot {
  int64_t time_ns = 0;
  solvers::Pose2D local_pose;
  int64_t points_offset = 0;
  int num_points = 0;
  int num_insertion_submaps = 0;
  int insertion_submaps[2] = {-1, -1};
  Eigen::Vector2f insertion_origins[2];
  int finished_submap = -1;
  int handover = -1;  // slot with the finished submap's cells, -1 if none
  bool has_odometry_pose = false;
  solvers::Pose2D odometry_pose;
};

struct PoseGraph2D::HandOver {
  std::vector<uint16_t> cells;  // capacity: one full grid
  MapLimits2D limits;
};

struct PoseGraph2D::SubmapSlot {
  bool in_graph = false;
  bool finished = false;
  solvers::Pose2D local;  // the origin, no rotation (Cartographer's 2D submap local pose)
  solvers::Pose2D global;
  std::unique_ptr<ProbabilityGrid2D> grid;
  std::unique_ptr<FastCorrelativeScanMatcher2D> matcher;
  FixedRatioSampler sampler;
  double travel = 0.0;  // metres travelled up to the submap's first node
};

struct PoseGraph2D::LoopCandidate {
  int submap;
  int node;
  solvers::Pose2D relative;  // the node in the submap's local frame
  float score;
  double path;           // between node and submap, when it was searched
  float shape_xx = 1.f;  // see Constraint
  float shape_xy = 0.f;
  float shape_yy = 1.f;
};

struct PoseGraph2D::Worker {
  std::vector<SubmapSlot> submaps;
  int num_submaps = 0;
  std::vector<int> matchable;  // finished submaps with a matcher, in finishing order
  std::vector<solvers::Pose2D> node_global;
  int num_nodes = 0;
  // The search's uncertainty: metres travelled along the local SLAM poses up to each node
  // and up to each submap's first node; the accepted loop closures as shortcuts between two
  // such distances (one kept per kShortcutSpacing of either).
  std::vector<double> node_travel;
  double travel = 0.0;
  struct Shortcut {
    double node_travel;
    double submap_travel;
  };
  std::vector<Shortcut> shortcuts;
  // Loop closures held until another agrees with them (see HoldOrConfirm).
  struct Held {
    LoopCandidate closure;
    solvers::Pose2D correction;  // where it moves its node: placed * estimate^-1
    double travel;               // the node's
    bool accepted;
  };
  std::vector<Held> held;
  std::vector<solvers::Pose2D> submap_corrections;  // Publish()'s, before the copy
  std::vector<solvers::Pose2D> node_corrections;
  std::vector<Constraint> constraints;
  uint64_t num_loop_constraints = 0;
  int nodes_since_optimization = 0;
  ScanMatcher2D refiner;
  solvers::pose_graph::SparsePoseAdjustment2D solver;
  std::vector<solvers::Pose2D> poses;
  std::vector<uint8_t> fixed;
  std::vector<solvers::pose_graph::Constraint2D> spa;
  Counters counters;
  bool warned_constraints = false;
  bool warned_optimization = false;

  Worker(const PoseGraphOptions2D& o)
      : refiner(o.constraint_builder.ceres_scan_matcher, o.max_points_per_node),
        solver(o.max_num_nodes + o.max_num_submaps, o.max_num_constraints + 4 * o.max_num_nodes) {
    submaps.resize(static_cast<std::size_t>(o.max_num_submaps));
    matchable.reserve(static_cast<std::size_t>(o.max_num_submaps));
    node_global.resize(static_cast<std::size_t>(o.max_num_nodes));
    node_travel.resize(static_cast<std::size_t>(o.max_num_nodes));
    shortcuts.reserve(static_cast<std::size_t>(o.max_num_nodes));
    held.reserve(kMaxHeldClosures);
    submap_corrections.resize(static_cast<std::size_t>(o.max_num_submaps));
    node_corrections.resize(static_cast<std::size_t>(o.max_num_nodes));
    constraints.reserve(static_cast<std::size_t>(o.max_num_constraints) +
                        4 * static_cast<std::size_t>(o.max_num_nodes));
  }
};

PoseGraph2D::PoseGraph2D(const PoseGraphOptions2D& options, const SubmapsOptions2D& submaps)
    : options_(options),
      handover_capacity_cells_(submaps.grid_options_2d.num_x_cells *
                               submaps.grid_options_2d.num_y_cells) {
  LIMO_CHECK(ValidatePoseGraphOptions2D(options).empty());
  nodes_.resize(static_cast<std::size_t>(options.max_num_nodes));
  // Reserved, not touched: the pages are used as nodes arrive.
  points_.reset(new Eigen::Vector2f[static_cast<std::size_t>(options.max_num_nodes) *
                                    static_cast<std::size_t>(options.max_points_per_node)]);
  handovers_.resize(static_cast<std::size_t>(options.max_pending_finished_submaps));
  for (HandOver& h : handovers_)
    h.cells.reserve(static_cast<std::size_t>(handover_capacity_cells_));
  free_handovers_mask_.store((1 << options.max_pending_finished_submaps) - 1);
  published_submap_corrections_.resize(static_cast<std::size_t>(options.max_num_submaps));
  published_node_corrections_.resize(static_cast<std::size_t>(options.max_num_nodes));
  worker_ = std::make_unique<Worker>(options);
  thread_ = std::thread([this] { Run(); });
}

PoseGraph2D::~PoseGraph2D() {
  {
    std::lock_guard<std::mutex> lock(wake_mutex_);
    stop_ = true;
    stop_requested_.store(true);
  }
  wake_.notify_all();
  idle_.notify_all();
  thread_.join();
}

AddNodeStatus PoseGraph2D::AddNode(const NodeInput2D& in, const AddNodeOptions& add_options) {
  const int n = published_nodes_.load(std::memory_order_relaxed);
  {
    std::lock_guard<std::mutex> lock(wake_mutex_);
    if (stopped_adding_ || stop_) return AddNodeStatus::kStopped;
  }
  auto drop = [this](AddNodeStatus status) {
    dropped_nodes_.fetch_add(1, std::memory_order_relaxed);
    return status;
  };
  if (n >= options_.max_num_nodes) {
    Warn(kWarnNodeCapacity);
    return drop(AddNodeStatus::kNodeCapacity);
  }
  const bool valid =
      IsFinite2D(in.local_pose) && !in.points.empty() && in.num_insertion_submaps >= 1 &&
      in.num_insertion_submaps <= 2 && in.time_ns > last_time_ns_ && in.insertion_submaps[0] >= 0 &&
      (in.num_insertion_submaps == 1 || in.insertion_submaps[1] == in.insertion_submaps[0] + 1) &&
      in.insertion_submaps[0] <= next_submap_ &&
      in.insertion_submaps[in.num_insertion_submaps - 1] <= next_submap_ + 1 &&
      (in.finished_submap < 0 || in.finished_submap == in.insertion_submaps[0]);
  if (!valid) return drop(AddNodeStatus::kInvalid);
  const int newest = in.insertion_submaps[in.num_insertion_submaps - 1];
  if (newest >= options_.max_num_submaps) {
    Warn(kWarnSubmapCapacity);
    return drop(AddNodeStatus::kSubmapCapacity);
  }
  NodeSlot& slot = nodes_[static_cast<std::size_t>(n)];
  slot.time_ns = in.time_ns;
  slot.local_pose = in.local_pose;
  slot.has_odometry_pose = in.has_odometry_pose && IsFinite2D(in.odometry_pose);
  slot.odometry_pose = in.odometry_pose;
  slot.num_insertion_submaps = in.num_insertion_submaps;
  for (int i = 0; i < 2; ++i) {
    slot.insertion_submaps[i] = in.insertion_submaps[i];
    slot.insertion_origins[i] = in.insertion_origins[i];
  }
  // Points, thinned evenly to the per-node capacity.
  const int count = static_cast<int>(in.points.size());
  const int keep = std::min(count, options_.max_points_per_node);
  slot.points_offset = num_points_;
  slot.num_points = keep;
  for (int i = 0; i < keep; ++i) {
    points_[static_cast<std::size_t>(num_points_ + i)] =
        in.points[static_cast<std::size_t>(static_cast<int64_t>(i) * count / keep)];
  }
  num_points_ += keep;
  if (keep < count) thinned_points_.fetch_add(static_cast<uint64_t>(count - keep));
  // A finished submap's cells go to a free hand-over slot.
  slot.finished_submap = in.finished_submap;
  slot.handover = -1;
  if (in.finished_submap >= 0) {
    const bool fits = !in.finished_cells.empty() &&
                      static_cast<int>(in.finished_cells.size()) <= handover_capacity_cells_ &&
                      static_cast<int>(in.finished_cells.size()) == in.finished_limits.num_cells();
    int mask = free_handovers_mask_.load(std::memory_order_acquire);
    if (fits && mask == 0 && add_options.wait_for_room) {
      waits_for_room_.fetch_add(1, std::memory_order_relaxed);
      std::unique_lock<std::mutex> lock(wake_mutex_);
      idle_.wait(lock, [&] {
        mask = free_handovers_mask_.load(std::memory_order_acquire);
        return mask != 0 || stop_;
      });
    }
    if (fits && mask != 0) {
      const int h = __builtin_ctz(static_cast<unsigned>(mask));
      free_handovers_mask_.fetch_and(~(1 << h), std::memory_order_acq_rel);
      HandOver& handover = handovers_[static_cast<std::size_t>(h)];
      handover.cells.assign(in.finished_cells.begin(), in.finished_cells.end());
      handover.limits = in.finished_limits;
      slot.handover = h;
    } else {
      unmatchable_submaps_.fetch_add(1);
      Warn(fits ? kWarnNoHandOverSlot : kWarnCellsDoNotFit);
    }
  }
  last_time_ns_ = in.time_ns;
  next_submap_ = std::max(next_submap_, newest + 1);
  {
    std::lock_guard<std::mutex> lock(wake_mutex_);  // the worker cannot miss the wake-up
    published_nodes_.store(n + 1, std::memory_order_release);
  }
  added_nodes_.fetch_add(1, std::memory_order_relaxed);
  wake_.notify_one();
  return AddNodeStatus::kAdded;
}

void PoseGraph2D::Run() {
  Worker& w = *worker_;
#ifdef __linux__
  // Background work: 10 nice levels below the thread that started it, so that local SLAM
  // (and the daemon's other threads) win a busy CPU. Raising one's own niceness needs no
  // privilege; a failure only leaves the priority as it was.
  const pid_t tid = static_cast<pid_t>(syscall(SYS_gettid));
  errno = 0;
  const int nice_now = getpriority(PRIO_PROCESS, static_cast<id_t>(tid));
  if (errno == 0)
    (void)setpriority(PRIO_PROCESS, static_cast<id_t>(tid), std::min(nice_now + 10, 19));
#endif
  for (;;) {
    int target = 0;
    bool finish = false;
    {
      std::unique_lock<std::mutex> lock(wake_mutex_);
      wake_.wait(lock, [&] {
        return stop_ || processed_nodes_ < published_nodes_.load(std::memory_order_acquire) ||
               pending_finish_ > 0;
      });
      if (stop_) return;
      target = published_nodes_.load(std::memory_order_acquire);
      finish = pending_finish_ > 0 && processed_nodes_ == target;
    }
    for (int n = w.num_nodes; n < target; ++n) {
      ProcessNode(n);
      {
        std::lock_guard<std::mutex> lock(wake_mutex_);
        processed_nodes_ = n + 1;
        if (stop_) return;
      }
      idle_.notify_all();
    }
    if (finish) {
      if (options_.optimize_every_n_nodes > 0) Optimize(options_.max_num_final_iterations);
      Publish();
      {
        std::lock_guard<std::mutex> lock(wake_mutex_);
        pending_finish_ = 0;
      }
      idle_.notify_all();
    } else if (target == w.num_nodes) {
      // Idle: publish the counters for status readers.
      std::lock_guard<std::mutex> lock(published_mutex_);
      published_counters_ = w.counters;
    }
  }
}

void PoseGraph2D::AddSubmapIfNew(int submap, const Eigen::Vector2f& origin) {
  Worker& w = *worker_;
  if (submap < w.num_submaps) return;
  LIMO_CHECK(submap == w.num_submaps);
  SubmapSlot& s = w.submaps[static_cast<std::size_t>(submap)];
  s.in_graph = true;
  s.local = OriginPose(origin);
  s.travel = w.travel;
  if (submap == 0) {
    s.global = s.local;
  } else {
    const SubmapSlot& previous = w.submaps[static_cast<std::size_t>(submap - 1)];
    s.global = Compose2D(previous.global, Between2D(previous.local, s.local));
  }
  ++w.num_submaps;
  ++w.counters.submaps;
}

void PoseGraph2D::PrepareFinishedSubmap(int submap, int handover) {
  Worker& w = *worker_;
  SubmapSlot& s = w.submaps[static_cast<std::size_t>(submap)];
  s.finished = true;
  ++w.counters.finished_submaps;
  if (handover < 0) return;
  const Clock::time_point start = Clock::now();
  const HandOver& h = handovers_[static_cast<std::size_t>(handover)];
  s.grid = std::make_unique<ProbabilityGrid2D>(h.limits, std::span<const uint16_t>(h.cells));
  free_handovers_mask_.fetch_or(1 << handover, std::memory_order_acq_rel);
  { std::lock_guard<std::mutex> lock(wake_mutex_); }
  idle_.notify_all();
  s.matcher = std::make_unique<FastCorrelativeScanMatcher2D>(
      *s.grid, options_.constraint_builder.fast_correlative_scan_matcher);
  w.matchable.push_back(submap);
  w.counters.precompute_seconds += SecondsSince(start);
}

void PoseGraph2D::ProcessNode(int n) {
  Worker& w = *worker_;
  const NodeSlot& node = nodes_[static_cast<std::size_t>(n)];
  if (n > 0) {
    const solvers::Pose2D& previous = nodes_[static_cast<std::size_t>(n - 1)].local_pose;
    w.travel += std::hypot(node.local_pose.x - previous.x, node.local_pose.y - previous.y);
  }
  w.node_travel[static_cast<std::size_t>(n)] = w.travel;
  for (int i = 0; i < node.num_insertion_submaps; ++i) {
    AddSubmapIfNew(node.insertion_submaps[i], node.insertion_origins[i]);
  }
  const SubmapSlot& first = w.submaps[static_cast<std::size_t>(node.insertion_submaps[0])];
  w.node_global[static_cast<std::size_t>(n)] =
      Compose2D(first.global, Between2D(first.local, node.local_pose));
  w.num_nodes = n + 1;
  ++w.counters.nodes_processed;
  for (int i = 0; i < node.num_insertion_submaps; ++i) {
    const int s = node.insertion_submaps[i];
    w.constraints.push_back(
        Constraint{s, n, Between2D(w.submaps[static_cast<std::size_t>(s)].local, node.local_pose),
                   ConstraintTag::kIntraSubmap, 0.f});
    ++w.counters.intra_constraints;
  }
  if (n > 0) {
    const NodeSlot& previous = nodes_[static_cast<std::size_t>(n - 1)];
    w.constraints.push_back(Constraint{n - 1, n, Between2D(previous.local_pose, node.local_pose),
                                       ConstraintTag::kLocalSlam, 0.f});
    const auto& op = options_.optimization_problem;
    if (previous.has_odometry_pose && node.has_odometry_pose &&
        (op.odometry_translation_weight > 0.0 || op.odometry_rotation_weight > 0.0)) {
      w.constraints.push_back(Constraint{n - 1, n,
                                         Between2D(previous.odometry_pose, node.odometry_pose),
                                         ConstraintTag::kOdometry, 0.f});
    }
  }
  // Loop closure against the submaps finished before this node.
  const std::size_t num_matchable = w.matchable.size();
  for (std::size_t k = 0; k < num_matchable; ++k) {
    if (stop_requested_.load(std::memory_order_relaxed)) return;
    MaybeAddLoopConstraint(n, w.matchable[k]);
  }
  if (node.finished_submap >= 0) {
    const int f = node.finished_submap;
    PrepareFinishedSubmap(f, node.handover);
    if (w.submaps[static_cast<std::size_t>(f)].matcher != nullptr) {
      for (int m = 0; m < n; ++m) {
        const NodeSlot& other = nodes_[static_cast<std::size_t>(m)];
        bool inside = false;
        for (int i = 0; i < other.num_insertion_submaps; ++i) {
          inside = inside || other.insertion_submaps[i] == f;
        }
        if (!inside) MaybeAddLoopConstraint(m, f);
        if (stop_requested_.load(std::memory_order_relaxed)) return;
      }
    }
  }
  if (options_.optimize_every_n_nodes > 0 &&
      ++w.nodes_since_optimization > options_.optimize_every_n_nodes) {
    Optimize(options_.optimization_problem.max_num_iterations);
    Publish();
  }
}

void PoseGraph2D::MaybeAddLoopConstraint(int n, int submap) {
  Worker& w = *worker_;
  SubmapSlot& s = w.submaps[static_cast<std::size_t>(submap)];
  const auto& cb = options_.constraint_builder;
  const auto& fast_options = cb.fast_correlative_scan_matcher;
  const solvers::Pose2D initial_relative =
      Between2D(s.global, w.node_global[static_cast<std::size_t>(n)]);
  // The path between the node and the submap, shortened by the accepted closures, widens the
  // local search (with fixed windows it is only counted, and not shortened).
  const bool growing = WindowsGrow(cb);
  const double node_travel = w.node_travel[static_cast<std::size_t>(n)];
  const double drift =
      growing ? PathBetween(node_travel, s.travel) : std::abs(node_travel - s.travel);
  const double linear_window =
      std::min(fast_options.linear_search_window + cb.linear_search_window_growth * drift,
               cb.max_linear_search_window);
  const double angular_window =
      std::min(fast_options.angular_search_window + cb.angular_search_window_growth * drift,
               cb.max_angular_search_window);
  const double candidate_distance =
      cb.max_constraint_distance + (linear_window - fast_options.linear_search_window);
  if (std::hypot(initial_relative.x, initial_relative.y) > candidate_distance) return;
  ++w.counters.loop_candidates;
  if (!s.sampler.Pulse(cb.sampling_ratio)) return;
  ++w.counters.loop_searches;
  w.counters.max_search_path = std::max(w.counters.max_search_path, drift);
  const NodeSlot& node = nodes_[static_cast<std::size_t>(n)];
  const Clock::time_point start = Clock::now();
  const std::span<const Eigen::Vector2f> points(points_.get() + node.points_offset,
                                                static_cast<std::size_t>(node.num_points));
  const solvers::Pose2D initial = Compose2D(s.local, initial_relative);
  float score = 0.f;
  solvers::Pose2D fast;
  const bool found =
      s.matcher->MatchWithSearchParameters(linear_window, angular_window, initial, points,
                                           static_cast<float>(cb.min_score), &score, &fast);
  solvers::Pose2D refined = fast;
  bool refined_ok = false;
  if (found) {
    ScanMatcher2D::Summary summary;
    refined_ok = w.refiner.Match(Eigen::Vector2d(fast.x, fast.y), fast, points, s.grid->view(),
                                 &refined, &summary) == ScanMatcher2D::Status::kOk &&
                 IsFinite2D(refined);
  }
  const bool needs_information =
      cb.min_translation_information_ratio > 0.0 || cb.weigh_loop_closures_by_information;
  const Eigen::Matrix2d information =
      refined_ok && needs_information ? TranslationInformation2D(points, s.grid->view(), refined)
                                      : Eigen::Matrix2d::Identity();
  const bool conditioned =
      refined_ok && (cb.min_translation_information_ratio <= 0.0 ||
                     InformationRatio2D(information) >= cb.min_translation_information_ratio);
  w.counters.matching_seconds += SecondsSince(start);
  if (!found || !refined_ok) return;
  if (!conditioned) {
    ++w.counters.loop_ambiguous;
    return;
  }
  LoopCandidate closure{submap, n, Between2D(s.local, refined), score, drift};
  double xx = 1.0;
  double xy = 0.0;
  double yy = 1.0;
  if (cb.weigh_loop_closures_by_information &&
      InformationShape2D(information, s.local.theta, &xx, &xy, &yy)) {
    closure.shape_xx = static_cast<float>(xx);
    closure.shape_xy = static_cast<float>(xy);
    closure.shape_yy = static_cast<float>(yy);
  }
  // A closure a window grown beyond the fixed one found across a long path is more likely an
  // alias; it is held until another one agrees with it.
  const bool grown = linear_window > fast_options.linear_search_window ||
                     angular_window > fast_options.angular_search_window;
  if (grown && drift > cb.max_constraint_distance) {
    HoldOrConfirm(closure);
  } else {
    AddLoopClosure(closure);
  }
}

void PoseGraph2D::HoldOrConfirm(const LoopCandidate& closure) {
  Worker& w = *worker_;
  const double travel = w.node_travel[static_cast<std::size_t>(closure.node)];
  // Held closures too far back along the path to be confirmed any more go.
  std::size_t kept = 0;
  for (std::size_t i = 0; i < w.held.size(); ++i) {
    if (travel - w.held[i].travel > kConfirmTravel) {
      if (!w.held[i].accepted) ++w.counters.loop_unconfirmed;
    } else {
      w.held[kept++] = w.held[i];
    }
  }
  w.held.resize(kept);
  // Where this closure puts its node (its submap's global pose and the match).
  const solvers::Pose2D& estimate = w.node_global[static_cast<std::size_t>(closure.node)];
  const solvers::Pose2D placed =
      Compose2D(w.submaps[static_cast<std::size_t>(closure.submap)].global, closure.relative);
  Worker::Held candidate{closure, Compose2D(placed, Inverse2D(estimate)), travel, false};
  for (Worker::Held& h : w.held) {
    // Where the held closure's correction puts this node, against where the match puts it.
    const solvers::Pose2D predicted = Compose2D(h.correction, estimate);
    const solvers::Pose2D difference = Between2D(predicted, placed);
    const double separation = std::abs(travel - h.travel);
    if (std::hypot(difference.x, difference.y) <= 0.3 + 0.02 * separation &&
        std::abs(NormalizeAngle2D(difference.theta)) <= 0.035 + 0.002 * separation) {
      if (!h.accepted) {
        h.accepted = true;
        AddLoopClosure(h.closure);
        ++w.counters.loop_confirmed;
      }
      candidate.accepted = true;
    }
  }
  if (candidate.accepted) {
    AddLoopClosure(closure);
    ++w.counters.loop_confirmed;
  } else {
    ++w.counters.loop_held;
  }
  if (w.held.size() == w.held.capacity()) {
    if (!w.held.front().accepted) ++w.counters.loop_unconfirmed;
    w.held.erase(w.held.begin());
  }
  w.held.push_back(candidate);
}

void PoseGraph2D::AddLoopClosure(const LoopCandidate& closure) {
  Worker& w = *worker_;
  const auto& cb = options_.constraint_builder;
  if (w.num_loop_constraints >= static_cast<uint64_t>(options_.max_num_constraints)) {
    ++w.counters.loop_constraints_dropped;
    if (!w.warned_constraints) {
      w.warned_constraints = true;
      Warn(kWarnConstraintCapacity);
    }
    return;
  }
  const int n = closure.node;
  const SubmapSlot& s = w.submaps[static_cast<std::size_t>(closure.submap)];
  const double drift = closure.path;
  w.constraints.push_back(Constraint{closure.submap, n, closure.relative,
                                     ConstraintTag::kLoopClosure, closure.score, closure.shape_xx,
                                     closure.shape_xy, closure.shape_yy});
  ++w.num_loop_constraints;
  ++w.counters.loop_constraints;
  // With growing windows, a closure that closed a loop (its path longer than
  // max_constraint_distance; closures across a short path tell nothing local SLAM did not) is
  // a shortcut for the uncertainty of later searches.
  if (WindowsGrow(cb) && drift > cb.max_constraint_distance) {
    const double node_travel = w.node_travel[static_cast<std::size_t>(n)];
    const bool spaced = w.shortcuts.empty() ||
                        std::abs(w.shortcuts.back().node_travel - node_travel) > kShortcutSpacing ||
                        std::abs(w.shortcuts.back().submap_travel - s.travel) > kShortcutSpacing;
    if (spaced && w.shortcuts.size() < w.shortcuts.capacity()) {
      w.shortcuts.push_back({node_travel, s.travel});
    }
  }
}

double PoseGraph2D::PathBetween(double node_travel, double submap_travel) const {
  const Worker& w = *worker_;
  double best = std::abs(node_travel - submap_travel);
  for (const Worker::Shortcut& c : w.shortcuts) {
    const double to_node = std::abs(node_travel - c.node_travel);
    if (to_node >= best) continue;
    best = std::min(best, to_node + std::abs(c.submap_travel - submap_travel));
  }
  return best;
}

void PoseGraph2D::BuildProblem(int max_num_iterations,
                               solvers::pose_graph::SpaOptions* spa_options) {
  Worker& w = *worker_;
  const int num_submaps = w.num_submaps;
  const int num_nodes = w.num_nodes;
  w.poses.clear();
  w.fixed.clear();
  for (int s = 0; s < num_submaps; ++s) {
    w.poses.push_back(w.submaps[static_cast<std::size_t>(s)].global);
    w.fixed.push_back(s == 0 ? 1 : 0);
  }
  for (int n = 0; n < num_nodes; ++n) {
    w.poses.push_back(w.node_global[static_cast<std::size_t>(n)]);
    w.fixed.push_back(0);
  }
  w.spa.clear();
  const auto& cb = options_.constraint_builder;
  const auto& op = options_.optimization_problem;
  for (const Constraint& c : w.constraints) {
    solvers::pose_graph::Constraint2D spa;
    spa.end = num_submaps + c.node;
    spa.relative = c.relative;
    switch (c.tag) {
      case ConstraintTag::kIntraSubmap:
        spa.start = c.submap_or_node;
        spa.translation_weight = options_.matcher_translation_weight;
        spa.rotation_weight = options_.matcher_rotation_weight;
        break;
      case ConstraintTag::kLocalSlam:
        spa.start = num_submaps + c.submap_or_node;
        spa.translation_weight = op.local_slam_pose_translation_weight;
        spa.rotation_weight = op.local_slam_pose_rotation_weight;
        break;
      case ConstraintTag::kOdometry:
        spa.start = num_submaps + c.submap_or_node;
        spa.translation_weight = op.odometry_translation_weight;
        spa.rotation_weight = op.odometry_rotation_weight;
        break;
      case ConstraintTag::kLoopClosure:
        spa.start = c.submap_or_node;
        spa.translation_weight = cb.loop_closure_translation_weight;
        spa.rotation_weight = cb.loop_closure_rotation_weight;
        spa.shape_xx = c.shape_xx;
        spa.shape_xy = c.shape_xy;
        spa.shape_yy = c.shape_yy;
        spa.use_huber = true;
        break;
    }
    w.spa.push_back(spa);
  }
  *spa_options = solvers::pose_graph::SpaOptions();
  spa_options->max_num_iterations = max_num_iterations;
  spa_options->huber_scale = op.huber_scale;
  spa_options->robust_kernel = op.loop_closure_robust_kernel == LoopClosureKernel2D::kDcs
                                   ? solvers::pose_graph::RobustKernel2D::kDcs
                                   : solvers::pose_graph::RobustKernel2D::kHuber;
  spa_options->dcs_phi = op.loop_closure_dcs_phi;
}

void PoseGraph2D::Optimize(int max_num_iterations) {
  Worker& w = *worker_;
  w.nodes_since_optimization = 0;
  const int num_submaps = w.num_submaps;
  const int num_nodes = w.num_nodes;
  if (num_nodes == 0 || num_submaps == 0) return;
  const Clock::time_point start = Clock::now();
  solvers::pose_graph::SpaOptions spa_options;
  BuildProblem(max_num_iterations, &spa_options);
  solvers::pose_graph::SpaSummary summary;
  const solvers::pose_graph::SpaStatus status = w.solver.Solve(
      std::span<solvers::Pose2D>(w.poses), std::span<const uint8_t>(w.fixed),
      std::span<const solvers::pose_graph::Constraint2D>(w.spa), spa_options, &summary);
  const bool ok = (status == solvers::pose_graph::SpaStatus::kConverged ||
                   status == solvers::pose_graph::SpaStatus::kMaxIterations) &&
                  std::all_of(w.poses.begin(), w.poses.end(), IsFinite2D);
  ++w.counters.optimizations;
  if (ok) {
    w.counters.loop_downweighted = static_cast<uint64_t>(summary.robust_downweighted);
    w.counters.loop_rejected = static_cast<uint64_t>(summary.robust_rejected);
    for (int s = 0; s < num_submaps; ++s) {
      w.submaps[static_cast<std::size_t>(s)].global = w.poses[static_cast<std::size_t>(s)];
    }
    for (int n = 0; n < num_nodes; ++n) {
      w.node_global[static_cast<std::size_t>(n)] =
          w.poses[static_cast<std::size_t>(num_submaps + n)];
    }
  } else {
    ++w.counters.optimization_failures;
    if (!w.warned_optimization) {
      w.warned_optimization = true;
      Warn(kWarnOptimizationFailed);
    }
  }
  const double seconds = SecondsSince(start);
  w.counters.optimization_seconds += seconds;
  w.counters.max_optimization_seconds = std::max(w.counters.max_optimization_seconds, seconds);
  w.counters.last_optimization_iterations = summary.iterations;
}

void PoseGraph2D::Publish() {
  Worker& w = *worker_;
  // Computed outside the lock, copied under it: LocalToGlobal() on the local SLAM thread
  // waits at most for the copy.
  for (int s = 0; s < w.num_submaps; ++s) {
    const SubmapSlot& slot = w.submaps[static_cast<std::size_t>(s)];
    w.submap_corrections[static_cast<std::size_t>(s)] =
        Compose2D(slot.global, Inverse2D(slot.local));
  }
  for (int n = 0; n < w.num_nodes; ++n) {
    w.node_corrections[static_cast<std::size_t>(n)] =
        Compose2D(w.node_global[static_cast<std::size_t>(n)],
                  Inverse2D(nodes_[static_cast<std::size_t>(n)].local_pose));
  }
  std::lock_guard<std::mutex> lock(published_mutex_);
  std::copy_n(w.submap_corrections.begin(), w.num_submaps, published_submap_corrections_.begin());
  std::copy_n(w.node_corrections.begin(), w.num_nodes, published_node_corrections_.begin());
  published_num_submaps_ = w.num_submaps;
  published_num_nodes_ = w.num_nodes;
  if (w.num_submaps > 0) {
    published_local_to_global_ =
        published_submap_corrections_[static_cast<std::size_t>(w.num_submaps - 1)];
  }
  published_counters_ = w.counters;
}

void PoseGraph2D::Finish(const std::function<void(int processed, int added)>& progress) {
  std::unique_lock<std::mutex> lock(wake_mutex_);
  stopped_adding_ = true;
  ++pending_finish_;
  wake_.notify_all();
  while (pending_finish_ > 0 && !stop_) {
    idle_.wait_for(lock, std::chrono::milliseconds(500));
    if (progress && pending_finish_ > 0) {
      const int processed = processed_nodes_;
      const int added = published_nodes_.load(std::memory_order_acquire);
      lock.unlock();
      progress(processed, added);
      lock.lock();
    }
  }
}

void PoseGraph2D::WaitUntilIdle() {
  std::unique_lock<std::mutex> lock(wake_mutex_);
  idle_.wait(lock, [&] {
    return stop_ || processed_nodes_ >= published_nodes_.load(std::memory_order_acquire);
  });
}

solvers::Pose2D PoseGraph2D::LocalToGlobal() const {
  std::lock_guard<std::mutex> lock(published_mutex_);
  return published_local_to_global_;
}

int PoseGraph2D::CopySubmapCorrections(std::span<solvers::Pose2D> out) const {
  std::lock_guard<std::mutex> lock(published_mutex_);
  for (std::size_t i = 0; i < out.size(); ++i) {
    out[i] = static_cast<int>(i) < published_num_submaps_ ? published_submap_corrections_[i]
                                                          : published_local_to_global_;
  }
  return published_num_submaps_;
}

void PoseGraph2D::CorrectPoses(std::span<const int64_t> times_ns,
                               std::span<solvers::Pose2D> poses) const {
  LIMO_CHECK(times_ns.size() == poses.size());
  std::lock_guard<std::mutex> lock(published_mutex_);
  const int count = published_num_nodes_;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    solvers::Pose2D correction = published_local_to_global_;
    if (count > 0) {
      const int64_t t = times_ns[i];
      // The first published node later than t.
      int lo = 0;
      int hi = count;
      while (lo < hi) {
        const int mid = (lo + hi) / 2;
        if (nodes_[static_cast<std::size_t>(mid)].time_ns <= t) {
          lo = mid + 1;
        } else {
          hi = mid;
        }
      }
      if (lo == 0) {
        correction = published_node_corrections_[0];
      } else if (lo == count) {
        correction = published_node_corrections_[static_cast<std::size_t>(count - 1)];
      } else {
        const int64_t ta = nodes_[static_cast<std::size_t>(lo - 1)].time_ns;
        const int64_t tb = nodes_[static_cast<std::size_t>(lo)].time_ns;
        const double f = static_cast<double>(t - ta) / static_cast<double>(tb - ta);
        correction = Interpolate2D(published_node_corrections_[static_cast<std::size_t>(lo - 1)],
                                   published_node_corrections_[static_cast<std::size_t>(lo)], f);
      }
    }
    poses[i] = Compose2D(correction, poses[i]);
  }
}

int PoseGraph2D::num_nodes() const { return worker_->num_nodes; }
int PoseGraph2D::num_submaps() const { return worker_->num_submaps; }
solvers::Pose2D PoseGraph2D::node_global_pose(int node) const {
  LIMO_CHECK(node >= 0 && node < worker_->num_nodes);
  return worker_->node_global[static_cast<std::size_t>(node)];
}
solvers::Pose2D PoseGraph2D::node_local_pose(int node) const {
  LIMO_CHECK(node >= 0 && node < worker_->num_nodes);
  return nodes_[static_cast<std::size_t>(node)].local_pose;
}
int64_t PoseGraph2D::node_time_ns(int node) const {
  LIMO_CHECK(node >= 0 && node < worker_->num_nodes);
  return nodes_[static_cast<std::size_t>(node)].time_ns;
}
solvers::Pose2D PoseGraph2D::submap_global_pose(int submap) const {
  LIMO_CHECK(submap >= 0 && submap < worker_->num_submaps);
  return worker_->submaps[static_cast<std::size_t>(submap)].global;
}
std::span<const PoseGraph2D::Constraint> PoseGraph2D::constraints() const {
  return worker_->constraints;
}

int PoseGraph2D::CountSatisfiedLoopConstraints(double max_translation, double max_rotation) const {
  const Worker& w = *worker_;
  int satisfied = 0;
  for (const Constraint& c : w.constraints) {
    if (c.tag != ConstraintTag::kLoopClosure) continue;
    const solvers::Pose2D actual =
        Between2D(w.submaps[static_cast<std::size_t>(c.submap_or_node)].global,
                  w.node_global[static_cast<std::size_t>(c.node)]);
    const solvers::Pose2D error = Between2D(c.relative, actual);
    if (std::hypot(error.x, error.y) < max_translation && std::abs(error.theta) < max_rotation) {
      ++satisfied;
    }
  }
  return satisfied;
}

void PoseGraph2D::CopyOptimizationProblem(
    std::vector<solvers::Pose2D>* poses, std::vector<uint8_t>* fixed,
    std::vector<solvers::pose_graph::Constraint2D>* constraints,
    solvers::pose_graph::SpaOptions* options) {
  BuildProblem(options_.max_num_final_iterations, options);
  const Worker& w = *worker_;
  *poses = w.poses;
  *fixed = w.fixed;
  *constraints = w.spa;
}

PoseGraph2D::Counters PoseGraph2D::counters() const {
  Counters c;
  {
    std::lock_guard<std::mutex> lock(published_mutex_);
    c = published_counters_;
  }
  c.nodes = added_nodes_.load(std::memory_order_relaxed);
  c.nodes_dropped = dropped_nodes_.load(std::memory_order_relaxed);
  c.points_thinned = thinned_points_.load(std::memory_order_relaxed);
  c.submaps_unmatchable = unmatchable_submaps_.load(std::memory_order_relaxed);
  c.wait_for_room = waits_for_room_.load(std::memory_order_relaxed);
  return c;
}

std::string PoseGraph2D::warnings() const {
  static constexpr std::pair<uint32_t, const char*> kTexts[] = {
      {kWarnNodeCapacity, "node capacity reached: later scans are not added to the graph"},
      {kWarnSubmapCapacity, "submap capacity reached: later scans are not added to the graph"},
      {kWarnNoHandOverSlot, "finished submap skipped by loop closure: no free hand-over slot"},
      {kWarnCellsDoNotFit, "finished submap skipped by loop closure: its cells do not fit"},
      {kWarnConstraintCapacity,
       "loop constraint capacity reached: no more loop closures are added"},
      {kWarnOptimizationFailed, "pose graph optimization failed: the previous poses are kept"}};
  const uint32_t bits = warning_bits_.load(std::memory_order_relaxed);
  std::string text;
  for (const auto& [bit, words] : kTexts) {
    if ((bits & bit) == 0) continue;
    if (!text.empty()) text += '\n';
    text += words;
  }
  return text;
}

void PoseGraph2D::Warn(uint32_t bit) { warning_bits_.fetch_or(bit, std::memory_order_relaxed); }

void PoseGraph2D::CopyNodes(std::vector<int64_t>* out_times_ns,
                            std::vector<solvers::Pose2D>* out_local_poses,
                            std::vector<uint32_t>* out_offsets,
                            std::vector<Eigen::Vector2f>* out_points) const {
  const int published = published_nodes_.load(std::memory_order_acquire);
  if (out_offsets->empty()) out_offsets->push_back(static_cast<uint32_t>(out_points->size()));
  for (int n = static_cast<int>(out_times_ns->size()); n < published; ++n) {
    const NodeSlot& slot = nodes_[static_cast<std::size_t>(n)];
    out_times_ns->push_back(slot.time_ns);
    out_local_poses->push_back(slot.local_pose);
    const Eigen::Vector2f* points = points_.get() + slot.points_offset;
    out_points->insert(out_points->end(), points, points + slot.num_points);
    out_offsets->push_back(static_cast<uint32_t>(out_points->size()));
  }
}

NodeInput2D MakeNodeInput2D(const LocalSlam2D& slam, const LocalSlam2D::ScanResult& scan) {
  NodeInput2D node;
  node.time_ns = scan.time_ns;
  node.local_pose = scan.pose;
  node.points = slam.last_matched_points();
  node.num_insertion_submaps = scan.num_insertion_submaps;
  node.has_odometry_pose = scan.has_odometry_pose;
  node.odometry_pose = scan.odometry_pose;
  const ActiveSubmaps2D& submaps = slam.submaps();
  for (int i = 0; i < 2; ++i) {
    node.insertion_submaps[i] = scan.insertion_submaps[i];
    node.insertion_origins[i] = Eigen::Vector2f::Zero();
  }
  for (int v = submaps.num_views() - 1; v >= 0; --v) {
    const SubmapView2D view = submaps.view(v);
    for (int i = 0; i < scan.num_insertion_submaps && i < 2; ++i) {
      if (view.index == scan.insertion_submaps[i]) node.insertion_origins[i] = view.origin;
    }
    if (view.index == scan.finished_submap && view.finished && scan.finished_submap >= 0) {
      node.finished_submap = scan.finished_submap;
      node.finished_limits = view.limits;
      node.finished_cells = view.cells;
    }
    if (view.index < scan.insertion_submaps[0]) break;
  }
  if (scan.finished_submap >= 0) node.finished_submap = scan.finished_submap;
  return node;
}

}  // namespace core
