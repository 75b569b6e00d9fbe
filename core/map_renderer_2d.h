#ifndef LIMO_CORE_MAP_RENDERER_2D_H_
#define LIMO_CORE_MAP_RENDERER_2D_H_

// core::MapRenderer2D: merges the submap grids of one trajectory (ProbabilityGrid2D, possibly
// overlapping) into one occupancy grid for the map writer. The submaps either all live in one
// frame (Render of plain grids) or each is placed in the global frame by a rigid transform
// (Render of PlacedSubmap2D, e.g. the loop-closure-corrected submap poses).
//
// Output box: the union of the submaps' known cells (known_cells_box) in world metres, grown
// outward to the cell lattice of the first submap that knows a cell, plus
// Options::margin_cells unknown cells on every side. Output resolution: that submap's.
// Placed submaps: each known box's 4 corners are transformed into the global frame and the
// union is taken of their axis-aligned bounds; the lattice is the first known submap's, with
// its max corner transformed (so a first submap placed by a pure translation, or by none,
// keeps its cells one to one).
//
// Sampling: an output cell takes, from each submap, the submap cell that contains the output
// cell's centre. Submaps of the output's resolution are copied with one integer index offset
// per submap (exact when their lattice is the output's; nearest-neighbour otherwise: submaps
// centred by CenteredMapLimits on arbitrary poses do not share a lattice in general, since
// their max corner is the pose plus half the grid). Submaps of another resolution are
// sampled cell by cell (slower, but still the containing cell). A placed submap whose
// transform is not exactly the identity is sampled by the inverse transform of each output
// cell centre (the containing submap cell, nearest neighbour), stepped incrementally along an
// output row and only over the output cells its transformed known box covers. When every
// transform is exactly the identity the output is bit for bit the plain Render's.
//
// Combination: the mean of the log-odds, log(p / (1 - p)), over the submaps that know the
// cell, turned back into a probability. Every scan is inserted into two submaps, so summing
// log-odds (Bayes over submaps) would count the same evidence twice; the mean keeps one
// submap's confidence and lets overlapping submaps vote. Cells no submap knows stay unknown
// (kUnknownOccupancy).
//
// Units: metres, probabilities in [0.1, 0.9]. The caller owns the submaps (only read, during
// Render) and the output. Not thread safe; one renderer per writer thread.
// Allocates: in the constructor (a 256 KiB log-odds table) and in Render (the output and a
// per-cell count, each the size of the output). It runs when a map is written, never in the
// scan loop. A full 640 x 640 submap takes under a millisecond, 200 placed submaps of
// 300 x 300 at arbitrary angles well under a second (see map_renderer_2d_test).

#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "core/map_limits_2d.h"
#include "core/probability_grid_2d.h"
#include "solvers/scan_match_problem.h"

namespace core {

// Probability of a cell that no submap knows.
inline constexpr float kUnknownOccupancy = -1.f;

// A rendered map. `probability` has limits.num_cells() entries in MapLimits2D flat order
// (index x from world y, index y from world x, both downward from limits.max()); each is an
// occupancy probability in [0.1, 0.9] or kUnknownOccupancy.
struct OccupancyGrid2D {
  MapLimits2D limits;
  std::vector<float> probability;

  bool IsKnown(int flat_index) const { return probability[flat_index] >= 0.f; }
};

struct MapRenderer2DOptions {
  int margin_cells = 2;               // unknown border around the known cells, per side
  int64_t max_num_cells = 1ll << 26;  // refuse larger outputs (256 MiB of floats); < 2^31
};

// Empty when valid, otherwise a message naming the bad value.
[[nodiscard]] std::string_view ValidateMapRenderer2DOptions(const MapRenderer2DOptions& options);

enum class RenderStatus {
  kRendered,
  kNothingKnown,  // no submap knows a cell (or no submaps): *out is left with zero cells
  kTooLarge,      // the output would have more than max_num_cells cells, or a placed submap
                  // lands farther than 2^30 cells from the origin: *out has zero cells
  kBadPose,       // a placed submap's transform is not finite (NaN or infinite x, y or
                  // theta): *out has zero cells
};

// A submap grid and the transform taking its frame into the global frame:
// p_global = R(theta) p_local + (x, y), theta in radians, x and y in metres.
struct PlacedSubmap2D {
  const ProbabilityGrid2D* grid = nullptr;
  solvers::Pose2D local_to_global;  // identity by default
};

class MapRenderer2D {
 public:
  // The options must be valid (ValidateMapRenderer2DOptions).
  explicit MapRenderer2D(const MapRenderer2DOptions& options = {});

  // Renders `submaps` (none null) into *out, replacing its contents.
  [[nodiscard]] RenderStatus Render(std::span<const ProbabilityGrid2D* const> submaps,
                                    OccupancyGrid2D* out);

  // The output limits Render uses, without touching any cell; the status as Render's.
  [[nodiscard]] RenderStatus ComputeLimits(std::span<const ProbabilityGrid2D* const> submaps,
                                           MapLimits2D* limits) const;

  // Renders `submaps` (no grid null), each placed by its local_to_global transform, into
  // *out, replacing its contents. kBadPose when a transform is not finite.
  [[nodiscard]] RenderStatus Render(std::span<const PlacedSubmap2D> submaps, OccupancyGrid2D* out);

  // The output limits the placed Render uses; the status as its.
  [[nodiscard]] RenderStatus ComputeLimits(std::span<const PlacedSubmap2D> submaps,
                                           MapLimits2D* limits) const;

 private:
  template <typename Submaps>
  RenderStatus ComputeLimitsOf(const Submaps& submaps, MapLimits2D* limits) const;
  template <typename Submaps>
  RenderStatus RenderOf(const Submaps& submaps, OccupancyGrid2D* out);

  const MapRenderer2DOptions options_;
  std::vector<float> log_odds_;   // by cell value (marker ignored); 0 for unknown
  std::vector<uint32_t> counts_;  // submaps that know each output cell
};

}  // namespace core

#endif  // LIMO_CORE_MAP_RENDERER_2D_H_
