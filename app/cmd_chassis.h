#ifndef LIMO_APP_CMD_CHASSIS_H_
#define LIMO_APP_CMD_CHASSIS_H_

// `limo-mapper chassis decode` (app/cmd_chassis.cc), as a function the tests call with
// their own files and streams.
//
// Threads: the calling thread. Allocates: freely (a command-line tool, not the daemon's run
// phase).

#include <cstdio>
#include <string>
#include <string_view>

#include "hal/can_bus.h"
#include "hal/clock.h"

namespace app {

struct ChassisDecodeArgs {
  std::string file;
  std::string format = "auto";  // auto, candump or uart
};

// Decodes a `candump -L` log (lines like `(1700000000.123456) can0 221#00C8000000000000`)
// or a raw LIMO UART-bridge capture (the serial bytes as received) and writes one JSON
// object per decoded message on `out`: "time" (seconds, as in the log; null for a raw
// capture, which has none), "offset" (the frame's byte offset, raw captures only),
// "interface" (candump only), "id", "name", and every field in SI units. Malformed lines,
// unknown ids and wrong lengths are counted, never fatal; the counts go to `err` as one
// JSON object at the end. `auto` picks candump when the file starts with text in the
// `(time) iface id#data` form, else the raw format. Returns an exit code (kExitFailure
// only when the file cannot be read).
int RunChassisDecode(const ChassisDecodeArgs& args, std::FILE* out, std::FILE* err);

struct ChassisMonitorArgs {
  std::string uart;  // serial device of the UART bridge (460800 baud), or
  std::string can;   // SocketCAN interface (500 kbit/s, brought up by the system)
  double seconds = 10.0;
  double rate_hz = 10.0;     // state lines per second
  bool listen_only = false;  // send nothing (no 0x421, no 0x111): watch another host's session
};

// Runs limo::Chassis on `bus` for args.seconds of `clock` without requesting motion (the
// command loop sends zero velocity unless listen_only) and prints the chassis state and
// odometry as one JSON object per 1/rate_hz on `out`; the counters go to `err` at the end.
// Returns kExitFailure when no frame came from the base.
int RunChassisMonitor(const ChassisMonitorArgs& args, hal::CanBus& bus, hal::Clock& clock,
                      std::FILE* out, std::FILE* err);

// "candump" or "uart" for the first bytes of a file.
[[nodiscard]] std::string_view DetectChassisCaptureFormat(std::string_view head);

}  // namespace app

#endif  // LIMO_APP_CMD_CHASSIS_H_
