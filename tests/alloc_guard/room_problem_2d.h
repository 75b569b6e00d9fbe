#ifndef LIMO_TESTS_ALLOC_GUARD_ROOM_PROBLEM_2D_H_
#define LIMO_TESTS_ALLOC_GUARD_ROOM_PROBLEM_2D_H_

// A workload-B-sized scan-matching problem made in memory (test code only): an 8 m x 6 m
// room, a 200 x 200 grid at 5 cm whose correspondence cost dips to 0.1 on the walls, and
// 450 wall points seen from a known pose. Allocates: in the constructor only.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <vector>

#include "solvers/scan_match_problem.h"

namespace tests {

class RoomProblem2D {
 public:
  static constexpr int kCells = 200;
  static constexpr int kNumPoints = 450;

  RoomProblem2D() {
    cost_.resize(kCells * kCells);
    for (int j = 0; j < kCells; ++j) {
      for (int i = 0; i < kCells; ++i) {
        const double x = kMax - (j + 0.5) * kResolution;
        const double y = kMax - (i + 0.5) * kResolution;
        const double d = std::min({std::abs(std::abs(x) - 4.0) + std::max(0.0, std::abs(y) - 3.0),
                                   std::abs(std::abs(y) - 3.0) + std::max(0.0, std::abs(x) - 4.0)});
        cost_[j * kCells + i] =
            static_cast<float>(0.9 - 0.8 * std::exp(-d * d / (2 * 0.05 * 0.05)));
      }
    }
    const double c = std::cos(truth_.theta);
    const double s = std::sin(truth_.theta);
    for (int k = 0; k < kNumPoints; ++k) {
      // A point on the perimeter, 28 m long, then into the sensor frame (inverse of truth).
      const double t = 28.0 * (k + 0.5) / kNumPoints;
      Eigen::Vector2d w;
      if (t < 8.0) {
        w = {-4.0 + t, -3.0};
      } else if (t < 14.0) {
        w = {4.0, -3.0 + (t - 8.0)};
      } else if (t < 22.0) {
        w = {4.0 - (t - 14.0), 3.0};
      } else {
        w = {-4.0, 3.0 - (t - 22.0)};
      }
      const Eigen::Vector2d d = w - Eigen::Vector2d(truth_.x, truth_.y);
      points_.emplace_back(static_cast<float>(c * d.x() + s * d.y()),
                           static_cast<float>(-s * d.x() + c * d.y()));
    }
  }

  solvers::ScanMatchProblem Problem() const {
    solvers::ScanMatchProblem problem;
    problem.points = points_;
    problem.grid.correspondence_cost = cost_.data();
    problem.grid.num_x_cells = kCells;
    problem.grid.num_y_cells = kCells;
    problem.grid.resolution = kResolution;
    problem.grid.max_x = kMax;
    problem.grid.max_y = kMax;
    problem.initial_pose = solvers::Pose2D{truth_.x + 0.04, truth_.y - 0.03, truth_.theta + 0.02};
    problem.target_translation = Eigen::Vector2d(problem.initial_pose.x, problem.initial_pose.y);
    return problem;
  }

  const solvers::Pose2D& truth() const { return truth_; }

 private:
  static constexpr double kResolution = 0.05;
  static constexpr double kMax = 5.0;
  solvers::Pose2D truth_{0.03, -0.02, 0.02};
  std::vector<float> cost_;
  std::vector<Eigen::Vector2f> points_;
};

}  // namespace tests

#endif  // LIMO_TESTS_ALLOC_GUARD_ROOM_PROBLEM_2D_H_
