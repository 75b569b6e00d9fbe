#ifndef LIMO_APP_BENCH_PLOT_H_
#define LIMO_APP_BENCH_PLOT_H_

// The seed paper's figure for `limo-mapper bench solvers --plot FILE.png`: every case's true
// pose, initial pose and each solver's final pose, drawn as a dot with a short heading line,
// one colour (and dot size) per set, on a white canvas scaled to the poses, with a legend of
// coloured boxes in the top-left corner in the order of `sets`. Written with libpng.
//
// Units: world metres in, pixels out. Allocates: the image buffer (bench code).

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "solvers/scan_match_problem.h"

namespace app {

struct PoseSet {
  std::array<uint8_t, 3> rgb;
  std::vector<solvers::Pose2D> poses;
  double radius_px = 4.0;  // dot size; draw larger sets first so coinciding sets stay visible
};

// False (and *error) when the file cannot be written.
bool WritePosePlotPng(const std::string& path, const std::vector<PoseSet>& sets, int size_px,
                      std::string* error);

}  // namespace app

#endif  // LIMO_APP_BENCH_PLOT_H_
