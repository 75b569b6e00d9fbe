// limo-mapper bench solvers: the seed paper's experiment and a realistic one, Ceres against
// Ceres' TinySolver and the static LM, side by side (app/bench_solvers.h).
// limo-mapper bench slam: SLAM on generated office floors with ground truth
// (app/bench_slam.h).

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "app/bench_plot.h"
#include "app/bench_slam.h"
#include "app/bench_solvers.h"
#include "app/bench_workloads.h"
#include "app/commands.h"
#include "app/demo_world.h"
#include "app/slam_config.h"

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

struct BenchSlamArgs {
  BenchSlamOptions options;
  bool json = false;
  bool no_loop_closure = false;
  std::string sensor = "tmini";
  std::string config;  // laser180: the options the logs are replayed with
};

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

const char* VerdictText(const BuildingFigures& f) {
  if (!f.judged) return "-";
  return f.consistent ? "consistent" : "places";
}

// "flagged/judged" of the copies broken on purpose, "-" when none was judged.
std::string BrokenText(const BuildingFigures& f) {
  if (f.broken_judged == 0) return "-";
  return std::to_string(f.broken_flagged) + "," + std::to_string(f.broken_flagged_other_passes) +
         "/" + std::to_string(f.broken_judged);
}

// The verdict against the other passes on the map as it is: "ok", or its places.
std::string OtherPassesText(const BuildingFigures& f) {
  if (f.broken_judged == 0) return "-";
  return f.other_passes_consistent ? "ok" : std::to_string(f.other_passes_places) + " pl";
}

int RunBenchSlam(const BenchSlamArgs& args) {
  BenchSlamOptions options = args.options;
  options.loop_closure = !args.no_loop_closure;
  std::string config_name = "the demo's";
  if (args.sensor == "laser180") {
    options.sensor = BenchSensor::kLaser180;
    std::string error;
    const bool ok = args.config.empty()
                        ? ParseSlamOptions(EmbeddedFreiburgConfig(), kEmbeddedFreiburgConfigName,
                                           &options.laser_slam, &error)
                        : LoadSlamOptions(args.config, &options.laser_slam, &error);
    if (!ok) {
      std::fprintf(stderr, "limo-mapper bench slam: %s\n", error.c_str());
      return kExitUsage;
    }
    config_name = args.config.empty() ? std::string(kEmbeddedFreiburgConfigName) : args.config;
  } else if (args.sensor != "tmini") {
    std::fprintf(stderr, "limo-mapper bench slam: --sensor '%s' is not tmini or laser180\n",
                 args.sensor.c_str());
    return kExitUsage;
  } else if (!args.config.empty()) {
    std::string error;
    SlamOptions slam;
    if (!LoadSlamOptions(args.config, &slam, &error)) {
      std::fprintf(stderr, "limo-mapper bench slam: %s\n", error.c_str());
      return kExitUsage;
    }
    options.tmini_slam = slam;
    config_name = args.config;
  }
  const bool laser = options.sensor == BenchSensor::kLaser180;
  if (!laser && (options.people > 0 || options.spurious_return_share > 0.0)) {
    std::fprintf(stderr,
                 "limo-mapper bench slam: --people and --spurious-returns need --sensor "
                 "laser180\n");
    return kExitUsage;
  }
  if (laser && options.hand_placed) {
    std::fprintf(stderr, "limo-mapper bench slam: --hand-placed needs --sensor tmini\n");
    return kExitUsage;
  }
  std::vector<BuildingFigures> all;
  if (!args.json) {
    std::printf("bench slam: %d generated office floors from seed %llu, %s, %s, options %s\n",
                options.buildings, static_cast<unsigned long long>(options.seed),
                laser ? "a 180-degree 5 Hz laser with the Freiburg logs' odometry noise"
                      : "the T-mini Pro and LIMO base models",
                options.loop_closure ? "local and global SLAM" : "local SLAM alone",
                config_name.c_str());
    if (options.people > 0 || options.spurious_return_share > 0.0) {
      std::printf(
          "  in the logs: %d people walking along the path's legs, %.1f%% spurious returns\n",
          options.people, 100.0 * options.spurious_return_share);
    }
    if (options.hand_placed) {
      std::printf("  the robot put down as by hand: up to 3 cm and 3 deg off each start\n");
    }
    std::printf(
        "%6s %11s %5s %7s %5s %9s %9s %9s %6s %9s %15s %15s %6s %17s %10s %6s %7s %6s %6s\n",
        "seed", "size m", "cross", "path m", "done", "ATE rms", "ATE max", "aligned", "rot",
        "odom ATE", "rel C / K", "walls / aligned", "loops", "right/bad/sat/kept", "verdict",
        "passes", "broken", "weak", "speed");
  }
  for (int i = 0; i < options.buildings; ++i) {
    BuildingFigures f;
    std::string error;
    if (!RunBenchBuilding(options.seed + static_cast<uint64_t>(i), options, &f, &error)) {
      std::fprintf(stderr, "limo-mapper bench slam: %s\n", error.c_str());
      return kExitFailure;
    }
    all.push_back(f);
    if (!args.json) {
      std::printf(
          "%6llu %5.1fx%-5.1f %5s %7.1f %5s %7.3f m %7.3f m %7.3f m %5.2f° %7.3f m %6.3f/%6.3f m "
          "%5.1f%%/%5.1f%% %6llu %4d/%-3d/%-3d/%-2d %10s %6s %7s %5.1f%% %5.0fx\n",
          static_cast<unsigned long long>(f.seed), f.length_m, f.width_m,
          f.cross_corridor ? "yes" : "no", f.path_m, f.path_completed ? "yes" : "no", f.ate_rms_m,
          f.ate_max_m, f.ate_aligned_rms_m, f.rotation_rms_deg, f.odometry_ate_rms_m,
          f.relative_trans_m, f.relative_trans_kuemmerle_m, 100.0 * f.walls_within,
          100.0 * f.walls_within_aligned, static_cast<unsigned long long>(f.loop_closures),
          f.truth_closures.right, f.truth_closures.wrong, f.truth_closures.wrong_satisfied,
          f.truth_closures.wrong_kept, VerdictText(f), OtherPassesText(f).c_str(),
          BrokenText(f).c_str(), 100.0 * f.weak_share,
          f.wall_seconds > 0.0 ? f.sim_seconds / f.wall_seconds : 0.0);
      std::fflush(stdout);
    }
  }
  std::vector<double> ate;
  std::vector<double> aligned;
  std::vector<double> walls;
  int wrong = 0;
  int wrong_satisfied = 0;
  int wrong_kept = 0;
  int consistent = 0;
  int judged = 0;
  int broken_judged = 0;
  int broken_flagged = 0;
  int broken_flagged_either = 0;
  int other_passes_consistent = 0;
  for (const BuildingFigures& f : all) {
    broken_judged += f.broken_judged;
    broken_flagged += f.broken_flagged;
    broken_flagged_either += f.broken_flagged_other_passes;
    other_passes_consistent += f.broken_judged > 0 && f.other_passes_consistent ? 1 : 0;
    ate.push_back(f.ate_rms_m);
    aligned.push_back(f.ate_aligned_rms_m);
    walls.push_back(f.walls_within);
    wrong += f.truth_closures.wrong;
    wrong_satisfied += f.truth_closures.wrong_satisfied;
    wrong_kept += f.truth_closures.wrong_kept;
    consistent += f.consistent ? 1 : 0;
    judged += f.judged ? 1 : 0;
  }
  const double worst = *std::max_element(ate.begin(), ate.end());
  const double fewest_walls = *std::min_element(walls.begin(), walls.end());
  if (args.json) {
    std::printf(
        "{\"seed\": %llu, \"sensor\": \"%s\", \"loop_closure\": %s, \"hand_placed\": %s, "
        "\"people\": %d, \"spurious_return_share\": %.4f, \"buildings\": [",
        static_cast<unsigned long long>(options.seed), laser ? "laser180" : "tmini",
        options.loop_closure ? "true" : "false", options.hand_placed ? "true" : "false",
        options.people, options.spurious_return_share);
    for (std::size_t i = 0; i < all.size(); ++i) {
      const BuildingFigures& f = all[i];
      std::printf(
          "%s{\"seed\": %llu, \"length_m\": %.2f, \"width_m\": %.2f, \"cross_corridor\": %s, "
          "\"path_m\": %.2f, \"path_completed\": %s, \"scans\": %d, \"sim_seconds\": %.2f, "
          "\"wall_seconds\": %.3f, \"ate_rms_m\": %.4f, \"ate_max_m\": %.4f, "
          "\"rotation_rms_deg\": %.3f, \"odometry_ate_rms_m\": %.4f, "
          "\"ate_aligned_rms_m\": %.4f, \"walls_within_aligned\": %.4f, "
          "\"relations\": %d, \"relative_trans_m\": %.4f, \"relative_trans_kuemmerle_m\": %.4f, "
          "\"relative_rot_deg\": %.3f, \"walls_within\": %.4f, "
          "\"loop_closures\": %llu, \"closures_right\": %d, \"closures_wrong\": %d, "
          "\"closures_wrong_satisfied\": %d, \"closures_wrong_kept\": %d, "
          "\"closures_unknown\": %d, \"verdict_judged\": %s, "
          "\"consistent\": %s, "
          "\"disagreeing_places\": %d, \"disagreeing_share\": %.4f, "
          "\"other_passes_consistent\": %s, \"other_passes_places\": %d, "
          "\"other_passes_mean_agreement\": %.4f, "
          "\"broken_judged\": %d, \"broken_flagged\": %d, "
          "\"broken_flagged_with_other_passes\": %d, "
          "\"weakly_constrained_share\": %.4f}",
          i == 0 ? "" : ", ", static_cast<unsigned long long>(f.seed), f.length_m, f.width_m,
          f.cross_corridor ? "true" : "false", f.path_m, f.path_completed ? "true" : "false",
          f.scans, f.sim_seconds, f.wall_seconds, f.ate_rms_m, f.ate_max_m, f.rotation_rms_deg,
          f.odometry_ate_rms_m, f.ate_aligned_rms_m, f.walls_within_aligned, f.relations,
          f.relative_trans_m, f.relative_trans_kuemmerle_m, f.relative_rot_deg, f.walls_within,
          static_cast<unsigned long long>(f.loop_closures), f.truth_closures.right,
          f.truth_closures.wrong, f.truth_closures.wrong_satisfied, f.truth_closures.wrong_kept,
          f.truth_closures.unknown, f.judged ? "true" : "false", f.consistent ? "true" : "false",
          f.disagreeing_places, f.disagreeing_share, f.other_passes_consistent ? "true" : "false",
          f.other_passes_places, f.other_passes_mean_agreement, f.broken_judged, f.broken_flagged,
          f.broken_flagged_other_passes, f.weak_share);
    }
    std::printf(
        "], \"median_ate_rms_m\": %.4f, \"worst_ate_rms_m\": %.4f, "
        "\"median_ate_aligned_rms_m\": %.4f, \"worst_ate_aligned_rms_m\": %.4f, "
        "\"median_walls_within\": %.4f, \"fewest_walls_within\": %.4f, "
        "\"closures_wrong\": %d, \"closures_wrong_satisfied\": %d, "
        "\"closures_wrong_kept\": %d, \"judged_buildings\": %d, "
        "\"consistent_buildings\": %d, \"other_passes_consistent_buildings\": %d, "
        "\"broken_judged\": %d, \"broken_flagged\": %d, "
        "\"broken_flagged_with_other_passes\": %d}\n",
        Median(ate), worst, Median(aligned), *std::max_element(aligned.begin(), aligned.end()),
        Median(walls), fewest_walls, wrong, wrong_satisfied, wrong_kept, judged, consistent,
        other_passes_consistent, broken_judged, broken_flagged, broken_flagged_either);
  } else {
    std::printf(
        "ATE rms: median %.3f m, worst %.3f m (aligned: %.3f m, %.3f m); walls within 10 cm: "
        "median %.1f%%, fewest "
        "%.1f%%; %d wrong loop closures in all, %d of them satisfied by the final graph, %d "
        "kept (the graph follows them away from the truth); %s%s\n"
        "(aligned: after the rigid motion that best fits the trajectory to the truth; rel C / K: "
        "mean relation error in Cartographer's and Kuemmerle's composition, %s; "
        "walls: the share of the map's occupied cells within 10 cm of the world's walls, as "
        "placed and aligned; right/bad/sat/kept: loop closures within 20 cm and 1 deg of the "
        "truth, not, wrong but satisfied by the final graph within the same bounds, and of "
        "those the ones where the graph is outside the bounds of the truth; passes: the "
        "verdict of every node against the map without its own stretch of the path; broken: "
        "of the map's copies broken on purpose (the second half of the path and its submaps "
        "turned by 3 deg about the node halfway along it, or slid 1 m along its heading), "
        "those the verdict flagged, those it or the other passes flagged, of those judged; "
        "weak: scans below a translation information ratio of 0.05)\n",
        Median(ate), worst, Median(aligned), *std::max_element(aligned.begin(), aligned.end()),
        100.0 * Median(walls), 100.0 * fewest_walls, wrong, wrong_satisfied, wrong_kept,
        (judged == 0 ? std::string("no map verdict (local SLAM alone on the T-mini Pro floors)")
                     : std::to_string(consistent) + " of " + std::to_string(judged) +
                           " maps judged consistent by the map verdict")
            .c_str(),
        broken_judged == 0
            ? ""
            : ("; against the other passes " + std::to_string(other_passes_consistent) +
               " consistent; of the " + std::to_string(broken_judged) +
               " copies broken on purpose the verdict flagged " + std::to_string(broken_flagged) +
               ", with the other passes " + std::to_string(broken_flagged_either))
                  .c_str(),
        laser ? "pairs 1 s and 5 s apart and where the path comes back" : "pairs 10 s apart");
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

  CLI::App* slam = bench->add_subcommand(
      "slam",
      "SLAM on generated office floors (corridors 30-80 m, loops, rooms, glass) with the "
      "T-mini Pro and LIMO base models, or a 180-degree laser replayed as a CARMEN log: ATE, "
      "relation errors, walls, loop closures right and wrong, map verdict per floor");
  auto slam_args = std::make_shared<BenchSlamArgs>();
  slam->add_option("--buildings", slam_args->options.buildings, "Floors to generate and map")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  slam->add_option("--seed", slam_args->options.seed, "Seed of the first floor (then +1, +2, ...)")
      ->capture_default_str();
  slam->add_flag("--json", slam_args->json, "Print one JSON object instead of a table");
  slam->add_option("--out", slam_args->options.out,
                   "Write each floor's world file to DIR (office-<seed>.world, for demo --world); "
                   "laser180: also its office-<seed>.clf and .relations, for replay and eval");
  slam->add_flag("--no-loop-closure", slam_args->no_loop_closure, "Local SLAM alone");
  slam->add_option("--sensor", slam_args->sensor,
                   "tmini: the simulated LIMO (demo options); laser180: a 180-degree 5 Hz laser "
                   "with the Freiburg logs' odometry noise, written as a CARMEN log and replayed")
      ->capture_default_str();
  slam->add_option("--config", slam_args->config,
                   "TOML options of the SLAM: laser180, the options to replay the logs with "
                   "(default: the built-in config/freiburg.toml); tmini, instead of the demo's "
                   "(for instance config/sim-robot.toml)")
      ->check(CLI::ExistingFile);
  slam->add_option("--people", slam_args->options.people,
                   "laser180: people walking to and fro along the path's legs in every log")
      ->check(CLI::Range(0, 100))
      ->capture_default_str();
  slam->add_option("--spurious-returns", slam_args->options.spurious_return_share,
                   "laser180: the share of readings replaced by a spurious shorter range")
      ->check(CLI::Range(0.0, 0.5))
      ->capture_default_str();
  slam->add_flag("--hand-placed", slam_args->options.hand_placed,
                 "tmini: put the robot down on each floor as by hand, up to 3 cm and 3 degrees "
                 "off its start (the floor's seed as demo --placement-seed), not exactly at it");
  slam->callback([slam_args, exit_code] { *exit_code = RunBenchSlam(*slam_args); });
}

}  // namespace app
