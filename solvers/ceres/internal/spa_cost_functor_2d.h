#ifndef LIMO_SOLVERS_CERES_INTERNAL_SPA_COST_FUNCTOR_2D_H_
#define LIMO_SOLVERS_CERES_INTERNAL_SPA_COST_FUNCTOR_2D_H_

// solvers::ceres_internal::SpaCostFunctor2D: Cartographer's templated SPA cost (the one its
// CreateAutoDiffSpaCostFunction wraps; reference cartographer_2d.md section 5.5) for
// ceres::AutoDiffCostFunction<SpaCostFunctor2D, 3, 3, 3>: residual (w_t S e_xy,
// w_r e_theta) with e in the start pose's frame, S the constraint's shape (ours; the identity
// is Cartographer's) and e_theta normalised to [-pi, pi] by
// repeated +-2 pi (beyond 16 pi the bulk is removed first, as in the SPA solver, so no
// input makes the loop long).
//
// Units: metres, radians. Holds a copy of the constraint. Allocates: never.

#include <ceres/jet.h>

#include <cmath>
#include <numbers>

#include "solvers/pose_graph/sparse_pose_adjustment_2d.h"

namespace solvers::ceres_internal {

inline double ScalarPart(double v) { return v; }
template <typename T, int N>
double ScalarPart(const ceres::Jet<T, N>& v) {
  return v.a;
}

template <typename T>
T NormalizeAngleDifferenceT(T difference) {
  constexpr double kPi = std::numbers::pi;
  const double a = ScalarPart(difference);
  if (std::abs(a) > 16.0 * kPi) difference -= a - std::remainder(a, 2.0 * kPi);
  while (difference > kPi) difference -= 2.0 * kPi;
  while (difference < -kPi) difference += 2.0 * kPi;
  return difference;
}

class SpaCostFunctor2D {
 public:
  explicit SpaCostFunctor2D(const pose_graph::Constraint2D& constraint) : constraint_(constraint) {}

  template <typename T>
  bool operator()(const T* const start, const T* const end, T* residual) const {
    using std::cos;
    using std::sin;
    const T cos_theta = cos(start[2]);
    const T sin_theta = sin(start[2]);
    const T dx = end[0] - start[0];
    const T dy = end[1] - start[1];
    const T hx = cos_theta * dx + sin_theta * dy;
    const T hy = -sin_theta * dx + cos_theta * dy;
    const T h_theta = end[2] - start[2];
    const T ex = constraint_.relative.x - hx;
    const T ey = constraint_.relative.y - hy;
    const double w = constraint_.translation_weight;
    residual[0] = w * (constraint_.shape_xx * ex + constraint_.shape_xy * ey);
    residual[1] = w * (constraint_.shape_xy * ex + constraint_.shape_yy * ey);
    residual[2] = constraint_.rotation_weight *
                  NormalizeAngleDifferenceT(T(constraint_.relative.theta) - h_theta);
    return true;
  }

 private:
  const pose_graph::Constraint2D constraint_;
};

}  // namespace solvers::ceres_internal

#endif  // LIMO_SOLVERS_CERES_INTERNAL_SPA_COST_FUNCTOR_2D_H_
