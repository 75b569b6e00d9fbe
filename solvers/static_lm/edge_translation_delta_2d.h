#ifndef LIMO_SOLVERS_STATIC_LM_EDGE_TRANSLATION_DELTA_2D_H_
#define LIMO_SOLVERS_STATIC_LM_EDGE_TRANSLATION_DELTA_2D_H_

// solvers::static_lm::EdgeTranslationDelta: Cartographer's TranslationDeltaCostFunctor2D as a
// unary g2o-style edge on VertexPose2D. Residuals r = w * (x - t_x), w * (y - t_y), unscaled
// (reference cartographer_2d.md section 1.3). Jacobian rows: (w, 0, 0) and (0, w, 0).
//
// Units: metres in, weighted metres out. Plain value type, any thread. Allocates: never.

#include <Eigen/Core>

#include "solvers/static_lm/vertex_pose_2d.h"

namespace solvers::static_lm {

class EdgeTranslationDelta {
 public:
  static constexpr int kNumResiduals = 2;

  EdgeTranslationDelta(double weight, const Eigen::Vector2d& target)
      : weight_(weight), target_(target) {}

  // Residuals and (if jacobian is not null) the 2x3 Jacobian at the vertex.
  void Evaluate(const VertexPose2D& vertex, Eigen::Vector2d* residuals,
                Eigen::Matrix<double, 2, 3>* jacobian) const {
    const Eigen::Vector3d& x = vertex.estimate();
    (*residuals)[0] = weight_ * (x[0] - target_[0]);
    (*residuals)[1] = weight_ * (x[1] - target_[1]);
    if (jacobian != nullptr) {
      *jacobian << weight_, 0.0, 0.0, 0.0, weight_, 0.0;
    }
  }

  double weight() const { return weight_; }
  const Eigen::Vector2d& target() const { return target_; }

 private:
  double weight_;
  Eigen::Vector2d target_;
};

}  // namespace solvers::static_lm

#endif  // LIMO_SOLVERS_STATIC_LM_EDGE_TRANSLATION_DELTA_2D_H_
