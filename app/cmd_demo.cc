// limo-mapper demo: the embedded default that runs on any machine. The simulated LIMO
// drives a scripted path through a furnished flat (the world compiled into the binary, or
// --world FILE), the real lidar and chassis drivers decode the simulated bytes and frames,
// local and global SLAM map it (loop closure included, as on the robot), and the demo
// writes the map and prints how far the trajectory is from
// the simulated truth and how well the map's walls match the world's.

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <Eigen/Core>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "app/commands.h"
#include "app/demo_sim.h"
#include "app/demo_world.h"
#include "app/map_files.h"
#include "app/relations_metric.h"
#include "app/replay.h"
#include "app/replay_outputs.h"
#include "app/slam_config.h"
#include "app/trajectory_file.h"
#include "core/scan_matcher_2d.h"

namespace app {
namespace {

struct DemoArgs {
  std::string world;  // empty: the embedded world
  std::string out = "out/demo";
  bool json = false;
  std::string solver = "static_lm";
  int waypoints = 0;         // 0: the whole path
  double max_seconds = 0.0;  // 0: until the path ends
  bool no_loop_closure = false;
  std::string data_dir = "../shared/data";  // where the Freiburg logs may be
  bool skip_dataset = false;
  uint64_t placement_seed = 0;
  std::string config;         // TOML SLAM options instead of the demo's (empty: the demo's)
  bool solver_given = false;  // --solver on the command line: it wins over the config's
};

// A string as a JSON string literal (the paths we print).
std::string JsonString(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buffer[8];
      std::snprintf(buffer, sizeof(buffer), "\\u%04x", static_cast<unsigned char>(c));
      out += buffer;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

// The map (map.pgm + map.yaml, map.png), the map with the estimated trajectory over the true
// one (trajectory.png), and both trajectories as text (trajectory.txt, ground_truth.txt;
// time in simulated seconds from the first scan, poses in the map frame).
bool WriteDemoOutputs(const std::string& dir, const DemoResult& r, std::vector<std::string>* files,
                      std::string* error) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) {
    *error = "cannot create " + dir + ": " + ec.message();
    return false;
  }
  if (!WriteRosMap(r.map, dir, "map", error)) return false;
  files->push_back(dir + "/map.pgm");
  files->push_back(dir + "/map.yaml");
  if (!WriteMapPng(r.map, dir + "/map.png", error)) return false;
  files->push_back(dir + "/map.png");
  std::vector<Eigen::Vector2d> estimate;
  std::vector<Eigen::Vector2d> truth;
  std::vector<TrajectoryEntry> estimate_entries;
  std::vector<TrajectoryEntry> truth_entries;
  const int64_t t0 = r.scans.front().time_ns;
  for (const DemoScanRecord& s : r.scans) {
    const double t = static_cast<double>(s.time_ns - t0) * 1e-9;
    estimate.emplace_back(s.slam.x, s.slam.y);
    truth.emplace_back(s.truth.x, s.truth.y);
    estimate_entries.push_back({t, s.slam.x, s.slam.y, s.slam.theta});
    truth_entries.push_back({t, s.truth.x, s.truth.y, s.truth.theta});
  }
  if (!WriteTrajectoryPng(r.map, estimate, dir + "/trajectory.png", error, truth)) return false;
  files->push_back(dir + "/trajectory.png");
  if (!WriteTrajectoryFile(dir + "/trajectory.txt", estimate_entries, error)) return false;
  files->push_back(dir + "/trajectory.txt");
  if (!WriteTrajectoryFile(dir + "/ground_truth.txt", truth_entries, error)) return false;
  files->push_back(dir + "/ground_truth.txt");
  return true;
}

// The translation information ratios of the matched scans, summarised as replay does.
ConstraintSummary DemoConstraints(const DemoResult& r) {
  std::vector<float> ratios;
  ratios.reserve(r.scans.size());
  for (const DemoScanRecord& s : r.scans) {
    ratios.push_back(s.status == core::LocalSlam2D::ScanStatus::kMatched
                         ? static_cast<float>(s.translation_information_ratio)
                         : -1.f);
  }
  return SummarizeConstraints(ratios);
}

// `solver`: the backend the simulation's SLAM used.
void PrintJson(const DemoArgs& args, std::string_view solver, const std::string& world_name,
               const DemoResult& r, const std::vector<std::string>& files,
               const std::string& dataset_json) {
  auto error_object = [](const TrajectoryError& e) {
    char buffer[256];
    std::snprintf(buffer, sizeof(buffer),
                  "{\"rms_m\": %.6f, \"max_m\": %.6f, \"final_m\": %.6f, "
                  "\"rotation_rms_deg\": %.6f}",
                  e.translation_rms_m, e.translation_max_m, e.translation_final_m,
                  e.rotation_rms_deg);
    return std::string(buffer);
  };
  std::string file_list = "[";
  for (std::size_t i = 0; i < files.size(); ++i) {
    file_list += (i > 0 ? ", " : "") + JsonString(files[i]);
  }
  file_list += "]";
  const WallMatch& w = r.wall_match;
  const ConstraintSummary constraints = DemoConstraints(r);
  std::printf(
      "{\"world\": %s, \"placed_start\": {\"x\": %.4f, \"y\": %.4f, \"theta_deg\": %.4f}, "
      "\"solver\": %s, \"scans\": %zu, \"sim_seconds\": %.3f, "
      "\"wall_seconds\": %.3f, \"path_length_m\": %.3f, \"waypoints_reached\": %d, "
      "\"waypoints_total\": %d, \"path_completed\": %s, \"stopped_by_limit\": %s, "
      "\"loop_closure\": %s, \"loop_closures\": %llu, \"ate\": %s, \"odometry_ate\": %s, "
      "\"wall_match\": {\"occupied_cells\": %d, \"fraction_within_0_10_m\": %.6f, "
      "\"mean_distance_m\": %.6f, \"p95_distance_m\": %.6f, \"coverage\": %.6f, "
      "\"wall_samples_seen\": %d, \"wall_samples_total\": %d}, "
      "\"lidar_revolutions\": %llu, \"lidar_checksum_errors\": %llu, "
      "\"chassis_commands\": %llu, \"odometry_samples\": %llu, "
      "\"constraint_ratio_median\": %.4f, \"constraint_ratio_p5\": %.4f, "
      "\"weakly_constrained_share\": %.4f, \"out_dir\": %s, "
      "\"files\": %s, \"intel\": %s}\n",
      JsonString(world_name).c_str(), r.placed_start.x, r.placed_start.y,
      r.placed_start.theta * 180.0 / M_PI, JsonString(std::string(solver)).c_str(), r.scans.size(),
      r.sim_seconds, r.wall_seconds, r.path_length_m, r.waypoints_reached, r.waypoints_total,
      r.path_completed ? "true" : "false", r.stopped_by_limit ? "true" : "false",
      r.pose_graph != nullptr ? "true" : "false",
      static_cast<unsigned long long>(
          r.pose_graph != nullptr ? r.pose_graph->counters().loop_constraints : 0),
      error_object(r.slam_error).c_str(), error_object(r.odometry_error).c_str(), w.occupied_cells,
      w.fraction_within, w.mean_distance_m, w.p95_distance_m, w.coverage, w.samples_seen,
      w.samples_total, static_cast<unsigned long long>(r.lidar_revolutions),
      static_cast<unsigned long long>(r.lidar_checksum_errors),
      static_cast<unsigned long long>(r.chassis_commands),
      static_cast<unsigned long long>(r.odometry_samples), constraints.median, constraints.p5,
      constraints.weak_share, JsonString(args.out).c_str(), file_list.c_str(),
      dataset_json.c_str());
}

void PrintText(const std::string& world_name, const DemoResult& r,
               const std::vector<std::string>& files) {
  const WallMatch& w = r.wall_match;
  std::printf("demo: %s, %zu scans over %.1f s simulated (%.1f m, %d/%d waypoints) in %.2f s\n",
              world_name.c_str(), r.scans.size(), r.sim_seconds, r.path_length_m,
              r.waypoints_reached, r.waypoints_total, r.wall_seconds);
  const sim::Pose2D& start = r.world.start;
  std::printf(
      "  put down at (%.3f, %.3f) m, %.2f deg: %+.1f cm, %+.1f cm, %+.2f deg off the world's "
      "start\n",
      r.placed_start.x, r.placed_start.y, r.placed_start.theta * 180.0 / M_PI,
      100.0 * (r.placed_start.x - start.x), 100.0 * (r.placed_start.y - start.y),
      (r.placed_start.theta - start.theta) * 180.0 / M_PI);
  const ConstraintSummary constraints = DemoConstraints(r);
  std::printf(
      "  how well the scans held their translation (lambda_min / lambda_max): median %.3f, "
      "5th percentile %.3f; %.1f%% below %.2f (corridor-like)\n",
      constraints.median, constraints.p5, 100.0 * constraints.weak_share, kWeakConstraintRatio);
  if (r.stopped_by_limit) {
    std::printf("  the path was not finished: the driving time limit ended it\n");
  }
  if (r.pose_graph != nullptr) {
    std::printf("  global SLAM: %llu loop closures, %llu optimizations\n",
                static_cast<unsigned long long>(r.pose_graph->counters().loop_constraints),
                static_cast<unsigned long long>(r.pose_graph->counters().optimizations));
  } else {
    std::printf("  local SLAM alone (--no-loop-closure)\n");
  }
  std::printf("trajectory error against the simulated truth (nothing aligned):\n");
  std::printf("  slam:     ATE rms %.3f m, max %.3f m, final %.3f m, rotation rms %.2f deg\n",
              r.slam_error.translation_rms_m, r.slam_error.translation_max_m,
              r.slam_error.translation_final_m, r.slam_error.rotation_rms_deg);
  std::printf("  odometry: ATE rms %.3f m, max %.3f m, final %.3f m, rotation rms %.2f deg\n",
              r.odometry_error.translation_rms_m, r.odometry_error.translation_max_m,
              r.odometry_error.translation_final_m, r.odometry_error.rotation_rms_deg);
  std::printf("map against the world's walls:\n");
  std::printf(
      "  %d occupied cells (p > 0.65): %.1f%% within 0.10 m of a wall, mean %.3f m, "
      "p95 %.3f m\n",
      w.occupied_cells, 100.0 * w.fraction_within, w.mean_distance_m, w.p95_distance_m);
  std::printf(
      "  coverage: %.1f%% of the %d wall samples (every 5 cm) the lidar saw have an "
      "occupied cell within 0.10 m\n",
      100.0 * w.coverage, w.samples_seen);
  std::printf("wrote:");
  for (const std::string& f : files) std::printf(" %s", f.c_str());
  std::printf("\n");
}

// The recorded-data part: where the Intel Research Lab log and its relations are at hand
// (--data-dir, by default ../shared/data), replays it with the built-in Freiburg options,
// writes its map and trajectory to <out>/intel and scores it with the relations metric.
// Returns false on a failure (not when the log is absent); *json gets the "intel" value
// (null when skipped).
bool RunDatasetDemo(const DemoArgs& args, std::string* json) {
  *json = "null";
  if (args.skip_dataset) return true;
  const std::string log = args.data_dir + "/intel/intel.clf.bz2";
  const std::string relations_path = args.data_dir + "/intel/intel.relations";
  std::error_code ec;
  if (!std::filesystem::is_regular_file(log, ec) ||
      !std::filesystem::is_regular_file(relations_path, ec)) {
    if (!args.json) {
      std::printf(
          "recorded data: %s is not here, so the Intel replay is skipped (the Freiburg logs "
          "are not part of the repository; --data-dir names their folder)\n",
          log.c_str());
    }
    return true;
  }
  ReplayOptions options;
  options.log_path = log;
  std::string error;
  SlamOptions slam;
  if (!ParseSlamOptions(EmbeddedFreiburgConfig(), kEmbeddedFreiburgConfigName, &slam, &error)) {
    std::fprintf(stderr, "limo-mapper demo: %s\n", error.c_str());
    return false;
  }
  options.slam = slam.local;
  options.pose_graph = slam.pose_graph;
  options.slam.ceres_scan_matcher.solver =
      args.solver == "ceres" ? core::ScanMatchSolver::kCeres : core::ScanMatchSolver::kStaticLm;
  const bool tty = !args.json && isatty(fileno(stderr)) != 0;
  if (tty) {
    options.progress = [](double fraction, uint64_t scans) {
      PrintProgress(stderr, "intel", fraction, scans);
    };
  }
  ReplayResult result;
  const bool ok = RunReplay(options, &result, &error);
  if (tty) std::fputc('\n', stderr);
  if (!ok) {
    std::fprintf(stderr, "limo-mapper demo: %s\n", error.c_str());
    return false;
  }
  ReplayOutputs outputs;
  const std::string out = args.out + "/intel";
  std::vector<Relation> relations;
  if (!WriteReplayOutputs(out, result, true, &outputs, &error) ||
      !ReadRelationsFile(relations_path, &relations, &error)) {
    std::fprintf(stderr, "limo-mapper demo: %s\n", error.c_str());
    return false;
  }
  RelationsMetricOptions metric_options;
  const std::optional<RelationsMetricResult> all =
      ComputeRelationsMetric(relations, result.trajectory, metric_options, &error);
  metric_options.max_scan_gap = 50;
  const std::optional<RelationsMetricResult> near =
      all ? ComputeRelationsMetric(relations, result.trajectory, metric_options, &error)
          : std::nullopt;
  if (!all || !near) {
    std::fprintf(stderr, "limo-mapper demo: %s\n", error.c_str());
    return false;
  }
  const double factor = result.data_seconds / result.wall_seconds;
  const uint64_t loop_closures =
      result.pose_graph != nullptr ? result.pose_graph->counters().loop_constraints : 0;
  char buffer[768];
  std::snprintf(buffer, sizeof(buffer),
                "{\"log\": %s, \"scans\": %llu, \"data_seconds\": %.3f, \"wall_seconds\": %.3f, "
                "\"realtime_factor\": %.1f, \"mean_scan_us\": %.1f, \"p99_scan_us\": %.1f, "
                "\"relations\": %zu, \"trans_abs_mean\": %.6f, \"trans_abs_std\": %.6f, "
                "\"rot_abs_mean_deg\": %.6f, \"near_relations\": %zu, "
                "\"near_trans_abs_mean\": %.6f, \"near_rot_abs_mean_deg\": %.6f, "
                "\"loop_closures\": %llu, \"out_dir\": %s}",
                JsonString(log).c_str(), static_cast<unsigned long long>(result.scans),
                result.data_seconds, result.wall_seconds, factor, result.mean_scan_us,
                result.p99_scan_us, all->used, all->trans_abs_m.mean, all->trans_abs_m.std,
                all->rot_abs_deg.mean, near->used, near->trans_abs_m.mean, near->rot_abs_deg.mean,
                static_cast<unsigned long long>(loop_closures), JsonString(out).c_str());
  *json = buffer;
  if (!args.json) {
    std::printf("recorded data: the Intel Research Lab log (%s), local and global SLAM with %s\n",
                log.c_str(), std::string(kEmbeddedFreiburgConfigName).c_str());
    std::printf(
        "  %llu scans, %.0f s of data in %.2f s: %.0fx real time (mean %.0f us, "
        "p99 %.0f us per scan)\n",
        static_cast<unsigned long long>(result.scans), result.data_seconds, result.wall_seconds,
        factor, result.mean_scan_us, result.p99_scan_us);
    std::printf(
        "  relations (%zu): %.4f +- %.4f m, %.3f deg; at most 50 scans apart (%zu): "
        "%.4f m, %.3f deg\n",
        all->used, all->trans_abs_m.mean, all->trans_abs_m.std, all->rot_abs_deg.mean, near->used,
        near->trans_abs_m.mean, near->rot_abs_deg.mean);
    std::printf(
        "  %llu loop closures (Cartographer with loop closure, Hess et al. 2016: 0.0229 m and "
        "0.453 deg; its local SLAM alone: 1.38 m and 0.0155 m; raw odometry "
        "7.37 m and 0.0235 m)\n",
        static_cast<unsigned long long>(loop_closures));
    std::printf("  wrote %s/: map.pgm, map.yaml, map.png, trajectory.png, trajectory.txt\n",
                out.c_str());
  }
  return true;
}

// The simulated part of the demo: world, models, drivers, SLAM, metrics, files. Returns the
// exit code. The recorded-data part (RunDatasetDemo) runs after it.
int RunSimulatedDemo(const DemoArgs& args) {
  DemoOptions options = DefaultDemoOptions(args.world);
  std::string world_name = args.world;
  if (args.world.empty()) {
    world_name = std::string(kEmbeddedDemoWorldName);
    options.world_path = world_name;
    options.world_text = std::string(EmbeddedDemoWorld());
  }
  if (!args.config.empty()) {
    SlamOptions slam;
    std::string error;
    if (!LoadSlamOptions(args.config, &slam, &error)) {
      std::fprintf(stderr, "limo-mapper demo: %s\n", error.c_str());
      return kExitUsage;
    }
    options.slam = slam.local;
    options.pose_graph = slam.pose_graph;
  }
  options.max_waypoints = args.waypoints;
  options.max_sim_seconds = args.max_seconds;
  options.pose_graph.enabled = options.pose_graph.enabled && !args.no_loop_closure;
  options.placement_seed = args.placement_seed;
  if (args.config.empty() || args.solver_given) {
    options.slam.ceres_scan_matcher.solver =
        args.solver == "ceres" ? core::ScanMatchSolver::kCeres : core::ScanMatchSolver::kStaticLm;
  }
  if (!args.json) {
    // A line that rewrites itself on a terminal; one line per 20 s simulated in a log.
    const bool tty = isatty(fileno(stderr)) != 0;
    options.progress = [tty](double sim_seconds, uint64_t scans) {
      const int second = static_cast<int>(std::lround(sim_seconds));
      if (!tty && second % 20 != 0) return;
      std::fprintf(
          stderr,
          tty ? "\rdemo: %5.1f s simulated, %llu scans" : "demo: %5.1f s simulated, %llu scans\n",
          sim_seconds, static_cast<unsigned long long>(scans));
      std::fflush(stderr);
    };
  }
  DemoResult result;
  std::string error;
  const bool ok = RunDemoSimulation(options, &result, &error);
  if (!args.json && isatty(fileno(stderr)) != 0) std::fputs("\n", stderr);
  if (!ok) {
    std::fprintf(stderr, "limo-mapper demo: %s\n", error.c_str());
    return kExitFailure;
  }
  std::vector<std::string> files;
  if (!WriteDemoOutputs(args.out, result, &files, &error)) {
    std::fprintf(stderr, "limo-mapper demo: %s\n", error.c_str());
    return kExitFailure;
  }
  std::string dataset_json;
  if (args.json) {
    if (!RunDatasetDemo(args, &dataset_json)) return kExitFailure;
    PrintJson(args, core::ScanMatchSolverName(options.slam.ceres_scan_matcher.solver), world_name,
              result, files, dataset_json);
  } else {
    PrintText(world_name, result, files);
    if (!RunDatasetDemo(args, &dataset_json)) return kExitFailure;
  }
  return kExitOk;
}

}  // namespace

void AddDemoCommand(CLI::App& parent, int* exit_code) {
  auto args = std::make_shared<DemoArgs>();
  CLI::App* demo = parent.add_subcommand(
      "demo",
      "simulated LIMO through a furnished flat: the real drivers and SLAM map it; prints "
      "the trajectory error and the wall match, writes the map");
  demo->add_option("--world", args->world,
                   "world file (sim_hal/world_file.h format; default: the built-in "
                   "apartment.world)");
  demo->add_option("--out", args->out, "output folder")->capture_default_str();
  demo->add_flag("--json", args->json, "print one JSON object instead of text");
  demo->add_option("--solver", args->solver, "scan-matching solver")
      ->check(CLI::IsMember({"static_lm", "ceres"}))
      ->capture_default_str();
  demo->add_option("--waypoints", args->waypoints,
                   "follow only the first N waypoints of the path (0: all of them)")
      ->check(CLI::Range(0, 100000))
      ->capture_default_str();
  demo->add_option("--max-seconds", args->max_seconds,
                   "stop driving after this many simulated seconds (0: drive the whole path, "
                   "giving up only at three times the time it needs)")
      ->check(CLI::Range(0.0, 1e6))
      ->capture_default_str();
  demo->add_flag("--no-loop-closure", args->no_loop_closure,
                 "local SLAM alone (no global SLAM behind it)");
  demo->add_option("--data-dir", args->data_dir,
                   "folder of the Freiburg logs (intel/intel.clf.bz2 and its relations); "
                   "the Intel replay is skipped when they are not there")
      ->capture_default_str();
  demo->add_flag("--skip-dataset", args->skip_dataset, "run the simulation only");
  demo->add_option("--placement-seed", args->placement_seed,
                   "0: put the robot down exactly at the world's start; N > 0: up to 3 cm and "
                   "3 degrees off it, as by hand, drawn from N")
      ->capture_default_str();
  demo->add_option("--config", args->config,
                   "TOML options of the SLAM ([trajectory_builder_2d], [pose_graph]) instead of "
                   "the demo's, for instance config/limo-mapper.toml (its solver unless --solver "
                   "is given)")
      ->check(CLI::ExistingFile);
  demo->callback([args, exit_code, demo] {
    args->solver_given = demo->count("--solver") > 0;
    *exit_code = RunSimulatedDemo(*args);
  });
}

}  // namespace app
