// Google Benchmark of the static LM on Cartographer's workloads (../shared/data): whole
// solves, round-robin over the cases (and Ceres, as Cartographer runs it, on the same cases
// for the ratio), and one evaluation pass over a 450-point cloud by the
// double chain rule (the solver's path) against Cartographer's Jet arithmetic.
//
// Lives in tests/ because it reads the data through tests/support (solvers/ may include
// only solvers/).

#include <benchmark/benchmark.h>

#include <cstdio>
#include <optional>
#include <string>

#include "solvers/ceres/ceres_scan_matcher_2d.h"
#include "solvers/ceres/tiny_solver_scan_matcher_2d.h"
#include "solvers/static_lm/static_lm_scan_matcher_2d.h"
#include "tests/support/cartographer_workload.h"

namespace {

using solvers::static_lm::Jet3;
using solvers::static_lm::NormalEquations;
using solvers::static_lm::ScanMatchLmProblem;
using solvers::static_lm::StaticLmScanMatcher2D;
using solvers::static_lm::VertexPose2D;

const tests::CartographerWorkload* Workload(const std::string& name) {
  static std::optional<tests::CartographerWorkload> a;
  static std::optional<tests::CartographerWorkload> b;
  std::optional<tests::CartographerWorkload>& w = name == "a" ? a : b;
  if (!w.has_value()) {
    std::string error;
    w = tests::LoadCartographerWorkload(LIMO_SHARED_DATA_DIR, name, &error);
    if (!w.has_value()) {
      std::fprintf(stderr, "%s\n", error.c_str());
      return nullptr;
    }
  }
  return &*w;
}

void BM_StaticLmSolve(benchmark::State& state, const std::string& name) {
  const tests::CartographerWorkload* workload = Workload(name);
  if (workload == nullptr) {
    state.SkipWithError("no Cartographer workload (LIMO_SHARED_DATA_DIR)");
    return;
  }
  StaticLmScanMatcher2D matcher;
  std::size_t k = 0;
  long iterations = 0;
  long evaluations = 0;
  for (auto _ : state) {
    const auto result = matcher.Solve(workload->Problem(k));
    benchmark::DoNotOptimize(result.pose);
    iterations += result.summary.iterations;
    evaluations += result.summary.num_residual_evaluations;
    k = k + 1 == workload->cases.size() ? 0 : k + 1;
  }
  state.counters["iterations"] =
      benchmark::Counter(static_cast<double>(iterations), benchmark::Counter::kAvgIterations);
  state.counters["evaluations"] =
      benchmark::Counter(static_cast<double>(evaluations), benchmark::Counter::kAvgIterations);
}
BENCHMARK_CAPTURE(BM_StaticLmSolve, workload_a, std::string("a"));
BENCHMARK_CAPTURE(BM_StaticLmSolve, workload_b, std::string("b"));

// Cartographer's solver on the same cases, for the ratio under the same machine load.
void BM_CeresSolve(benchmark::State& state, const std::string& name) {
  const tests::CartographerWorkload* workload = Workload(name);
  if (workload == nullptr) {
    state.SkipWithError("no Cartographer workload (LIMO_SHARED_DATA_DIR)");
    return;
  }
  const solvers::CeresScanMatcher2D matcher(solvers::CeresScanMatcher2D::Options{});
  std::size_t k = 0;
  long iterations = 0;
  for (auto _ : state) {
    solvers::Pose2D pose;
    solvers::CeresScanMatcher2D::Summary summary;
    benchmark::DoNotOptimize(matcher.Solve(workload->Problem(k), &pose, &summary));
    benchmark::DoNotOptimize(pose);
    iterations += summary.iterations;
    k = k + 1 == workload->cases.size() ? 0 : k + 1;
  }
  state.counters["iterations"] =
      benchmark::Counter(static_cast<double>(iterations), benchmark::Counter::kAvgIterations);
}
BENCHMARK_CAPTURE(BM_CeresSolve, workload_a, std::string("a"));
BENCHMARK_CAPTURE(BM_CeresSolve, workload_b, std::string("b"));

// Ceres' TinySolver on the same cases.
void BM_TinySolverSolve(benchmark::State& state, const std::string& name) {
  const tests::CartographerWorkload* workload = Workload(name);
  if (workload == nullptr) {
    state.SkipWithError("no Cartographer workload (LIMO_SHARED_DATA_DIR)");
    return;
  }
  const solvers::TinySolverScanMatcher2D matcher(solvers::TinySolverScanMatcher2D::Options{});
  std::size_t k = 0;
  long iterations = 0;
  for (auto _ : state) {
    solvers::Pose2D pose;
    solvers::TinySolverScanMatcher2D::Summary summary;
    benchmark::DoNotOptimize(matcher.Solve(workload->Problem(k), &pose, &summary));
    benchmark::DoNotOptimize(pose);
    iterations += summary.iterations;
    k = k + 1 == workload->cases.size() ? 0 : k + 1;
  }
  state.counters["iterations"] =
      benchmark::Counter(static_cast<double>(iterations), benchmark::Counter::kAvgIterations);
}
BENCHMARK_CAPTURE(BM_TinySolverSolve, workload_a, std::string("a"));
BENCHMARK_CAPTURE(BM_TinySolverSolve, workload_b, std::string("b"));

// One pass over the cloud: value, Jacobian and J^T J / J^T f accumulation.
void BM_EvaluateChainRule(benchmark::State& state) {
  const tests::CartographerWorkload* workload = Workload("b");
  if (workload == nullptr) {
    state.SkipWithError("no Cartographer workload (LIMO_SHARED_DATA_DIR)");
    return;
  }
  const solvers::ScanMatchProblem problem = workload->Problem(0);
  const ScanMatchLmProblem lm_problem(problem);
  const Eigen::Vector3d x(problem.initial_pose.x, problem.initial_pose.y,
                          problem.initial_pose.theta);
  NormalEquations<3> normal;
  for (auto _ : state) {
    normal.SetZero();
    benchmark::DoNotOptimize(lm_problem.Evaluate(x, &normal));
    benchmark::DoNotOptimize(normal);
  }
  state.SetItemsProcessed(state.iterations() * problem.points.size());
}
BENCHMARK(BM_EvaluateChainRule);

void BM_EvaluateJet(benchmark::State& state) {
  const tests::CartographerWorkload* workload = Workload("b");
  if (workload == nullptr) {
    state.SkipWithError("no Cartographer workload (LIMO_SHARED_DATA_DIR)");
    return;
  }
  const solvers::ScanMatchProblem problem = workload->Problem(0);
  const ScanMatchLmProblem lm_problem(problem);
  const VertexPose2D vertex(
      Eigen::Vector3d(problem.initial_pose.x, problem.initial_pose.y, problem.initial_pose.theta));
  const auto& edge = lm_problem.occupied_space();
  for (auto _ : state) {
    NormalEquations<3> normal;
    for (int i = 0; i < edge.num_residuals(); ++i) {
      const Jet3 r = edge.EvaluatePointJet(vertex, i);
      const Eigen::Vector3d j(r.v[0], r.v[1], r.v[2]);
      normal.jtj.selfadjointView<Eigen::Upper>().rankUpdate(j);
      normal.jtf += j * r.a;
      normal.cost += 0.5 * r.a * r.a;
    }
    benchmark::DoNotOptimize(normal);
  }
  state.SetItemsProcessed(state.iterations() * problem.points.size());
}
BENCHMARK(BM_EvaluateJet);

}  // namespace

BENCHMARK_MAIN();
