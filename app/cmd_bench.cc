// limo-mapper bench solvers: the seed paper's experiment and a realistic one, Ceres against
// Ceres' TinySolver and the static LM, side by side (app/bench_solvers.h).

#include <CLI/CLI.hpp>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "app/bench_plot.h"
#include "app/bench_solvers.h"
#include "app/bench_workloads.h"
#include "app/commands.h"

namespace app {
namespace {

struct BenchSolversArgs {
  bool json = false;
  std::string workload_dir;
  std::string plot;
  uint32_t seed = 20240611;
  int paper_runs = 20;
  int paper_repetitions = 200;
  int realistic_cases = 1000;
  int realistic_repetitions = 5;
};

int RunBenchSolvers(const BenchSolversArgs& args) {
  std::vector<BenchWorkload> workloads;
  if (!args.workload_dir.empty()) {
    for (const auto& [letter, name] : {std::pair{"a", "paper"}, std::pair{"b", "realistic"}}) {
      std::string error;
      auto w = LoadCartographerDump(args.workload_dir, letter, name, &error);
      if (!w) {
        std::fprintf(stderr, "bench solvers: --workload-dir %s: %s\n", args.workload_dir.c_str(),
                     error.c_str());
        return kExitFailure;
      }
      workloads.push_back(std::move(*w));
    }
  } else {
    workloads.push_back(MakePaperWorkload(args.paper_runs, args.seed));
    workloads.push_back(MakeRealisticWorkload(args.realistic_cases, args.seed + 1));
  }
  std::vector<WorkloadReport> reports;
  for (const BenchWorkload& w : workloads) {
    const int repetitions = w.name == "paper" ? args.paper_repetitions : args.realistic_repetitions;
    reports.push_back(RunSolverBench(w, repetitions));
  }
  const std::string cpu = CpuModelName();
  const std::string out = args.json ? BenchReportJson(reports, cpu) : BenchReportText(reports, cpu);
  std::fputs(out.c_str(), stdout);

  if (!args.plot.empty()) {
    const BenchWorkload& paper = workloads.front();
    const WorkloadReport& report = reports.front();
    std::vector<PoseSet> sets(2);
    sets[0].rgb = {0, 0, 0};     // true poses: black
    sets[1].rgb = {0, 90, 255};  // initial poses: blue (as in the paper)
    for (const BenchCase& c : paper.cases) {
      sets[0].poses.push_back(c.truth);
      sets[1].poses.push_back(c.init);
    }
    const std::array<std::array<uint8_t, 3>, 3> colours = {
        std::array<uint8_t, 3>{230, 20, 20},  // ceres: red (as in the paper)
        std::array<uint8_t, 3>{255, 150, 0},  // tiny_solver: orange
        std::array<uint8_t, 3>{0, 170, 60}};  // static_lm: green (the paper's g2o colour)
    // Solutions usually coincide: ceres is drawn largest, static_lm smallest and last.
    const std::array<double, 3> radii = {8.0, 6.0, 4.0};
    for (std::size_t s = 0; s < 3; ++s) {
      sets.push_back(PoseSet{colours[s], report.solvers[s].final_poses, radii[s]});
    }
    std::string error;
    if (!WritePosePlotPng(args.plot, sets, 800, &error)) {
      std::fprintf(stderr, "bench solvers: --plot %s: %s\n", args.plot.c_str(), error.c_str());
      return kExitFailure;
    }
    if (!args.json) {
      std::printf(
          "\nplot written to %s: true poses black, initial blue, ceres red, tiny_solver "
          "orange, static_lm green (legend boxes top-left in that order; coinciding finals\n"
          "show as concentric red, orange and green dots)\n",
          args.plot.c_str());
    }
  }
  return kExitOk;
}

}  // namespace

void AddBenchCommand(CLI::App& parent, int* exit_code) {
  CLI::App* bench = parent.add_subcommand("bench", "Benchmarks");
  bench->require_subcommand(1);
  CLI::App* solvers = bench->add_subcommand(
      "solvers",
      "Scan matching: Ceres, Ceres' TinySolver and the static LM on the paper's experiment and a "
      "realistic workload");
  auto args = std::make_shared<BenchSolversArgs>();
  solvers->add_flag("--json", args->json, "Print one JSON object instead of tables");
  solvers
      ->add_option("--workload-dir", args->workload_dir,
                   "Run on Cartographer's dumped workloads in DIR (workload_a = paper, "
                   "workload_b = realistic) and count agreement with its results")
      ->check(CLI::ExistingDirectory);
  solvers->add_option("--plot", args->plot,
                      "Write the paper's figure for the paper workload to FILE.png");
  solvers->add_option("--seed", args->seed, "Seed of the synthetic workloads")
      ->capture_default_str();
  solvers->add_option("--paper-runs", args->paper_runs, "Cases of the paper workload")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  solvers
      ->add_option("--paper-repetitions", args->paper_repetitions,
                   "Timed solves per case and solver, paper workload")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  solvers->add_option("--realistic-cases", args->realistic_cases, "Cases of the realistic workload")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  solvers
      ->add_option("--realistic-repetitions", args->realistic_repetitions,
                   "Timed solves per case and solver, realistic workload")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  solvers->callback([args, exit_code] { *exit_code = RunBenchSolvers(*args); });
}

}  // namespace app
