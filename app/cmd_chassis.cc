// limo-mapper chassis decode: candump logs and raw UART-bridge captures of the LIMO base,
// decoded into one JSON object per message (app/cmd_chassis.h).

#include "app/cmd_chassis.h"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "app/commands.h"
#include "drivers/limo_base_can/chassis.h"
#include "drivers/limo_base_can/limo_codec.h"
#include "drivers/limo_base_can/uart_can_bridge.h"
#include "drivers/limo_base_can/uart_frame.h"
#include "hal/can_bus.h"
#include "hal/linux/socket_can_bus.h"
#include "hal/linux/termios_serial_port.h"

namespace app {
namespace {

template <class... Ts>
struct Overloaded : Ts... {
  using Ts::operator()...;
};
template <class... Ts>
Overloaded(Ts...) -> Overloaded<Ts...>;

// A JSON object built field by field.
class JsonObject {
 public:
  void Number(std::string_view key, double v) {
    Key(key);
    char buf[40];
    if (!std::isfinite(v)) {
      text_ += "null";
      return;
    }
    std::snprintf(buf, sizeof(buf), "%.10g", v);
    text_ += buf;
  }
  // Fixed decimals (candump times carry microseconds).
  void Fixed(std::string_view key, double v, int decimals) {
    Key(key);
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
    text_ += buf;
  }
  void Integer(std::string_view key, long long v) {
    Key(key);
    text_ += std::to_string(v);
  }
  void Bool(std::string_view key, bool v) {
    Key(key);
    text_ += v ? "true" : "false";
  }
  void Null(std::string_view key) {
    Key(key);
    text_ += "null";
  }
  void String(std::string_view key, std::string_view v) {
    Key(key);
    Quoted(v);
  }
  void Hex(std::string_view key, uint32_t v, int digits) {
    char buf[16];
    std::snprintf(buf, sizeof(buf), "0x%0*" PRIX32, digits, v);
    String(key, buf);
  }
  void StringList(std::string_view key, const std::vector<std::string_view>& items) {
    Key(key);
    text_ += '[';
    for (std::size_t i = 0; i < items.size(); ++i) {
      if (i) text_ += ", ";
      Quoted(items[i]);
    }
    text_ += ']';
  }
  std::string Finish() const { return "{" + text_ + "}"; }

 private:
  void Key(std::string_view key) {
    if (!text_.empty()) text_ += ", ";
    Quoted(key);
    text_ += ": ";
  }
  void Quoted(std::string_view s) {
    text_ += '"';
    for (char c : s) {
      if (c == '"' || c == '\\') {
        text_ += '\\';
        text_ += c;
      } else if (static_cast<unsigned char>(c) < 0x20) {
        char buf[8];
        std::snprintf(buf, sizeof(buf), "\\u%04x", c);
        text_ += buf;
      } else {
        text_ += c;
      }
    }
    text_ += '"';
  }
  std::string text_;
};

void ErrorNames(JsonObject& j, uint16_t code) {
  std::vector<std::string_view> names;
  limo::ForEachErrorName(code, [&](std::string_view n) { names.push_back(n); });
  j.StringList("errors", names);
}

// The fields that a command and its state report share.
template <typename Motion>
void MotionFields(JsonObject& j, const Motion& m) {
  j.Number("linear_velocity_mps", m.linear_mps);
  j.Number("angular_velocity_radps", m.angular_radps);
  j.Number("lateral_velocity_mps", m.lateral_mps);
  j.Number("steering_raw", m.steering);
}

template <typename Light>
void LightFields(JsonObject& j, const Light& m) {
  j.Bool("enable", m.enable);
  j.Integer("front_mode", m.front_mode);
  j.Integer("front_brightness_pct", m.front_brightness_pct);
  j.Integer("rear_mode", m.rear_mode);
  j.Integer("rear_brightness_pct", m.rear_brightness_pct);
  j.Integer("count", m.count);
}

// Every field of a message, in SI units.
void Fields(JsonObject& j, const limo::Message& message) {
  std::visit(Overloaded{
                 [&](const limo::MotionCommand& m) { MotionFields(j, m); },
                 [&](const limo::MotionState& m) { MotionFields(j, m); },
                 [&](const limo::LightCommand& m) { LightFields(j, m); },
                 [&](const limo::LightState& m) { LightFields(j, m); },
                 [&](const limo::SetMotionMode& m) { j.Integer("mode", m.mode); },
                 [&](const limo::SystemState& m) {
                   j.String("vehicle_state",
                            limo::ToString(static_cast<limo::VehicleState>(m.vehicle_state)));
                   j.Integer("vehicle_state_code", m.vehicle_state);
                   j.String("control_mode",
                            limo::ToString(static_cast<limo::ControlMode>(m.control_mode)));
                   j.Integer("control_mode_code", m.control_mode);
                   j.Number("battery_voltage_v", m.battery_v);
                   j.Hex("error_code", m.error_code, 4);
                   ErrorNames(j, m.error_code);
                   j.String("motion_mode",
                            limo::ToString(static_cast<limo::MotionMode>(m.motion_mode)));
                   j.Integer("motion_mode_code", m.motion_mode);
                   j.Integer("count", m.count);
                 },
                 [&](const limo::ActuatorHighSpeed& m) {
                   j.Integer("motor", m.motor + 1);
                   j.Number("speed_radps", m.speed_radps);
                   j.Number("current_a", m.current_a);
                   j.Integer("position_pulses", m.position_pulses);
                 },
                 [&](const limo::ActuatorLowSpeed& m) {
                   j.Integer("motor", m.motor + 1);
                   j.Number("driver_voltage_v", m.driver_voltage_v);
                   j.Number("driver_temperature_c", m.driver_temperature_c);
                   j.Number("motor_temperature_c", m.motor_temperature_c);
                   j.Hex("driver_state", m.driver_state, 2);
                 },
                 [&](const limo::MotionModeState& m) {
                   j.Integer("mode", m.mode);
                   j.Bool("changing", m.changing);
                 },
                 [&](const limo::WheelOdometry& m) {
                   j.Number("left_m", m.left_m);
                   j.Number("right_m", m.right_m);
                 },
                 [&](const limo::ImuAccel& m) {
                   j.Number("x_mps2", m.x_mps2);
                   j.Number("y_mps2", m.y_mps2);
                   j.Number("z_mps2", m.z_mps2);
                   j.Integer("count", m.count);
                 },
                 [&](const limo::ImuGyro& m) {
                   j.Number("x_radps", m.x_radps);
                   j.Number("y_radps", m.y_radps);
                   j.Number("z_radps", m.z_radps);
                   j.Integer("count", m.count);
                 },
                 [&](const limo::ImuEuler& m) {
                   j.Number("yaw_rad", m.yaw_rad);
                   j.Number("pitch_rad", m.pitch_rad);
                   j.Number("roll_rad", m.roll_rad);
                   j.Integer("count", m.count);
                 },
                 [&](const limo::BmsBasic& m) {
                   j.Integer("soc_pct", m.soc_pct);
                   j.Integer("soh_pct", m.soh_pct);
                   j.Number("voltage_v", m.voltage_v);
                   j.Number("current_a", m.current_a);
                   j.Number("temperature_c", m.temperature_c);
                 },
                 [&](const limo::BmsExtended& m) {
                   j.Hex("alarm1", m.alarm1, 2);
                   j.Hex("alarm2", m.alarm2, 2);
                   j.Hex("warning1", m.warning1, 2);
                   j.Hex("warning2", m.warning2, 2);
                 },
                 [&](const limo::VersionRequest& m) { j.Integer("request", m.request); },
                 [&](const limo::VersionText& m) {
                   std::string text;
                   for (char c : m.text) {
                     const auto u = static_cast<unsigned char>(c);
                     if (u == 0) break;
                     text += (u >= 0x20 && u < 0x7F) ? c : '?';
                   }
                   j.String("text", text);
                 },
                 [&](const limo::SteeringNeutral& m) { j.Hex("request", m.request, 2); },
                 [&](const limo::SteeringNeutralReply& m) {
                   j.Hex("result", m.result, 2);
                   j.Bool("success", m.result == 0xEE);
                 },
                 [&](const limo::VersionResponse& m) {
                   j.Hex("controller_hw", m.controller_hw, 4);
                   j.Hex("driver_hw", m.driver_hw, 4);
                   j.Hex("controller_sw", m.controller_sw, 4);
                   j.Hex("driver_sw", m.driver_sw, 4);
                 },
                 [&](const limo::ControlModeConfig& m) {
                   j.String("control_mode",
                            limo::ToString(static_cast<limo::ControlMode>(m.control_mode)));
                   j.Integer("control_mode_code", m.control_mode);
                   j.Integer("mecanum_request", m.mecanum_request);
                 },
                 [&](const limo::StateReset& m) { j.Integer("target", m.target); },
             },
             message);
}

struct Counts {
  uint64_t lines = 0;
  uint64_t decoded = 0;
  uint64_t malformed = 0;
  uint64_t unknown_id = 0;
  uint64_t wrong_length = 0;
  uint64_t not_standard = 0;  // extended, remote or error frames
};

// Decodes one frame and prints it, or counts why it is not decodable.
void Emit(const hal::CanFrame& frame, std::optional<double> time_s, std::string_view iface,
          std::optional<uint64_t> offset, Counts* counts, std::FILE* out) {
  const limo::DecodeResult r = limo::Decode(frame);
  switch (r.status) {
    case limo::DecodeStatus::kOk:
      break;
    case limo::DecodeStatus::kUnknownId:
      ++counts->unknown_id;
      return;
    case limo::DecodeStatus::kWrongLength:
      ++counts->wrong_length;
      return;
    case limo::DecodeStatus::kNotStandard:
      ++counts->not_standard;
      return;
  }
  ++counts->decoded;
  JsonObject j;
  if (time_s) {
    j.Fixed("time", *time_s, 6);
  } else {
    j.Null("time");
  }
  if (offset) j.Integer("offset", static_cast<long long>(*offset));
  if (!iface.empty()) j.String("interface", iface);
  j.Hex("id", frame.id, 3);
  j.String("name", limo::MessageName(frame.id));
  Fields(j, r.message);
  const std::string line = j.Finish();
  std::fprintf(out, "%s\n", line.c_str());
}

int HexDigit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

struct CandumpLine {
  double time_s = 0.0;
  std::string iface;
  hal::CanFrame frame;
};

// `(1700000000.123456) can0 221#00C8000000000000`; also `123#R` (remote) and 8-digit
// extended ids. CAN FD (`##`) and anything else is malformed.
std::optional<CandumpLine> ParseCandump(std::string_view line) {
  while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t')) {
    line.remove_suffix(1);
  }
  std::size_t i = 0;
  auto skip_space = [&] {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
  };
  skip_space();
  if (i >= line.size() || line[i] != '(') return std::nullopt;
  const std::size_t close = line.find(')', i);
  if (close == std::string_view::npos) return std::nullopt;
  const std::string stamp(line.substr(i + 1, close - i - 1));
  if (stamp.empty() || stamp.find_first_not_of("0123456789.") != std::string::npos ||
      std::count(stamp.begin(), stamp.end(), '.') > 1) {
    return std::nullopt;
  }
  CandumpLine out;
  errno = 0;
  char* end = nullptr;
  out.time_s = std::strtod(stamp.c_str(), &end);
  if (errno != 0 || end != stamp.c_str() + stamp.size() || !std::isfinite(out.time_s)) {
    return std::nullopt;
  }
  i = close + 1;
  skip_space();
  const std::size_t iface_start = i;
  while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
  if (i == iface_start) return std::nullopt;
  out.iface = std::string(line.substr(iface_start, i - iface_start));
  skip_space();
  const std::string_view frame = line.substr(i);
  const std::size_t hash = frame.find('#');
  if (hash == std::string_view::npos || frame.find(' ') != std::string_view::npos) {
    return std::nullopt;
  }
  const std::string_view id_text = frame.substr(0, hash);
  if (id_text.size() != 3 && id_text.size() != 8) return std::nullopt;
  uint32_t id = 0;
  for (char c : id_text) {
    const int d = HexDigit(c);
    if (d < 0) return std::nullopt;
    id = (id << 4) | static_cast<uint32_t>(d);
  }
  out.frame.extended = id_text.size() == 8;
  if (out.frame.extended) {
    // candump marks error frames with CAN_ERR_FLAG (0x20000000) in an 8-digit id.
    if (id & 0x20000000u) {
      out.frame.error = true;
      id &= hal::kCanExtendedIdMask;
    }
    if (id > hal::kCanExtendedIdMask) return std::nullopt;
  } else if (id > hal::kCanStandardIdMask) {
    return std::nullopt;
  }
  out.frame.id = id;
  std::string_view data = frame.substr(hash + 1);
  if (!data.empty() && data[0] == '#') return std::nullopt;  // CAN FD
  if (!data.empty() && (data[0] == 'R' || data[0] == 'r')) {
    out.frame.rtr = true;
    return out;
  }
  // Data bytes, optionally separated by '.'.
  std::size_t n = 0;
  for (std::size_t k = 0; k < data.size();) {
    if (data[k] == '.') {
      ++k;
      continue;
    }
    if (k + 1 >= data.size() || n >= 8) return std::nullopt;
    const int hi = HexDigit(data[k]);
    const int lo = HexDigit(data[k + 1]);
    if (hi < 0 || lo < 0) return std::nullopt;
    out.frame.data[n++] = static_cast<uint8_t>((hi << 4) | lo);
    k += 2;
  }
  out.frame.dlc = static_cast<uint8_t>(n);
  return out;
}

int DecodeCandump(std::istream& in, std::FILE* out, std::FILE* err) {
  Counts c;
  std::string line;
  while (std::getline(in, line)) {
    std::string_view v(line);
    if (v.find_first_not_of(" \t\r") == std::string_view::npos) continue;  // blank
    ++c.lines;
    const auto parsed = ParseCandump(v);
    if (!parsed) {
      ++c.malformed;
      continue;
    }
    Emit(parsed->frame, parsed->time_s, parsed->iface, std::nullopt, &c, out);
  }
  std::fprintf(err,
               "{\"format\": \"candump\", \"lines\": %" PRIu64 ", \"decoded\": %" PRIu64
               ", \"malformed\": %" PRIu64 ", \"unknown_id\": %" PRIu64
               ", \"wrong_length\": %" PRIu64 ", \"not_standard\": %" PRIu64 "}\n",
               c.lines, c.decoded, c.malformed, c.unknown_id, c.wrong_length, c.not_standard);
  return kExitOk;
}

int DecodeUart(std::istream& in, std::FILE* out, std::FILE* err) {
  Counts c;
  limo::UartFrameParser parser;
  uint64_t bytes = 0;
  std::vector<char> buf(1 << 16);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    const std::streamsize got = in.gcount();
    if (got <= 0) break;
    for (std::streamsize k = 0; k < got; ++k) {
      ++bytes;
      const auto f = parser.Push(static_cast<uint8_t>(buf[static_cast<std::size_t>(k)]));
      if (!f) continue;
      hal::CanFrame frame;
      frame.id = f->id;
      frame.dlc = 8;
      frame.data = f->data;
      Emit(frame, std::nullopt, {}, bytes - limo::kUartFrameSize, &c, out);
    }
  }
  const limo::UartParserCounters& p = parser.counters();
  std::fprintf(err,
               "{\"format\": \"uart\", \"bytes\": %" PRIu64 ", \"frames\": %" PRIu64
               ", \"decoded\": %" PRIu64 ", \"unknown_id\": %" PRIu64
               ", \"checksum_errors\": %" PRIu64 ", \"header_errors\": %" PRIu64
               ", \"discarded_bytes\": %" PRIu64 ", \"resyncs\": %" PRIu64
               ", \"trailing_bytes\": %zu}\n",
               bytes, p.frames, c.decoded, c.unknown_id, p.checksum_errors, p.header_errors,
               p.discarded_bytes, p.resyncs, parser.pending_bytes());
  return kExitOk;
}

std::string_view ControlName(core::ChassisControl c) {
  switch (c) {
    case core::ChassisControl::kUnknown:
      return "unknown";
    case core::ChassisControl::kStandby:
      return "standby";
    case core::ChassisControl::kCommand:
      return "command";
    case core::ChassisControl::kRemote:
      return "remote";
  }
  return "unknown";
}

std::string_view MotionModeName(core::ChassisMotionMode m) {
  switch (m) {
    case core::ChassisMotionMode::kUnknown:
      return "unknown";
    case core::ChassisMotionMode::kFourWheelDiff:
      return "four_wheel_diff";
    case core::ChassisMotionMode::kAckermann:
      return "ackermann";
    case core::ChassisMotionMode::kMecanum:
      return "mecanum";
  }
  return "unknown";
}

void PrintState(const limo::Chassis& chassis, int64_t now, int64_t start, std::FILE* out) {
  const core::ChassisState st = chassis.state(now);
  JsonObject j;
  j.Fixed("time", static_cast<double>(now - start) * 1e-9, 3);
  j.Bool("link_ok", st.link_ok);
  j.Number("battery_voltage_v", st.battery_v);
  j.String("control", ControlName(st.control));
  j.String("motion_mode", MotionModeName(st.motion_mode));
  j.Hex("error_code", st.error_bits, 4);
  ErrorNames(j, st.error_bits);
  j.Bool("deadman_active", st.deadman_active);
  if (const auto odo = chassis.odometry()) {
    j.Number("x_m", odo->x_m);
    j.Number("y_m", odo->y_m);
    j.Number("heading_rad", odo->heading_rad);
    j.Number("linear_velocity_mps", odo->linear_velocity_mps);
    j.Number("angular_velocity_radps", odo->angular_velocity_radps);
  } else {
    j.Null("x_m");
  }
  std::fprintf(out, "%s\n", j.Finish().c_str());
  std::fflush(out);
}

}  // namespace

int RunChassisMonitor(const ChassisMonitorArgs& args, hal::CanBus& bus, hal::Clock& clock,
                      std::FILE* out, std::FILE* err) {
  limo::Chassis chassis(bus, limo::ChassisOptions{});
  const int64_t start = clock.NowNs();
  const int64_t end = start + static_cast<int64_t>(args.seconds * 1e9);
  const auto print_period = static_cast<int64_t>(1e9 / args.rate_hz);
  int64_t next_print = start + print_period;
  if (!args.listen_only && chassis.Start(start) != hal::CanStatus::kOk) {
    std::fprintf(err, "chassis monitor: sending the command-mode request failed (%s)\n",
                 std::string(hal::ToString(bus.state())).c_str());
  }
  for (int64_t now = start; now < end; now = clock.NowNs()) {
    if (!args.listen_only && now >= chassis.next_tick_ns()) chassis.Step(now);
    int64_t until = std::min(next_print, end);
    if (!args.listen_only) until = std::min(until, chassis.next_tick_ns());
    const int64_t wait = std::clamp<int64_t>(until - now, 0, 5'000'000);
    hal::CanFrame frame;
    const hal::CanStatus status = bus.Receive(&frame, wait);
    if (status == hal::CanStatus::kOk) {
      chassis.HandleFrame(frame);
    } else if (status != hal::CanStatus::kTimeout) {
      clock.SleepUntilNs(now + wait);  // down: do not spin
    }
    if (clock.NowNs() >= next_print) {
      PrintState(chassis, clock.NowNs(), start, out);
      next_print += print_period;
    }
  }
  if (!args.listen_only) chassis.Shutdown(clock.NowNs());
  const limo::ChassisCounters c = chassis.counters();
  std::fprintf(err,
               "{\"rx_frames\": %" PRIu64 ", \"decoded\": %" PRIu64 ", \"unknown_ids\": %" PRIu64
               ", \"wrong_length\": %" PRIu64 ", \"error_frames\": %" PRIu64
               ", \"implausible\": %" PRIu64 ", \"commands_sent\": %" PRIu64
               ", \"command_send_errors\": %" PRIu64 ", \"enable_requests\": %" PRIu64 "}\n",
               c.rx_frames, c.decoded, c.unknown_ids, c.wrong_length, c.error_frames, c.implausible,
               c.commands_sent, c.command_send_errors, c.enable_requests);
  if (c.rx_frames == 0) {
    std::fprintf(err, "chassis monitor: no frame from the base in %.1f s\n", args.seconds);
    return kExitFailure;
  }
  return kExitOk;
}

std::string_view DetectChassisCaptureFormat(std::string_view head) {
  std::size_t i = 0;
  while (i < head.size() && std::isspace(static_cast<unsigned char>(head[i]))) ++i;
  if (i >= head.size() || head[i] != '(') return "uart";
  for (char ch : head) {
    const auto u = static_cast<unsigned char>(ch);
    if (u >= 0x80 || (u < 0x20 && u != '\n' && u != '\r' && u != '\t')) return "uart";
  }
  return "candump";
}

int RunChassisDecode(const ChassisDecodeArgs& args, std::FILE* out, std::FILE* err) {
  std::ifstream in(args.file, std::ios::binary);
  if (!in) {
    std::fprintf(err, "chassis decode: cannot open '%s': %s\n", args.file.c_str(),
                 std::strerror(errno));
    return kExitFailure;
  }
  std::string format = args.format;
  if (format == "auto") {
    char head[256];
    in.read(head, sizeof(head));
    const std::streamsize got = in.gcount();
    format = std::string(
        DetectChassisCaptureFormat(std::string_view(head, static_cast<std::size_t>(got))));
    in.clear();
    in.seekg(0);
  }
  if (format == "candump") return DecodeCandump(in, out, err);
  if (format == "uart") return DecodeUart(in, out, err);
  std::fprintf(err, "chassis decode: unknown --format '%s' (auto, candump or uart)\n",
               format.c_str());
  return kExitUsage;
}

void AddChassisCommand(CLI::App& parent, int* exit_code) {
  CLI::App* chassis = parent.add_subcommand("chassis", "LIMO chassis tools: decode, monitor");
  chassis->require_subcommand(1);
  auto decode_args = std::make_shared<ChassisDecodeArgs>();
  CLI::App* decode = chassis->add_subcommand(
      "decode",
      "Decode a candump -L log or a raw LIMO UART-bridge capture into one JSON object per "
      "message (name, id, time, every field in SI units). Malformed lines and unknown ids "
      "are counted; the counts go to stderr as one JSON object.");
  decode->add_option("FILE", decode_args->file, "candump -L log or raw UART capture")->required();
  decode->add_option("--format", decode_args->format, "auto, candump or uart")
      ->check(CLI::IsMember({"auto", "candump", "uart"}))
      ->capture_default_str();
  decode->callback(
      [decode_args, exit_code] { *exit_code = RunChassisDecode(*decode_args, stdout, stderr); });

  auto monitor_args = std::make_shared<ChassisMonitorArgs>();
  CLI::App* monitor = chassis->add_subcommand(
      "monitor",
      "Run the chassis driver on the base (UART bridge or SocketCAN) without requesting "
      "motion and print its state and odometry as JSON lines; counters to stderr.");
  auto* uart = monitor->add_option("--uart", monitor_args->uart,
                                   "serial device of the UART bridge, e.g. /dev/ttyTHS1");
  auto* can = monitor->add_option("--can", monitor_args->can, "SocketCAN interface, e.g. can0");
  uart->excludes(can);
  can->excludes(uart);
  monitor->add_option("--seconds", monitor_args->seconds, "how long to run")
      ->check(CLI::Range(0.1, 86400.0))
      ->capture_default_str();
  monitor->add_option("--rate", monitor_args->rate_hz, "state lines per second")
      ->check(CLI::Range(0.1, 100.0))
      ->capture_default_str();
  monitor->add_flag("--listen-only", monitor_args->listen_only,
                    "send nothing (no command mode request, no zero commands)");
  monitor->callback([monitor_args, exit_code] {
    if (monitor_args->uart.empty() == monitor_args->can.empty()) {
      std::fprintf(stderr, "chassis monitor: give exactly one of --uart DEVICE or --can IFACE\n");
      *exit_code = kExitUsage;
      return;
    }
    hal::MonotonicClock clock;
    if (!monitor_args->uart.empty()) {
      hal::TermiosSerialPort port;
      const hal::SerialStatus s = port.Open(monitor_args->uart, 460800);
      if (s != hal::SerialStatus::kOk) {
        std::fprintf(stderr, "chassis monitor: --uart %s: %s\n", monitor_args->uart.c_str(),
                     std::string(hal::ToString(s)).c_str());
        *exit_code = kExitFailure;
        return;
      }
      limo::UartCanBridge bridge(port, clock);
      *exit_code = RunChassisMonitor(*monitor_args, bridge, clock, stdout, stderr);
      const auto b = bridge.bridge_counters();
      std::fprintf(stderr,
                   "{\"uart_frames\": %" PRIu64 ", \"checksum_errors\": %" PRIu64
                   ", \"header_errors\": %" PRIu64 ", \"discarded_bytes\": %" PRIu64 "}\n",
                   b.parser.frames, b.parser.checksum_errors, b.parser.header_errors,
                   b.parser.discarded_bytes);
      return;
    }
    hal::SocketCanBus bus;
    const hal::CanStatus s = bus.Open(monitor_args->can);
    if (s != hal::CanStatus::kOk) {
      std::fprintf(stderr, "chassis monitor: --can %s: %s\n", monitor_args->can.c_str(),
                   std::string(hal::ToString(s)).c_str());
      *exit_code = kExitFailure;
      return;
    }
    *exit_code = RunChassisMonitor(*monitor_args, bus, clock, stdout, stderr);
  });
}

}  // namespace app
