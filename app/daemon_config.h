#ifndef LIMO_APP_DAEMON_CONFIG_H_
#define LIMO_APP_DAEMON_CONFIG_H_

// app::DaemonConfig: everything `limo-mapper run --config FILE` reads from its TOML file, and
// its loader. config/limo-mapper.toml lists every key with its default and a comment;
// config/sim-robot.toml is the simulated robot.
//
// Tables: [lidar], [chassis], [gpio], [output], [control], [realtime], [sim] (this file),
// [trajectory_builder_2d] and [pose_graph] (app/slam_config.h, read through ParseSlamOptions).
//
// Rules (as app/slam_config.h):
//   * every key is optional: a missing key keeps the default written in the structs below;
//   * an unknown key or table is an error, and so is a value of the wrong type (an integer is
//     accepted where a number is expected; a float where an integer is expected is not);
//   * every value is range-checked, then the cross-field rules: gpio.enabled needs at least
//     one line; two GPIO lines may not be equal; a simulated device needs sim.world; a
//     sim.world that is set must name an existing regular file of at most
//     sim::kMaxWorldFileBytes (not a FIFO or a device); control.socket_path fits
//     sockaddr_un's sun_path (kMaxSocketPathBytes);
//   * every error reads "<source>:<line>:<column>: <dotted.key>: <what> (got <value>;
//     expected <accepted>)"; the [trajectory_builder_2d] and [pose_graph] errors are
//     slam_config's; text beyond app/toml_limits.h's bounds gives that check's message
//     before toml++ sees it; malformed TOML gives toml++'s message with its line and column;
//     several errors go on separate lines, in file order. No exception escapes.
//
// Paths: sim.world, when relative, is resolved against `base_dir` (LoadDaemonConfig: the
// config file's folder) and stored resolved, made absolute and lexically normal, so
// FormatDaemonConfig's text loads the same world from anywhere. output.directory and
// control.socket_path are kept as written (relative ones are relative to the daemon's working
// directory).
//
// Simulation: SimConfig maps onto the sim_hal models: lidar_range_noise_m ->
// sim::TminiProModelOptions::range_noise_m, wheel_slip -> sim::LimoBaseModelOptions::linear_slip,
// angular_slip -> LimoBaseModelOptions::angular_slip (added beside the brief's fields: the base
// model has both), seed -> the models' seeds.
//
// Units: seconds, metres, radians, Hz, MiB where a name says so. Threads: any; no shared
// state. Allocates: freely (configure phase only, DESIGN.md).

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "core/local_slam_2d.h"
#include "core/pose_graph_2d.h"

namespace app {

enum class DeviceSource : uint8_t { kReal, kSimulated };      // "real" | "simulated"
enum class ChassisTransport : uint8_t { kUart, kSocketCan };  // "uart" | "socketcan"

std::string_view ToString(DeviceSource source);         // "real", "simulated"
std::string_view ToString(ChassisTransport transport);  // "uart", "socketcan"
std::optional<DeviceSource> ParseDeviceSource(std::string_view text);
std::optional<ChassisTransport> ParseChassisTransport(std::string_view text);

struct LidarConfig {  // [lidar]
  DeviceSource source = DeviceSource::kReal;
  std::string device = "/dev/limo-lidar";  // serial device (udev symlink by USB port path)
  uint32_t baud = 230400;                  // 230400 only (the T-mini Pro's one baud rate)
  double frequency_hz = 0.0;               // 0: keep the device's; else 6..12
  double watchdog_s = 1.0;                 // no packet this long: restart scanning (0.2..10)
  int queue_capacity = 8;                  // scans between the lidar and SLAM threads (2..64)
};

struct ChassisConfig {  // [chassis]
  bool enabled = true;  // false: map on the lidar alone
  DeviceSource source = DeviceSource::kReal;
  ChassisTransport transport = ChassisTransport::kUart;
  std::string device = "/dev/limo-base";  // uart transport
  uint32_t baud = 460800;                 // uart transport: 460800 (also 230400, 115200)
  std::string interface = "can0";         // socketcan transport: 1..15 chars
  double deadman_s = 0.25;                // 0.05..2
  double max_linear_mps = 1.0;            // (0, 1.0]
  double max_angular_radps = 2.47;        // (0, 2.47]
  double silence_s = 0.5;                 // no frame this long: chassis silent (0.1..10)
};

struct GpioConfig {  // [gpio]
  bool enabled = false;
  std::string chip = "gpiochip0";
  int status_led_line = -1;  // -1: none; else 0..511
  bool status_led_active_low = false;
  int save_button_line = -1;
  bool save_button_active_low = true;
  int lidar_power_line = -1;
  bool lidar_power_active_low = false;
};

struct OutputConfig {  // [output]
  std::string directory = "/var/lib/limo-mapper";
  double map_save_period_s = 30.0;      // 0: only on request, button and stop; else >= 1
  bool png = true;                      // also map.png
  bool record = false;                  // raw recording of lidar bytes and chassis frames
  double record_max_file_mib = 64.0;    // rotate the recording at this size (1..4096)
  int max_trajectory_poses = 1000000;   // capacity reserved for the trajectory (1000..100000000)
  int keep_maps = 20;                   // archived maps kept under maps/ (1..10000), oldest go
  double new_map_min_interval_s = 5.0;  // new-map refused sooner than this after the last (0..3600)
};

struct ControlConfig {  // [control]
  std::string socket_path = "/run/limo-mapper/control.sock";
  std::string group = "";        // group of the socket (mode 0660); empty: the daemon's
  int max_clients = 8;           // connections served at once (1..256), plus one slot for one-shots
  double idle_timeout_s = 60.0;  // a client silent this long is disconnected (1..86400)
};

struct RealtimeConfig {      // [realtime]
  int slam_priority = 0;     // SCHED_FIFO priority of the SLAM thread, 0: normal (0..99)
  int lidar_priority = 0;    // the same for the lidar thread
  int chassis_priority = 0;  // and for the chassis thread
  bool lock_memory = false;  // mlockall(MCL_CURRENT | MCL_FUTURE)
  // The memory the capacities may take (app/preflight.h estimates it); more: refused at start
  // and by --check (64..1048576).
  double memory_budget_mib = 4096.0;
};

struct SimConfig {         // [sim]
  std::string world = "";  // world file (sim_hal/world_file.h); relative paths are resolved
                           // against the config file's folder (stored resolved). Required
                           // (error otherwise) when any device is simulated.
  uint64_t seed = 1;       // 0..2^63-1 (a TOML integer)
  double lidar_range_noise_m = 0.01;  // 0..0.1, TminiProModelOptions::range_noise_m
  double wheel_slip = 0.02;           // 0..0.5, LimoBaseModelOptions::linear_slip
  double angular_slip = 0.05;         // 0..0.5, LimoBaseModelOptions::angular_slip
};

struct DaemonConfig {
  LidarConfig lidar;
  ChassisConfig chassis;
  GpioConfig gpio;
  OutputConfig output;
  ControlConfig control;
  RealtimeConfig realtime;
  SimConfig sim;
  core::LocalSlamOptions2D slam;        // [trajectory_builder_2d] through ParseSlamOptions
  core::PoseGraphOptions2D pose_graph;  // [pose_graph] through ParseSlamOptions
  std::string source_text;              // the whole file as read
  std::string source_path;              // as given
};

// sockaddr_un::sun_path holds 108 bytes with the terminating NUL.
inline constexpr std::size_t kMaxSocketPathBytes = 107;

// Parses text; `base_dir` resolves relative sim.world. On success fills *config (source_text =
// the text, source_path = source_name) and returns true; on failure leaves *config unchanged,
// *error has every problem (one per line) and returns false.
[[nodiscard]] bool ParseDaemonConfig(std::string_view toml_text, std::string_view source_name,
                                     const std::string& base_dir, DaemonConfig* config,
                                     std::string* error);

// Reads the file at `path` (at most kMaxConfigBytes, app/slam_config.h) and parses it with its
// folder as base_dir.
[[nodiscard]] bool LoadDaemonConfig(const std::string& path, DaemonConfig* config,
                                    std::string* error);

// The config as TOML text with every value, daemon tables, [trajectory_builder_2d] and
// [pose_graph] (for `limo-mapper run --print-config`). Parsing it gives back the same config
// (numbers are written in their shortest exact form); source_text and source_path are not
// part of it.
std::string FormatDaemonConfig(const DaemonConfig& config);

}  // namespace app

#endif  // LIMO_APP_DAEMON_CONFIG_H_
