#include "solvers/static_lm/edge_occupied_space_2d.h"

#include <climits>
#include <cmath>
#include <cstring>
#include <limits>

// The 4-lane vector types are used only inside this file (never across a non-inline call),
// so the note that their ABI differs without AVX does not apply.
#pragma GCC diagnostic ignored "-Wpsabi"

namespace solvers::static_lm {
namespace {

using V2d = double __attribute__((vector_size(16)));
using V4d = double __attribute__((vector_size(32)));
using V4f = float __attribute__((vector_size(16)));
using V4i = int __attribute__((vector_size(16)));
using V4l = long __attribute__((vector_size(32)));

// BicubicGrid2D::Spline() in every lane (the same operations in the same order).
template <typename V>
[[gnu::always_inline]] inline void SplineLanes(V p0, V p1, V p2, V p3, V t, V* f, V* dfdt) {
  const V a = 0.5 * (-p0 + 3.0 * p1 - 3.0 * p2 + p3);
  const V b = 0.5 * (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3);
  const V c = 0.5 * (-p0 + p2);
  const V d = p1;
  *f = d + t * (c + t * (b + t * a));
  *dfdt = c + t * (2.0 * b + 3.0 * a * t);
}

}  // namespace

// Per-lane accumulators: row k of J^T [J f] for k = 0..2, and f^T f in lane 3 of the last.
// Written (not added to) by AccumulateRange, so it needs no initialisation.
struct EdgeOccupiedSpace::Sums {
  V4d j0_times;  // (h00, h01, h02, g0)
  V4d j1_times;  // (-, h11, h12, g1)
  V4d j2_times;  // (-, -, h22, g2)
  V4d r_times;   // (-, -, -, sum r^2)
  bool finite;
};

// Ceres' horizontal spline coefficients of the four rows (lanes), from the 4 x 4 floats.
// Unknown samples (exactly kMaxCorrespondenceCost) read as `unknown_cost`.
[[gnu::always_inline]] inline void RowCoefficients(const float* base, long stride,
                                                   float unknown_cost, V4d* a, V4d* b, V4d* c,
                                                   V4d* d) {
  // Each row to doubles, then a 4 x 4 transpose so that lane k holds row k.
  V4f r0, r1, r2, r3;
  std::memcpy(&r0, base, sizeof(V4f));
  std::memcpy(&r1, base + stride, sizeof(V4f));
  std::memcpy(&r2, base + 2 * stride, sizeof(V4f));
  std::memcpy(&r3, base + 3 * stride, sizeof(V4f));
  r0 = BicubicGrid2D::ReadLanes(r0, unknown_cost);
  r1 = BicubicGrid2D::ReadLanes(r1, unknown_cost);
  r2 = BicubicGrid2D::ReadLanes(r2, unknown_cost);
  r3 = BicubicGrid2D::ReadLanes(r3, unknown_cost);
  const V4d d0 = __builtin_convertvector(r0, V4d);
  const V4d d1 = __builtin_convertvector(r1, V4d);
  const V4d d2 = __builtin_convertvector(r2, V4d);
  const V4d d3 = __builtin_convertvector(r3, V4d);
  const V4d t0 = __builtin_shufflevector(d0, d1, 0, 4, 2, 6);  // (r00, r10, r02, r12)
  const V4d t1 = __builtin_shufflevector(d0, d1, 1, 5, 3, 7);  // (r01, r11, r03, r13)
  const V4d t2 = __builtin_shufflevector(d2, d3, 0, 4, 2, 6);
  const V4d t3 = __builtin_shufflevector(d2, d3, 1, 5, 3, 7);
  const V4d p0 = __builtin_shufflevector(t0, t2, 0, 1, 4, 5);
  const V4d p1 = __builtin_shufflevector(t1, t3, 0, 1, 4, 5);
  const V4d p2 = __builtin_shufflevector(t0, t2, 2, 3, 6, 7);
  const V4d p3 = __builtin_shufflevector(t1, t3, 2, 3, 6, 7);
  *a = 0.5 * (-p0 + 3.0 * p1 - 3.0 * p2 + p3);
  *b = 0.5 * (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3);
  *c = 0.5 * (-p0 + p2);
  *d = p1;
}

// Where one point falls: its padded grid coordinates split into cell and fraction.
struct PointPlace {
  double px, py;      // the point, in double
  double u, v;        // fractions along the column and the row
  long j, i;          // the cell (unpadded); the 4 x 4 neighbourhood starts at (j - 1, i - 1)
  std::uint64_t key;  // the cell's two int lanes as one word (the patch cache's tag)
  bool usable;        // finite and inside the int range (else: the scalar path)
  bool interior;      // the neighbourhood lies inside the grid (else: gathered sample by sample)
};

template <bool kCached, bool kAvx2>
[[gnu::always_inline]] inline void EdgeOccupiedSpace::AccumulateRange(double c, double s, double x,
                                                                      double y, Sums* sums) const {
  const GridView2D& g = grid_.grid();
  const float* cells = g.correspondence_cost;
  const long num_x = g.num_x_cells;
  const long num_y = g.num_y_cells;
  constexpr double kLow = static_cast<double>(INT_MIN) + 4.0;
  constexpr double kHigh = static_cast<double>(INT_MAX) - 4.0;
  const double k = -scale_ * inverse_resolution_;

  // Points index and index + 1 as (xa, ya, xb, yb).
  const auto load2 = [&](std::size_t index) __attribute__((always_inline)) {
    V4f xy;
    std::memcpy(&xy, &points_[index], sizeof(V4f));
    return xy;
  };
  // place() for two points at once, lanes (row A, col A, row B, col B): the same operations
  // per lane as place(), so the same results.
  const V4d lane_c1 = {c, s, c, s};
  const V4d lane_c2 = {-s, c, -s, c};
  const V4d lane_t = {x, y, x, y};
  const V4d lane_max = {max_x_, max_y_, max_x_, max_y_};
  const V4d lane_inverse_resolution = {inverse_resolution_, inverse_resolution_,
                                       inverse_resolution_, inverse_resolution_};
  const V4i low = {1, 1, 1, 1};
  const V4i high = {static_cast<int>(num_y - 2), static_cast<int>(num_x - 2),
                    static_cast<int>(num_y - 2), static_cast<int>(num_x - 2)};
  const auto place2 = [&](const V4f& xy, PointPlace* pa, PointPlace* pb)
      __attribute__((always_inline)) {
    // xy = (xa, ya, xb, yb)
    const V4d pxy = __builtin_convertvector(xy, V4d);
    const V4d px = __builtin_shufflevector(pxy, pxy, 0, 0, 2, 2);
    const V4d py = __builtin_shufflevector(pxy, pxy, 1, 1, 3, 3);
    const V4d w = lane_c1 * px + lane_c2 * py + lane_t;
    const V4d rc = (lane_max - w) * lane_inverse_resolution - 0.5 + kPaddingD;
    const V4l in_range = (rc > kLow) & (rc < kHigh);
    const V4d safe = in_range ? rc : V4d{0.0, 0.0, 0.0, 0.0};
    V4d floor_d;
    if constexpr (kAvx2) {
      // With AVX (SSE4.1 round) the compiler makes this one instruction per lane.
      floor_d = V4d{__builtin_floor(safe[0]), __builtin_floor(safe[1]), __builtin_floor(safe[2]),
                    __builtin_floor(safe[3])};
    } else {
      // Truncate, then step down where that rounded up (negative non-integers).
      const V4d truncated_d = __builtin_convertvector(__builtin_convertvector(safe, V4i), V4d);
      const V4d one = {1.0, 1.0, 1.0, 1.0};
      floor_d = truncated_d - (safe < truncated_d ? one : V4d{0.0, 0.0, 0.0, 0.0});
    }
    const V4i floor_i = __builtin_convertvector(floor_d, V4i);  // exact: integral values
    const V4d fraction = safe - floor_d;
    const V4i cell = floor_i - BicubicGrid2D::kPadding;  // (j A, i A, j B, i B)
    const V4i inside = (cell >= low) & (cell < high);
    pa->px = pxy[0];
    pa->py = pxy[1];
    pb->px = pxy[2];
    pb->py = pxy[3];
    pa->v = fraction[0];
    pa->u = fraction[1];
    pb->v = fraction[2];
    pb->u = fraction[3];
    pa->j = cell[0];
    pa->i = cell[1];
    pb->j = cell[2];
    pb->i = cell[3];
    using V2u = std::uint64_t __attribute__((vector_size(16)));
    const V2u keys = (V2u)cell;  // lanes (j A, i A), (j B, i B)
    pa->key = keys[0];
    pb->key = keys[1];
    // Lanes are 0 or all ones: bitwise and, no branches.
    pa->usable = (in_range[0] & in_range[1]) != 0;
    pb->usable = (in_range[2] & in_range[3]) != 0;
    pa->interior = (inside[0] & inside[1]) != 0;
    pb->interior = (inside[2] & inside[3]) != 0;
  };
  // Ceres' coefficients from the grid, or from the samples one by one (padding outside).
  const auto coefficients = [&](const PointPlace& p, V4d* a, V4d* b, V4d* cc, V4d* d)
      __attribute__((always_inline)) {
    if (p.interior) [[likely]] {
      RowCoefficients(cells + (p.j - 1) * num_x + (p.i - 1), num_x, g.unknown_cost, a, b, cc, d);
    } else {
      float samples[16];
      const int row0 = static_cast<int>(p.j + BicubicGrid2D::kPadding) - 1;
      const int col0 = static_cast<int>(p.i + BicubicGrid2D::kPadding) - 1;
      for (int kr = 0; kr < 4; ++kr) {
        for (int kc = 0; kc < 4; ++kc) {
          samples[kr * 4 + kc] = static_cast<float>(grid_.GetValue(row0 + kr, col0 + kc));
        }
      }
      // GetValue has read unknown samples as unknown_cost already.
      RowCoefficients(samples, 4, kMaxCorrespondenceCost, a, b, cc, d);
    }
  };
  // The four horizontal splines at u: values and derivatives, one row per lane.
  const auto horizontal = [&](std::size_t index, const PointPlace& p, V4d* f_rows, V4d* df_rows)
      __attribute__((always_inline)) {
    V4d a, b, cc, d;
    if constexpr (kCached) {
      OccupiedSpacePatchCache::Entry& entry = cache_->entries[index];
      if (entry.key == p.key) {
        std::memcpy(&a, entry.coefficients, sizeof(V4d));
        std::memcpy(&b, entry.coefficients + 4, sizeof(V4d));
        std::memcpy(&cc, entry.coefficients + 8, sizeof(V4d));
        std::memcpy(&d, entry.coefficients + 12, sizeof(V4d));
      } else {
        coefficients(p, &a, &b, &cc, &d);
        std::memcpy(entry.coefficients, &a, sizeof(V4d));
        std::memcpy(entry.coefficients + 4, &b, sizeof(V4d));
        std::memcpy(entry.coefficients + 8, &cc, sizeof(V4d));
        std::memcpy(entry.coefficients + 12, &d, sizeof(V4d));
        entry.key = p.key;
      }
    } else {
      (void)index;
      coefficients(p, &a, &b, &cc, &d);
    }
    // Ceres' Horner forms.
    const V4d uu = {p.u, p.u, p.u, p.u};
    *f_rows = d + uu * (cc + uu * (b + uu * a));
    *df_rows = cc + uu * (2.0 * b + 3.0 * a * uu);
  };
  const auto jacobian = [&](const PointPlace& p, double f, double dfdr, double dfdc, V4d* jr)
      __attribute__((always_inline)) {
    const double dwx_dtheta = -s * p.px - c * p.py;
    const double dwy_dtheta = c * p.px - s * p.py;
    *jr = V4d{k * dfdr, k * dfdc, k * (dfdr * dwx_dtheta + dfdc * dwy_dtheta), scale_ * f};
  };
  // jacobian() for the two points of a pair, lanes of pxy = (xa, ya, xb, yb), value =
  // (f A, dfdc A, f B, dfdc B), derivative = (dfdr A, -, dfdr B, -): the same operations per
  // lane, so the same results.
  const V4d lane_minus_s_c = {-s, c, -s, c};
  const V4d lane_c_s = {c, s, c, s};
  const V4d lane_k = {k, k, k, scale_};
  const auto jacobian2 =
      [ lane_minus_s_c, lane_c_s, lane_k ](const V4d& pxy, const V4d& value, const V4d& derivative,
                                           V4d* jra, V4d* jrb) __attribute__((always_inline)) {
    const V4d px = __builtin_shufflevector(pxy, pxy, 0, 0, 2, 2);
    const V4d py = __builtin_shufflevector(pxy, pxy, 1, 1, 3, 3);
    const V4d dw = lane_minus_s_c * px - lane_c_s * py;  // (dwx/dtheta, dwy/dtheta) of A, B
    const V4d grad = __builtin_shufflevector(derivative, value, 0, 5, 2, 7);
    const V4d product = grad * dw;
    *jra = lane_k * V4d{grad[0], grad[1], product[0] + product[1], value[0]};
    *jrb = lane_k * V4d{grad[2], grad[3], product[2] + product[3], value[2]};
  };
  // One point alone: the vertical spline of values (lane 0) and horizontal derivatives
  // (lane 1) at v, or the scalar path for non-finite or huge coordinates.
  bool finite = true;
  const auto single = [&](std::size_t index, const PointPlace& p, V4d* jr)
      __attribute__((always_inline)) {
    if (p.usable) [[likely]] {
      V4d f_rows, df_rows;
      horizontal(index, p, &f_rows, &df_rows);
      const V2d vv = {p.v, p.v};
      V2d value, derivative;
      SplineLanes(V2d(__builtin_shufflevector(f_rows, df_rows, 0, 4)),
                  V2d(__builtin_shufflevector(f_rows, df_rows, 1, 5)),
                  V2d(__builtin_shufflevector(f_rows, df_rows, 2, 6)),
                  V2d(__builtin_shufflevector(f_rows, df_rows, 3, 7)), vv, &value, &derivative);
      jacobian(p, value[0], derivative[0], value[1], jr);
      return;
    }
    double r, j0, j1, j2;
    finite &= Linearize(points_[index], c, s, x, y, &r, &j0, &j1, &j2);
    *jr = V4d{j0, j1, j2, r};
  };

  V4d j0_times = {0.0, 0.0, 0.0, 0.0};
  V4d j1_times = {0.0, 0.0, 0.0, 0.0};
  V4d j2_times = {0.0, 0.0, 0.0, 0.0};
  V4d r_times = {0.0, 0.0, 0.0, 0.0};
  const auto add = [&](const V4d& jr) __attribute__((always_inline)) {
    j0_times += jr[0] * jr;
    j1_times += jr[1] * jr;
    j2_times += jr[2] * jr;
    r_times += jr[3] * jr;
  };
  const std::size_t n = points_.size();
  std::size_t index = 0;
  // Two points at a time: their vertical splines share one 4-lane spline (value and
  // horizontal derivative of point A, then of point B). The sums still take the points in
  // order, so the result equals the one-at-a-time path bit for bit.
  if constexpr (kCached) {
    // Two passes, so that each has short, independent iterations: first place the pairs and
    // run their horizontal splines, then their vertical splines, Jacobians and sums.
    const std::size_t pairs = n / 2;
    for (std::size_t k = 0; k < pairs; ++k) {
      const std::size_t first = 2 * k;
      OccupiedSpacePatchCache::Stage& stage = cache_->stages[k];
      PointPlace pa, pb;
      place2(load2(first), &pa, &pb);
      if (pa.usable && pb.usable) [[likely]] {
        V4d fa, dfa, fb, dfb;
        horizontal(first, pa, &fa, &dfa);
        horizontal(first + 1, pb, &fb, &dfb);
        const V4d t0 = __builtin_shufflevector(fa, dfa, 0, 4, 2, 6);
        const V4d t1 = __builtin_shufflevector(fa, dfa, 1, 5, 3, 7);
        const V4d t2 = __builtin_shufflevector(fb, dfb, 0, 4, 2, 6);
        const V4d t3 = __builtin_shufflevector(fb, dfb, 1, 5, 3, 7);
        const V4d q0 = __builtin_shufflevector(t0, t2, 0, 1, 4, 5);
        const V4d q1 = __builtin_shufflevector(t1, t3, 0, 1, 4, 5);
        const V4d q2 = __builtin_shufflevector(t0, t2, 2, 3, 6, 7);
        const V4d q3 = __builtin_shufflevector(t1, t3, 2, 3, 6, 7);
        const V4d vv = {pa.v, pa.v, pb.v, pb.v};
        std::memcpy(stage.lanes, &q0, sizeof(V4d));
        std::memcpy(stage.lanes + 4, &q1, sizeof(V4d));
        std::memcpy(stage.lanes + 8, &q2, sizeof(V4d));
        std::memcpy(stage.lanes + 12, &q3, sizeof(V4d));
        std::memcpy(stage.lanes + 16, &vv, sizeof(V4d));
        stage.direct = false;
      } else {
        V4d jr;
        single(first, pa, &jr);
        std::memcpy(stage.lanes, &jr, sizeof(V4d));
        single(first + 1, pb, &jr);
        std::memcpy(stage.lanes + 4, &jr, sizeof(V4d));
        stage.direct = true;
      }
    }
    for (std::size_t k = 0; k < pairs; ++k) {
      const OccupiedSpacePatchCache::Stage& stage = cache_->stages[k];
      V4d jr;
      if (!stage.direct) [[likely]] {
        V4d q0, q1, q2, q3, vv;
        std::memcpy(&q0, stage.lanes, sizeof(V4d));
        std::memcpy(&q1, stage.lanes + 4, sizeof(V4d));
        std::memcpy(&q2, stage.lanes + 8, sizeof(V4d));
        std::memcpy(&q3, stage.lanes + 12, sizeof(V4d));
        std::memcpy(&vv, stage.lanes + 16, sizeof(V4d));
        V4d value, derivative;
        SplineLanes(q0, q1, q2, q3, vv, &value, &derivative);
        V4d jrb;
        jacobian2(__builtin_convertvector(load2(2 * k), V4d), value, derivative, &jr, &jrb);
        add(jr);
        add(jrb);
      } else {
        std::memcpy(&jr, stage.lanes, sizeof(V4d));
        add(jr);
        std::memcpy(&jr, stage.lanes + 4, sizeof(V4d));
        add(jr);
      }
    }
    index = 2 * pairs;
  } else {
    for (; index + 1 < n; index += 2) {
      PointPlace pa, pb;
      place2(load2(index), &pa, &pb);
      if (pa.usable && pb.usable) [[likely]] {
        V4d fa, dfa, fb, dfb;
        horizontal(index, pa, &fa, &dfa);
        horizontal(index + 1, pb, &fb, &dfb);
        // The 4 x 4 transpose to q_k = (fa_k, dfa_k, fb_k, dfb_k).
        const V4d t0 = __builtin_shufflevector(fa, dfa, 0, 4, 2, 6);
        const V4d t1 = __builtin_shufflevector(fa, dfa, 1, 5, 3, 7);
        const V4d t2 = __builtin_shufflevector(fb, dfb, 0, 4, 2, 6);
        const V4d t3 = __builtin_shufflevector(fb, dfb, 1, 5, 3, 7);
        const V4d q0 = __builtin_shufflevector(t0, t2, 0, 1, 4, 5);
        const V4d q1 = __builtin_shufflevector(t1, t3, 0, 1, 4, 5);
        const V4d q2 = __builtin_shufflevector(t0, t2, 2, 3, 6, 7);
        const V4d q3 = __builtin_shufflevector(t1, t3, 2, 3, 6, 7);
        const V4d vv = {pa.v, pa.v, pb.v, pb.v};
        V4d value, derivative;
        SplineLanes(q0, q1, q2, q3, vv, &value, &derivative);
        V4d jr, jrb;
        jacobian2(__builtin_convertvector(load2(index), V4d), value, derivative, &jr, &jrb);
        add(jr);
        add(jrb);
      } else {
        V4d jr;
        single(index, pa, &jr);
        add(jr);
        single(index + 1, pb, &jr);
        add(jr);
      }
    }
  }
  if (index < n) {
    // The last point of an odd cloud in both halves of the pair path (computed once): the
    // same lanes as a pair, so no scalar placement.
    const Eigen::Vector2f& point = points_[index];
    const V4f xy = {point.x(), point.y(), point.x(), point.y()};
    PointPlace pa, pb;
    place2(xy, &pa, &pb);
    V4d jr;
    if (pa.usable) [[likely]] {
      V4d fa, dfa;
      horizontal(index, pa, &fa, &dfa);
      const V4d t0 = __builtin_shufflevector(fa, dfa, 0, 4, 2, 6);
      const V4d t1 = __builtin_shufflevector(fa, dfa, 1, 5, 3, 7);
      const V4d q0 = __builtin_shufflevector(t0, t0, 0, 1, 4, 5);
      const V4d q1 = __builtin_shufflevector(t1, t1, 0, 1, 4, 5);
      const V4d q2 = __builtin_shufflevector(t0, t0, 2, 3, 6, 7);
      const V4d q3 = __builtin_shufflevector(t1, t1, 2, 3, 6, 7);
      const V4d vv = {pa.v, pa.v, pa.v, pa.v};
      V4d value, derivative;
      SplineLanes(q0, q1, q2, q3, vv, &value, &derivative);
      V4d twin;  // the same row again
      jacobian2(__builtin_convertvector(xy, V4d), value, derivative, &jr, &twin);
    } else {
      single(index, pa, &jr);
    }
    add(jr);
  }
  sums->j0_times = j0_times;
  sums->j1_times = j1_times;
  sums->j2_times = j2_times;
  sums->r_times = r_times;
  sums->finite = finite;
}

void EdgeOccupiedSpace::AccumulateDefault(double c, double s, double x, double y,
                                          Sums* sums) const {
  if (cache_ != nullptr) {
    AccumulateRange<true, false>(c, s, x, y, sums);
  } else {
    AccumulateRange<false, false>(c, s, x, y, sums);
  }
}

#if defined(__x86_64__) && defined(__GNUC__)
__attribute__((target("avx2"))) void EdgeOccupiedSpace::AccumulateAvx2(double c, double s, double x,
                                                                       double y, Sums* sums) const {
  if (cache_ != nullptr) {
    AccumulateRange<true, true>(c, s, x, y, sums);
  } else {
    AccumulateRange<false, true>(c, s, x, y, sums);
  }
}
namespace {
bool CpuHasAvx2() {
  static const bool has_avx2 = __builtin_cpu_supports("avx2");
  return has_avx2;
}
}  // namespace
#else
void EdgeOccupiedSpace::AccumulateAvx2(double c, double s, double x, double y, Sums* sums) const {
  AccumulateDefault(c, s, x, y, sums);
}
namespace {
bool CpuHasAvx2() { return false; }
}  // namespace
#endif

bool EdgeOccupiedSpace::Accumulate(const VertexPose2D& vertex, NormalEquations<3>* out) const {
  const Eigen::Vector3d& x = vertex.estimate();
  return AccumulateRotated(x, std::cos(x[2]), std::sin(x[2]), out);
}

bool EdgeOccupiedSpace::AccumulateRotated(const Eigen::Vector3d& x, double c, double s,
                                          NormalEquations<3>* out) const {
  Sums sums;
  if (CpuHasAvx2()) {
    AccumulateAvx2(c, s, x[0], x[1], &sums);
  } else {
    AccumulateDefault(c, s, x[0], x[1], &sums);
  }
  const double h00 = sums.j0_times[0], h01 = sums.j0_times[1], h02 = sums.j0_times[2];
  const double h11 = sums.j1_times[1], h12 = sums.j1_times[2], h22 = sums.j2_times[2];
  const double g0 = sums.j0_times[3], g1 = sums.j1_times[3], g2 = sums.j2_times[3];
  const double sum_sq = sums.r_times[3];
  // NaN propagates through the sums: one test at the end instead of one per point (the
  // tests are independent, no chain of additions).
  const auto bounded = [](double v) { return std::abs(v) <= std::numeric_limits<double>::max(); };
  const bool finite = bounded(h00) & bounded(h01) & bounded(h02) & bounded(h11) & bounded(h12) &
                      bounded(h22) & bounded(g0) & bounded(g1) & bounded(g2) & bounded(sum_sq);
  if (!sums.finite || !finite) return false;
  out->jtj(0, 0) += h00;
  out->jtj(0, 1) += h01;
  out->jtj(0, 2) += h02;
  out->jtj(1, 1) += h11;
  out->jtj(1, 2) += h12;
  out->jtj(2, 2) += h22;
  out->jtj(1, 0) = out->jtj(0, 1);
  out->jtj(2, 0) = out->jtj(0, 2);
  out->jtj(2, 1) = out->jtj(1, 2);
  out->jtf += Eigen::Vector3d(g0, g1, g2);
  out->cost += 0.5 * sum_sq;
  return true;
}

bool EdgeOccupiedSpace::AccumulateScalar(const VertexPose2D& vertex,
                                         NormalEquations<3>* out) const {
  const Eigen::Vector3d& x = vertex.estimate();
  const double c = std::cos(x[2]);
  const double s = std::sin(x[2]);
  double h00 = 0.0, h01 = 0.0, h02 = 0.0, h11 = 0.0, h12 = 0.0, h22 = 0.0;
  double g0 = 0.0, g1 = 0.0, g2 = 0.0, sum_sq = 0.0;
  bool finite = true;
  for (const Eigen::Vector2f& point : points_) {
    double r = 0.0, j0 = 0.0, j1 = 0.0, j2 = 0.0;
    finite &= Linearize(point, c, s, x[0], x[1], &r, &j0, &j1, &j2);
    sum_sq += r * r;
    h00 += j0 * j0;
    h01 += j0 * j1;
    h02 += j0 * j2;
    h11 += j1 * j1;
    h12 += j1 * j2;
    h22 += j2 * j2;
    g0 += j0 * r;
    g1 += j1 * r;
    g2 += j2 * r;
  }
  if (!finite || !std::isfinite(sum_sq + h00 + h11 + h22 + g0 + g1 + g2 + h01 + h02 + h12)) {
    return false;
  }
  Eigen::Matrix3d jtj;
  jtj << h00, h01, h02, h01, h11, h12, h02, h12, h22;
  out->jtj += jtj;
  out->jtf += Eigen::Vector3d(g0, g1, g2);
  out->cost += 0.5 * sum_sq;
  return true;
}

}  // namespace solvers::static_lm
