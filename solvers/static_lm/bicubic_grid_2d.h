#ifndef LIMO_SOLVERS_STATIC_LM_BICUBIC_GRID_2D_H_
#define LIMO_SOLVERS_STATIC_LM_BICUBIC_GRID_2D_H_

// solvers::static_lm::BicubicGrid2D: exactly what Cartographer's OccupiedSpaceCostFunction2D
// samples: ceres::BiCubicInterpolator (Keys' cubic convolution, i.e. Catmull-Rom / cubic
// Hermite with central-difference tangents) over Cartographer's padded grid adapter, where
// every sample outside the grid is kMaxCorrespondenceCost (0.9f) (reference
// cartographer_2d.md section 1.2). Unknown cells and the outside are read as the view's
// unknown_cost (ReadCorrespondenceCost; Cartographer's 0.9 unless the caller set it). Coordinates
// are the padded ones Cartographer passes: row = (max_x - wx)/res - 0.5 + kPadding, col = (max_y -
// wy)/res - 0.5 + kPadding, with kPadding = INT_MAX/4; the floor and the fraction are taken from
// the padded value, as in Ceres, so the fraction carries the same rounding.
//
// The interior of the grid is read through one pointer (no per-sample bounds test); only a
// 4x4 neighbourhood that touches the border takes the per-sample path.
//
// Units: cells in, correspondence cost out (dimensionless). Does not own the grid: the
// GridView2D's array must outlive this object. Const methods, any thread.
// Allocates: never.

#include <climits>
#include <cmath>
#include <cstring>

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
      return static_cast<double>(grid_.unknown_cost);
    }
    return static_cast<double>(ReadCorrespondenceCost(
        grid_.correspondence_cost[j * grid_.num_x_cells + i], grid_.unknown_cost));
  }

  // ReadCorrespondenceCost in every lane of four floats.
  template <typename V4>
  static V4 ReadLanes(V4 values, float unknown_cost) {
    const V4 unknown = {unknown_cost, unknown_cost, unknown_cost, unknown_cost};
    return values == kMaxCorrespondenceCost ? unknown : values;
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
    constexpr double kLow = static_cast<double>(INT_MIN) + 4.0;
    constexpr double kHigh = static_cast<double>(INT_MAX) - 4.0;
    // False for NaN too: one test on the hot path.
    if (!(r > kLow && r < kHigh && c > kLow && c < kHigh)) [[unlikely]] {
      if (!std::isfinite(r) || !std::isfinite(c)) {
        *f = *dfdr = *dfdc = NAN;
        return false;
      }
      *f = static_cast<double>(grid_.unknown_cost);
      *dfdr = *dfdc = 0.0;
      return true;
    }
    const int row = Floor(r);
    const int col = Floor(c);
    const double u = c - col;
    const double v = r - row;
    const long j = static_cast<long>(row) - kPadding;
    const long i = static_cast<long>(col) - kPadding;
    // The 4 x 4 neighbourhood as four rows of four floats.
    V4f line[4];
    if (j >= 1 && i >= 1 && j + 2 < grid_.num_y_cells && i + 2 < grid_.num_x_cells) [[likely]] {
      const float* base = grid_.correspondence_cost + (j - 1) * grid_.num_x_cells + (i - 1);
      for (int k = 0; k < 4; ++k) {
        std::memcpy(&line[k], base + k * grid_.num_x_cells, sizeof(V4f));
        line[k] = ReadLanes(line[k], grid_.unknown_cost);
      }
    } else {
      for (int k = 0; k < 4; ++k) {
        for (int l = 0; l < 4; ++l) line[k][l] = GetFloat(row - 1 + k, col - 1 + l);
      }
    }
    // Ceres' order of operations, two splines at a time (one per SIMD lane, so every lane
    // computes exactly what the scalar code computes): the four horizontal splines as the
    // row pairs (0, 1) and (2, 3), then the vertical spline of the values and of the
    // horizontal derivatives together.
    const V2d uu = {u, u};
    V2d f01, df01, f23, df23;
    Spline2(line[0], line[1], uu, &f01, &df01);
    Spline2(line[2], line[3], uu, &f23, &df23);
    const V2d q0 = {f01[0], df01[0]};
    const V2d q1 = {f01[1], df01[1]};
    const V2d q2 = {f23[0], df23[0]};
    const V2d q3 = {f23[1], df23[1]};
    const V2d vv = {v, v};
    V2d value, derivative;
    SplineLanes(q0, q1, q2, q3, vv, &value, &derivative);
    *f = value[0];
    *dfdc = value[1];
    *dfdr = derivative[0];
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

  // std::floor for a value inside the int range, without a libm call on baseline x86-64
  // (no SSE4.1 roundsd): truncate, then step down for negative non-integers.
  static int Floor(double value) {
    const int truncated = static_cast<int>(value);
    return truncated - (value < static_cast<double>(truncated) ? 1 : 0);
  }

 private:
  using V2d = double __attribute__((vector_size(16)));
  using V4f = float __attribute__((vector_size(16)));

  float GetFloat(int row, int col) const {
    const long j = static_cast<long>(row) - kPadding;
    const long i = static_cast<long>(col) - kPadding;
    if (j < 0 || i < 0 || j >= grid_.num_y_cells || i >= grid_.num_x_cells) {
      return grid_.unknown_cost;
    }
    return ReadCorrespondenceCost(grid_.correspondence_cost[j * grid_.num_x_cells + i],
                                  grid_.unknown_cost);
  }

  // Spline() in each lane.
  static void SplineLanes(V2d p0, V2d p1, V2d p2, V2d p3, V2d t, V2d* f, V2d* dfdt) {
    const V2d a = 0.5 * (-p0 + 3.0 * p1 - 3.0 * p2 + p3);
    const V2d b = 0.5 * (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3);
    const V2d c = 0.5 * (-p0 + p2);
    const V2d d = p1;
    *f = d + t * (c + t * (b + t * a));
    *dfdt = c + t * (2.0 * b + 3.0 * a * t);
  }

  // The horizontal splines of two grid rows (lanes: row A, row B), from their floats.
  static void Spline2(V4f row_a, V4f row_b, V2d t, V2d* f, V2d* dfdt) {
    using V2f = float __attribute__((vector_size(8)));
    const V4f lo = __builtin_shufflevector(row_a, row_b, 0, 4, 1, 5);
    const V4f hi = __builtin_shufflevector(row_a, row_b, 2, 6, 3, 7);
    const V2d p0 = __builtin_convertvector(V2f(__builtin_shufflevector(lo, lo, 0, 1)), V2d);
    const V2d p1 = __builtin_convertvector(V2f(__builtin_shufflevector(lo, lo, 2, 3)), V2d);
    const V2d p2 = __builtin_convertvector(V2f(__builtin_shufflevector(hi, hi, 0, 1)), V2d);
    const V2d p3 = __builtin_convertvector(V2f(__builtin_shufflevector(hi, hi, 2, 3)), V2d);
    SplineLanes(p0, p1, p2, p3, t, f, dfdt);
  }

  GridView2D grid_;
};

}  // namespace solvers::static_lm

#endif  // LIMO_SOLVERS_STATIC_LM_BICUBIC_GRID_2D_H_
