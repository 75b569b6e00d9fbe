#ifndef LIMO_CORE_FAST_CORRELATIVE_SCAN_MATCHER_2D_H_
#define LIMO_CORE_FAST_CORRELATIVE_SCAN_MATCHER_2D_H_

// core::FastCorrelativeScanMatcher2D: Cartographer's FastCorrelativeScanMatcher2D (reference
// cartographer_2d.md section 5.3), after Olson, "Real-Time Correlative Scan Matching" (ICRA
// 2009) and Hess et al., "Real-Time Loop Closure in 2D LIDAR SLAM" (ICRA 2016): a branch and
// bound search over a wide window of translations and rotations of a scan against a finished
// submap, with one precomputation grid per depth level (cell w holds the maximum probability
// over a w x w block, w = 1, 2, 4, ...) giving upper bounds on every score below a node. The
// loop closure (constraint builder) and global localisation use it.
//
// Units: metres, radians. Owns its precomputation grids (a copy of what it needs of the
// submap: the grid is not referenced after construction).
// Threads: the constructor may run on any (background) thread; once built, Match and
// MatchFullSubmap are const and may run on several threads at once (working storage is a
// per-thread scratch).
// Allocates: constructor (the grids, about depth x (cells + border) bytes); Match and
// MatchFullSubmap grow their thread's scratch (rotated scans, candidates) when a call needs
// more than any earlier call on that thread, and allocate nothing otherwise.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "core/internal/correlative_scan_matcher_2d.h"
#include "core/map_limits_2d.h"
#include "core/probability_grid_2d.h"
#include "solvers/scan_match_problem.h"

namespace core {

// pose_graph.constraint_builder.fast_correlative_scan_matcher.*
struct FastCorrelativeScanMatcherOptions2D {
  double linear_search_window = 7.0;                  // metres
  double angular_search_window = 0.5235987755982988;  // radians (30 degrees)
  int branch_and_bound_depth = 7;
};

// Largest branch_and_bound_depth accepted (widths up to 2^11 cells).
inline constexpr int kMaxBranchAndBoundDepth = 12;
// Largest linear_search_window accepted, metres.
inline constexpr double kMaxFastLinearSearchWindow = 1e4;

// Empty when the options are valid, otherwise a message naming the bad value.
[[nodiscard]] std::string_view ValidateFastCorrelativeScanMatcherOptions2D(
    const FastCorrelativeScanMatcherOptions2D& options);

namespace internal {

// Cartographer's PrecomputationGrid2D for one width w: wide cell (x, y), for x in
// [-w + 1, num_x - 1] and y in [-w + 1, num_y - 1], holds the largest probability (0.1 where
// unknown) of the grid's cells in [x, x + w) x [y, y + w) (cells outside the grid left out),
// as uint8 lround((p - 0.1) 255 / 0.8). Outside the wide grid the value is 0.
//
// It lives in this header (not internal/) because the matcher's members need it complete;
// only the matcher and its tests use it.
//
// Layout: the wide grid plus a border of zero cells, so that cell (x, y) is valid memory for
// x in [-w, num_x] and y in [-w, num_y], and every cell outside the wide grid but in that
// range holds 0. Clamping an index into that range therefore gives GetValue's result, and
// the matcher's hot loop needs no bounds test per point.
//
// Units: none (cell values). Owns its cells. Immutable after construction (any thread).
// Allocates: constructor only.
class PrecomputationGrid2D {
 public:
  // `width` must be >= 1. The grid's cell counts come from its limits. `reusable` (optional)
  // is working storage kept between the levels of one stack, as in Cartographer.
  PrecomputationGrid2D(const ProbabilityGrid2D& grid, int width,
                       std::vector<uint8_t>* reusable = nullptr);

  // Cartographer's GetValue: 0 outside the wide grid.
  int GetValue(const Eigen::Array2i& xy_index) const {
    const int x = xy_index.x();
    const int y = xy_index.y();
    if (x < -width_ + 1 || x > num_x_cells_ - 1 || y < -width_ + 1 || y > num_y_cells_ - 1) {
      return 0;
    }
    return origin()[static_cast<std::ptrdiff_t>(y) * stride_ + x];
  }

  // Cartographer's ToScore: maps [0, 255] to [0.1, 0.9] (float arithmetic as Cartographer).
  static float ToScore(float value) {
    return kMinScore + value * ((kMaxScore - kMinScore) / 255.f);
  }
  // Cartographer's ComputeCellValue: lround((probability - 0.1) 255 / 0.8) in float,
  // clamped to [0, 255].
  static uint8_t ComputeCellValue(float probability);

  int width() const { return width_; }
  int num_x_cells() const { return num_x_cells_; }  // of the submap grid
  int num_y_cells() const { return num_y_cells_; }
  // Cell (x, y) is origin()[y * stride() + x] for x in [-w, num_x], y in [-w, num_y].
  const uint8_t* origin() const {
    return cells_.data() + static_cast<std::ptrdiff_t>(width_) * stride_ + width_;
  }
  int stride() const { return stride_; }
  std::size_t memory_bytes() const { return cells_.size(); }

  // Zero bytes after the last cell (the matcher reads cells four bytes at a time).
  static constexpr int kSpareBytes = 3;
  static constexpr float kMinScore = 1.f - kMaxCorrespondenceCost;  // 0.1 as Cartographer's
  static constexpr float kMaxScore = 1.f - kMinCorrespondenceCost;  // 0.9 as Cartographer's

 private:
  int width_;
  int num_x_cells_;
  int num_y_cells_;
  int stride_;  // num_x + w + 1
  std::vector<uint8_t> cells_;
};

// The matcher's scoring kernel, for tests: the sum of grid.GetValue(cell + (x_offset,
// y_offset)) over `cells` (indices within +-2^30, offsets within +-2^24), computed by the
// code path `level` (which must be available). Allocates: never.
int SumPrecomputedValues(SimdLevel level, const PrecomputationGrid2D& grid,
                         std::span<const Eigen::Array2i> cells, int x_offset, int y_offset);

}  // namespace internal

class FastCorrelativeScanMatcher2D {
 public:
  // Builds the precomputation grids (depth levels, widths 1,2,4,...) from `grid` (a finished
  // submap; not referenced afterwards). Options must be valid. Allocates (background thread).
  FastCorrelativeScanMatcher2D(const ProbabilityGrid2D& grid,
                               const FastCorrelativeScanMatcherOptions2D& options);

  // Cartographer's Match: initial_pose_estimate is in the grid's (submap's local) frame, the
  // cloud in the node's (tracking, gravity-aligned) frame. True iff a pose with score >
  // min_score was found; then *score (in [0.1, 0.9]) and *pose_estimate are written.
  // Bad input (empty cloud, non-finite values, absurd windows) returns false, never crashes:
  // a non-finite point, pose or min_score, a pose beyond 1e9 m or rad, or a search too big to
  // run (more than internal::kMaxNumAngularPerturbations angular steps, more than
  // kMaxRotatedScanCells scan cells or kMaxLowestResolutionCandidates candidates).
  [[nodiscard]] bool Match(const solvers::Pose2D& initial_pose_estimate,
                           std::span<const Eigen::Vector2f> point_cloud, float min_score,
                           float* score, solvers::Pose2D* pose_estimate) const;

  // Cartographer's MatchFullSubmap (whole grid, angular window pi), centred on the grid's
  // centre with zero rotation.
  [[nodiscard]] bool MatchFullSubmap(std::span<const Eigen::Vector2f> point_cloud, float min_score,
                                     float* score, solvers::Pose2D* pose_estimate) const;

  // Match with the windows given instead of the options' (metres and radians, each way); the
  // same refusals as Match.
  [[nodiscard]] bool MatchWithSearchParameters(double linear_search_window,
                                               double angular_search_window,
                                               const solvers::Pose2D& initial_pose_estimate,
                                               std::span<const Eigen::Vector2f> point_cloud,
                                               float min_score, float* score,
                                               solvers::Pose2D* pose_estimate) const;

  std::size_t memory_bytes() const;  // the precomputation grids' size
  const FastCorrelativeScanMatcherOptions2D& options() const { return options_; }
  const MapLimits2D& limits() const { return limits_; }
  // Level i has width 2^i.
  const internal::PrecomputationGrid2D& precomputation_grid(int level) const {
    return grids_[static_cast<std::size_t>(level)];
  }

  // Work bounds of one match (beyond them the match fails): scan cells (num scans x points)
  // and lowest-resolution candidates.
  static constexpr std::size_t kMaxRotatedScanCells = std::size_t{1} << 24;
  static constexpr std::size_t kMaxLowestResolutionCandidates = std::size_t{1} << 22;

 private:
  const FastCorrelativeScanMatcherOptions2D options_;
  const MapLimits2D limits_;
  std::vector<internal::PrecomputationGrid2D> grids_;  // level i: width 2^i
};

}  // namespace core

#endif  // LIMO_CORE_FAST_CORRELATIVE_SCAN_MATCHER_2D_H_
