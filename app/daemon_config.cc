#include "app/daemon_config.h"

#include <toml++/toml.h>
#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <system_error>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include "app/slam_config.h"
#include "app/toml_limits.h"
#include "app/toml_text.h"
#include "core/scan_matcher_2d.h"
#include "sim_hal/world_file.h"

namespace app {
namespace {

constexpr std::string_view kSlamTable = "trajectory_builder_2d";
constexpr std::string_view kPoseGraphTable = "pose_graph";

// A key's target: a field of DaemonConfig.
template <typename T>
using Field = T& (*)(DaemonConfig&);
using Target =
    std::variant<Field<bool>, Field<int>, Field<uint32_t>, Field<uint64_t>, Field<double>,
                 Field<std::string>, Field<DeviceSource>, Field<ChassisTransport>>;

// One key of the schema. `number_ok` (integers and numbers) or `text_ok` (strings) accepts a
// value; `accepted` says what is accepted, for messages and for FormatDaemonConfig's comments;
// `bad` is the message for a value that fails the check.
struct Entry {
  std::string_view table;
  std::string_view key;
  Target target;
  bool (*number_ok)(double) = nullptr;
  bool (*text_ok)(std::string_view) = nullptr;
  std::string_view accepted;
  std::string_view bad = "out of range";
};

#define LIMO_FIELD(member) [](DaemonConfig& c) -> decltype(auto) { return (c.member); }
#define LIMO_NUMBER(expr) [](double v) { return (expr); }
#define LIMO_TEXT(expr) [](std::string_view s) { return (expr); }

bool IsNameChar(char c) { return !(c == '/' || c == ' ' || c == '\t' || c == '\n' || c == '\r'); }

// As the kernel's dev_valid_name(): 1..15 bytes (IFNAMSIZ - 1), not "." or "..", no '/', ':'
// or blanks.
bool IsInterfaceName(std::string_view s) {
  return !s.empty() && s.size() <= 15 && s != "." && s != ".." &&
         s.find(':') == std::string_view::npos && std::all_of(s.begin(), s.end(), IsNameChar);
}

bool IsGroupName(std::string_view s) {
  return s.empty() ||
         (s.size() <= 32 && s.find(':') == std::string_view::npos &&
          s.find(',') == std::string_view::npos && std::all_of(s.begin(), s.end(), IsNameChar));
}

bool IsLine(double v) { return v == -1.0 || (v >= 0.0 && v <= 511.0); }
bool IsPriority(double v) { return v >= 0.0 && v <= 99.0; }

// Every daemon key, in the order of the tables in config/limo-mapper.toml.
const std::array kEntries = {
    Entry{"lidar", "source", LIMO_FIELD(lidar.source), nullptr, nullptr,
          "\"real\" or \"simulated\"", "unknown device source"},
    Entry{"lidar", "device", LIMO_FIELD(lidar.device), nullptr, LIMO_TEXT(!s.empty()),
          "a serial device path such as \"/dev/limo-lidar\"", "empty device path"},
    Entry{"lidar", "baud", LIMO_FIELD(lidar.baud), LIMO_NUMBER(v == 230400.0), nullptr,
          "230400, the T-mini Pro's only baud rate", "unsupported baud rate"},
    Entry{"lidar", "frequency_hz", LIMO_FIELD(lidar.frequency_hz),
          LIMO_NUMBER(v == 0.0 || (v >= 6.0 && v <= 12.0)), nullptr,
          "0 (keep the device's) or 6..12 Hz"},
    Entry{"lidar", "watchdog_s", LIMO_FIELD(lidar.watchdog_s), LIMO_NUMBER(v >= 0.2 && v <= 10.0),
          nullptr, "0.2..10 s"},
    Entry{"lidar", "queue_capacity", LIMO_FIELD(lidar.queue_capacity),
          LIMO_NUMBER(v >= 2.0 && v <= 64.0), nullptr, "2..64 scans"},

    Entry{"chassis", "enabled", LIMO_FIELD(chassis.enabled), nullptr, nullptr, "true or false"},
    Entry{"chassis", "source", LIMO_FIELD(chassis.source), nullptr, nullptr,
          "\"real\" or \"simulated\"", "unknown device source"},
    Entry{"chassis", "transport", LIMO_FIELD(chassis.transport), nullptr, nullptr,
          "\"uart\" or \"socketcan\"", "unknown transport"},
    Entry{"chassis", "device", LIMO_FIELD(chassis.device), nullptr, LIMO_TEXT(!s.empty()),
          "a serial device path such as \"/dev/limo-base\"", "empty device path"},
    Entry{"chassis", "baud", LIMO_FIELD(chassis.baud),
          LIMO_NUMBER(v == 460800.0 || v == 230400.0 || v == 115200.0), nullptr,
          "460800 (the LIMO's UART), 230400 or 115200", "unsupported baud rate"},
    Entry{"chassis", "interface", LIMO_FIELD(chassis.interface), nullptr,
          LIMO_TEXT(IsInterfaceName(s)),
          "a network interface name such as \"can0\": 1..15 characters, no '/', ':' or blanks",
          "invalid interface name"},
    Entry{"chassis", "deadman_s", LIMO_FIELD(chassis.deadman_s), LIMO_NUMBER(v >= 0.05 && v <= 2.0),
          nullptr, "0.05..2 s"},
    Entry{"chassis", "max_linear_mps", LIMO_FIELD(chassis.max_linear_mps),
          LIMO_NUMBER(v > 0.0 && v <= 1.0), nullptr, "(0, 1.0] m/s, the LIMO's limit"},
    Entry{"chassis", "max_angular_radps", LIMO_FIELD(chassis.max_angular_radps),
          LIMO_NUMBER(v > 0.0 && v <= 2.47), nullptr, "(0, 2.47] rad/s, the LIMO's limit"},
    Entry{"chassis", "silence_s", LIMO_FIELD(chassis.silence_s), LIMO_NUMBER(v >= 0.1 && v <= 10.0),
          nullptr, "0.1..10 s"},

    Entry{"gpio", "enabled", LIMO_FIELD(gpio.enabled), nullptr, nullptr, "true or false"},
    Entry{"gpio", "chip", LIMO_FIELD(gpio.chip), nullptr, LIMO_TEXT(!s.empty()),
          "a GPIO chip name or path such as \"gpiochip0\"", "empty chip name"},
    Entry{"gpio", "status_led_line", LIMO_FIELD(gpio.status_led_line), IsLine, nullptr,
          "-1 (none) or a line offset 0..511"},
    Entry{"gpio", "status_led_active_low", LIMO_FIELD(gpio.status_led_active_low), nullptr, nullptr,
          "true or false"},
    Entry{"gpio", "save_button_line", LIMO_FIELD(gpio.save_button_line), IsLine, nullptr,
          "-1 (none) or a line offset 0..511"},
    Entry{"gpio", "save_button_active_low", LIMO_FIELD(gpio.save_button_active_low), nullptr,
          nullptr, "true or false"},
    Entry{"gpio", "lidar_power_line", LIMO_FIELD(gpio.lidar_power_line), IsLine, nullptr,
          "-1 (none) or a line offset 0..511"},
    Entry{"gpio", "lidar_power_active_low", LIMO_FIELD(gpio.lidar_power_active_low), nullptr,
          nullptr, "true or false"},

    Entry{"output", "directory", LIMO_FIELD(output.directory), nullptr, LIMO_TEXT(!s.empty()),
          "a folder path such as \"/var/lib/limo-mapper\"", "empty folder path"},
    Entry{"output", "map_save_period_s", LIMO_FIELD(output.map_save_period_s),
          LIMO_NUMBER(v == 0.0 || v >= 1.0), nullptr,
          "0 (only on request, button and stop) or >= 1 s"},
    Entry{"output", "png", LIMO_FIELD(output.png), nullptr, nullptr, "true or false"},
    Entry{"output", "record", LIMO_FIELD(output.record), nullptr, nullptr, "true or false"},
    Entry{"output", "record_max_file_mib", LIMO_FIELD(output.record_max_file_mib),
          LIMO_NUMBER(v >= 1.0 && v <= 4096.0), nullptr, "1..4096 MiB"},
    Entry{"output", "max_trajectory_poses", LIMO_FIELD(output.max_trajectory_poses),
          LIMO_NUMBER(v >= 1000.0 && v <= 100000000.0), nullptr, "1000..100000000 poses"},
    Entry{"output", "keep_maps", LIMO_FIELD(output.keep_maps),
          LIMO_NUMBER(v >= 1.0 && v <= 10000.0), nullptr, "1..10000 archived maps"},
    Entry{"output", "new_map_min_interval_s", LIMO_FIELD(output.new_map_min_interval_s),
          LIMO_NUMBER(v >= 0.0 && v <= 3600.0), nullptr, "0..3600 s"},

    Entry{"control", "socket_path", LIMO_FIELD(control.socket_path), nullptr,
          LIMO_TEXT(!s.empty() && s.size() <= kMaxSocketPathBytes),
          "a socket path of 1..107 bytes (sockaddr_un's sun_path)", "invalid socket path"},
    Entry{"control", "group", LIMO_FIELD(control.group), nullptr, LIMO_TEXT(IsGroupName(s)),
          "\"\" (the daemon's group) or a group name: up to 32 characters, no ':', ',', '/' "
          "or blanks",
          "invalid group name"},
    Entry{"control", "max_clients", LIMO_FIELD(control.max_clients),
          LIMO_NUMBER(v >= 1.0 && v <= 256.0), nullptr, "1..256 connections"},
    Entry{"control", "idle_timeout_s", LIMO_FIELD(control.idle_timeout_s),
          LIMO_NUMBER(v >= 1.0 && v <= 86400.0), nullptr, "1..86400 s"},

    Entry{"realtime", "slam_priority", LIMO_FIELD(realtime.slam_priority), IsPriority, nullptr,
          "0 (normal scheduling) or a SCHED_FIFO priority 1..99"},
    Entry{"realtime", "lidar_priority", LIMO_FIELD(realtime.lidar_priority), IsPriority, nullptr,
          "0 (normal scheduling) or a SCHED_FIFO priority 1..99"},
    Entry{"realtime", "chassis_priority", LIMO_FIELD(realtime.chassis_priority), IsPriority,
          nullptr, "0 (normal scheduling) or a SCHED_FIFO priority 1..99"},
    Entry{"realtime", "lock_memory", LIMO_FIELD(realtime.lock_memory), nullptr, nullptr,
          "true or false"},
    Entry{"realtime", "memory_budget_mib", LIMO_FIELD(realtime.memory_budget_mib),
          LIMO_NUMBER(v >= 64.0 && v <= 1048576.0), nullptr, "64..1048576 MiB"},

    Entry{"sim", "world", LIMO_FIELD(sim.world), nullptr, nullptr,
          "\"\" (no simulated device) or a world file, relative to the config file's folder"},
    Entry{"sim", "seed", LIMO_FIELD(sim.seed), nullptr, nullptr, "an integer 0..2^63-1"},
    Entry{"sim", "lidar_range_noise_m", LIMO_FIELD(sim.lidar_range_noise_m),
          LIMO_NUMBER(v >= 0.0 && v <= 0.1), nullptr, "0..0.1 m"},
    Entry{"sim", "wheel_slip", LIMO_FIELD(sim.wheel_slip), LIMO_NUMBER(v >= 0.0 && v <= 0.5),
          nullptr, "0..0.5"},
    Entry{"sim", "angular_slip", LIMO_FIELD(sim.angular_slip), LIMO_NUMBER(v >= 0.0 && v <= 0.5),
          nullptr, "0..0.5"},
};

#undef LIMO_FIELD
#undef LIMO_NUMBER
#undef LIMO_TEXT

bool IsDaemonTable(std::string_view name) {
  return std::find(kDaemonTables.begin(), kDaemonTables.end(), name) != kDaemonTables.end();
}

const Entry* FindEntry(std::string_view table, std::string_view key) {
  for (const Entry& e : kEntries) {
    if (e.table == table && e.key == key) return &e;
  }
  return nullptr;
}

std::string KeysOf(std::string_view table) {
  std::string out;
  for (const Entry& e : kEntries) {
    if (e.table != table) continue;
    if (!out.empty()) out += ", ";
    out += e.key;
  }
  return out;
}

std::string TablesList() {
  std::string out;
  for (std::string_view t : kDaemonTables) {
    out += '[';  // appended piece by piece: "[" + std::string trips GCC 12's -Wrestrict
    out += t;
    out += "], ";
  }
  out += '[';
  out += kSlamTable;
  out += "], [";
  out += kPoseGraphTable;
  return out += ']';
}

// The shortest text that reads back as `v` (std::to_chars), always a valid TOML float.
std::string FormatDouble(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  std::array<char, 64> buffer{};
  const auto result = std::to_chars(buffer.data(), buffer.data() + buffer.size(), v);
  std::string text(buffer.data(), result.ptr);
  if (text.find_first_of(".eEn") == std::string::npos) text += ".0";
  return text;
}

// A float written so that reading it as a double and narrowing gives it back.
std::string FormatFloat(float v) {
  if (!std::isfinite(v)) return FormatDouble(v);
  std::array<char, 64> buffer{};
  const auto result = std::to_chars(buffer.data(), buffer.data() + buffer.size(), v);
  std::string text(buffer.data(), result.ptr);
  double back = 0.0;
  std::from_chars(text.data(), text.data() + text.size(), back);
  if (static_cast<float>(back) != v) {
    return FormatDouble(static_cast<double>(v));
  }
  if (text.find_first_of(".eEn") == std::string::npos) text += ".0";
  return text;
}

// A TOML basic string.
std::string Quote(std::string_view s) {
  std::string out = "\"";
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '\t') {
      out += "\\t";
    } else if (u < 0x20 || u == 0x7f) {
      std::array<char, 8> hex{};
      std::snprintf(hex.data(), hex.size(), "\\u%04x", u);
      out += hex.data();
    } else {
      out += c;
    }
  }
  return out + "\"";
}

// A bare key as written, else quoted.
std::string KeyText(std::string_view key) {
  return IsBareTomlKey(key) ? std::string(key) : Quote(key);
}

// The value of a scalar as a config would write it; long strings are cut.
std::string ValueText(const toml::node& node) {
  if (const auto* s = node.as_string()) {
    const std::string& v = s->get();
    return v.size() > 120 ? Quote(v.substr(0, 120)) + "..." : Quote(v);
  }
  if (const auto* i = node.as_integer()) return std::to_string(i->get());
  if (const auto* f = node.as_floating_point()) return FormatDouble(f->get());
  if (const auto* b = node.as_boolean()) return b->get() ? "true" : "false";
  return std::string(TomlTypeName(node.type()));
}

// For a wrong type: the type, and the value when it is a scalar.
std::string TypedValueText(const toml::node& node) {
  std::string out(TomlTypeName(node.type()));
  if (node.is_string() || node.is_integer() || node.is_floating_point() || node.is_boolean()) {
    out += ' ';
    out += ValueText(node);
  }
  return out;
}

struct Located {
  uint32_t line = 0;
  uint32_t column = 0;
  std::string text;
};

bool Earlier(const Located& a, const Located& b) {
  return a.line != b.line ? a.line < b.line : a.column < b.column;
}

struct Place {
  std::string key;  // dotted
  uint32_t line = 0;
  uint32_t column = 0;
};

class Reader {
 public:
  Reader(std::string_view source, DaemonConfig* config) : source_(source), config_(config) {}

  // Reads the daemon's tables; the names of the other top-level keys, which the SLAM loader
  // must skip, go to *others.
  void ReadRoot(const toml::table& root, std::vector<std::string>* others) {
    for (auto&& [key, node] : root) {
      const std::string_view name = key.str();
      if (name == kSlamTable || name == kPoseGraphTable) continue;  // ParseSlamOptions reads them
      others->emplace_back(name);
      if (!IsDaemonTable(name)) {
        if (node.is_table()) {
          Error(key.source(), KeyText(name), "unknown table",
                std::string(1, '[') + KeyText(name) + "]; expected one of " + TablesList());
        } else {
          Error(key.source(), KeyText(name), "unknown key",
                KeyText(name) + " = " + ValueText(node) +
                    " at the top level; expected a table: one of " + TablesList());
        }
        continue;
      }
      const toml::table* table = node.as_table();
      if (table == nullptr) {
        Error(key.source(), std::string(name), "not a table",
              TypedValueText(node) + "; expected the table [" + std::string(name) + "]");
        continue;
      }
      for (auto&& [sub_key, sub_node] : *table) {
        const std::string full = std::string(name) + "." + KeyText(sub_key.str());
        if (const Entry* entry = FindEntry(name, sub_key.str())) {
          Apply(*entry, sub_node, full, sub_key.source());
        } else {
          Error(sub_key.source(), full, sub_node.is_table() ? "unknown table" : "unknown key",
                KeyText(sub_key.str()) + "; expected one of " + KeysOf(name));
        }
      }
    }
  }

  // The rules between keys. A rule is skipped when a key it reads had an error of its own.
  void CrossChecks(const std::string& base_dir) {
    const DaemonConfig& c = *config_;
    // GPIO lines.
    struct Line {
      std::string_view key;
      int value;
    };
    const std::array<Line, 3> lines = {Line{"gpio.status_led_line", c.gpio.status_led_line},
                                       Line{"gpio.save_button_line", c.gpio.save_button_line},
                                       Line{"gpio.lidar_power_line", c.gpio.lidar_power_line}};
    const bool lines_ok =
        std::none_of(lines.begin(), lines.end(), [this](const Line& l) { return Bad(l.key); });
    if (c.gpio.enabled && lines_ok && !Bad("gpio.enabled") &&
        std::all_of(lines.begin(), lines.end(), [](const Line& l) { return l.value < 0; })) {
      ErrorAt("gpio.enabled", "no GPIO line is set",
              "true; expected at least one of gpio.status_led_line, gpio.save_button_line, "
              "gpio.lidar_power_line set to a line 0..511, or gpio.enabled = false");
    }
    if (lines_ok) {
      for (std::size_t i = 0; i < lines.size(); ++i) {
        for (std::size_t j = i + 1; j < lines.size(); ++j) {
          if (lines[i].value < 0 || lines[i].value != lines[j].value) continue;
          // Reported at the one written later.
          const Place* a = Find(lines[i].key);
          const Place* b = Find(lines[j].key);
          const bool j_later =
              a == nullptr ||
              (b != nullptr && (b->line != a->line ? b->line > a->line : b->column > a->column));
          const Line& later = j_later ? lines[j] : lines[i];
          const Line& other = j_later ? lines[i] : lines[j];
          ErrorAt(
              later.key, "the same line as " + std::string(other.key),
              std::to_string(later.value) + "; expected a line that no other GPIO function uses");
        }
      }
    }

    // The world of the simulated devices.
    const bool lidar_sim = c.lidar.source == DeviceSource::kSimulated;
    const bool chassis_sim = c.chassis.enabled && c.chassis.source == DeviceSource::kSimulated;
    if (!Bad("sim.world") && !c.sim.world.empty()) {
      std::filesystem::path path(c.sim.world);
      if (path.is_relative()) {
        const std::filesystem::path base =
            base_dir.empty() ? std::filesystem::current_path() : std::filesystem::path(base_dir);
        path = base / path;
      }
      std::error_code ec;
      std::filesystem::path absolute = std::filesystem::absolute(path, ec);
      if (ec) absolute = path;
      const std::string resolved = absolute.lexically_normal().string();
      const std::filesystem::file_status status = std::filesystem::status(resolved, ec);
      if (status.type() == std::filesystem::file_type::not_found) {
        ErrorAt("sim.world", "no such file: " + resolved,
                Quote(c.sim.world) +
                    "; expected an existing world file (a relative path is "
                    "relative to the config file's folder)");
      } else if (ec) {
        ErrorAt("sim.world", "cannot read " + resolved + ": " + ec.message(),
                Quote(c.sim.world) + "; expected a readable world file");
      } else if (status.type() == std::filesystem::file_type::directory) {
        ErrorAt("sim.world", "is a directory: " + resolved,
                Quote(c.sim.world) + "; expected a world file");
      } else if (status.type() != std::filesystem::file_type::regular) {
        // A FIFO or a device (/dev/zero) would block the reader or never end.
        ErrorAt("sim.world", resolved + " is not a regular file",
                Quote(c.sim.world) + "; expected a world file");
      } else if (const std::uintmax_t size = std::filesystem::file_size(resolved, ec);
                 !ec && size > sim::kMaxWorldFileBytes) {
        ErrorAt("sim.world",
                resolved + " is larger than " + std::to_string(sim::kMaxWorldFileBytes) + " bytes",
                Quote(c.sim.world) + "; expected a world file (a few kilobytes)");
      }
      config_->sim.world = resolved;
    }
    if ((lidar_sim || chassis_sim) && c.sim.world.empty() && !Bad("sim.world") &&
        !Bad("lidar.source") && !Bad("chassis.source") && !Bad("chassis.enabled")) {
      const std::string_view at = lidar_sim ? "lidar.source" : "chassis.source";
      const std::string devices =
          lidar_sim && chassis_sim
              ? "lidar.source and chassis.source are"
              : std::string(lidar_sim ? "lidar.source" : "chassis.source") + " is";
      // Placed at the device's source key, which is what asks for the world.
      ErrorAt(at, "required: " + devices + " \"simulated\"",
              std::string(Find("sim.world") != nullptr ? "sim.world = \"\"" : "no sim.world") +
                  "; expected sim.world = a world file such as \"worlds/apartment.world\", or "
                  "source = \"real\"",
              "sim.world");
    }
  }

  std::vector<Located>& errors() { return errors_; }

 private:
  bool Bad(std::string_view key) const {
    return std::find(bad_.begin(), bad_.end(), key) != bad_.end();
  }

  const Place* Find(std::string_view key) const {
    for (const Place& p : applied_) {
      if (p.key == key) return &p;
    }
    return nullptr;
  }

  void Error(const toml::source_region& where, const std::string& key, std::string_view what,
             const std::string& got_expected) {
    errors_.push_back({where.begin.line, where.begin.column,
                       std::string(source_) + ":" + std::to_string(where.begin.line) + ":" +
                           std::to_string(where.begin.column) + ": " + key + ": " +
                           std::string(what) + " (got " + got_expected + ")"});
  }

  // At the place of `key` in the file (the start of the file when it is not there), about
  // `name` (default: `key`).
  void ErrorAt(std::string_view key, const std::string& what, const std::string& got_expected,
               std::string_view name = {}) {
    if (name.empty()) name = key;
    const Place* p = Find(key);
    const uint32_t line = p != nullptr ? p->line : 1;
    const uint32_t column = p != nullptr ? p->column : 1;
    errors_.push_back({line, column,
                       std::string(source_) + ":" + std::to_string(line) + ":" +
                           std::to_string(column) + ": " + std::string(name) + ": " + what +
                           " (got " + got_expected + ")"});
  }

  void Apply(const Entry& entry, const toml::node& node, const std::string& full,
             const toml::source_region& key_source) {
    const toml::source_region& where = node.source();
    const std::string accepted(entry.accepted);
    const auto wrong_type = [&](std::string_view expected_type) {
      Error(where, full, "wrong type",
            TypedValueText(node) + "; expected " + std::string(expected_type) + ": " + accepted);
    };
    const auto bad_value = [&]() {
      Error(where, full, entry.bad, ValueText(node) + "; expected " + accepted);
    };
    const bool ok = std::visit(
        [&](auto target) -> bool {
          using T = std::remove_reference_t<decltype(target(*config_))>;
          if constexpr (std::is_same_v<T, bool>) {
            const auto* b = node.as_boolean();
            if (b == nullptr) return wrong_type("a boolean"), false;
            target(*config_) = b->get();
          } else if constexpr (std::is_integral_v<T>) {
            const auto* i = node.as_integer();
            if (i == nullptr) return wrong_type("an integer"), false;
            const int64_t v = i->get();
            if (std::cmp_less(v, std::numeric_limits<T>::min()) ||
                std::cmp_greater(v, std::numeric_limits<T>::max())) {
              return bad_value(), false;
            }
            if (entry.number_ok != nullptr && !entry.number_ok(static_cast<double>(v))) {
              return bad_value(), false;
            }
            target(*config_) = static_cast<T>(v);
          } else if constexpr (std::is_same_v<T, double>) {
            double v = 0.0;
            if (const auto* i = node.as_integer()) {
              v = static_cast<double>(i->get());
            } else if (const auto* f = node.as_floating_point()) {
              v = f->get();
            } else {
              return wrong_type("a number"), false;
            }
            if (!std::isfinite(v) || (entry.number_ok != nullptr && !entry.number_ok(v))) {
              return bad_value(), false;
            }
            target(*config_) = v;
          } else {
            const auto* s = node.as_string();
            if (s == nullptr) return wrong_type("a string"), false;
            const std::string& v = s->get();
            if constexpr (std::is_same_v<T, DeviceSource>) {
              const std::optional<DeviceSource> parsed = ParseDeviceSource(v);
              if (!parsed) return bad_value(), false;
              target(*config_) = *parsed;
            } else if constexpr (std::is_same_v<T, ChassisTransport>) {
              const std::optional<ChassisTransport> parsed = ParseChassisTransport(v);
              if (!parsed) return bad_value(), false;
              target(*config_) = *parsed;
            } else {
              static_assert(std::is_same_v<T, std::string>);
              if (v.find('\0') != std::string::npos) {
                Error(where, full, "a NUL character in a string",
                      ValueText(node) + "; expected " + accepted);
                return false;
              }
              if (entry.text_ok != nullptr && !entry.text_ok(v)) return bad_value(), false;
              target(*config_) = v;
            }
          }
          return true;
        },
        entry.target);
    if (ok) {
      applied_.push_back({full, key_source.begin.line, key_source.begin.column});
    } else {
      bad_.push_back(full);
    }
  }

  const std::string_view source_;
  DaemonConfig* const config_;
  std::vector<Located> errors_;
  std::vector<Place> applied_;
  std::vector<std::string> bad_;
};

// Splits slam_config's message into lines placed by their "<source>:<line>:<column>: " prefix
// (a line without one goes last).
void AddSlamErrors(std::string_view source, const std::string& message,
                   std::vector<Located>* errors) {
  std::size_t start = 0;
  while (start <= message.size()) {
    std::size_t end = message.find('\n', start);
    if (end == std::string::npos) end = message.size();
    const std::string_view line(message.data() + start, end - start);
    if (!line.empty()) {
      Located located{std::numeric_limits<uint32_t>::max(), 0, std::string(line)};
      if (line.size() > source.size() && line.starts_with(source) && line[source.size()] == ':') {
        const char* p = line.data() + source.size() + 1;
        const char* e = line.data() + line.size();
        uint32_t l = 0;
        uint32_t c = 0;
        const auto rl = std::from_chars(p, e, l);
        if (rl.ec == std::errc() && rl.ptr < e && *rl.ptr == ':') {
          const auto rc = std::from_chars(rl.ptr + 1, e, c);
          if (rc.ec == std::errc()) located = {l, c, std::string(line)};
        }
      }
      errors->push_back(std::move(located));
    }
    start = end + 1;
  }
}

bool ParseImpl(std::string_view toml_text, std::string_view source_name,
               const std::string& base_dir, DaemonConfig* config, std::string* error) {
  // toml++ recurses per key part and nesting level: refuse deep text before it sees it.
  if (!CheckTomlLimits(toml_text, source_name, error)) return false;
  toml::table root;
  try {
    root = toml::parse(toml_text, source_name);
  } catch (const toml::parse_error& e) {
    *error = TomlParseErrorMessage(source_name, static_cast<int>(e.source().begin.line),
                                   static_cast<int>(e.source().begin.column), e.description());
    return false;
  }

  DaemonConfig parsed;
  Reader reader(source_name, &parsed);
  std::vector<std::string> others;
  reader.ReadRoot(root, &others);
  reader.CrossChecks(base_dir);

  // [trajectory_builder_2d] and [pose_graph]: every other top-level name is skipped there
  // (the daemon's tables, and the unknown ones this reader reported).
  const std::vector<std::string_view> skipped(others.begin(), others.end());
  std::string slam_error;
  SlamOptions slam;
  if (ParseSlamOptions(toml_text, source_name, &slam, &slam_error, skipped)) {
    parsed.slam = slam.local;
    parsed.pose_graph = slam.pose_graph;
  } else {
    AddSlamErrors(source_name, slam_error, &reader.errors());
  }

  std::vector<Located>& errors = reader.errors();
  if (!errors.empty()) {
    std::stable_sort(errors.begin(), errors.end(), Earlier);
    error->clear();
    for (const Located& e : errors) {
      if (!error->empty()) *error += "\n";
      *error += e.text;
    }
    return false;
  }
  parsed.source_text = std::string(toml_text);
  parsed.source_path = std::string(source_name);
  *config = std::move(parsed);
  return true;
}

// Writes "key = value  # comment" lines.
class Writer {
 public:
  void Table(std::string_view name) {
    if (!text_.empty()) text_ += "\n";
    text_ += '[';
    text_ += name;
    text_ += "]\n";
  }
  void Line(std::string_view key, const std::string& value, std::string_view comment = {}) {
    std::string line = std::string(key) + " = " + value;
    if (!comment.empty()) {
      if (line.size() < 38) line.resize(38, ' ');
      line += "  # " + std::string(comment);
    }
    text_ += line + "\n";
  }
  void Bool(std::string_view key, bool v) { Line(key, v ? "true" : "false"); }
  void Int(std::string_view key, int v) { Line(key, std::to_string(v)); }
  void Double(std::string_view key, double v) { Line(key, FormatDouble(v)); }
  void Float(std::string_view key, float v) { Line(key, FormatFloat(v)); }
  std::string& text() { return text_; }

 private:
  std::string text_;
};

void FormatSlam(const core::LocalSlamOptions2D& o, Writer* w) {
  w->Table(kSlamTable);
  w->Bool("use_imu_data", o.use_imu_data);
  w->Double("min_range", o.min_range);
  w->Double("max_range", o.max_range);
  w->Double("missing_data_ray_length", o.missing_data_ray_length);
  w->Double("voxel_filter_size", o.voxel_filter_size);
  w->Float("adaptive_voxel_filter.max_length", o.adaptive_voxel_filter.max_length);
  w->Int("adaptive_voxel_filter.min_num_points", o.adaptive_voxel_filter.min_num_points);
  w->Float("adaptive_voxel_filter.max_range", o.adaptive_voxel_filter.max_range);
  w->Bool("use_online_correlative_scan_matching", o.use_online_correlative_scan_matching);
  const auto& rt = o.real_time_correlative_scan_matcher;
  w->Double("real_time_correlative_scan_matcher.linear_search_window", rt.linear_search_window);
  w->Double("real_time_correlative_scan_matcher.angular_search_window", rt.angular_search_window);
  w->Double("real_time_correlative_scan_matcher.translation_delta_cost_weight",
            rt.translation_delta_cost_weight);
  w->Double("real_time_correlative_scan_matcher.rotation_delta_cost_weight",
            rt.rotation_delta_cost_weight);
  const auto& cs = o.ceres_scan_matcher;
  w->Double("ceres_scan_matcher.occupied_space_weight", cs.occupied_space_weight);
  w->Double("ceres_scan_matcher.translation_weight", cs.translation_weight);
  w->Double("ceres_scan_matcher.rotation_weight", cs.rotation_weight);
  w->Bool("ceres_scan_matcher.ceres_solver_options.use_nonmonotonic_steps",
          cs.ceres_solver_options.use_nonmonotonic_steps);
  w->Int("ceres_scan_matcher.ceres_solver_options.max_num_iterations",
         cs.ceres_solver_options.max_num_iterations);
  w->Int("ceres_scan_matcher.ceres_solver_options.num_threads",
         cs.ceres_solver_options.num_threads);
  w->Line("ceres_scan_matcher.solver", Quote(core::ScanMatchSolverName(cs.solver)));
  w->Bool("ceres_scan_matcher.unknown_cost_follows_free_space", o.unknown_cost_follows_free_space);
  w->Double("motion_filter.max_time_seconds", o.motion_filter.max_time_seconds);
  w->Double("motion_filter.max_distance_meters", o.motion_filter.max_distance_meters);
  w->Double("motion_filter.max_angle_radians", o.motion_filter.max_angle_radians);
  const auto& pe = o.pose_extrapolator;
  w->Double("pose_extrapolator.constant_velocity.imu_gravity_time_constant",
            pe.constant_velocity.imu_gravity_time_constant);
  w->Double("pose_extrapolator.constant_velocity.pose_queue_duration",
            pe.constant_velocity.pose_queue_duration);
  w->Bool("pose_extrapolator.integrate_odometry", pe.integrate_odometry);
  w->Bool("pose_extrapolator.estimate_odometry_scale", pe.estimate_odometry_scale);
  const auto& sm = o.submaps;
  w->Int("submaps.num_range_data", sm.num_range_data);
  w->Double("submaps.grid_options_2d.resolution", sm.grid_options_2d.resolution);
  w->Int("submaps.grid_options_2d.num_x_cells", sm.grid_options_2d.num_x_cells);
  w->Int("submaps.grid_options_2d.num_y_cells", sm.grid_options_2d.num_y_cells);
  w->Bool("submaps.range_data_inserter.probability_grid_range_data_inserter.insert_free_space",
          sm.range_data_inserter.insert_free_space);
  w->Double("submaps.range_data_inserter.probability_grid_range_data_inserter.hit_probability",
            sm.range_data_inserter.hit_probability);
  w->Double("submaps.range_data_inserter.probability_grid_range_data_inserter.miss_probability",
            sm.range_data_inserter.miss_probability);
  w->Int("submaps.max_num_finished_submaps", sm.max_num_finished_submaps);
  w->Double("laser_mounting.x", o.laser_mounting.x);
  w->Double("laser_mounting.y", o.laser_mounting.y);
  w->Double("laser_mounting.yaw", o.laser_mounting.yaw);
  w->Bool("use_odometry", o.use_odometry);
}

void FormatPoseGraph(const core::PoseGraphOptions2D& o, Writer* w) {
  w->Table(kPoseGraphTable);
  w->Bool("enabled", o.enabled);
  w->Int("optimize_every_n_nodes", o.optimize_every_n_nodes);
  const auto& cb = o.constraint_builder;
  w->Double("constraint_builder.sampling_ratio", cb.sampling_ratio);
  w->Double("constraint_builder.max_constraint_distance", cb.max_constraint_distance);
  w->Double("constraint_builder.min_score", cb.min_score);
  w->Double("constraint_builder.min_translation_information_ratio",
            cb.min_translation_information_ratio);
  w->Bool("constraint_builder.weigh_loop_closures_by_information",
          cb.weigh_loop_closures_by_information);
  w->Double("constraint_builder.linear_search_window_growth", cb.linear_search_window_growth);
  w->Double("constraint_builder.angular_search_window_growth", cb.angular_search_window_growth);
  w->Double("constraint_builder.max_linear_search_window", cb.max_linear_search_window);
  w->Double("constraint_builder.max_angular_search_window", cb.max_angular_search_window);
  w->Double("constraint_builder.loop_closure_translation_weight",
            cb.loop_closure_translation_weight);
  w->Double("constraint_builder.loop_closure_rotation_weight", cb.loop_closure_rotation_weight);
  const auto& fc = cb.fast_correlative_scan_matcher;
  w->Double("constraint_builder.fast_correlative_scan_matcher.linear_search_window",
            fc.linear_search_window);
  w->Double("constraint_builder.fast_correlative_scan_matcher.angular_search_window",
            fc.angular_search_window);
  w->Int("constraint_builder.fast_correlative_scan_matcher.branch_and_bound_depth",
         fc.branch_and_bound_depth);
  const auto& cs = cb.ceres_scan_matcher;
  w->Double("constraint_builder.ceres_scan_matcher.occupied_space_weight",
            cs.occupied_space_weight);
  w->Double("constraint_builder.ceres_scan_matcher.translation_weight", cs.translation_weight);
  w->Double("constraint_builder.ceres_scan_matcher.rotation_weight", cs.rotation_weight);
  w->Bool("constraint_builder.ceres_scan_matcher.ceres_solver_options.use_nonmonotonic_steps",
          cs.ceres_solver_options.use_nonmonotonic_steps);
  w->Int("constraint_builder.ceres_scan_matcher.ceres_solver_options.max_num_iterations",
         cs.ceres_solver_options.max_num_iterations);
  w->Int("constraint_builder.ceres_scan_matcher.ceres_solver_options.num_threads",
         cs.ceres_solver_options.num_threads);
  w->Line("constraint_builder.ceres_scan_matcher.solver",
          Quote(core::ScanMatchSolverName(cs.solver)));
  w->Double("matcher_translation_weight", o.matcher_translation_weight);
  w->Double("matcher_rotation_weight", o.matcher_rotation_weight);
  const auto& op = o.optimization_problem;
  w->Double("optimization_problem.huber_scale", op.huber_scale);
  w->Line("optimization_problem.loop_closure_robust_kernel",
          Quote(core::LoopClosureKernel2DName(op.loop_closure_robust_kernel)));
  w->Double("optimization_problem.loop_closure_dcs_phi", op.loop_closure_dcs_phi);
  w->Double("optimization_problem.local_slam_pose_translation_weight",
            op.local_slam_pose_translation_weight);
  w->Double("optimization_problem.local_slam_pose_rotation_weight",
            op.local_slam_pose_rotation_weight);
  w->Double("optimization_problem.odometry_translation_weight", op.odometry_translation_weight);
  w->Double("optimization_problem.odometry_rotation_weight", op.odometry_rotation_weight);
  w->Int("optimization_problem.ceres_solver_options.max_num_iterations", op.max_num_iterations);
  w->Int("max_num_final_iterations", o.max_num_final_iterations);
  w->Int("max_num_nodes", o.max_num_nodes);
  w->Int("max_num_submaps", o.max_num_submaps);
  w->Int("max_points_per_node", o.max_points_per_node);
  w->Int("max_num_constraints", o.max_num_constraints);
  w->Int("max_pending_finished_submaps", o.max_pending_finished_submaps);
}

}  // namespace

std::string_view ToString(DeviceSource source) {
  return source == DeviceSource::kSimulated ? "simulated" : "real";
}

std::string_view ToString(ChassisTransport transport) {
  return transport == ChassisTransport::kSocketCan ? "socketcan" : "uart";
}

std::optional<DeviceSource> ParseDeviceSource(std::string_view text) {
  if (text == "real") return DeviceSource::kReal;
  if (text == "simulated") return DeviceSource::kSimulated;
  return std::nullopt;
}

std::optional<ChassisTransport> ParseChassisTransport(std::string_view text) {
  if (text == "uart") return ChassisTransport::kUart;
  if (text == "socketcan") return ChassisTransport::kSocketCan;
  return std::nullopt;
}

bool ParseDaemonConfig(std::string_view toml_text, std::string_view source_name,
                       const std::string& base_dir, DaemonConfig* config, std::string* error) {
  try {
    return ParseImpl(toml_text, source_name, base_dir, config, error);
  } catch (const std::exception& e) {
    *error = std::string(source_name) + ": " + e.what();
  } catch (...) {
    *error = std::string(source_name) + ": unexpected failure while reading the config";
  }
  return false;
}

bool LoadDaemonConfig(const std::string& path, DaemonConfig* config, std::string* error) {
  std::string text;
  if (!ReadConfigFile(path, &text, error)) return false;
  const std::string base_dir = std::filesystem::path(path).parent_path().string();
  return ParseDaemonConfig(text, path, base_dir, config, error);
}

std::string FormatDaemonConfig(const DaemonConfig& config) {
  Writer w;
  DaemonConfig c = config;  // a copy: the schema's accessors take a non-const reference
  std::string_view table;
  for (const Entry& e : kEntries) {
    if (e.table != table) {
      table = e.table;
      w.Table(table);
    }
    const std::string value = std::visit(
        [&c](auto target) -> std::string {
          using T = std::remove_reference_t<decltype(target(c))>;
          const T& v = target(c);
          if constexpr (std::is_same_v<T, bool>) {
            return v ? "true" : "false";
          } else if constexpr (std::is_integral_v<T>) {
            return std::to_string(v);
          } else if constexpr (std::is_same_v<T, double>) {
            return FormatDouble(v);
          } else if constexpr (std::is_same_v<T, std::string>) {
            return Quote(v);
          } else {
            return Quote(ToString(v));
          }
        },
        e.target);
    w.Line(e.key, value, e.accepted);
  }
  FormatSlam(config.slam, &w);
  FormatPoseGraph(config.pose_graph, &w);
  return std::move(w.text());
}

}  // namespace app
