#include "app/bench_solvers.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>

#include "solvers/ceres/ceres_scan_matcher_2d.h"
#include "solvers/ceres/tiny_solver_scan_matcher_2d.h"
#include "solvers/static_lm/static_lm_scan_matcher_2d.h"

namespace app {
namespace {

// Keeps the compiler from discarding a result that is only timed.
template <typename T>
inline void DoNotOptimize(const T& value) {
  asm volatile("" : : "r"(&value) : "memory");
}

struct SolveOutcome {
  solvers::Pose2D pose;
  int iterations = 0;
  double final_cost = 0.0;
  bool ok = false;
};

class Solvers {
 public:
  Solvers()
      : ceres_(solvers::CeresScanMatcher2D::Options{}),
        tiny_(solvers::TinySolverScanMatcher2D::Options{}),
        static_lm_(std::make_unique<solvers::static_lm::StaticLmScanMatcher2D>()) {}

  SolveOutcome Solve(BenchSolver solver, const solvers::ScanMatchProblem& problem) {
    SolveOutcome out;
    switch (solver) {
      case BenchSolver::kCeres: {
        solvers::CeresScanMatcher2D::Summary summary;
        out.ok = ceres_.Solve(problem, &out.pose, &summary) ==
                     solvers::CeresScanMatcher2D::Status::kOk &&
                 summary.termination != solvers::CeresScanMatcher2D::Termination::kFailure;
        out.iterations = summary.iterations;
        out.final_cost = summary.final_cost;
        break;
      }
      case BenchSolver::kTinySolver: {
        solvers::TinySolverScanMatcher2D::Summary summary;
        out.ok = tiny_.Solve(problem, &out.pose, &summary) ==
                 solvers::TinySolverScanMatcher2D::Status::kOk;
        out.iterations = summary.iterations;
        out.final_cost = summary.final_cost;
        break;
      }
      case BenchSolver::kStaticLm: {
        const solvers::static_lm::StaticLmScanMatchResult result = static_lm_->Solve(problem);
        out.ok = result.summary.IsSolutionUsable();
        out.pose = result.pose;
        out.iterations = result.summary.iterations;
        out.final_cost = result.summary.final_cost;
        break;
      }
    }
    return out;
  }

 private:
  const solvers::CeresScanMatcher2D ceres_;
  const solvers::TinySolverScanMatcher2D tiny_;
  std::unique_ptr<solvers::static_lm::StaticLmScanMatcher2D> static_lm_;
};

double Percentile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const double rank = q * (values.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(rank));
  const std::size_t hi = std::min(values.size() - 1, lo + 1);
  return values[lo] + (rank - lo) * (values[hi] - values[lo]);
}

std::string Number(double v) {
  if (!std::isfinite(v)) return "null";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.6g", v);
  return buffer;
}

std::string Quoted(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      out += ' ';
    } else {
      out += c;
    }
  }
  return out + "\"";
}

}  // namespace

const char* BenchSolverName(const BenchSolver solver) {
  switch (solver) {
    case BenchSolver::kCeres:
      return "ceres";
    case BenchSolver::kTinySolver:
      return "tiny_solver";
    case BenchSolver::kStaticLm:
      return "static_lm";
  }
  return "unknown";
}

WorkloadReport RunSolverBench(const BenchWorkload& workload, const int repetitions) {
  using Clock = std::chrono::steady_clock;
  constexpr int kBatch = 20;
  WorkloadReport report;
  report.name = workload.name;
  report.source = workload.source;
  report.num_cases = static_cast<int>(workload.cases.size());
  report.repetitions = repetitions;
  Solvers solvers_under_test;
  const std::size_t n = workload.cases.size();
  std::array<std::vector<double>, 3> case_us;
  std::array<double, 3> sum_iterations{};
  std::array<double, 3> sum_cost{};
  std::array<double, 3> sum_sq_m{};
  std::array<double, 3> sum_sq_rad{};
  std::array<int, 3> agree_1e9{};
  std::array<int, 3> agree_1e6{};
  std::array<int, 3> agree_iterations{};
  double sum_points = 0.0;
  double sum_sq_initial = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    const BenchCase& c = workload.cases[k];
    const solvers::ScanMatchProblem problem = workload.Problem(k);
    sum_points += static_cast<double>(c.points.size());
    sum_sq_initial += std::pow(c.init.x - c.truth.x, 2) + std::pow(c.init.y - c.truth.y, 2);
    std::array<double, 3> total_ns{};
    std::array<SolveOutcome, 3> outcome;
    for (std::size_t s = 0; s < 3; ++s)
      outcome[s] = solvers_under_test.Solve(kBenchSolvers[s], problem);
    // The repetitions run in rounds; in each round every solver (in a rotating order) runs a
    // batch of back-to-back solves between two clock reads, so that the clock's own cost
    // (about 26 ns here) stays out of a 1.5 us solve.
    int done = 0;
    for (int round = 0; done < repetitions; ++round) {
      const int batch = std::min(kBatch, repetitions - done);
      for (std::size_t s0 = 0; s0 < 3; ++s0) {
        const std::size_t s = (s0 + static_cast<std::size_t>(round)) % 3;  // rotate the order
        const auto start = Clock::now();
        for (int b = 0; b < batch; ++b) {
          const SolveOutcome result = solvers_under_test.Solve(kBenchSolvers[s], problem);
          DoNotOptimize(result);
        }
        const auto stop = Clock::now();
        total_ns[s] += std::chrono::duration<double, std::nano>(stop - start).count();
      }
      done += batch;
    }
    for (std::size_t s = 0; s < 3; ++s) {
      SolverStats& stats = report.solvers[s];
      const SolveOutcome& o = outcome[s];
      case_us[s].push_back(total_ns[s] / repetitions / 1000.0);
      stats.failures += o.ok ? 0 : 1;
      stats.final_poses.push_back(o.pose);
      sum_iterations[s] += o.iterations;
      sum_cost[s] += o.final_cost;
      sum_sq_m[s] += std::pow(o.pose.x - c.truth.x, 2) + std::pow(o.pose.y - c.truth.y, 2);
      sum_sq_rad[s] += std::pow(o.pose.theta - c.truth.theta, 2);
      if (c.reference) {
        const solvers::Pose2D& ref = c.reference->pose;
        const double d = std::max({std::abs(o.pose.x - ref.x), std::abs(o.pose.y - ref.y),
                                   std::abs(o.pose.theta - ref.theta)});
        agree_1e9[s] += d <= 1e-9 ? 1 : 0;
        agree_1e6[s] += d <= 1e-6 ? 1 : 0;
        agree_iterations[s] += o.iterations == c.reference->iterations ? 1 : 0;
      }
    }
  }
  const double dn = static_cast<double>(std::max<std::size_t>(n, 1));
  report.mean_points = sum_points / dn;
  report.initial_rmse_m = std::sqrt(sum_sq_initial / dn);
  const bool has_reference = n > 0 && workload.cases.front().reference.has_value();
  for (std::size_t s = 0; s < 3; ++s) {
    SolverStats& stats = report.solvers[s];
    double sum_us = 0.0;
    for (const double us : case_us[s]) sum_us += us;
    stats.mean_us = sum_us / dn;
    stats.median_us = Percentile(case_us[s], 0.5);
    stats.p99_us = Percentile(case_us[s], 0.99);
    stats.mean_iterations = sum_iterations[s] / dn;
    stats.mean_final_cost = sum_cost[s] / dn;
    stats.rmse_m = std::sqrt(sum_sq_m[s] / dn);
    stats.rmse_rad = std::sqrt(sum_sq_rad[s] / dn);
    if (has_reference) {
      stats.agree_1e9 = agree_1e9[s];
      stats.agree_1e6 = agree_1e6[s];
      stats.agree_iterations = agree_iterations[s];
    }
  }
  return report;
}

std::string BenchReportJson(const std::vector<WorkloadReport>& reports, const std::string& cpu) {
  std::ostringstream out;
  out << "{\"workloads\": {";
  for (std::size_t w = 0; w < reports.size(); ++w) {
    const WorkloadReport& r = reports[w];
    out << (w ? ", " : "") << Quoted(r.name) << ": {\"source\": " << Quoted(r.source)
        << ", \"cases\": " << r.num_cases << ", \"repetitions\": " << r.repetitions
        << ", \"mean_points\": " << Number(r.mean_points)
        << ", \"initial_rmse_m\": " << Number(r.initial_rmse_m);
    for (std::size_t s = 0; s < 3; ++s) {
      const SolverStats& st = r.solvers[s];
      out << ", " << Quoted(BenchSolverName(kBenchSolvers[s])) << ": {"
          << "\"mean_us\": " << Number(st.mean_us) << ", \"median_us\": " << Number(st.median_us)
          << ", \"p99_us\": " << Number(st.p99_us)
          << ", \"mean_iterations\": " << Number(st.mean_iterations)
          << ", \"rmse_m\": " << Number(st.rmse_m) << ", \"rmse_rad\": " << Number(st.rmse_rad)
          << ", \"mean_final_cost\": " << Number(st.mean_final_cost)
          << ", \"failures\": " << st.failures;
      if (st.agree_1e9) {
        out << ", \"agree_cartographer_1e9\": " << *st.agree_1e9
            << ", \"agree_cartographer_1e6\": " << *st.agree_1e6
            << ", \"agree_cartographer_iterations\": " << *st.agree_iterations;
      }
      out << "}";
    }
    out << "}";
  }
  out << "}, \"cpu\": " << Quoted(cpu) << "}\n";
  return out.str();
}

std::string BenchReportText(const std::vector<WorkloadReport>& reports, const std::string& cpu) {
  std::ostringstream out;
  char line[256];
  out << "CPU: " << cpu << "\n";
  for (const WorkloadReport& r : reports) {
    out << "\nworkload " << r.name << ": " << r.source << "\n  " << r.num_cases << " cases, "
        << Number(r.mean_points) << " points on average, " << r.repetitions
        << " timed repetitions per case and solver; initial pose RMSE " << Number(r.initial_rmse_m)
        << " m\n";
    std::snprintf(line, sizeof(line), "  %-12s %10s %10s %10s %7s %10s %10s %12s%s\n", "solver",
                  "mean_us", "median_us", "p99_us", "iters", "rmse_m", "rmse_rad", "final_cost",
                  r.solvers[0].agree_1e9 ? "  agree(1e-9/1e-6/iters)" : "");
    out << line;
    for (std::size_t s = 0; s < 3; ++s) {
      const SolverStats& st = r.solvers[s];
      std::snprintf(line, sizeof(line), "  %-12s %10.2f %10.2f %10.2f %7.2f %10.5f %10.5f %12.6g",
                    BenchSolverName(kBenchSolvers[s]), st.mean_us, st.median_us, st.p99_us,
                    st.mean_iterations, st.rmse_m, st.rmse_rad, st.mean_final_cost);
      out << line;
      if (st.agree_1e9) {
        out << "  " << *st.agree_1e9 << "/" << *st.agree_1e6 << "/" << *st.agree_iterations
            << " of " << r.num_cases;
      }
      if (st.failures) out << "  (" << st.failures << " failed)";
      out << "\n";
    }
    const SolverStats& ceres = r.solvers[0];
    const SolverStats& tiny = r.solvers[1];
    const SolverStats& lm = r.solvers[2];
    if (lm.mean_us > 0.0) {
      std::snprintf(line, sizeof(line),
                    "  speed-up of static_lm: mean %.1fx over ceres, %.1fx over tiny_solver; "
                    "median %.1fx and %.1fx\n",
                    ceres.mean_us / lm.mean_us, tiny.mean_us / lm.mean_us,
                    ceres.median_us / lm.median_us, tiny.median_us / lm.median_us);
      out << line;
    }
    if (r.name == "paper") {
      out << "  the paper (Qiu and Lau, Tables I and II; i9-13900 laptop, their set-up):\n";
      std::snprintf(line, sizeof(line), "  %-12s %10s %7s %10s\n", "solver", "time_ms", "iters",
                    "RMSE");
      out << line;
      out << "  ceres              1.14      13    0.49624\n";
      out << "  g2o                1.59      23    0.51640\n";
      std::snprintf(line, sizeof(line), "  ours: ceres %.4f ms, static_lm %.4f ms\n",
                    ceres.mean_us / 1000.0, lm.mean_us / 1000.0);
      out << line;
    }
  }
  return out.str();
}

std::string CpuModelName() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      const std::size_t colon = line.find(':');
      if (colon != std::string::npos) {
        std::size_t start = line.find_first_not_of(' ', colon + 1);
        return start == std::string::npos ? "unknown" : line.substr(start);
      }
    }
  }
  return "unknown";
}

}  // namespace app
