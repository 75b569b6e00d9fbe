#ifndef LIMO_SOLVERS_STATIC_LM_VERTEX_POSE_2D_H_
#define LIMO_SOLVERS_STATIC_LM_VERTEX_POSE_2D_H_

// solvers::static_lm::VertexPose2D: the one vertex of the scan-matching graph, in g2o's
// vocabulary (g2o::VertexSE2 without a manifold): the pose (x, y, theta) of the scan in the
// grid's frame. Cartographer's parameter block has no local parameterisation, so the update
// is plain addition and theta is never wrapped (reference cartographer_2d.md section 1.1).
//
// Units: metres, radians. Plain value type, any thread. Allocates: never.

#include <Eigen/Core>

#include "solvers/scan_match_problem.h"

namespace solvers::static_lm {

class VertexPose2D {
 public:
  VertexPose2D() = default;
  explicit VertexPose2D(const Pose2D& pose) : estimate_(pose.x, pose.y, pose.theta) {}
  explicit VertexPose2D(const Eigen::Vector3d& estimate) : estimate_(estimate) {}

  // g2o's oplusImpl: x <- x + delta (Euclidean, as Cartographer's parameter block).
  void Oplus(const Eigen::Vector3d& delta) { estimate_ += delta; }

  const Eigen::Vector3d& estimate() const { return estimate_; }
  void set_estimate(const Eigen::Vector3d& estimate) { estimate_ = estimate; }
  Pose2D pose() const { return Pose2D{estimate_.x(), estimate_.y(), estimate_.z()}; }

 private:
  Eigen::Vector3d estimate_ = Eigen::Vector3d::Zero();
};

}  // namespace solvers::static_lm

#endif  // LIMO_SOLVERS_STATIC_LM_VERTEX_POSE_2D_H_
