#ifndef LIMO_SOLVERS_STATIC_LM_BICUBIC_GRID_2D_H_
#define LIMO_SOLVERS_STATIC_LM_BICUBIC_GRID_2D_H_

// solvers::static_lm::BicubicGrid2D: exactly what Cartographer's OccupiedSpaceCostFunction2D
// samples: ceres::BiCubicInterpolator (Keys' cubic convolution, i.e. Catmull-Rom / cubic
// Hermite with central-difference tangents) over Cartographer's padded grid adapter, where
// every sample outside the grid is kMaxCorrespondenceCost (0.9f) (reference
// cartographer_2d.md section 1.2). Coordinates are the padded ones Cartographer passes:
// row = (max_x - wx)/res - 0.5 + kPadding, col = (max_y - wy)/res - 0.5 + kPadding, with
// kPadding = INT_MAX/4; the floor and the fraction are taken from the padded value, as in
// Ceres, so the fraction carries the same rounding.
//
// The interior of the grid is read through one pointer (no per-sample bounds test); only a
// 4x4 neighbourhood that touches the border takes the per-sample path.
//
// Units: cells in, correspondence cost out (dimensionless). Does not own the grid: the
// GridView2D's array must outlive this object. Const methods, any thread.
// Allocates: never.

#include <climits>
#include <cmath>

#include "solvers/scan_match_problem.h"
#include "solvers/static_lm/jet3.h"

namespace solvers::static_lm {

class BicubicGrid2D {
 public:
  static constexpr int kPadding = INT_MAX / 4;

  explicit BicubicGrid2D(const GridView2D& grid) : grid_(grid) {}

  // Cartographer's GridArrayAdapter::GetValue at padded (row, col): row indexes j (world x),
  // col indexes i (world y).
  double GetValue(int row, int col) const {
    const long j = static_cast<long>(row) - kPadding;
    const long i = static_cast<long>(col) - kPadding;
    if (j < 0 || i < 0 || j >= grid_.num_y_cells || i >= grid_.num_x_cells) {
      return static_cast<double>(kMaxCorrespondenceCost);
    }
    return static_cast<double>(grid_.correspondence_cost[j * grid_.num_x_cells + i]);
  }

  // One Catmull-Rom segment between p1 and p2 at t in [0, 1), as ceres::CubicHermiteSpline
  // computes it (same operations in the same order).
  static void Spline(double p0, double p1, double p2, double p3, double t, double* f,
                     double* dfdt) {
    const double a = 0.5 * (-p0 + 3.0 * p1 - 3.0 * p2 + p3);
    const double b = 0.5 * (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3);
    const double c = 0.5 * (-p0 + p2);
    const double d = p1;
    *f = d + t * (c + t * (b + t * a));
    if (dfdt != nullptr) *dfdt = c + t * (2.0 * b + 3.0 * a * t);
  }

  // ceres::BiCubicInterpolator::Evaluate at padded (r, c). Returns false (and NaN in *f)
  // if r or c is not finite. Coordinates beyond the int range read as all padding.
  bool Evaluate(double r, double c, double* f, double* dfdr, double* dfdc) const {
    if (!std::isfinite(r) || !std::isfinite(c)) [[unlikely]] {
      *f = *dfdr = *dfdc = NAN;
      return false;
    }
    constexpr double kLow = static_cast<double>(INT_MIN) + 4.0;
    constexpr double kHigh = static_cast<double>(INT_MAX) - 4.0;
    if (!(r > kLow && r < kHigh && c > kLow && c < kHigh)) [[unlikely]] {
      *f = static_cast<double>(kMaxCorrespondenceCost);
      *dfdr = *dfdc = 0.0;
      return true;
    }
    const int row = static_cast<int>(std::floor(r));
    const int col = static_cast<int>(std::floor(c));
    const double u = c - col;
    const double v = r - row;
    double p[4][4];
    const long j = static_cast<long>(row) - kPadding;
    const long i = static_cast<long>(col) - kPadding;
    if (j >= 1 && i >= 1 && j + 2 < grid_.num_y_cells && i + 2 < grid_.num_x_cells) [[likely]] {
      const float* base = grid_.correspondence_cost + (j - 1) * grid_.num_x_cells + (i - 1);
      for (int k = 0; k < 4; ++k) {
        const float* line = base + k * grid_.num_x_cells;
        p[k][0] = line[0];
        p[k][1] = line[1];
        p[k][2] = line[2];
        p[k][3] = line[3];
      }
    } else {
      for (int k = 0; k < 4; ++k) {
        for (int l = 0; l < 4; ++l) p[k][l] = GetValue(row - 1 + k, col - 1 + l);
      }
    }
    double fk[4];
    double dfk[4];
    for (int k = 0; k < 4; ++k) Spline(p[k][0], p[k][1], p[k][2], p[k][3], u, &fk[k], &dfk[k]);
    Spline(fk[0], fk[1], fk[2], fk[3], v, f, dfdr);
    Spline(dfk[0], dfk[1], dfk[2], dfk[3], v, dfdc, nullptr);
    return true;
  }

  // The Jet overload of ceres::BiCubicInterpolator: f.v = df/dr * r.v + df/dc * c.v.
  Jet3 Evaluate(const Jet3& r, const Jet3& c) const {
    double f = 0.0;
    double dfdr = 0.0;
    double dfdc = 0.0;
    (void)Evaluate(r.a, c.a, &f, &dfdr, &dfdc);
    return Jet3(f, dfdr * r.v[0] + dfdc * c.v[0], dfdr * r.v[1] + dfdc * c.v[1],
                dfdr * r.v[2] + dfdc * c.v[2]);
  }

  const GridView2D& grid() const { return grid_; }

 private:
  GridView2D grid_;
};

}  // namespace solvers::static_lm

#endif  // LIMO_SOLVERS_STATIC_LM_BICUBIC_GRID_2D_H_
