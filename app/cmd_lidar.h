#ifndef LIMO_APP_CMD_LIDAR_H_
#define LIMO_APP_CMD_LIDAR_H_

// `limo-mapper lidar decode` and `limo-mapper lidar capture` (app/cmd_lidar.cc), as
// functions the tests call with their own files, port and clock.
//
// Threads: the calling thread. Allocates: freely (command-line tools, not the daemon's run
// phase).

#include <cstddef>
#include <cstdio>
#include <string>

#include "hal/clock.h"
#include "hal/serial_port.h"

namespace app {

struct LidarDecodeArgs {
  std::string file;
  std::string format = "csv";   // csv or jsonl
  std::size_t min_beams = 100;  // revolutions with fewer beams count as short
};

// Decodes a raw capture (the serial bytes as received) into one line per point on `out`:
// revolution index (-1 before the first zero packet), device angle in degrees (clockwise),
// range in metres (0: no return), intensity, flag. Ends with the counters as one JSON object
// on `err`. Returns an exit code (kExitFailure for an unreadable file or one without a
// single valid packet).
int RunLidarDecode(const LidarDecodeArgs& args, std::FILE* out, std::FILE* err);

struct LidarCaptureArgs {
  std::string device;
  double seconds = 0.0;
  std::string out;
  double frequency_hz = 0.0;  // 0: leave the lidar's frequency as it is
};

// Opens `port` on args.device at 230400 baud, runs the bring-up, records every byte read
// for args.seconds (of `clock`) into args.out, stops the lidar. Messages and the counters
// go to `err`. Returns an exit code.
int RunLidarCapture(const LidarCaptureArgs& args, hal::SerialPort& port, hal::Clock& clock,
                    std::FILE* err);

}  // namespace app

#endif  // LIMO_APP_CMD_LIDAR_H_
