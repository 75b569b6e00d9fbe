#ifndef LIMO_CORE_PROBABILITY_GRID_2D_H_
#define LIMO_CORE_PROBABILITY_GRID_2D_H_

// core::ProbabilityGrid2D: Cartographer's 2D probability grid (Grid2D + ProbabilityGrid,
// reference cartographer_2d.md sections 2.2 to 2.7) with fixed memory.
//
// Cells hold uint16 correspondence-cost values (0 = unknown, 1..32767 = cost 0.1..0.9, bit
// 15 = "updated in this insertion", see probability_values.h). Indices follow MapLimits2D
// (index x from world y, index y from world x, both downward from max).
//
// Difference from Cartographer: the grid never grows. Cartographer starts a submap at
// 100 x 100 cells around its origin and doubles it whenever a point falls outside
// (GrowLimits); here the cell counts come from ProbabilityGrid2DOptions and the grid is
// centred on the point given at construction (CenteredMapLimits), so memory is fixed after
// start-up (DESIGN.md). With even cell counts the cell lattice is the one Cartographer's
// grown grid has (the centre lies on a cell corner). Writes to cells outside the grid are
// dropped and counted in writes_outside_grid().
//
// The grid also keeps a float mirror of every cell's correspondence cost (0.9 where
// unknown), updated on every cell change, laid out as solvers::GridView2D describes, so
// that the scan matcher reads it through view() with no per-scan conversion.
//
// Ours: UnknownCostFromFreeSpace(), the cost an unknown cell may have so that it costs no
// more than the freest cell the grid knows. In Cartographer an unknown cell costs 0.9, as much
// as free space seen so often that it reached the bound (about 54 misses at miss probability
// 0.49). A young submap has no such cell: after one scan its free space costs 0.51 and its
// walls 0.45, and the frontier of what the first scan saw (0.9 beyond every wall and at the
// range) pulls the matched points more than the walls do; the gradient matcher then holds back
// part of every turn (the heading local SLAM takes in the first second, docs/benchmarks.md,
// "A young submap's unknown cells"). Local SLAM hands this cost to the gradient matcher
// (solvers::GridView2D::unknown_cost) with ceres_scan_matcher.unknown_cost_follows_free_space.
//
// Units: metres. Owns its cells. Not thread safe: one writer, and no reads while writing.
// Allocates: constructor only (cells, mirror and the update list: 10 bytes per cell).

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "core/map_limits_2d.h"
#include "core/probability_values.h"
#include "solvers/scan_match_problem.h"

namespace core {

// Options of a submap grid (Cartographer: submaps.grid_options_2d; the cell counts are ours).
struct ProbabilityGrid2DOptions {
  double resolution = 0.05;  // metres per cell (grid_options_2d.resolution)
  int num_x_cells = 640;     // cells along world y (32 m at 5 cm)
  int num_y_cells = 640;     // cells along world x
};

// Largest cell count per axis we accept (keeps superscaled ray indices in int range).
inline constexpr int kMaxGridCellsPerAxis = 16384;

// Empty when the options are valid, otherwise a message naming the bad value.
[[nodiscard]] std::string_view ValidateProbabilityGrid2DOptions(
    const ProbabilityGrid2DOptions& options);

// Limits of a grid of the option's size whose centre is `centre` (world, metres).
MapLimits2D CenteredMapLimits(const Eigen::Vector2f& centre,
                              const ProbabilityGrid2DOptions& options);

enum class GridWriteStatus {
  kWritten,         // the cell changed
  kAlreadyUpdated,  // the cell already changed in this update (marker set): unchanged
  kAlreadyKnown,    // SetProbability on a known cell: unchanged
  kOutsideGrid,     // dropped and counted
};

class ProbabilityGrid2D {
 public:
  // The limits must be valid (positive resolution, 1..kMaxGridCellsPerAxis cells per axis).
  explicit ProbabilityGrid2D(const MapLimits2D& limits);
  // A grid holding `cells` (correspondence-cost values without update markers, flat index
  // order, limits.num_cells() of them), e.g. a finished submap's cropped cells.
  ProbabilityGrid2D(const MapLimits2D& limits, std::span<const uint16_t> cells);

  const MapLimits2D& limits() const { return limits_; }

  // Makes every cell unknown and moves the grid to `limits`, which must have the same cell
  // counts (reuses the memory; for recycling a finished submap). Allocates: never.
  void Reset(const MapLimits2D& limits);

  // Sets an unknown cell to `probability` (clamped to [0.1, 0.9]).
  [[nodiscard]] GridWriteStatus SetProbability(const Eigen::Array2i& cell_index, float probability);

  // Cartographer's ApplyLookupTable: if the cell has not been updated since the last
  // FinishUpdate, sets it to table[value] (which carries the update marker) and records it.
  // `table` comes from ComputeLookupTableToApplyCorrespondenceCostOdds.
  // Inline: the inserter calls it for every cell of every ray.
  [[nodiscard]] GridWriteStatus ApplyLookupTable(
      const Eigen::Array2i& cell_index, std::span<const uint16_t, kUpdateTableSize> table) {
    if (!limits_.Contains(cell_index)) [[unlikely]] {
      ++writes_outside_grid_;
      return GridWriteStatus::kOutsideGrid;
    }
    const int flat = limits_.ToFlatIndex(cell_index);
    uint16_t& cell = cells_[static_cast<std::size_t>(flat)];
    if (cell >= kUpdateMarker) return GridWriteStatus::kAlreadyUpdated;
    update_indices_[static_cast<std::size_t>(num_update_indices_++)] = flat;
    cell = table[cell];
    mirror_[static_cast<std::size_t>(flat)] = value_to_cost_[cell];  // the table ignores the marker
    freest_value_ = std::max(freest_value_, static_cast<uint16_t>(cell & ~kUpdateMarker));
    known_cells_box_.extend(cell_index.matrix());
    return GridWriteStatus::kWritten;
  }

  // Clears the update marker of every cell updated since the last call.
  void FinishUpdate();

  // 0.1 outside the grid and for unknown cells.
  float GetProbability(const Eigen::Array2i& cell_index) const;
  // 0.9 outside the grid and for unknown cells.
  float GetCorrespondenceCost(const Eigen::Array2i& cell_index) const;
  bool IsKnown(const Eigen::Array2i& cell_index) const;

  // Box of every cell written since construction or Reset (cell indices, inclusive).
  const Eigen::AlignedBox2i& known_cells_box() const { return known_cells_box_; }
  // Cartographer's ComputeCroppedLimits: the known box as offset and size, (0, 0) and 1 x 1
  // when nothing is known.
  void ComputeCroppedLimits(Eigen::Array2i* offset, CellLimits2D* limits) const;

  // The float mirror for the scan matchers; valid while the grid lives and unchanged. Its
  // unknown_cost is Cartographer's kMaxCorrespondenceCost.
  solvers::GridView2D view() const;

  // The correspondence cost of the freest cell known since construction or Reset (the largest
  // cost any cell has had; a grid made from cells: the largest of them), and
  // kMaxCorrespondenceCost when no cell is known.
  float freest_known_cost() const { return value_to_cost_[freest_value_]; }
  // max(0.5, freest_known_cost()) while that is below the bound, kMaxCorrespondenceCost once a
  // cell reached it (and when nothing is known): see above.
  float UnknownCostFromFreeSpace() const;

  // Raw cell values, flat index order (see MapLimits2D::ToFlatIndex).
  std::span<const uint16_t> correspondence_cost_cells() const { return cells_; }
  // Cells updated since the last FinishUpdate.
  int pending_updates() const { return num_update_indices_; }
  // Writes (SetProbability, ApplyLookupTable) dropped because the cell was outside the grid.
  uint64_t writes_outside_grid() const { return writes_outside_grid_; }

 private:
  MapLimits2D limits_;
  std::vector<uint16_t> cells_;
  std::vector<float> mirror_;  // correspondence cost of every cell, 0.9 where unknown
  // Flat indices updated since the last FinishUpdate. A cell is recorded at most once (its
  // marker blocks further updates), so num_cells entries always suffice.
  std::vector<int> update_indices_;
  int num_update_indices_ = 0;
  Eigen::AlignedBox2i known_cells_box_;
  // The largest known cell value (values grow with the correspondence cost), 0 when none.
  uint16_t freest_value_ = kUnknownCorrespondenceValue;
  uint64_t writes_outside_grid_ = 0;
  std::span<const float, kValueTableSize> value_to_cost_;
};

}  // namespace core

#endif  // LIMO_CORE_PROBABILITY_GRID_2D_H_
