// limo-mapper replay LOG: local and global SLAM over a recorded CARMEN log (app/replay.h) or a raw
// recording of `limo-mapper run` (app/raw_replay.h; a file whose first bytes are the
// recording magic or whose name ends in .lmlog), writing the map, the trajectory and their
// images to --out, with a progress line on a terminal and a JSON summary with --json. Only a
// regular file is read (a FIFO or a device would never end); a raw recording's gaps are
// warnings on stderr and a list in the JSON, the exit code staying 0
// (docs/recording_format.md).

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "app/atomic_file.h"
#include "app/commands.h"
#include "app/control_protocol.h"
#include "app/preflight.h"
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
  bool no_loop_closure = false;
};

// Loop closures that the optimized graph satisfies within Hess et al.'s bounds.
constexpr double kLoopTranslationBound = 0.20;             // metres
constexpr double kLoopRotationBound = 1.0 * M_PI / 180.0;  // radians

struct GlobalFigures {
  bool on = false;
  core::PoseGraph2D::Counters counters;
  int satisfied = 0;
  double precision = 0.0;
  std::string warnings;
  std::string kernel;  // the loss on loop closures, "huber" or "dcs"
};

GlobalFigures Figures(const ReplayResult& result) {
  GlobalFigures f;
  if (result.pose_graph == nullptr) return f;
  f.on = true;
  f.counters = result.pose_graph->counters();
  f.satisfied =
      result.pose_graph->CountSatisfiedLoopConstraints(kLoopTranslationBound, kLoopRotationBound);
  f.precision =
      f.counters.loop_constraints > 0
          ? static_cast<double>(f.satisfied) / static_cast<double>(f.counters.loop_constraints)
          : 0.0;
  f.kernel = std::string(core::LoopClosureKernel2DName(
      result.pose_graph->options().optimization_problem.loop_closure_robust_kernel));
  f.warnings = result.pose_graph->warnings();
  for (char& c : f.warnings) {
    if (c == '\n') c = ';';
  }
  return f;
}

// Checks the input before any reader opens it: opened with O_NONBLOCK (a FIFO without a
// writer would block), refused unless a regular file. *raw: a raw recording (its magic, or
// its name: a damaged .lmlog must be reported as one, never parsed as a CARMEN log).
// kExitOk, or the exit code with *error.
int CheckReplayInput(const std::string& path, bool* raw, std::string* error) {
  const int fd = open(path.c_str(), O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    *error = path + ": " + std::strerror(err);
    return err == ENOENT || err == ENOTDIR ? kExitUsage : kExitFailure;
  }
  struct stat st {};
  if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    *error = path + " is not a regular file (" + FileTypeName(st.st_mode) + ")";
    close(fd);
    return kExitUsage;
  }
  std::array<uint8_t, sim::kRawLogMagic.size()> head{};
  ssize_t n = 0;
  do {
    n = read(fd, head.data(), head.size());
  } while (n < 0 && errno == EINTR);
  close(fd);
  const std::string_view ext = sim::kRawLogExtension;
  *raw =
      (n == static_cast<ssize_t>(head.size()) && head == sim::kRawLogMagic) ||
      (path.size() >= ext.size() && path.compare(path.size() - ext.size(), ext.size(), ext) == 0);
  return kExitOk;
}

void WarnGaps(const std::vector<sim::RawLogGap>& gaps) {
  for (const sim::RawLogGap& gap : gaps) {
    std::fprintf(stderr, "limo-mapper replay: warning: %s\n", gap.message.c_str());
  }
}

std::string GapsJson(const std::vector<sim::RawLogGap>& gaps) {
  std::string j = "[";
  for (const sim::RawLogGap& g : gaps) {
    if (j.size() > 1) j += ", ";
    j += "{\"reason\": \"" + std::string(sim::RawLogGapReasonName(g.reason)) +
         "\", \"first\": " + std::to_string(g.first) + ", \"last\": " + std::to_string(g.last) +
         ", \"previous\": " + std::to_string(g.previous) + ", \"next\": " + std::to_string(g.next) +
         ", \"message\": \"" + JsonEscape(g.message) + "\"}";
  }
  return j + "]";
}

int RunReplayCommand(const ReplayArgs& args) {
  bool raw = false;
  {
    std::string error;
    const int code = CheckReplayInput(args.log, &raw, &error);
    if (code != kExitOk) {
      std::fprintf(stderr, "limo-mapper replay: %s\n", error.c_str());
      return code;
    }
  }
  ReplayOptions options;
  RawReplayOptions raw_options;
  options.log_path = args.log;
  raw_options.log_path = args.log;
  if (!args.config.empty()) {
    std::string error;
    SlamOptions slam;
    if (!LoadSlamOptions(args.config, &slam, &error)) {
      std::fprintf(stderr, "limo-mapper replay: %s\n", error.c_str());
      return kExitUsage;
    }
    core::PoseGraphOptions2D checked_graph = slam.pose_graph;
    checked_graph.enabled = checked_graph.enabled && !args.no_loop_closure;
    if (!CheckSlamMemory(slam.local, checked_graph, &error)) {
      std::fprintf(stderr, "limo-mapper replay: %s: the options cannot run here: %s\n",
                   args.config.c_str(), error.c_str());
      return kExitUsage;
    }
    options.slam = slam.local;
    options.pose_graph = slam.pose_graph;
    raw_options.slam = slam.local;
    raw_options.pose_graph = slam.pose_graph;
  }
  if (args.no_loop_closure) options.pose_graph.enabled = false;
  raw_options.no_loop_closure = args.no_loop_closure;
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
    options.global_progress = [](int processed, int added) {
      PrintProgress(stderr, "global SLAM",
                    added > 0 ? static_cast<double>(processed) / added : -1.0,
                    static_cast<uint64_t>(processed));
    };
    raw_options.global_progress = options.global_progress;
  }
  ReplayResult result;
  std::string error;
  const bool ok =
      raw ? RunRawReplay(raw_options, &result, &error) : RunReplay(options, &result, &error);
  if (!ok) {
    if (tty) std::fputc('\n', stderr);
    WarnGaps(result.gaps);
    std::fprintf(stderr, "limo-mapper replay: %s\n", error.c_str());
    return kExitFailure;
  }
  if (tty) {
    PrintProgress(stderr, "replay", 1.0, result.scans);
    std::fputc('\n', stderr);
  }
  WarnGaps(result.gaps);
  ReplayOutputs outputs;
  if (!WriteReplayOutputs(args.out, result, !args.no_images, &outputs, &error)) {
    std::fprintf(stderr, "limo-mapper replay: %s\n", error.c_str());
    for (const std::string& file : outputs.files) {
      std::fprintf(stderr, "limo-mapper replay: written before that: %s\n", file.c_str());
    }
    return kExitFailure;
  }
  const double factor = result.wall_seconds > 0.0 ? result.data_seconds / result.wall_seconds : 0.0;
  const int submaps = result.slam->submaps().num_submaps_created();
  const core::ScanMatchSolver solver = result.slam->options().ceres_scan_matcher.solver;
  const GlobalFigures global = Figures(result);
  const ConstraintSummary constraints = SummarizeConstraints(result.constraint_ratios);
  // The verdict with the loop closures global SLAM accepted and refused.
  std::string verdict_json = MapVerdictJson(outputs.verdict);
  verdict_json.pop_back();
  verdict_json +=
      ", \"loop_closure\": " + std::string(global.on ? "true" : "false") +
      ", \"loop_closures\": " + std::to_string(global.counters.loop_constraints) +
      ", \"loop_satisfied\": " + std::to_string(global.satisfied) +
      ", \"loop_ambiguous\": " + std::to_string(global.counters.loop_ambiguous) +
      ", \"loop_dropped\": " + std::to_string(global.counters.loop_constraints_dropped) + "}";
  if (args.json) {
    std::printf(
        "{\"scans\": %llu, \"data_seconds\": %.3f, \"wall_seconds\": %.3f, "
        "\"realtime_factor\": %.1f, \"mean_scan_us\": %.1f, \"p99_scan_us\": %.1f, "
        "\"submaps\": %d, \"inserted\": %llu, \"match_failures\": %llu, "
        "\"mean_solver_iterations\": %.2f, \"solver\": \"%s\", \"format\": \"%s\", "
        "\"pose_digest\": \"%016llx\", \"pose_count\": %llu, \"out\": \"%s\", "
        "\"loop_closure\": %s, \"nodes\": %llu, \"loop_searches\": %llu, "
        "\"loop_constraints\": %llu, \"loop_ambiguous\": %llu, \"loop_held\": %llu, "
        "\"loop_confirmed\": %llu, \"loop_unconfirmed\": %llu, \"max_search_path\": %.1f, "
        "\"loop_kernel\": \"%s\", "
        "\"loop_downweighted\": %llu, \"loop_rejected\": %llu, \"loop_satisfied\": %d, "
        "\"loop_precision\": %.4f, "
        "\"optimizations\": %llu, \"optimization_seconds\": %.3f, "
        "\"max_optimization_ms\": %.1f, \"matching_seconds\": %.3f, "
        "\"global_wait_seconds\": %.3f, \"global_digest\": \"%016llx\", "
        "\"global_warnings\": \"%s\", \"constraint_ratio_median\": %.4f, "
        "\"constraint_ratio_p5\": %.4f, \"weakly_constrained_share\": %.4f, "
        "\"odometry_scale\": %.4f, \"odometry_scale_metres\": %.1f, "
        "\"gaps\": %s, \"verdict\": %s, \"verdict_other_passes\": %s}\n",
        static_cast<unsigned long long>(result.scans), result.data_seconds, result.wall_seconds,
        factor, result.mean_scan_us, result.p99_scan_us, submaps,
        static_cast<unsigned long long>(result.counters.inserted),
        static_cast<unsigned long long>(result.counters.match_failures),
        result.mean_solver_iterations, std::string(core::ScanMatchSolverName(solver)).c_str(),
        raw ? "raw" : "carmen", static_cast<unsigned long long>(result.pose_digest),
        static_cast<unsigned long long>(result.pose_count), args.out.c_str(),
        global.on ? "true" : "false", static_cast<unsigned long long>(global.counters.nodes),
        static_cast<unsigned long long>(global.counters.loop_searches),
        static_cast<unsigned long long>(global.counters.loop_constraints),
        static_cast<unsigned long long>(global.counters.loop_ambiguous),
        static_cast<unsigned long long>(global.counters.loop_held),
        static_cast<unsigned long long>(global.counters.loop_confirmed),
        static_cast<unsigned long long>(global.counters.loop_unconfirmed),
        global.counters.max_search_path, global.kernel.c_str(),
        static_cast<unsigned long long>(global.counters.loop_downweighted),
        static_cast<unsigned long long>(global.counters.loop_rejected), global.satisfied,
        global.precision, static_cast<unsigned long long>(global.counters.optimizations),
        global.counters.optimization_seconds, global.counters.max_optimization_seconds * 1e3,
        global.counters.matching_seconds, result.global_wait_seconds,
        static_cast<unsigned long long>(result.global_digest), global.warnings.c_str(),
        constraints.median, constraints.p5, constraints.weak_share,
        result.slam->extrapolator().odometry_scale(),
        result.slam->extrapolator().odometry_scale_metres(), GapsJson(result.gaps).c_str(),
        verdict_json.c_str(), MapVerdictJson(outputs.other_passes).c_str());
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
        "  how well the scans held their translation (lambda_min / lambda_max, "
        "scan_constraints.txt): median %.3f, 5th percentile %.3f; %.1f%% below %.2f "
        "(corridor-like: the prediction decides along it)\n",
        constraints.median, constraints.p5, 100.0 * constraints.weak_share, kWeakConstraintRatio);
    std::printf(
        "  local SLAM alone: %.2f s on one core; lines out of time order: %llu; ODOM "
        "lines behind the scans skipped: %llu\n",
        result.slam_seconds, static_cast<unsigned long long>(result.out_of_order_lines),
        static_cast<unsigned long long>(result.odometry_skipped));
    if (result.slam->extrapolator().EstimatesScale()) {
      std::printf("  wheel odometry scale learnt: %.4f over %.1f m the scans held\n",
                  result.slam->extrapolator().odometry_scale(),
                  result.slam->extrapolator().odometry_scale_metres());
    }
    std::printf("  laser mounting %s: x %.3f m, y %.3f m, yaw %.4f rad\n",
                raw ? "(SLAM options)" : "from the log", result.mounting.x, result.mounting.y,
                result.mounting.yaw);
    std::printf("  pose digest %016llx over %llu poses\n",
                static_cast<unsigned long long>(result.pose_digest),
                static_cast<unsigned long long>(result.pose_count));
    if (global.on) {
      const core::PoseGraph2D::Counters& c = global.counters;
      std::printf(
          "  global SLAM: %llu nodes, %llu loop searches, %llu loop closures (%d = %.1f%% "
          "satisfied within 20 cm and 1 deg; %llu more refused as ambiguous; %s loss: %llu "
          "down-weighted, %llu rejected, i.e. under 1%% of their weight, contradicted by the "
          "rest of the graph; windows grown for paths of up to %.0f m: %llu closures held "
          "for a second that agrees, %llu confirmed, %llu expired unconfirmed), %llu "
          "optimizations "
          "(%.2f s, max %.1f ms), "
          "matching %.2f s; %.2f s after the last scan; trajectory digest %016llx\n",
          static_cast<unsigned long long>(c.nodes),
          static_cast<unsigned long long>(c.loop_searches),
          static_cast<unsigned long long>(c.loop_constraints), global.satisfied,
          global.precision * 100.0, static_cast<unsigned long long>(c.loop_ambiguous),
          global.kernel.c_str(), static_cast<unsigned long long>(c.loop_downweighted),
          static_cast<unsigned long long>(c.loop_rejected), c.max_search_path,
          static_cast<unsigned long long>(c.loop_held),
          static_cast<unsigned long long>(c.loop_confirmed),
          static_cast<unsigned long long>(c.loop_unconfirmed),
          static_cast<unsigned long long>(c.optimizations), c.optimization_seconds,
          c.max_optimization_seconds * 1e3, c.matching_seconds, result.global_wait_seconds,
          static_cast<unsigned long long>(result.global_digest));
      if (!global.warnings.empty())
        std::printf("  global SLAM warnings: %s\n", global.warnings.c_str());
    } else {
      std::printf("  global SLAM off (--no-loop-closure or pose_graph.enabled = false)\n");
    }
    const core::MapVerdict2D& v = outputs.verdict;
    std::printf(
        "  map verdict: %s (%d scans judged: mean agreement %.1f%%, %.1f%% of points on walls, "
        "%d = %.1f%% disagree, %zu places, %d scattered)\n",
        v.sentence.c_str(), v.scans, v.mean_agreement * 100.0, v.point_agreement * 100.0,
        v.disagreeing_scans, v.disagreeing_share * 100.0, v.places.size(),
        v.scattered_disagreeing_scans);
    for (std::size_t i = 0; i < v.places.size() && i < 20; ++i) {
      const core::MapVerdictPlace2D& p = v.places[i];
      std::printf("    place %zu at (%.1f, %.1f) m: %d scans disagree (%d..%d), agreement %.1f%%\n",
                  i + 1, p.x, p.y, p.num_scans, p.first_scan, p.last_scan,
                  p.mean_agreement * 100.0);
    }
    const core::MapVerdict2D& o = outputs.other_passes;
    std::printf(
        "  against the other passes: %s (%d scans judged: mean agreement %.1f%%, %d disagree, "
        "%zu places)\n",
        o.sentence.c_str(), o.scans, o.mean_agreement * 100.0, o.disagreeing_scans,
        o.places.size());
    std::printf("%s", result.log_summary.c_str());
    for (const sim::RawLogGap& gap : result.gaps) std::printf("  gap: %s\n", gap.message.c_str());
    for (const std::string& file : outputs.files) std::printf("  wrote %s\n", file.c_str());
  }
  return kExitOk;
}

}  // namespace

void AddReplayCommand(CLI::App& parent, int* exit_code) {
  auto args = std::make_shared<ReplayArgs>();
  CLI::App* replay =
      parent.add_subcommand("replay",
                            "Run SLAM (local, then global with loop closure) over a recorded "
                            "CARMEN log (plain or .bz2) or a raw recording of "
                            "`limo-mapper run` (.lmlog); write map and trajectory");
  replay
      ->add_option("LOG", args->log,
                   "a CARMEN log (FLASER/ROBOTLASER1/ODOM lines), or any file of a raw "
                   "recording session (the whole session is replayed); a regular file")
      ->required();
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
  replay->add_flag("--no-loop-closure", args->no_loop_closure,
                   "local SLAM only: no pose graph, no loop closure (for comparison)");
  replay->callback([args, exit_code] { *exit_code = RunReplayCommand(*args); });
}

}  // namespace app
