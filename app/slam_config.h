#ifndef LIMO_APP_SLAM_CONFIG_H_
#define LIMO_APP_SLAM_CONFIG_H_

// SLAM options from a TOML file: the `[trajectory_builder_2d]` table (local SLAM), whose keys
// and sub-tables carry Cartographer's names (trajectory_builder_2d.lua), into a
// core::LocalSlamOptions2D, and the `[pose_graph]` table (global SLAM, pose_graph.lua) into a
// core::PoseGraphOptions2D. config/limo-mapper.toml lists every key with its default.
//
// Rules:
//   * every key is optional: a missing key keeps the default of core::LocalSlamOptions2D;
//   * a key or table that is not in the schema is an error ("unknown key"), so typos are
//     caught; so is a top-level table other than trajectory_builder_2d and pose_graph, except
//     the ones the caller reserves (`reserved_tables`, skipped unread: the daemon's own sections);
//   * types: a boolean for flags, a string for names, an integer for counts, a number for
//     everything else (an integer is accepted where a float is expected; a float where an
//     integer is expected is an error);
//   * values are range-checked by core::ValidateLocalSlamOptions2D and
//     core::ValidatePoseGraphOptions2D; the message is reported with the key (the first in the
//     file whose value takes part in the failure) and line;
//   * Cartographer keys that have no counterpart here (see Settings in slam_config.cc and the
//     end of each SLAM section of config/limo-mapper.toml) are accepted only with values for
//     which they make no difference, and rejected with a message otherwise; those that act
//     only on logging, 3D or several trajectories are accepted as no-ops.
// Every error starts with "<source>:<line>:<column>: " (toml++'s own message for malformed
// TOML); several errors go on separate lines. No exception escapes.
//
// Threads: any; no shared state. Allocates: freely (configure phase only, DESIGN.md).

#include <span>
#include <string>
#include <string_view>

#include "core/local_slam_2d.h"
#include "core/pose_graph_2d.h"

namespace app {

// Top-level tables of the daemon's config beside the SLAM tables (app/daemon_config.h
// reads them); the SLAM loader skips them, and every other top-level table is an error.
inline constexpr std::string_view kDaemonTableNames[] = {"lidar",   "chassis",  "gpio", "output",
                                                         "control", "realtime", "sim"};
inline constexpr std::span<const std::string_view> kDaemonTables{kDaemonTableNames};

// Both SLAM tables.
struct SlamOptions {
  core::LocalSlamOptions2D local;       // [trajectory_builder_2d]
  core::PoseGraphOptions2D pose_graph;  // [pose_graph]
};

// Parses `toml_text` (named `source_name` in messages). On success writes the options to
// *options and returns true; on failure leaves *options unchanged, writes the messages to
// *error and returns false.
[[nodiscard]] bool ParseSlamOptions(
    std::string_view toml_text, std::string_view source_name, SlamOptions* options,
    std::string* error, std::span<const std::string_view> reserved_tables = kDaemonTables);

// Reads the file at `path` (at most kMaxConfigBytes) and parses it as above.
[[nodiscard]] bool LoadSlamOptions(
    const std::string& path, SlamOptions* options, std::string* error,
    std::span<const std::string_view> reserved_tables = kDaemonTables);

// As ParseSlamOptions, for the local SLAM options alone: a [pose_graph] table is parsed and
// validated too, and then ignored.
[[nodiscard]] bool ParseLocalSlamOptions(
    std::string_view toml_text, std::string_view source_name, core::LocalSlamOptions2D* options,
    std::string* error, std::span<const std::string_view> reserved_tables = kDaemonTables);

// Reads the file at `path` (at most kMaxConfigBytes) and parses it as ParseLocalSlamOptions.
[[nodiscard]] bool LoadLocalSlamOptions(
    const std::string& path, core::LocalSlamOptions2D* options, std::string* error,
    std::span<const std::string_view> reserved_tables = kDaemonTables);

// Reads the config file at `path` (at most kMaxConfigBytes) into *text. False with *error
// naming the path and the reason (missing, a directory, too large, a read error, or not a
// regular file: "f is not a regular file (a FIFO)"). Never blocks on a FIFO or a device (the
// file is opened O_NONBLOCK and must be a regular file before it is read).
[[nodiscard]] bool ReadConfigFile(const std::string& path, std::string* text, std::string* error);

// "<source>:<line>:<column>: <what>" for a TOML parser's error, on one line: control
// characters the parser quotes from a damaged file ("tr\ne") are written as escapes.
[[nodiscard]] std::string TomlParseErrorMessage(std::string_view source_name, int line, int column,
                                                std::string_view description);
// Larger files are refused (a config is a few kilobytes; this keeps a wrong path to a
// huge file from being read whole).
inline constexpr std::size_t kMaxConfigBytes = 1 << 20;

}  // namespace app

#endif  // LIMO_APP_SLAM_CONFIG_H_
