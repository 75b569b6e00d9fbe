#ifndef LIMO_SOLVERS_STATIC_LM_EDGE_OCCUPIED_SPACE_2D_H_
#define LIMO_SOLVERS_STATIC_LM_EDGE_OCCUPIED_SPACE_2D_H_

// solvers::static_lm::EdgeOccupiedSpace: Cartographer's OccupiedSpaceCostFunction2D as one
// unary g2o-style edge on VertexPose2D that covers the whole point cloud. Residual i is
// s * bicubic(cost at R(theta) p_i + t), s = occupied_space_weight / sqrt(N) (reference
// cartographer_2d.md section 1.2).
//
// One edge for the whole cloud rather than one edge per point: sin/cos of theta are taken
// once per evaluation, and the pass accumulates J^T J and J^T f directly, so no per-point
// residual or Jacobian storage exists and the solver never sees an N x 3 matrix.
//
// Two evaluations that agree to rounding: EvaluatePointJet() runs Cartographer's arithmetic
// in Jet3 (the reference), EvaluatePoint() and Accumulate() compute the value in the same
// double operations and the Jacobian by the chain rule (the fast path; the values are
// bit-identical, the derivatives agree to ~1e-15 relative).
//
// Units: metres, radians; residuals dimensionless. Does not own the points or the grid;
// both must outlive the edge. Const methods, any thread. Allocates: never.

#include <Eigen/Core>
#include <climits>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>

#include "solvers/scan_match_problem.h"
#include "solvers/static_lm/bicubic_grid_2d.h"
#include "solvers/static_lm/jet3.h"
#include "solvers/static_lm/normal_equations.h"
#include "solvers/static_lm/vertex_pose_2d.h"

namespace solvers::static_lm {

// Working storage for EdgeOccupiedSpace::Accumulate: per point, the grid cell of its last
// evaluation and that cell's horizontal spline coefficients (Ceres' a, b, c, d for the four
// rows of the 4 x 4 neighbourhood). Between LM iterations most points stay in their cell,
// so the float loads, conversions and coefficient sums are done once per cell, not once per
// evaluation; the results are bit-identical either way. Owned by the solver object,
// invalidated for each new edge (a new solve may bring a new grid).
// Allocates: never (fixed capacity; clouds beyond it are evaluated without the cache).
struct OccupiedSpacePatchCache {
  static constexpr int kCapacity = 1024;
  struct Entry {
    double coefficients[16];  // a, b, c, d, each for rows 0..3
    // The cell: its int row and column lanes as one word (row in the low half).
    std::uint64_t key;
  };
  Entry entries[kCapacity];
  // Per pair of points, what the first pass over the cloud leaves for the second.
  struct Stage {
    double lanes[20];  // q0..q3 and v of the paired vertical spline, or the two rows
    bool direct;       // lanes hold the two finished (j0, j1, j2, r) rows
  };
  Stage stages[kCapacity / 2];
  // No cell: a row of INT_MAX - kPadding needs a padded floor of INT_MAX, which the
  // placement refuses (it takes only coordinates below INT_MAX - 4).
  static constexpr std::uint64_t kNoCell =
      static_cast<std::uint32_t>(INT_MAX - BicubicGrid2D::kPadding);

  OccupiedSpacePatchCache() { Invalidate(kCapacity); }
  // Forgets the first count entries (those of a cloud of count points): one store each per
  // solve, so the per-evaluation test compares the cell only.
  void Invalidate(std::size_t count) {
    for (std::size_t k = 0; k < count; ++k) entries[k].key = kNoCell;
  }
};

class EdgeOccupiedSpace {
 public:
  // cache (optional, may be null) must outlive the edge; it is used when the cloud fits.
  EdgeOccupiedSpace(double weight, std::span<const Eigen::Vector2f> points, const GridView2D& grid,
                    OccupiedSpacePatchCache* cache = nullptr)
      : points_(points),
        grid_(grid),
        scale_(points.empty() ? 0.0 : weight / std::sqrt(static_cast<double>(points.size()))),
        inverse_resolution_(1.0 / grid.resolution),
        max_x_(grid.max_x),
        max_y_(grid.max_y),
        cache_(points.size() <= static_cast<std::size_t>(OccupiedSpacePatchCache::kCapacity)
                   ? cache
                   : nullptr) {
    if (cache_ != nullptr) cache_->Invalidate(points.size());
  }

  int num_residuals() const { return static_cast<int>(points_.size()); }
  double scale() const { return scale_; }

  // Residual i and its Jacobian row in Cartographer's Jet arithmetic.
  Jet3 EvaluatePointJet(const VertexPose2D& vertex, int i) const {
    const Eigen::Vector3d& x = vertex.estimate();
    const Jet3 tx(x[0], 0);
    const Jet3 ty(x[1], 1);
    const Jet3 theta(x[2], 2);
    const Jet3 c = cos(theta);
    const Jet3 s = sin(theta);
    const Jet3 px(static_cast<double>(points_[i].x()));
    const Jet3 py(static_cast<double>(points_[i].y()));
    const Jet3 one(1.0);
    // Eigen's 3x3 homogeneous transform times (px, py, 1), row by row.
    const Jet3 wx = c * px + (-s) * py + tx * one;
    const Jet3 wy = s * px + c * py + ty * one;
    const Jet3 row = (max_x_ - wx) / grid_.grid().resolution - 0.5 + kPaddingD;
    const Jet3 col = (max_y_ - wy) / grid_.grid().resolution - 0.5 + kPaddingD;
    return scale_ * grid_.Evaluate(row, col);
  }

  // Residual i and (if jacobian is not null) its Jacobian row, by the chain rule in double.
  // False if the residual is not finite.
  bool EvaluatePoint(const VertexPose2D& vertex, int i, double* residual,
                     Eigen::Matrix<double, 1, 3>* jacobian) const {
    const Eigen::Vector3d& x = vertex.estimate();
    double j0 = 0.0;
    double j1 = 0.0;
    double j2 = 0.0;
    const bool ok =
        Linearize(points_[i], std::cos(x[2]), std::sin(x[2]), x[0], x[1], residual, &j0, &j1, &j2);
    if (jacobian != nullptr) *jacobian << j0, j1, j2;
    return ok && std::isfinite(*residual);
  }

  // Adds this edge's J^T J, J^T f and 0.5 * sum r^2 to *out. False if any residual or
  // derivative is not finite (the sums are then not usable).
  // Vectorised (edge_occupied_space_2d.cc): one SIMD lane per grid row of the 4 x 4
  // neighbourhood, in Ceres' order of operations, so the sums equal those of the scalar
  // EvaluatePoint() bit for bit. Uses AVX2 where the CPU has it (chosen once at run time),
  // SSE2 otherwise; never FMA (it would change the rounding).
  bool Accumulate(const VertexPose2D& vertex, NormalEquations<3>* out) const;

  // Accumulate() at the pose x with the given c = cos(x[2]) and s = sin(x[2]) (the caller
  // may have them more cheaply than std::cos and std::sin).
  bool AccumulateRotated(const Eigen::Vector3d& x, double c, double s,
                         NormalEquations<3>* out) const;

  // The same sums by the scalar EvaluatePoint() path (the reference for tests).
  bool AccumulateScalar(const VertexPose2D& vertex, NormalEquations<3>* out) const;

 private:
  struct Sums;
  template <bool kCached, bool kAvx2>
  void AccumulateRange(double c, double s, double x, double y, Sums* sums) const;
  void AccumulateDefault(double c, double s, double x, double y, Sums* sums) const;
  void AccumulateAvx2(double c, double s, double x, double y, Sums* sums) const;

  static constexpr double kPaddingD = static_cast<double>(BicubicGrid2D::kPadding);

  bool Linearize(const Eigen::Vector2f& point, double c, double s, double x, double y,
                 double* residual, double* j0, double* j1, double* j2) const {
    const double px = static_cast<double>(point.x());
    const double py = static_cast<double>(point.y());
    // The same operations as the Jet value path, so the values are bit-identical.
    const double wx = c * px + (-s) * py + x;
    const double wy = s * px + c * py + y;
    const double row = (max_x_ - wx) * inverse_resolution_ - 0.5 + kPaddingD;
    const double col = (max_y_ - wy) * inverse_resolution_ - 0.5 + kPaddingD;
    double f = 0.0;
    double dfdr = 0.0;
    double dfdc = 0.0;
    const bool ok = grid_.Evaluate(row, col, &f, &dfdr, &dfdc);
    // d row / d(x, y, theta) = -1/res * (1, 0, dwx/dtheta), d col = -1/res * (0, 1, dwy/dtheta).
    const double k = -scale_ * inverse_resolution_;
    const double dwx_dtheta = -s * px - c * py;
    const double dwy_dtheta = c * px - s * py;
    *residual = scale_ * f;
    *j0 = k * dfdr;
    *j1 = k * dfdc;
    *j2 = k * (dfdr * dwx_dtheta + dfdc * dwy_dtheta);
    return ok;
  }

  std::span<const Eigen::Vector2f> points_;
  BicubicGrid2D grid_;
  double scale_;
  double inverse_resolution_;
  double max_x_;
  double max_y_;
  OccupiedSpacePatchCache* cache_;
};

}  // namespace solvers::static_lm

#endif  // LIMO_SOLVERS_STATIC_LM_EDGE_OCCUPIED_SPACE_2D_H_
