#ifndef LIMO_CORE_SUBMAPS_2D_H_
#define LIMO_CORE_SUBMAPS_2D_H_

// core::ActiveSubmaps2D: Cartographer's ActiveSubmaps2D (mapping/2d/submap_2d.cc; reference
// cartographer_2d.md section 3) with fixed memory, and the pool of finished submaps.
//
// At most two submaps are active. InsertRangeData() starts a new submap at the range data's
// origin when there is none or the newer one holds num_range_data insertions, inserts into
// every active submap, and finishes the older one when it holds 2 num_range_data. The older
// (front) submap is the one local SLAM matches against. Each grid is centred on the cell
// corner nearest its origin, so all submaps share one cell lattice (with even cell counts).
//
// Memory: three full grids (two active, one being recycled) and a pool of
// `max_num_finished_submaps` finished submaps, each stored cropped to its known cells in a
// slot whose capacity is one full grid's cells (reserved at construction; the pages are
// touched only when a slot is first used). When the pool is full, the oldest finished submap
// is overwritten and counted in finished_submaps_dropped().
//
// Units: metres, local frame. Owns its grids. Not thread safe.
// Allocates: constructor only.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string_view>
#include <vector>

#include "core/map_limits_2d.h"
#include "core/probability_grid_2d.h"
#include "core/range_data_2d.h"
#include "core/range_data_inserter_2d.h"

namespace core {

// trajectory_builder_2d.submaps.*
struct SubmapsOptions2D {
  int num_range_data = 90;
  ProbabilityGrid2DOptions grid_options_2d;        // grid_type PROBABILITY_GRID only
  RangeDataInserter2DOptions range_data_inserter;  // probability_grid_range_data_inserter
  int max_num_finished_submaps = 256;              // ours: the pool's size
};

[[nodiscard]] std::string_view ValidateSubmapsOptions2D(const SubmapsOptions2D& options);

// One submap: its grid while active; its cropped cells once finished.
struct SubmapView2D {
  int index = 0;           // 0, 1, 2, ... in creation order
  Eigen::Vector2f origin;  // local frame
  int num_range_data = 0;  // insertions so far
  bool finished = false;
  MapLimits2D limits;               // of `cells`
  std::span<const uint16_t> cells;  // correspondence-cost values, MapLimits2D flat order
};

class ActiveSubmaps2D {
 public:
  explicit ActiveSubmaps2D(const SubmapsOptions2D& options);
  ~ActiveSubmaps2D();
  ActiveSubmaps2D(const ActiveSubmaps2D&) = delete;
  ActiveSubmaps2D& operator=(const ActiveSubmaps2D&) = delete;

  // Inserts range data (local frame) as described above.
  void InsertRangeData(const RangeData2D& range_data);

  // Active submaps, older first (0, 1 or 2 of them).
  int num_active() const { return num_active_; }
  const ProbabilityGrid2D& active_grid(int i) const;
  int active_index(int i) const;
  // The submap to match against (the older active one); only when num_active() > 0.
  const ProbabilityGrid2D& matching_grid() const { return active_grid(0); }

  int num_submaps_created() const { return next_index_; }
  int num_finished_kept() const { return num_finished_; }
  uint64_t finished_submaps_dropped() const { return finished_dropped_; }
  const RangeDataInsertCounts& insert_totals() const { return inserter_.totals(); }

  // Every submap still held (finished ones in the pool, oldest first, then the active ones).
  // Valid until the next InsertRangeData().
  int num_views() const {
    return num_finished_ + num_active_ - (front_finished_ && !finished_.empty() ? 1 : 0);
  }
  SubmapView2D view(int i) const;

 private:
  struct Active {
    std::unique_ptr<ProbabilityGrid2D> grid;
    int index = 0;
    Eigen::Vector2f origin;
    int num_range_data = 0;
  };
  struct Finished {
    std::vector<uint16_t> cells;  // capacity reserved at construction
    MapLimits2D limits;
    int index = 0;
    Eigen::Vector2f origin;
    int num_range_data = 0;
  };

  void AddSubmap(const Eigen::Vector2f& origin);
  void FinishFront();

  const SubmapsOptions2D options_;
  RangeDataInserter2D inserter_;
  std::array<Active, 3> active_;  // [0], [1] active (older first); [2] spare
  int num_active_ = 0;
  bool front_finished_ = false;  // the front reached 2 num_range_data (and went to the pool)
  int next_index_ = 0;
  std::vector<Finished> finished_;  // ring of max_num_finished_submaps
  int finished_head_ = 0;
  int num_finished_ = 0;
  uint64_t finished_dropped_ = 0;
};

}  // namespace core

#endif  // LIMO_CORE_SUBMAPS_2D_H_
