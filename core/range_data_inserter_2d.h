#ifndef LIMO_CORE_RANGE_DATA_INSERTER_2D_H_
#define LIMO_CORE_RANGE_DATA_INSERTER_2D_H_

// core::RangeDataInserter2D: Cartographer's ProbabilityGridRangeDataInserter2D (reference
// cartographer_2d.md section 2.4). Insert() applies the hit table to the cell of every
// return, then (when insert_free_space) the miss table along the ray from the origin to
// every return and every miss, ray cast at a subpixel scale of 1000
// (core::internal::RayToPixelMask), then FinishUpdate(): every cell changes at most once per
// insertion, and hits win over misses.
//
// Difference from Cartographer, which grows the grid to hold every point first: our grid
// has a fixed size, so
//   * a return outside the grid gets no hit (counted in hits_outside_grid);
//   * a ray that leaves the grid, or starts outside it (rays_clipped), updates exactly the
//     cells inside the grid that the whole ray updates in Cartographer's grown grid
//     (internal::ClippedRayToPixelMask); a ray with no cell in the grid is counted in
//     rays_outside_grid;
//   * a non-finite point, or one more than about 10^12 cells away, is skipped
//     (points_invalid; a non-finite origin skips the whole insertion).
//
// Units: metres (the range data must be in the grid's frame). Owns its two update tables.
// Not thread safe (one inserter per thread; it keeps counters).
// Allocates: constructor only (two 64 KiB tables). Insert() allocates nothing.

#include <cstdint>
#include <string_view>
#include <vector>

#include "core/probability_grid_2d.h"
#include "core/range_data_2d.h"

namespace core {

// trajectory_builder_2d.submaps.range_data_inserter.probability_grid_range_data_inserter.*
struct RangeDataInserter2DOptions {
  double hit_probability = 0.55;   // in (0.5, 1)
  double miss_probability = 0.49;  // in (0, 0.5)
  bool insert_free_space = true;
};

// Empty when the options are valid, otherwise a message naming the bad value.
[[nodiscard]] std::string_view ValidateRangeDataInserter2DOptions(
    const RangeDataInserter2DOptions& options);

// Counts of one Insert() (and, summed, of all of them).
struct RangeDataInsertCounts {
  uint64_t hits_inserted = 0;       // returns whose cell got (or already had) this scan's hit
  uint64_t hits_outside_grid = 0;   // returns outside the grid: dropped
  uint64_t rays_clipped = 0;        // rays cut at the grid border
  uint64_t rays_outside_grid = 0;   // rays with no part in the grid: dropped
  uint64_t points_invalid = 0;      // non-finite or absurdly far points: dropped
  uint64_t insertions_dropped = 0;  // insertions skipped for a non-finite origin
};

class RangeDataInserter2D {
 public:
  static constexpr int kSubpixelScale = 1000;

  // The options must be valid (ValidateRangeDataInserter2DOptions).
  explicit RangeDataInserter2D(const RangeDataInserter2DOptions& options);

  const RangeDataInserter2DOptions& options() const { return options_; }

  // Inserts `range_data` (in the grid's frame) into `grid`; returns this insertion's counts.
  RangeDataInsertCounts Insert(const RangeData2D& range_data, ProbabilityGrid2D* grid);

  // Sums over every Insert() since construction.
  const RangeDataInsertCounts& totals() const { return totals_; }

  std::span<const uint16_t, kUpdateTableSize> hit_table() const {
    return std::span<const uint16_t, kUpdateTableSize>(hit_table_.data(), kUpdateTableSize);
  }
  std::span<const uint16_t, kUpdateTableSize> miss_table() const {
    return std::span<const uint16_t, kUpdateTableSize>(miss_table_.data(), kUpdateTableSize);
  }

 private:
  const RangeDataInserter2DOptions options_;
  std::vector<uint16_t> hit_table_;
  std::vector<uint16_t> miss_table_;
  RangeDataInsertCounts totals_;
};

}  // namespace core

#endif  // LIMO_CORE_RANGE_DATA_INSERTER_2D_H_
