#ifndef LIMO_SOLVERS_CERES_INTERNAL_SCAN_MATCH_COST_FUNCTORS_2D_H_
#define LIMO_SOLVERS_CERES_INTERNAL_SCAN_MATCH_COST_FUNCTORS_2D_H_

// The residuals of Cartographer's CeresScanMatcher2D as Ceres autodiff functors (reference
// cartographer_2d.md sections 1.2 and 1.3), each templated on the scalar (double or
// ceres::Jet) and taking the pose block [x, y, theta]:
//
// - OccupiedSpaceCostFunctor2D: N residuals, s * bicubic(correspondence cost) at each
//   transformed point, s = occupied_space_weight / sqrt(N).
// - TranslationDeltaCostFunctor2D: 2 residuals, w_t * (x - t_x), w_t * (y - t_y).
// - RotationDeltaCostFunctor2D: 1 residual, w_r * (theta - theta_0).
// - AllScanMatchResidualsFunctor2D: the N + 3 residuals above in that order, as one functor
//   (for ceres::TinySolver, which takes a single function).
//
// Units: metres, radians; residuals are dimensionless. Owns nothing: points and grid belong
// to the caller and must outlive the functor. Threads: const. Allocates: never.

#include <ceres/cubic_interpolation.h>
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <span>

#include "solvers/ceres/internal/padded_grid_adapter_2d.h"
#include "solvers/scan_match_problem.h"

namespace solvers::ceres_internal {

class OccupiedSpaceCostFunctor2D {
 public:
  OccupiedSpaceCostFunctor2D(const double scaling_factor,
                             const std::span<const Eigen::Vector2f> points, const GridView2D& grid)
      : scaling_factor_(scaling_factor), points_(points), grid_(grid) {}

  template <typename T>
  bool operator()(const T* const pose, T* residual) const {
    if (grid_.unknown_cost == kMaxCorrespondenceCost) return Evaluate<false>(pose, residual);
    return Evaluate<true>(pose, residual);
  }

 private:
  template <bool kReadsUnknown, typename T>
  bool Evaluate(const T* const pose, T* residual) const {
    const Eigen::Matrix<T, 2, 1> translation(pose[0], pose[1]);
    const Eigen::Rotation2D<T> rotation(pose[2]);
    const Eigen::Matrix<T, 2, 2> rotation_matrix = rotation.toRotationMatrix();
    Eigen::Matrix<T, 3, 3> transform;
    transform << rotation_matrix, translation, T(0.), T(0.), T(1.);

    const PaddedGridAdapter2D<kReadsUnknown> adapter(grid_);
    const ceres::BiCubicInterpolator<PaddedGridAdapter2D<kReadsUnknown>> interpolator(adapter);
    const double padding = static_cast<double>(kGridPadding);
    for (std::size_t i = 0; i < points_.size(); ++i) {
      const Eigen::Matrix<T, 3, 1> point(T(points_[i].x()), T(points_[i].y()), T(1.));
      const Eigen::Matrix<T, 3, 1> world = transform * point;
      interpolator.Evaluate((grid_.max_x - world[0]) / grid_.resolution - 0.5 + padding,
                            (grid_.max_y - world[1]) / grid_.resolution - 0.5 + padding,
                            &residual[i]);
      residual[i] = scaling_factor_ * residual[i];
    }
    return true;
  }

  const double scaling_factor_;
  const std::span<const Eigen::Vector2f> points_;
  const GridView2D& grid_;
};

class TranslationDeltaCostFunctor2D {
 public:
  TranslationDeltaCostFunctor2D(const double scaling_factor, const Eigen::Vector2d& target)
      : scaling_factor_(scaling_factor), x_(target.x()), y_(target.y()) {}

  template <typename T>
  bool operator()(const T* const pose, T* residual) const {
    residual[0] = scaling_factor_ * (pose[0] - x_);
    residual[1] = scaling_factor_ * (pose[1] - y_);
    return true;
  }

 private:
  const double scaling_factor_;
  const double x_;
  const double y_;
};

class RotationDeltaCostFunctor2D {
 public:
  RotationDeltaCostFunctor2D(const double scaling_factor, const double target_angle)
      : scaling_factor_(scaling_factor), angle_(target_angle) {}

  template <typename T>
  bool operator()(const T* const pose, T* residual) const {
    residual[0] = scaling_factor_ * (pose[2] - angle_);
    return true;
  }

 private:
  const double scaling_factor_;
  const double angle_;
};

// The whole problem as one residual vector of size NumResiduals() = N + 3.
class AllScanMatchResidualsFunctor2D {
 public:
  explicit AllScanMatchResidualsFunctor2D(const ScanMatchProblem& problem)
      : num_points_(static_cast<int>(problem.points.size())),
        occupied_(problem.weights.occupied_space_weight /
                      std::sqrt(static_cast<double>(problem.points.size())),
                  problem.points, problem.grid),
        translation_(problem.weights.translation_weight, problem.target_translation),
        rotation_(problem.weights.rotation_weight, problem.initial_pose.theta) {}

  int NumResiduals() const { return num_points_ + 3; }

  template <typename T>
  bool operator()(const T* const pose, T* residual) const {
    return occupied_(pose, residual) && translation_(pose, residual + num_points_) &&
           rotation_(pose, residual + num_points_ + 2);
  }

 private:
  const int num_points_;
  const OccupiedSpaceCostFunctor2D occupied_;
  const TranslationDeltaCostFunctor2D translation_;
  const RotationDeltaCostFunctor2D rotation_;
};

}  // namespace solvers::ceres_internal

#endif  // LIMO_SOLVERS_CERES_INTERNAL_SCAN_MATCH_COST_FUNCTORS_2D_H_
