#ifndef LIMO_SOLVERS_STATIC_LM_INTERNAL_CARTOGRAPHER_TEST_GRID_2D_H_
#define LIMO_SOLVERS_STATIC_LM_INTERNAL_CARTOGRAPHER_TEST_GRID_2D_H_

// Test fixtures: the grid of Cartographer's ceres_scan_matcher_2d_test (reference
// cartographer_2d.md sections 1.8 and 6.1): resolution 1 m, max (10, 10), 20 x 20 cells, one
// cell at kMaxProbability (correspondence cost 0.100000024f) centred on world (-3.5, 2.5),
// every other cell unknown (0.9f). Test code only.
//
// Owns its cell array. Allocates: never (std::array member).

#include <array>

#include "solvers/scan_match_problem.h"

namespace solvers::static_lm::internal {

class CartographerTestGrid2D {
 public:
  static constexpr int kCells = 20;

  CartographerTestGrid2D() {
    cost_.fill(kMaxCorrespondenceCost);
    // Cell index (x = 7, y = 13): world y = 10 - 7.5 = 2.5, world x = 10 - 13.5 = -3.5.
    cost_[13 * kCells + 7] = 0.100000024f;
  }

  GridView2D View() const {
    GridView2D view;
    view.correspondence_cost = cost_.data();
    view.num_x_cells = kCells;
    view.num_y_cells = kCells;
    view.resolution = 1.0;
    view.max_x = 10.0;
    view.max_y = 10.0;
    return view;
  }

 private:
  std::array<float, kCells * kCells> cost_{};
};

}  // namespace solvers::static_lm::internal

#endif  // LIMO_SOLVERS_STATIC_LM_INTERNAL_CARTOGRAPHER_TEST_GRID_2D_H_
