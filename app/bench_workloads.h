#ifndef LIMO_APP_BENCH_WORKLOADS_H_
#define LIMO_APP_BENCH_WORKLOADS_H_

// The inputs of `limo-mapper bench solvers`: sets of scan-matching cases over one grid.
//
// - MakePaperWorkload: the seed paper's experiment (Qiu and Lau, "g2o vs. Ceres", section
//   V.A): `runs` random clouds of 5 points with a random initial pose over a probability
//   grid. The paper leaves the grid, the point distribution and the offsets open; we use the
//   set-up of Cartographer's dumped workload A (an 8 m x 8 m walled room with an inner wall
//   and a box, 201 x 201 cells at 5 cm; true poses uniform in [-0.5, 0.5] m x [-pi, pi);
//   points drawn on the walls visible from the true pose; initial offsets uniform within
//   +-0.1 m and +-0.05 rad). See docs/benchmarks.md.
// - MakeRealisticWorkload: 360-degree scans of ~400 points of a furnished 8 m x 6 m room,
//   matched against a submap of 20 scans inserted with core's grid and inserter, initial
//   offsets uniform within +-0.1 m and +-3 degrees.
// - LoadCartographerDump: Cartographer's dumped workloads (A or B) with its results.
//
// Units: metres, radians. A BenchWorkload owns its grid values and points; GridView() points
// into them. Allocates: while building (bench code, not the real-time path).

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "solvers/scan_match_problem.h"

namespace app {

struct BenchReference {  // Cartographer's result for a dumped case
  solvers::Pose2D pose;
  int iterations = 0;
  double final_cost = 0.0;
};

struct BenchCase {
  solvers::Pose2D truth;
  solvers::Pose2D init;  // initial pose; the translation target is (init.x, init.y)
  std::vector<Eigen::Vector2f> points;
  std::optional<BenchReference> reference;
};

struct BenchWorkload {
  std::string name;    // "paper" or "realistic"
  std::string source;  // how it was made, for the report
  double resolution = 0.05;
  double max_x = 0.0;
  double max_y = 0.0;
  int num_x_cells = 0;
  int num_y_cells = 0;
  std::vector<float> correspondence_cost;  // GridView2D layout
  std::vector<BenchCase> cases;

  solvers::GridView2D GridView() const;
  // The problem of case k with Cartographer's default weights (1, 10, 40).
  solvers::ScanMatchProblem Problem(std::size_t k) const;
};

BenchWorkload MakePaperWorkload(int runs, uint32_t seed);
BenchWorkload MakeRealisticWorkload(int num_cases, uint32_t seed);

// Reads <dir>/workload_<letter>_{grid,cases}.txt.bz2 ("a" or "b"); names the result
// `name`. On failure returns std::nullopt and a message naming the file and line.
std::optional<BenchWorkload> LoadCartographerDump(const std::string& dir, const std::string& letter,
                                                  const std::string& name, std::string* error);

}  // namespace app

#endif  // LIMO_APP_BENCH_WORKLOADS_H_
