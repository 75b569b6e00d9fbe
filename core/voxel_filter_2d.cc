#include "core/voxel_filter_2d.h"

#include <cmath>
#include <random>

#include "core/check.h"

namespace core {
namespace {

// Cartographer's common::RoundToInt(float): std::lround, narrowed to int. Values lround
// cannot represent give what x86-64 gives (the "indefinite" LONG_MIN), deterministically.
int RoundToInt(float value) {
  if (!(std::fabs(value) < 9.2e18f)) return static_cast<int>(INT64_MIN);
  return static_cast<int>(std::lround(value));
}

uint64_t VoxelKey(float x, float y, float z, float edge_length) {
  const uint64_t kx = static_cast<uint64_t>(static_cast<int64_t>(RoundToInt(x / edge_length)));
  const uint64_t ky = static_cast<uint64_t>(static_cast<int64_t>(RoundToInt(y / edge_length)));
  const uint64_t kz = static_cast<uint64_t>(static_cast<int64_t>(RoundToInt(z / edge_length)));
  return (kx << 42) + (ky << 21) + kz;
}

uint64_t VoxelKey(const Eigen::Vector2f& p, float edge_length) {
  return VoxelKey(p.x(), p.y(), 0.f, edge_length);
}
uint64_t VoxelKey(const Eigen::Vector3f& p, float edge_length) {
  return VoxelKey(p.x(), p.y(), p.z(), edge_length);
}

uint64_t Mix(uint64_t key) {  // splitmix64's finaliser
  key ^= key >> 30;
  key *= 0xbf58476d1ce4e5b9ull;
  key ^= key >> 27;
  key *= 0x94d049bb133111ebull;
  key ^= key >> 31;
  return key;
}

}  // namespace

VoxelFilter2D::VoxelFilter2D() : slots_(kNumSlots) {}

VoxelFilter2D::Slot& VoxelFilter2D::FindSlot(uint64_t key) {
  std::size_t index = Mix(key) & (kNumSlots - 1);
  while (true) {
    Slot& slot = slots_[index];
    if (slot.generation != generation_) {
      slot.generation = generation_;
      slot.key = key;
      slot.count = 0;
      return slot;
    }
    if (slot.key == key) return slot;
    index = (index + 1) & (kNumSlots - 1);
  }
}

template <typename Point>
VoxelFilterStatus VoxelFilter2D::SelectImpl(std::span<const Point> points, float edge_length,
                                            std::span<bool> keep, int* num_kept) {
  LIMO_CHECK(keep.size() == points.size() && edge_length > 0.f);
  if (points.size() > kMaxRangeDataPoints) return VoxelFilterStatus::kTooManyPoints;
  if (++generation_ == 0) {  // wrapped: forget every slot
    for (Slot& slot : slots_) slot.generation = 0;
    generation_ = 1;
  }
  // Reservoir sampling (one point per voxel), as Cartographer: a fresh default-seeded
  // engine per call, one draw for every point that is not the first in its voxel.
  std::minstd_rand0 generator;
  int kept = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    Slot& voxel = FindSlot(VoxelKey(points[i], edge_length));
    ++voxel.count;
    keep[i] = false;
    if (voxel.count == 1) {
      voxel.chosen = static_cast<int>(i);
      keep[i] = true;
      ++kept;
    } else {
      std::uniform_int_distribution<> distribution(1, voxel.count);
      if (distribution(generator) == voxel.count) {
        keep[voxel.chosen] = false;
        voxel.chosen = static_cast<int>(i);
        keep[i] = true;
      }
    }
  }
  *num_kept = kept;
  return VoxelFilterStatus::kOk;
}

VoxelFilterStatus VoxelFilter2D::Select(std::span<const Eigen::Vector2f> points, float edge_length,
                                        std::span<bool> keep, int* num_kept) {
  return SelectImpl(points, edge_length, keep, num_kept);
}

VoxelFilterStatus VoxelFilter2D::Select(std::span<const Eigen::Vector3f> points, float edge_length,
                                        std::span<bool> keep, int* num_kept) {
  return SelectImpl(points, edge_length, keep, num_kept);
}

VoxelFilterStatus VoxelFilter2D::Filter(std::span<const Eigen::Vector2f> points, float edge_length,
                                        PointSet2D* out) {
  out->clear();
  if (points.size() > kMaxRangeDataPoints) return VoxelFilterStatus::kTooManyPoints;
  std::array<bool, kMaxRangeDataPoints> keep;
  int num_kept = 0;
  const VoxelFilterStatus status =
      Select(points, edge_length, std::span<bool>(keep.data(), points.size()), &num_kept);
  if (status != VoxelFilterStatus::kOk) return status;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (keep[i]) out->push_back(points[i]);
  }
  return VoxelFilterStatus::kOk;
}

std::string_view ValidateAdaptiveVoxelFilterOptions(const AdaptiveVoxelFilterOptions& options) {
  if (!(std::isfinite(options.max_length) && options.max_length > 0.f)) {
    return "adaptive_voxel_filter max_length must be a positive number of metres";
  }
  if (options.min_num_points < 0) return "adaptive_voxel_filter min_num_points must be >= 0";
  if (!(options.max_range > 0.f)) {
    return "adaptive_voxel_filter max_range must be a positive number of metres";
  }
  return {};
}

AdaptiveVoxelFilter2D::AdaptiveVoxelFilter2D(const AdaptiveVoxelFilterOptions& options)
    : options_(options) {
  LIMO_CHECK(ValidateAdaptiveVoxelFilterOptions(options).empty());
}

int AdaptiveVoxelFilter2D::Try(float edge_length, std::array<bool, kMaxRangeDataPoints>* keep) {
  int num_kept = 0;
  const VoxelFilterStatus status =
      voxel_filter_.Select(std::span<const Eigen::Vector2f>(in_range_.data(), in_range_.size()),
                           edge_length, std::span<bool>(keep->data(), in_range_.size()), &num_kept);
  LIMO_CHECK(status == VoxelFilterStatus::kOk);  // in_range_ holds at most the capacity
  return num_kept;
}

VoxelFilterStatus AdaptiveVoxelFilter2D::Filter(std::span<const Eigen::Vector2f> points,
                                                PointSet2D* out) {
  out->clear();
  if (points.size() > kMaxRangeDataPoints) return VoxelFilterStatus::kTooManyPoints;
  in_range_.clear();
  for (const Eigen::Vector2f& point : points) {
    if (point.norm() <= options_.max_range) in_range_.push_back(point);
  }
  const std::size_t min_num_points = static_cast<std::size_t>(options_.min_num_points);
  auto emit = [&](const std::array<bool, kMaxRangeDataPoints>& keep) {
    for (std::size_t i = 0; i < in_range_.size(); ++i) {
      if (keep[i]) out->push_back(in_range_[i]);
    }
    return VoxelFilterStatus::kOk;
  };
  if (in_range_.size() <= min_num_points) {  // already sparse enough
    out->assign(in_range_.begin(), in_range_.end());
    return VoxelFilterStatus::kOk;
  }
  std::size_t result_size = static_cast<std::size_t>(Try(options_.max_length, &result_));
  if (result_size >= min_num_points) return emit(result_);

  // Find a length known to leave enough points, halving from max_length (down to 1% of it),
  // then binary-search between it and the length that did not, to 10%.
  for (float high_length = options_.max_length; high_length > 1e-2f * options_.max_length;
       high_length /= 2.f) {
    float low_length = high_length / 2.f;
    result_size = static_cast<std::size_t>(Try(low_length, &result_));
    if (result_size >= min_num_points) {
      while ((high_length - low_length) / low_length > 1e-1f) {
        const float mid_length = (low_length + high_length) / 2.f;
        const std::size_t candidate_size = static_cast<std::size_t>(Try(mid_length, &candidate_));
        if (candidate_size >= min_num_points) {
          low_length = mid_length;
          result_.swap(candidate_);
        } else {
          high_length = mid_length;
        }
      }
      return emit(result_);
    }
  }
  return emit(result_);
}

}  // namespace core
