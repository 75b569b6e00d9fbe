#ifndef LIMO_CORE_VOXEL_FILTER_2D_H_
#define LIMO_CORE_VOXEL_FILTER_2D_H_

// core::VoxelFilter2D and core::AdaptiveVoxelFilter2D: Cartographer's voxel filter and
// adaptive voxel filter (sensor/internal/voxel_filter.cc; reference cartographer_2d.md
// section 4.4), with fixed memory.
//
// VoxelFilter keeps one point per cube of edge L, chosen by reservoir sampling with a fresh
// default-seeded std::minstd_rand0 and std::uniform_int_distribution<> per call (libstdc++'s,
// so the choice is Cartographer's bit for bit), and keeps the input order. The voxel key is
// Cartographer's: lround(p / L) per component (z = 0 for 2D points), cast to uint64 and
// packed as (kx << 42) + (ky << 21) + kz, so keys collide where Cartographer's do.
//
// The adaptive filter drops points farther than max_range from the origin, returns the
// cloud unchanged when it has at most min_num_points points, and otherwise searches for the
// largest edge length (max_length, then halving, then a binary search to 10%) that leaves
// at least min_num_points points; if none does, it returns the last (finest) result.
//
// Units: metres. Owns its working storage (a hash table and selection flags for
// kMaxRangeDataPoints points). Not thread safe (one filter object per thread).
// Allocates: constructor only.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "core/range_data_2d.h"

namespace core {

enum class VoxelFilterStatus {
  kOk,
  kTooManyPoints,  // more input points than kMaxRangeDataPoints: nothing written
};

class VoxelFilter2D {
 public:
  VoxelFilter2D();

  // Cartographer's VoxelFilter(points, edge_length); `edge_length` must be > 0. Writes the
  // kept points, in input order, to *out (cleared first; `out` may not alias `points`).
  [[nodiscard]] VoxelFilterStatus Filter(std::span<const Eigen::Vector2f> points, float edge_length,
                                         PointSet2D* out);

  // The same selection on 2D or 3D points: keep[i] tells whether point i is kept (`keep`
  // must have points.size() entries). Returns the number kept through *num_kept.
  [[nodiscard]] VoxelFilterStatus Select(std::span<const Eigen::Vector2f> points, float edge_length,
                                         std::span<bool> keep, int* num_kept);
  [[nodiscard]] VoxelFilterStatus Select(std::span<const Eigen::Vector3f> points, float edge_length,
                                         std::span<bool> keep, int* num_kept);

 private:
  struct Slot {
    uint64_t key = 0;
    uint32_t generation = 0;  // the slot is in use when it equals generation_
    int count = 0;            // points seen in this voxel
    int chosen = 0;           // index of the kept point
  };
  // A power of two; at most a quarter of the slots are used.
  static constexpr std::size_t kNumSlots = 4 * kMaxRangeDataPoints;
  static_assert((kNumSlots & (kNumSlots - 1)) == 0);

  template <typename Point>
  VoxelFilterStatus SelectImpl(std::span<const Point> points, float edge_length,
                               std::span<bool> keep, int* num_kept);
  Slot& FindSlot(uint64_t key);

  std::vector<Slot> slots_;
  uint32_t generation_ = 0;
};

// trajectory_builder_2d.adaptive_voxel_filter.*
struct AdaptiveVoxelFilterOptions {
  float max_length = 0.5f;   // metres
  int min_num_points = 200;  // points
  float max_range = 50.f;    // metres
};

// Empty when the options are valid, otherwise a message naming the bad value.
[[nodiscard]] std::string_view ValidateAdaptiveVoxelFilterOptions(
    const AdaptiveVoxelFilterOptions& options);

class AdaptiveVoxelFilter2D {
 public:
  // The options must be valid.
  explicit AdaptiveVoxelFilter2D(const AdaptiveVoxelFilterOptions& options);

  const AdaptiveVoxelFilterOptions& options() const { return options_; }

  // Filters `points` (in the tracking frame, so that the range is the distance from the
  // sensor) into *out (cleared first; may not alias `points`).
  [[nodiscard]] VoxelFilterStatus Filter(std::span<const Eigen::Vector2f> points, PointSet2D* out);

 private:
  // Voxel-filters in_range_ with `edge_length` into flags `keep`; returns the count kept.
  int Try(float edge_length, std::array<bool, kMaxRangeDataPoints>* keep);

  const AdaptiveVoxelFilterOptions options_;
  VoxelFilter2D voxel_filter_;
  PointSet2D in_range_;
  std::array<bool, kMaxRangeDataPoints> result_{};
  std::array<bool, kMaxRangeDataPoints> candidate_{};
};

}  // namespace core

#endif  // LIMO_CORE_VOXEL_FILTER_2D_H_
