// limo-mapper replay LOG: local SLAM over a recorded CARMEN log (app/replay.h) or a raw
// recording of `limo-mapper run` (app/raw_replay.h; told apart by the file's first bytes),
// writing the map, the trajectory and their images to --out, with a progress line on a
// terminal and a JSON summary with --json.

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "app/commands.h"
#include "app/raw_replay.h"
#include "app/replay.h"
#include "app/replay_outputs.h"
#include "app/slam_config.h"
#include "app/trajectory_file.h"
#include "core/scan_matcher_2d.h"
#include "sim_hal/raw_log.h"

namespace app {
namespace {

struct ReplayArgs {
  std::string log;
  std::string config;
  std::string solver;
  std::string out = "out/replay";
  bool json = false;
  bool no_images = false;
};

int RunReplayCommand(const ReplayArgs& args) {
  const bool raw = sim::HasRawLogMagic(args.log);
  ReplayOptions options;
  RawReplayOptions raw_options;
  options.log_path = args.log;
  raw_options.log_path = args.log;
  if (!args.config.empty()) {
    std::string error;
    if (!LoadLocalSlamOptions(args.config, &options.slam, &error)) {
      std::fprintf(stderr, "limo-mapper replay: %s\n", error.c_str());
      return kExitUsage;
    }
    raw_options.slam = options.slam;
  }
  if (!args.solver.empty()) {
    const std::optional<core::ScanMatchSolver> solver = core::ParseScanMatchSolver(args.solver);
    if (!solver.has_value()) {
      std::fprintf(stderr, "limo-mapper replay: --solver '%s' is not static_lm or ceres\n",
                   args.solver.c_str());
      return kExitUsage;
    }
    options.slam.ceres_scan_matcher.solver = *solver;
    raw_options.solver = *solver;
  }
  const bool tty = isatty(fileno(stderr)) != 0;
  if (tty) {
    options.progress = [](double fraction, uint64_t scans) {
      PrintProgress(stderr, "replay", fraction, scans);
    };
    raw_options.progress = options.progress;
  }
  ReplayResult result;
  std::string error;
  const bool ok =
      raw ? RunRawReplay(raw_options, &result, &error) : RunReplay(options, &result, &error);
  if (!ok) {
    if (tty) std::fputc('\n', stderr);
    std::fprintf(stderr, "limo-mapper replay: %s\n", error.c_str());
    return kExitFailure;
  }
  if (tty) {
    PrintProgress(stderr, "replay", 1.0, result.scans);
    std::fputc('\n', stderr);
  }
  ReplayOutputs outputs;
  if (!WriteReplayOutputs(args.out, result, !args.no_images, &outputs, &error)) {
    std::fprintf(stderr, "limo-mapper replay: %s\n", error.c_str());
    return kExitFailure;
  }
  const double factor = result.wall_seconds > 0.0 ? result.data_seconds / result.wall_seconds : 0.0;
  const int submaps = result.slam->submaps().num_submaps_created();
  const core::ScanMatchSolver solver = result.slam->options().ceres_scan_matcher.solver;
  if (args.json) {
    std::printf(
        "{\"scans\": %llu, \"data_seconds\": %.3f, \"wall_seconds\": %.3f, "
        "\"realtime_factor\": %.1f, \"mean_scan_us\": %.1f, \"p99_scan_us\": %.1f, "
        "\"submaps\": %d, \"inserted\": %llu, \"match_failures\": %llu, "
        "\"mean_solver_iterations\": %.2f, \"solver\": \"%s\", \"format\": \"%s\", "
        "\"pose_digest\": \"%016llx\", \"pose_count\": %llu, \"out\": \"%s\"}\n",
        static_cast<unsigned long long>(result.scans), result.data_seconds, result.wall_seconds,
        factor, result.mean_scan_us, result.p99_scan_us, submaps,
        static_cast<unsigned long long>(result.counters.inserted),
        static_cast<unsigned long long>(result.counters.match_failures),
        result.mean_solver_iterations, std::string(core::ScanMatchSolverName(solver)).c_str(),
        raw ? "raw" : "carmen", static_cast<unsigned long long>(result.pose_digest),
        static_cast<unsigned long long>(result.pose_count), args.out.c_str());
  } else {
    std::printf("replayed %s\n", args.log.c_str());
    std::printf("  %llu scans, %.1f s of data in %.2f s: %.0fx real time\n",
                static_cast<unsigned long long>(result.scans), result.data_seconds,
                result.wall_seconds, factor);
    std::printf("  per scan: mean %.1f us, p99 %.1f us, max %.1f us; %.2f solver iterations\n",
                result.mean_scan_us, result.p99_scan_us, result.max_scan_us,
                result.mean_solver_iterations);
    std::printf("  %d submaps, %llu scans inserted, %llu match failures\n", submaps,
                static_cast<unsigned long long>(result.counters.inserted),
                static_cast<unsigned long long>(result.counters.match_failures));
    std::printf(
        "  local SLAM alone: %.2f s on one core; lines out of time order: %llu; ODOM "
        "lines behind the scans skipped: %llu\n",
        result.slam_seconds, static_cast<unsigned long long>(result.out_of_order_lines),
        static_cast<unsigned long long>(result.odometry_skipped));
    std::printf("  laser mounting %s: x %.3f m, y %.3f m, yaw %.4f rad\n",
                raw ? "(SLAM options)" : "from the log", result.mounting.x, result.mounting.y,
                result.mounting.yaw);
    std::printf("  pose digest %016llx over %llu poses\n",
                static_cast<unsigned long long>(result.pose_digest),
                static_cast<unsigned long long>(result.pose_count));
    std::printf("%s", result.log_summary.c_str());
    for (const std::string& file : outputs.files) std::printf("  wrote %s\n", file.c_str());
  }
  return kExitOk;
}

}  // namespace

void AddReplayCommand(CLI::App& parent, int* exit_code) {
  auto args = std::make_shared<ReplayArgs>();
  CLI::App* replay = parent.add_subcommand(
      "replay",
      "Run local SLAM over a recorded CARMEN log (plain or .bz2) or a raw recording of "
      "`limo-mapper run` (.lmlog); write map and trajectory");
  replay
      ->add_option("LOG", args->log,
                   "a CARMEN log (FLASER/ROBOTLASER1/ODOM lines), or any file of a raw "
                   "recording session (the whole session is replayed)")
      ->required()
      ->check(CLI::ExistingFile);
  replay
      ->add_option("--config", args->config,
                   "TOML options ([trajectory_builder_2d]); a raw recording's own config "
                   "is the default")
      ->check(CLI::ExistingFile);
  replay->add_option("--solver", args->solver,
                     "scan-matcher backend: static_lm (default) or ceres");
  replay
      ->add_option("--out", args->out,
                   "output folder: map.pgm, map.yaml, map.png, trajectory.png, trajectory.txt")
      ->capture_default_str();
  replay->add_flag("--json", args->json, "print one JSON object with the figures");
  replay->add_flag("--no-images", args->no_images, "write trajectory.txt only");
  replay->callback([args, exit_code] { *exit_code = RunReplayCommand(*args); });
}

}  // namespace app
