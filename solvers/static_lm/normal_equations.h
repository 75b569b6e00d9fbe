#ifndef LIMO_SOLVERS_STATIC_LM_NORMAL_EQUATIONS_H_
#define LIMO_SOLVERS_STATIC_LM_NORMAL_EQUATIONS_H_

// solvers::static_lm::NormalEquations: what one pass over the residuals leaves for the
// Levenberg-Marquardt step: J^T J, J^T f and the Ceres cost 0.5 * |f|^2. The 3x3 (N x N)
// system replaces the (num_residuals + N) x N QR of Ceres' DENSE_QR: both solve the same
// damped least-squares problem.
//
// Plain value type (Eigen fixed sizes), any thread. Allocates: never.

#include <Eigen/Core>

namespace solvers::static_lm {

template <int N>
struct NormalEquations {
  Eigen::Matrix<double, N, N> jtj = Eigen::Matrix<double, N, N>::Zero();
  Eigen::Matrix<double, N, 1> jtf = Eigen::Matrix<double, N, 1>::Zero();
  double cost = 0.0;  // 0.5 * sum of squared residuals

  void SetZero() {
    jtj.setZero();
    jtf.setZero();
    cost = 0.0;
  }
};

}  // namespace solvers::static_lm

#endif  // LIMO_SOLVERS_STATIC_LM_NORMAL_EQUATIONS_H_
