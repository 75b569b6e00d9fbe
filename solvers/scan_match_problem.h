#ifndef LIMO_SOLVERS_SCAN_MATCH_PROBLEM_H_
#define LIMO_SOLVERS_SCAN_MATCH_PROBLEM_H_

// solvers::ScanMatchProblem: one call of Cartographer's CeresScanMatcher2D::Match, as data.
// Every solver backend (solvers/static_lm/, solvers/ceres/) solves exactly this problem.
//
// The grid is seen through GridView2D, Cartographer's layout (reference cartographer_2d.md
// section 2.5 and the workload README): cell (i, j) has its centre at world
// x = max_x - (j + 0.5) * resolution, y = max_y - (i + 0.5) * resolution; its correspondence
// cost (1 - probability, in [0.1, 0.9], 0.9 for unknown) is correspondence_cost[j * num_x_cells
// + i]. Outside the grid the cost is 0.9.
//
// Unknown cells hold exactly kMaxCorrespondenceCost: a known cell's value is below it (the
// uint16 encoding's freest value decodes to 0.899999917f; core/probability_values.h). The
// gradient solvers read every sample that is exactly kMaxCorrespondenceCost, and every
// sample outside the grid, as GridView2D::unknown_cost, which is kMaxCorrespondenceCost
// unless the caller sets it (then Cartographer's values are read unchanged); the
// correlative matchers in core/ read the values as they are.
//
// Units: metres, radians. Owns nothing: the points and the grid belong to the caller and
// must outlive the solve. Allocates: never.

#include <Eigen/Core>
#include <span>

namespace solvers {

// Cartographer's bounds: 1 - kMaxProbability and 1 - kMinProbability, computed in float
// (0.100000024f and 0.899999976f, which is 0.9f).
inline constexpr float kMinCorrespondenceCost = 1.0f - 0.9f;
inline constexpr float kMaxCorrespondenceCost = 1.0f - 0.1f;

struct Pose2D {
  double x = 0.0;
  double y = 0.0;
  double theta = 0.0;
};

struct GridView2D {
  const float* correspondence_cost = nullptr;  // num_y_cells rows of num_x_cells values
  int num_x_cells = 0;                         // count of index i (along world -y)
  int num_y_cells = 0;                         // count of index j (along world -x)
  double resolution = 0.05;                    // metres per cell
  double max_x = 0.0;                          // world x of the grid's max corner
  double max_y = 0.0;                          // world y of the grid's max corner
  // The cost of an unknown cell (and of the outside), in [kMinCorrespondenceCost,
  // kMaxCorrespondenceCost]; see above.
  float unknown_cost = kMaxCorrespondenceCost;
};

// A sample as the gradient solvers read it: unknown (exactly kMaxCorrespondenceCost) as
// `unknown_cost`, anything else as it is.
inline float ReadCorrespondenceCost(float value, float unknown_cost) {
  return value == kMaxCorrespondenceCost ? unknown_cost : value;
}

// Whether a GridView2D's unknown_cost is usable.
inline bool UnknownCostValid(float unknown_cost) {
  return unknown_cost >= kMinCorrespondenceCost && unknown_cost <= kMaxCorrespondenceCost;
}

// Cartographer's ceres_scan_matcher options (trajectory_builder_2d.ceres_scan_matcher.*).
struct ScanMatchWeights {
  double occupied_space_weight = 1.0;
  double translation_weight = 10.0;
  double rotation_weight = 40.0;
};

struct ScanMatchProblem {
  std::span<const Eigen::Vector2f> points;  // the point cloud in the tracking frame
  GridView2D grid;
  Eigen::Vector2d target_translation = Eigen::Vector2d::Zero();
  Pose2D initial_pose;  // the start of the solve; its theta is the rotation target
  ScanMatchWeights weights;
};

}  // namespace solvers

#endif  // LIMO_SOLVERS_SCAN_MATCH_PROBLEM_H_
