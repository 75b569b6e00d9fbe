#ifndef LIMO_APP_BENCH_SOLVERS_H_
#define LIMO_APP_BENCH_SOLVERS_H_

// The runner of `limo-mapper bench solvers`: Ceres (CeresScanMatcher2D, Cartographer's exact
// set-up), Ceres' TinySolver and the static LM on the same cases in one process, interleaved
// per case and repetition, and the per-solver statistics.
//
// Timing: each case is solved `repetitions` times by every solver in turn (solver order
// rotates with the repetition), each solve timed alone with the steady clock; a case's time
// is the mean of its repetitions, and mean/median/p99 are taken over the cases.
//
// Units: microseconds, metres, radians. Allocates freely (bench code).

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "app/bench_workloads.h"
#include "solvers/scan_match_problem.h"

namespace app {

enum class BenchSolver { kCeres, kTinySolver, kStaticLm };
inline constexpr std::array<BenchSolver, 3> kBenchSolvers = {
    BenchSolver::kCeres, BenchSolver::kTinySolver, BenchSolver::kStaticLm};
const char* BenchSolverName(BenchSolver solver);  // "ceres", "tiny_solver", "static_lm"

struct SolverStats {
  double mean_us = 0.0;
  double median_us = 0.0;
  double p99_us = 0.0;
  double mean_iterations = 0.0;
  double rmse_m = 0.0;    // translation RMSE of the final poses against the true poses
  double rmse_rad = 0.0;  // rotation RMSE against the true poses
  double mean_final_cost = 0.0;
  int failures = 0;  // solves that returned no usable pose
  // With a Cartographer dump: cases whose final pose is within 1e-9 (agree_1e9) or 1e-6
  // (agree_1e6) of Cartographer's in x, y and theta, and cases with its iteration count.
  std::optional<int> agree_1e9;
  std::optional<int> agree_1e6;
  std::optional<int> agree_iterations;
  std::vector<solvers::Pose2D> final_poses;  // one per case
};

struct WorkloadReport {
  std::string name;
  std::string source;
  int num_cases = 0;
  int repetitions = 0;
  double mean_points = 0.0;
  double initial_rmse_m = 0.0;         // of the initial poses, for scale
  std::array<SolverStats, 3> solvers;  // indexed as kBenchSolvers
};

WorkloadReport RunSolverBench(const BenchWorkload& workload, int repetitions);

// The JSON document that issue 5 specifies: {"workloads": {...}, "cpu": "..."}.
std::string BenchReportJson(const std::vector<WorkloadReport>& reports, const std::string& cpu);
// A human-readable table; the paper workload is printed beside the paper's Tables I and II.
std::string BenchReportText(const std::vector<WorkloadReport>& reports, const std::string& cpu);
// The model name in /proc/cpuinfo ("unknown" if absent).
std::string CpuModelName();

}  // namespace app

#endif  // LIMO_APP_BENCH_SOLVERS_H_
