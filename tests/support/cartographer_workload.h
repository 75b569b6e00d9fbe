#ifndef LIMO_TESTS_SUPPORT_CARTOGRAPHER_WORKLOAD_H_
#define LIMO_TESTS_SUPPORT_CARTOGRAPHER_WORKLOAD_H_

// Loader for Cartographer's scan-matcher dumps (../shared/data/cartographer-scan-matcher/,
// its README gives the format): the grid exactly as CeresScanMatcher2D saw it, and one case
// per Match call with its points, initial pose and Cartographer's result. Test and benchmark
// code only.
//
// Units: metres, radians; costs are Ceres costs (0.5 * sum r^2).
// Ownership: a CartographerWorkload owns its grid and points; the ScanMatchProblem from
// Problem() points into them and must not outlive the workload.
// Threads: loading is a free function; the result is plain data.
// Allocates: while loading (the whole decompressed text and the vectors); Problem() never.

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "solvers/scan_match_problem.h"

namespace tests {

struct CartographerGrid {
  double resolution = 0.0;
  double max_x = 0.0;
  double max_y = 0.0;
  int num_x_cells = 0;
  int num_y_cells = 0;
  std::vector<float> correspondence_cost;  // num_y_cells rows (j) of num_x_cells values (i)

  solvers::GridView2D View() const;
};

struct CartographerResult {
  solvers::Pose2D pose;
  int iterations = 0;    // summary.iterations.size(), iteration 0 included
  int successful = 0;    // num_successful_steps (iteration 0 included)
  int unsuccessful = 0;  // num_unsuccessful_steps
  double initial_cost = 0.0;
  double final_cost = 0.0;
  int termination = 0;  // 0 = CONVERGENCE, 1 = NO_CONVERGENCE
};

struct CartographerCase {
  int id = 0;
  solvers::Pose2D truth;
  solvers::Pose2D init;  // initial_pose_estimate; target_translation = (init.x, init.y)
  std::vector<Eigen::Vector2f> points;
  CartographerResult result;
};

struct CartographerWorkload {
  CartographerGrid grid;
  std::vector<CartographerCase> cases;

  // The problem Cartographer solved for cases[index], with its default weights (1, 10, 40).
  solvers::ScanMatchProblem Problem(std::size_t index) const;
};

// Reads "<data_dir>/cartographer-scan-matcher/workload_<name>_{grid,cases}.txt.bz2", where
// data_dir is the shared data folder (LIMO_SHARED_DATA_DIR) and name is "a" or "b".
// Returns std::nullopt and sets *error (if not null) to a message naming the file and the
// line when a file is missing or malformed.
std::optional<CartographerWorkload> LoadCartographerWorkload(const std::string& data_dir,
                                                             const std::string& name,
                                                             std::string* error);

// Decompresses a whole .bz2 file into *text; false (and *error) on failure.
bool ReadBzip2File(const std::string& path, std::string* text, std::string* error);

}  // namespace tests

#endif  // LIMO_TESTS_SUPPORT_CARTOGRAPHER_WORKLOAD_H_
