#ifndef LIMO_CORE_MAP_LIMITS_2D_H_
#define LIMO_CORE_MAP_LIMITS_2D_H_

// core::MapLimits2D: the geometry of a 2D grid, Cartographer's MapLimits and xy_index
// (reference cartographer_2d.md section 2.5). Units: metres.
//
// The cell-index convention is Cartographer's and unusual: index x (i) comes from world y
// and index y (j) from world x, both counted downward from `max`, the corner with the
// largest world x and y:
//   i = lround((max.y - y) / resolution - 0.5),  j = lround((max.x - x) / resolution - 0.5),
// and cell (i, j) has its centre at (max.x - (j + 0.5) res, max.y - (i + 0.5) res). The flat
// index is j * num_x_cells + i (x fastest; a row is a fixed world x).
//
// A value type; any thread. Allocates: never.

#include <Eigen/Core>
#include <cmath>
#include <cstdint>

namespace core {

struct CellLimits2D {
  int num_x_cells = 0;  // count of index i (along world -y)
  int num_y_cells = 0;  // count of index j (along world -x)
};

class MapLimits2D {
 public:
  MapLimits2D() = default;
  MapLimits2D(double resolution, const Eigen::Vector2d& max, CellLimits2D cell_limits)
      : resolution_(resolution), max_(max), cell_limits_(cell_limits) {}

  double resolution() const { return resolution_; }
  const Eigen::Vector2d& max() const { return max_; }
  const CellLimits2D& cell_limits() const { return cell_limits_; }
  int num_cells() const { return cell_limits_.num_x_cells * cell_limits_.num_y_cells; }

  // The cell containing `point`, computed in double as Cartographer does. Points so far
  // away that the index would not fit an int (or non-finite points) give kFarIndex, which
  // no grid contains.
  Eigen::Array2i GetCellIndex(const Eigen::Vector2f& point) const {
    return Eigen::Array2i(RoundIndex((max_.y() - point.y()) / resolution_ - 0.5),
                          RoundIndex((max_.x() - point.x()) / resolution_ - 0.5));
  }

  Eigen::Vector2f GetCellCenter(const Eigen::Array2i& cell_index) const {
    return Eigen::Vector2f(static_cast<float>(max_.x() - resolution_ * (cell_index.y() + 0.5)),
                           static_cast<float>(max_.y() - resolution_ * (cell_index.x() + 0.5)));
  }

  bool Contains(const Eigen::Array2i& cell_index) const {
    return cell_index.x() >= 0 && cell_index.x() < cell_limits_.num_x_cells &&
           cell_index.y() >= 0 && cell_index.y() < cell_limits_.num_y_cells;
  }

  // Only for a contained index.
  int ToFlatIndex(const Eigen::Array2i& cell_index) const {
    return cell_limits_.num_x_cells * cell_index.y() + cell_index.x();
  }

  static constexpr int kFarIndex = -(1 << 30);

 private:
  static int RoundIndex(double value) {
    // Within +-2^30 lround cannot overflow; NaN fails both comparisons.
    if (!(value > -1073741824.0 && value < 1073741824.0)) return kFarIndex;
    return static_cast<int>(std::lround(value));
  }

  double resolution_ = 0.05;
  Eigen::Vector2d max_ = Eigen::Vector2d::Zero();
  CellLimits2D cell_limits_;
};

}  // namespace core

#endif  // LIMO_CORE_MAP_LIMITS_2D_H_
