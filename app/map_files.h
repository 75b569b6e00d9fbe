#ifndef LIMO_APP_MAP_FILES_H_
#define LIMO_APP_MAP_FILES_H_

// Map files from a rendered core::OccupancyGrid2D (core/map_renderer_2d.h):
//  - the ROS map_server pair stem.pgm + stem.yaml (trinary: 254 free, 0 occupied, 205
//    unknown; DESIGN.md "Interfaces a user meets"),
//  - a shaded greyscale PNG of the map,
//  - an RGB PNG of the map with trajectories drawn over it,
// and a small reader of the ROS pair (for tests and tools).
//
// Orientation of every image: row 0 is the top of the map (largest world y), column 0 the
// smallest world x. Because MapLimits2D's index x runs along -y and index y along -x,
// pixel (col, row) of a W x H image is grid cell (i = row, j = W - 1 - col); W is
// num_y_cells, H num_x_cells. The YAML origin is the world position of the lower-left corner
// of pixel (0, H - 1), so pixel (col, row)'s centre is
// origin + ((col + 0.5) res, (H - 1 - row + 0.5) res).
//
// Every file is written to a temporary name in its directory that this program created
// (app/atomic_file.h: mkstemp, never through a planted symlink), flushed to disk and renamed
// over the target, so readers see the old file or the new one, never a partial one. Missing
// directories are created. Failures return false with *error naming the path; no temporary
// file is left behind.
//
// Units: metres. Not thread safe for one target path. Allocates: freely (image buffers,
// strings); map-writing time only, never in the SLAM loop.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/map_renderer_2d.h"

namespace app {

// The map_server thresholds we write (and apply when writing the trinary PGM).
inline constexpr double kRosOccupiedThreshold = 0.65;
inline constexpr double kRosFreeThreshold = 0.196;
inline constexpr uint8_t kRosFreeValue = 254;
inline constexpr uint8_t kRosOccupiedValue = 0;
inline constexpr uint8_t kRosUnknownValue = 205;

// Trinary PGM value of an occupancy probability (kUnknownOccupancy for unknown):
// p > 0.65 occupied, p < 0.196 free, otherwise unknown.
uint8_t RosTrinaryValue(float probability);

// Writes the ROS pair dir/stem.yaml and the image it names. `stem` is a plain file name (no
// '/'). The pair changes as one: the image goes to whichever of stem.pgm and stem-b.pgm the
// current stem.yaml does not name (stem.pgm when there is none, so a fresh folder gets
// stem.pgm), and the YAML is renamed into place last, naming it. A crash at any step leaves the
// old YAML with the old image it names, or the new pair; never a new image beside an old
// YAML. Readers must take the image from the YAML (as map_server does).
bool WriteRosMap(const core::OccupancyGrid2D& grid, const std::string& dir, const std::string& stem,
                 std::string* error);

// A greyscale PNG: known cells shaded from white (p <= 0.1) to black (p >= 0.9), unknown
// cells mid grey (128, as a cell of p = 0.5 would be). One pixel per cell. With `rings`
// (x, y, radius; world metres: the places where the map verdict's scans disagree) the image
// is RGB, the same shades with the rings drawn in `ring_rgb` on it.
bool WriteMapPng(const core::OccupancyGrid2D& grid, const std::string& path, std::string* error,
                 std::span<const Eigen::Vector3d> rings = {},
                 const std::array<uint8_t, 3>& ring_rgb = {255, 0, 0});

struct TrajectoryPngOptions {
  int min_long_side_px = 800;  // small maps are upscaled (whole factor) to at least this
  std::array<uint8_t, 3> trajectory_rgb{0, 90, 255};     // blue
  std::array<uint8_t, 3> ground_truth_rgb{255, 140, 0};  // orange
  std::array<uint8_t, 3> start_rgb{0, 170, 0};           // green disc at the first pose
  std::array<uint8_t, 3> end_rgb{220, 0, 0};             // red disc at the last pose
  // Rings (x, y, radius; world metres), e.g. the places where scans disagree with the map.
  std::vector<Eigen::Vector3d> rings;
  std::array<uint8_t, 3> ring_rgb{255, 0, 0};  // red
  // A second set, e.g. the places where scans disagree with the other passes of the path.
  std::vector<Eigen::Vector3d> other_rings;
  std::array<uint8_t, 3> other_ring_rgb{200, 0, 200};  // magenta
};

// An RGB PNG of the map (shaded as WriteMapPng) with `trajectory` (world x, y in metres)
// drawn as a polyline, and `ground_truth` (may be empty) as a second one under it; the
// start and end of `trajectory` are marked. Non-finite points break the line; segments are
// clipped to the image.
bool WriteTrajectoryPng(const core::OccupancyGrid2D& grid,
                        std::span<const Eigen::Vector2d> trajectory, const std::string& path,
                        std::string* error, std::span<const Eigen::Vector2d> ground_truth = {},
                        const TrajectoryPngOptions& options = {});

// A map_server pair read back: the YAML fields we write, and the PGM's pixels row by row.
struct RosMap {
  std::string image;
  std::string mode;
  double resolution = 0.0;
  std::array<double, 3> origin{};
  int negate = 0;
  double occupied_thresh = 0.0;
  double free_thresh = 0.0;
  int width = 0;
  int height = 0;
  std::vector<uint8_t> pixels;  // width * height, row 0 first

  uint8_t At(int col, int row) const { return pixels[static_cast<std::size_t>(row) * width + col]; }
};

// Reads `yaml_path` and the binary PGM (P5, maxval 255) it names, relative to its folder.
std::optional<RosMap> ReadRosMap(const std::string& yaml_path, std::string* error);

// The error for a map core::MapRenderer2D refused as too large (kTooLarge, default options):
// how far the placed submaps' grids reach (their union's width and height in metres, at
// the first submap's resolution, against the renderer's cell limit), which says that global
// SLAM placed some submap far off.
std::string TooLargeMapError(std::span<const core::PlacedSubmap2D> submaps);

}  // namespace app

#endif  // LIMO_APP_MAP_FILES_H_
