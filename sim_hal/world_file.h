#ifndef LIMO_SIM_HAL_WORLD_FILE_H_
#define LIMO_SIM_HAL_WORLD_FILE_H_

// sim::WorldFile: a small text format for simulated worlds (config/worlds/*.world), and its
// parser, which fills a sim::World2D plus the robot's start pose and scripted path.
//
// Format: one statement per line, fields separated by blanks; '#' starts a comment (to the
// end of the line); blank lines are ignored. Statements (metres, degrees for angles):
//   wall x1 y1 x2 y2             a wall segment
//   box cx cy w h yaw_deg        a rectangle outline (furniture): centre, width along its
//                                own x, height along its own y, rotated by yaw
//   circle cx cy r               a round object (pillar, bin) as a 16-sided polygon
//   start x y yaw_deg            the robot's start pose (at most one; default 0 0 0)
//   waypoint x y                 the next point of the scripted path, in order
//   reflectivity r               the reflectivity (0..1) of the walls, boxes and circles that
//                                follow (default 0.8); 0 is glass: the lidar models return
//                                nothing from it
// Sizes (w, h, r) must be positive, every number finite. Errors name the file and the line:
// "apartment.world:12: unknown keyword 'wal'", "...: 'box' takes 5 numbers, found 4",
// "...: '1.2x' is not a number".
//
// Units: metres, radians in the parsed result. Threads: any (no shared state).
// Allocates: freely (set-up only, never in a simulation loop).

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "sim_hal/world_2d.h"

namespace sim {

// Sides of the polygon that stands for a `circle`.
inline constexpr int kWorldCircleSides = 16;

struct WorldFile {
  World2D world;
  Pose2D start;                 // the robot's start pose (tracking frame)
  bool has_start = false;       // a `start` line was given
  std::vector<Vec2> waypoints;  // the scripted path, in file order
  int walls = 0;                // statements of each kind, for reports
  int boxes = 0;
  int circles = 0;
};

// Parses world text. `name` is used in error messages (a file name). Returns nullopt and
// sets *error ("<name>:<line>: <what>") on the first bad line.
[[nodiscard]] std::optional<WorldFile> ParseWorldText(std::string_view text, std::string_view name,
                                                      std::string* error);

// World files larger than this are refused (the shipped worlds are a few kilobytes).
inline constexpr std::size_t kMaxWorldFileBytes = std::size_t{64} << 20;

// Reads and parses the file at `path`; an unreadable file gives "<path>: <reason>". The file
// must be a regular file ("<path> is not a regular file": a FIFO or a device is refused
// without blocking on it) of at most kMaxWorldFileBytes; never more is read.
[[nodiscard]] std::optional<WorldFile> LoadWorldFile(const std::string& path, std::string* error);

}  // namespace sim

#endif  // LIMO_SIM_HAL_WORLD_FILE_H_
