#ifndef LIMO_APP_TRAJECTORY_FILE_H_
#define LIMO_APP_TRAJECTORY_FILE_H_

// The trajectory text file that `limo-mapper replay` writes and `limo-mapper eval` reads:
// one line `time x y theta` per scan, in the order the scans were processed, with lines
// starting with '#' as comments. `time` is the scan's label exactly as the log gives it (a
// CARMEN log's ipc_timestamp, seconds, 6 decimals; it need not be monotonic), x and y are
// metres and theta radians of the robot in the map frame.
//
// Threads: any; the functions share no state. Allocates: freely (offline file tools, never
// called from the daemon's run phase).

#include <functional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace app {

struct TrajectoryEntry {
  double time_s = 0.0;     // the scan's label, seconds (as in the log)
  double x_m = 0.0;        // map frame
  double y_m = 0.0;        // map frame
  double theta_rad = 0.0;  // map frame
};

// Writes `entries` to `path` as "%.6f %.6f %.6f %.9f" lines under a one-line '#' header,
// through a temporary file this program creates beside it, renamed over `path`
// (app/atomic_file.h: readers never see a partial file, a planted symlink is never followed). Times
// keep 6 decimals, so a log's microsecond labels round-trip exactly. Returns false and sets
// *error (naming the path or the entry) on a non-finite value or an I/O failure; the
// temporary file is removed then and `path` is left as it was.
[[nodiscard]] bool WriteTrajectoryFile(const std::string& path,
                                       std::span<const TrajectoryEntry> entries,
                                       std::string* error);

// Reads a trajectory file into *entries (cleared first), in file order. Blank lines and
// lines starting with '#' are skipped; every other line must hold exactly four finite
// numbers. Returns false and sets *error ("<path>:<line>: ..." for a malformed line, or the
// path and the system's reason when it cannot be read).
[[nodiscard]] bool ReadTrajectoryFile(const std::string& path,
                                      std::vector<TrajectoryEntry>* entries, std::string* error);

// Helpers shared with the other whitespace-separated text formats of app/ (relations).

// Calls on_line(line_number, text) for every line of the file at `path` that is neither
// blank nor a '#' comment (line numbers count from 1 and include skipped lines); a false
// return from on_line stops the reading. Returns false and sets *error when the file cannot
// be opened or read (naming the path and the reason), or when on_line returned false (it
// sets *error itself then).
[[nodiscard]] bool ForEachDataLine(
    const std::string& path,
    const std::function<bool(int line_number, std::string_view text, std::string* error)>& on_line,
    std::string* error);

// Parses exactly out.size() finite numbers separated by blanks (spaces, tabs, a trailing
// '\r'). Returns false and sets *why ("expected 4 numbers, found 3", "'1.2x' is not a
// number", "'nan' is not finite") otherwise.
[[nodiscard]] bool ParseNumbers(std::string_view text, std::span<double> out, std::string* why);

}  // namespace app

#endif  // LIMO_APP_TRAJECTORY_FILE_H_
