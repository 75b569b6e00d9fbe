// SparsePoseAdjustment2D against Ceres (SolveWithCeres, Cartographer's set-up) on a synthetic
// Intel-sized pose graph (internal/synthetic_graph_2d.h: 7000 nodes, 200 submaps, each node
// linked to its 2 submaps and the previous node, 3000 Huber loop constraints of which 30 are
// wrong, noise on all): a cold solve from the drifting local-SLAM guess (50 iterations), a
// warm re-solve after 90 nodes were added to an optimised graph (50 iterations; the pattern
// changes on every call, as in mapping), the same warm re-solve where only values changed
// (ours keeps its symbolic analysis), and the final optimisation (up to 200 iterations).
// The cases of both solvers are interleaved at random (Google Benchmark's random
// interleaving, on by default here); the end of the run prints the mean ms per solve, the
// iterations and the Ceres / ours ratio of each case.
//
//   sparse_pose_adjustment_2d_benchmark [--benchmark_repetitions=N] [--benchmark_filter=...]

#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <ctime>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "solvers/ceres/ceres_pose_graph_2d.h"
#include "solvers/pose_graph/internal/synthetic_graph_2d.h"
#include "solvers/pose_graph/sparse_pose_adjustment_2d.h"

namespace {

using solvers::Pose2D;
using solvers::pose_graph::SpaOptions;
using solvers::pose_graph::SparsePoseAdjustment2D;
using solvers::pose_graph::SpaStatus;
using solvers::pose_graph::SpaSummary;
namespace internal = solvers::pose_graph::internal;

constexpr int kNumNodes = 7000;
constexpr int kNodesPerOptimization = 90;

struct Case {
  std::vector<Pose2D> initial;
  std::vector<uint8_t> fixed;
  std::vector<solvers::pose_graph::Constraint2D> constraints;
};

struct Fixture {
  Case cold;
  Case warm[2];  // the graph grown by 90 nodes from two optimised prefixes (the pattern differs)
  int max_poses = 0;
  int max_constraints = 0;
};

// A graph cut after num_nodes nodes and optimised, then grown to `grown_nodes` nodes with the
// new poses chained from the last optimised node.
Case Grow(const internal::SyntheticGraph2D& full, int num_nodes, int grown_nodes) {
  const internal::SyntheticGraph2D before = internal::PrefixGraph2D(full, num_nodes);
  std::vector<Pose2D> optimised = before.initial;
  SparsePoseAdjustment2D spa(static_cast<int>(before.initial.size()),
                             static_cast<int>(before.constraints.size()));
  SpaOptions options;
  options.max_num_iterations = 200;
  (void)spa.Solve(optimised, before.fixed, before.constraints, options, nullptr);
  const internal::SyntheticGraph2D after = internal::PrefixGraph2D(full, grown_nodes);
  Case c{after.initial, after.fixed, after.constraints};
  std::copy(optimised.begin(), optimised.end(), c.initial.begin());
  internal::ChainInitialGuess(after, static_cast<int>(optimised.size()), c.initial);
  return c;
}

const Fixture& GetFixture() {
  static const Fixture fixture = [] {
    internal::SyntheticGraphOptions o;
    o.num_nodes = kNumNodes;
    o.nodes_per_submap = 35;
    o.num_loop_constraints = 3000;
    o.num_outliers = 30;
    const internal::SyntheticGraph2D full = internal::MakeSyntheticGraph2D(o);
    Fixture f;
    f.cold = Case{full.initial, full.fixed, full.constraints};
    f.warm[0] = Grow(full, kNumNodes - kNodesPerOptimization, kNumNodes);
    f.warm[1] = Grow(full, kNumNodes - kNodesPerOptimization - 1, kNumNodes - 1);
    f.max_poses = static_cast<int>(full.initial.size());
    f.max_constraints = static_cast<int>(full.constraints.size());
    std::printf("graph: %zu poses (%d nodes), %zu constraints\n", full.initial.size(), kNumNodes,
                full.constraints.size());
    return f;
  }();
  return fixture;
}

struct Totals {
  double seconds = 0.0;
  double cpu_seconds = 0.0;
  long solves = 0;
  long iterations = 0;
  double final_cost = 0.0;
};
std::map<std::string, Totals>& Results() {
  static std::map<std::string, Totals> results;
  return results;
}

enum Solver { kOurs = 0, kCeres = 1 };
enum Kind { kCold = 0, kWarmNewPattern = 1, kWarmSamePattern = 2, kFinal = 3 };
constexpr const char* kKindNames[] = {"cold", "warm_new_pattern", "warm_same_pattern", "final"};

void BM_Solve(benchmark::State& state) {
  const Fixture& f = GetFixture();
  const Solver solver = static_cast<Solver>(state.range(0));
  const Kind kind = static_cast<Kind>(state.range(1));
  SpaOptions options;
  options.max_num_iterations = kind == kFinal ? 200 : 50;
  std::unique_ptr<SparsePoseAdjustment2D> spa =
      std::make_unique<SparsePoseAdjustment2D>(f.max_poses, f.max_constraints);
  Totals& totals =
      Results()[std::string(kKindNames[kind]) + (solver == kOurs ? "/ours" : "/ceres")];
  if (kind == kWarmSamePattern && solver == kOurs) {
    std::vector<Pose2D> poses = f.warm[0].initial;  // leaves the analysis in place
    (void)spa->Solve(poses, f.warm[0].fixed, f.warm[0].constraints, options, nullptr);
  }
  long call = 0;
  SpaSummary summary;
  for (auto _ : state) {
    state.PauseTiming();
    const Case& c = kind == kCold || kind == kFinal ? f.cold
                    : kind == kWarmNewPattern       ? f.warm[call % 2]
                                                    : f.warm[0];
    std::vector<Pose2D> poses = c.initial;
    if (solver == kOurs && (kind == kCold || kind == kFinal)) {
      // A first solve of this graph: no analysis to reuse (the constructor is not timed).
      spa = std::make_unique<SparsePoseAdjustment2D>(f.max_poses, f.max_constraints);
    }
    state.ResumeTiming();
    const auto t0 = std::chrono::steady_clock::now();
    const std::clock_t c0 = std::clock();
    const SpaStatus status =
        solver == kOurs ? spa->Solve(poses, c.fixed, c.constraints, options, &summary)
                        : solvers::SolveWithCeres(poses, c.fixed, c.constraints, options, &summary);
    totals.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    totals.cpu_seconds += static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
    ++totals.solves;
    totals.iterations += summary.iterations;
    totals.final_cost = summary.final_cost;
    if (status == SpaStatus::kInvalidProblem || status == SpaStatus::kCapacityExceeded) {
      state.SkipWithError("the solve was refused");
      break;
    }
    benchmark::DoNotOptimize(poses.data());
    ++call;
  }
  state.counters["iterations"] = summary.iterations;
  state.counters["final_cost"] = summary.final_cost;
  state.counters["reused_symbolic"] = summary.reused_symbolic ? 1 : 0;
}

void Register() {
  for (int kind : {kCold, kWarmNewPattern, kWarmSamePattern, kFinal}) {
    for (int solver : {kOurs, kCeres}) {
      const std::string name =
          std::string("BM_Solve/") + kKindNames[kind] + (solver == kOurs ? "/ours" : "/ceres");
      benchmark::RegisterBenchmark(name.c_str(), BM_Solve)
          ->Args({solver, kind})
          ->Unit(benchmark::kMillisecond)
          ->MinTime(kind == kCold || kind == kFinal ? 1.0 : 0.5)
          ->UseRealTime();
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<char*> args(argv, argv + argc);
  std::string interleave = "--benchmark_enable_random_interleaving=true";
  args.insert(args.begin() + 1, interleave.data());
  int n = static_cast<int>(args.size());
  benchmark::Initialize(&n, args.data());
  if (benchmark::ReportUnrecognizedArguments(n, args.data())) return 1;
  Register();
  GetFixture();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  std::printf(
      "\nmean per solve (wall ms; process CPU ms, which other load on the machine "
      "disturbs less)\n%-18s %9s %9s %6s %9s %9s %6s %6s %6s\n",
      "case", "ours", "ours_cpu", "iters", "ceres", "ceres_cpu", "iters", "ratio", "r_cpu");
  for (const char* kind : kKindNames) {
    const auto ours = Results().find(std::string(kind) + "/ours");
    const auto ceres = Results().find(std::string(kind) + "/ceres");
    if (ours == Results().end() || ceres == Results().end() || ours->second.solves == 0 ||
        ceres->second.solves == 0) {
      continue;
    }
    const Totals& o = ours->second;
    const Totals& c = ceres->second;
    const double ours_ms = 1e3 * o.seconds / o.solves;
    const double ceres_ms = 1e3 * c.seconds / c.solves;
    const double ours_cpu = 1e3 * o.cpu_seconds / o.solves;
    const double ceres_cpu = 1e3 * c.cpu_seconds / c.solves;
    std::printf("%-18s %9.1f %9.1f %6.1f %9.1f %9.1f %6.1f %6.2f %6.2f\n", kind, ours_ms, ours_cpu,
                static_cast<double>(o.iterations) / o.solves, ceres_ms, ceres_cpu,
                static_cast<double>(c.iterations) / c.solves, ceres_ms / ours_ms,
                ceres_cpu / ours_cpu);
  }
  return 0;
}
