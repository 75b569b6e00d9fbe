// limo-mapper demo: the embedded default that runs on any machine. The simulated LIMO
// drives a scripted path through a furnished flat (the world compiled into the binary, or
// --world FILE), the real lidar and chassis drivers decode the simulated bytes and frames,
// local SLAM maps it, and the demo writes the map and prints how far the trajectory is from
// the simulated truth and how well the map's walls match the world's.

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <Eigen/Core>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

#include "app/commands.h"
#include "app/demo_sim.h"
#include "app/demo_world.h"
#include "app/map_files.h"
#include "app/trajectory_file.h"
#include "core/scan_matcher_2d.h"

namespace app {
namespace {

struct DemoArgs {
  std::string world;  // empty: the embedded world
  std::string out = "out/demo";
  bool json = false;
  std::string solver = "static_lm";
  int waypoints = 0;  // 0: the whole path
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

void PrintJson(const DemoArgs& args, const std::string& world_name, const DemoResult& r,
               const std::vector<std::string>& files) {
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
  std::printf(
      "{\"world\": %s, \"solver\": %s, \"scans\": %zu, \"sim_seconds\": %.3f, "
      "\"wall_seconds\": %.3f, \"path_length_m\": %.3f, \"waypoints_reached\": %d, "
      "\"waypoints_total\": %d, \"path_completed\": %s, \"ate\": %s, \"odometry_ate\": %s, "
      "\"wall_match\": {\"occupied_cells\": %d, \"fraction_within_0_10_m\": %.6f, "
      "\"mean_distance_m\": %.6f, \"p95_distance_m\": %.6f, \"coverage\": %.6f, "
      "\"wall_samples_seen\": %d, \"wall_samples_total\": %d}, "
      "\"lidar_revolutions\": %llu, \"lidar_checksum_errors\": %llu, "
      "\"chassis_commands\": %llu, \"odometry_samples\": %llu, \"out_dir\": %s, "
      "\"files\": %s}\n",
      JsonString(world_name).c_str(), JsonString(args.solver).c_str(), r.scans.size(),
      r.sim_seconds, r.wall_seconds, r.path_length_m, r.waypoints_reached, r.waypoints_total,
      r.path_completed ? "true" : "false", error_object(r.slam_error).c_str(),
      error_object(r.odometry_error).c_str(), w.occupied_cells, w.fraction_within,
      w.mean_distance_m, w.p95_distance_m, w.coverage, w.samples_seen, w.samples_total,
      static_cast<unsigned long long>(r.lidar_revolutions),
      static_cast<unsigned long long>(r.lidar_checksum_errors),
      static_cast<unsigned long long>(r.chassis_commands),
      static_cast<unsigned long long>(r.odometry_samples), JsonString(args.out).c_str(),
      file_list.c_str());
}

void PrintText(const std::string& world_name, const DemoResult& r,
               const std::vector<std::string>& files) {
  const WallMatch& w = r.wall_match;
  std::printf("demo: %s, %zu scans over %.1f s simulated (%.1f m, %d/%d waypoints) in %.2f s\n",
              world_name.c_str(), r.scans.size(), r.sim_seconds, r.path_length_m,
              r.waypoints_reached, r.waypoints_total, r.wall_seconds);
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

// The simulated part of the demo: world, models, drivers, SLAM, metrics, files. Returns the
// exit code. The recorded-dataset part (a replay of the Intel Research Lab log) is to be a
// function of its own beside this one, called after it from the callback below.
int RunSimulatedDemo(const DemoArgs& args) {
  DemoOptions options = DefaultDemoOptions(args.world);
  std::string world_name = args.world;
  if (args.world.empty()) {
    world_name = std::string(kEmbeddedDemoWorldName);
    options.world_path = world_name;
    options.world_text = std::string(EmbeddedDemoWorld());
  }
  options.max_waypoints = args.waypoints;
  options.slam.ceres_scan_matcher.solver =
      args.solver == "ceres" ? core::ScanMatchSolver::kCeres : core::ScanMatchSolver::kStaticLm;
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
  if (args.json) {
    PrintJson(args, world_name, result, files);
  } else {
    PrintText(world_name, result, files);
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
  demo->callback([args, exit_code] {
    *exit_code = RunSimulatedDemo(*args);
    // The recorded-dataset part of the demo goes here, once it exists.
  });
}

}  // namespace app
