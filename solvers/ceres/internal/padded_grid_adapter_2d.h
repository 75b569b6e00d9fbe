#ifndef LIMO_SOLVERS_CERES_INTERNAL_PADDED_GRID_ADAPTER_2D_H_
#define LIMO_SOLVERS_CERES_INTERNAL_PADDED_GRID_ADAPTER_2D_H_

// solvers::ceres_internal::PaddedGridAdapter2D: a GridView2D seen as the 2D array that
// ceres::BiCubicInterpolator samples, the way Cartographer's OccupiedSpaceCostFunction2D
// presents its probability grid (reference cartographer_2d.md section 1.2): the array is the
// grid surrounded by kPadding cells on every side, row = cell index j (world x), column =
// cell index i (world y); every sample outside the grid reads kMaxCorrespondenceCost. Unknown
// cells and the outside read as the view's unknown_cost (ReadCorrespondenceCost), which is
// Cartographer's kMaxCorrespondenceCost unless the caller set it.
//
// The padding is kept (rather than clamping indices) because adding it before the
// interpolator's floor() quantises the fractional coordinate exactly as Cartographer does.
//
// Units: correspondence cost (1 - probability). Owns nothing: the grid's values belong to
// the caller. Threads: const, so any number of threads. Allocates: never.

#include <climits>

#include "solvers/scan_match_problem.h"

namespace solvers::ceres_internal {

// Cartographer's kPadding: INT_MAX / 4 cells on every side.
inline constexpr int kGridPadding = INT_MAX / 4;

// kReadsUnknown false: Cartographer's adapter, every cell as it is and the outside at
// kMaxCorrespondenceCost; true: unknown cells and the outside as the view's unknown_cost (a
// template, so that Cartographer's path carries no test per sample).
template <bool kReadsUnknown>
class PaddedGridAdapter2D {
 public:
  enum { DATA_DIMENSION = 1 };

  explicit PaddedGridAdapter2D(const GridView2D& grid) : grid_(grid) {}

  void GetValue(const int row, const int column, double* const value) const {
    if (row < kGridPadding || column < kGridPadding || row >= NumRows() - kGridPadding ||
        column >= NumCols() - kGridPadding) {
      *value = static_cast<double>(kReadsUnknown ? grid_.unknown_cost : kMaxCorrespondenceCost);
      return;
    }
    const int i = column - kGridPadding;
    const int j = row - kGridPadding;
    const float cell = grid_.correspondence_cost[j * grid_.num_x_cells + i];
    *value = static_cast<double>(kReadsUnknown ? ReadCorrespondenceCost(cell, grid_.unknown_cost)
                                               : cell);
  }

  int NumRows() const { return grid_.num_y_cells + 2 * kGridPadding; }
  int NumCols() const { return grid_.num_x_cells + 2 * kGridPadding; }

 private:
  const GridView2D& grid_;
};

}  // namespace solvers::ceres_internal

#endif  // LIMO_SOLVERS_CERES_INTERNAL_PADDED_GRID_ADAPTER_2D_H_
