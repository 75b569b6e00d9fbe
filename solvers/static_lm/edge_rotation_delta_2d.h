#ifndef LIMO_SOLVERS_STATIC_LM_EDGE_ROTATION_DELTA_2D_H_
#define LIMO_SOLVERS_STATIC_LM_EDGE_ROTATION_DELTA_2D_H_

// solvers::static_lm::EdgeRotationDelta: Cartographer's RotationDeltaCostFunctor2D as a unary
// g2o-style edge on VertexPose2D. Residual r = w * (theta - theta_0), unscaled and without
// angle wrapping; theta_0 is the initial angle (reference cartographer_2d.md section 1.3).
// Jacobian row: (0, 0, w).
//
// Units: radians in, weighted radians out. Plain value type, any thread. Allocates: never.

#include <Eigen/Core>

#include "solvers/static_lm/vertex_pose_2d.h"

namespace solvers::static_lm {

class EdgeRotationDelta {
 public:
  static constexpr int kNumResiduals = 1;

  EdgeRotationDelta(double weight, double target_angle)
      : weight_(weight), target_angle_(target_angle) {}

  void Evaluate(const VertexPose2D& vertex, double* residual,
                Eigen::Matrix<double, 1, 3>* jacobian) const {
    *residual = weight_ * (vertex.estimate()[2] - target_angle_);
    if (jacobian != nullptr) *jacobian << 0.0, 0.0, weight_;
  }

  double weight() const { return weight_; }
  double target_angle() const { return target_angle_; }

 private:
  double weight_;
  double target_angle_;
};

}  // namespace solvers::static_lm

#endif  // LIMO_SOLVERS_STATIC_LM_EDGE_ROTATION_DELTA_2D_H_
