#include "core/range_data_inserter_2d.h"

#include <cmath>

#include "core/check.h"
#include "core/internal/ray_to_pixel_mask.h"

namespace core {
namespace {

// Subpixel coordinates beyond this many subpixels (5.6e7 km at 5 cm) are not representable.
constexpr double kMaxSubpixelCoordinate = 1125899906842624.0;  // 2^50

struct SubpixelIndex {
  int64_t x = 0;
  int64_t y = 0;
};

// The superscaled grid: same max, resolution / kSubpixelScale, cell counts * kSubpixelScale.
class SuperscaledLimits {
 public:
  explicit SuperscaledLimits(const MapLimits2D& limits)
      : max_(limits.max()),
        resolution_(limits.resolution() / RangeDataInserter2D::kSubpixelScale),
        size_x_(int64_t{limits.cell_limits().num_x_cells} * RangeDataInserter2D::kSubpixelScale),
        size_y_(int64_t{limits.cell_limits().num_y_cells} * RangeDataInserter2D::kSubpixelScale) {}

  // MapLimits2D::GetCellIndex on the superscaled grid, in 64 bits; false when unrepresentable.
  bool Index(const Eigen::Vector2f& point, SubpixelIndex* index) const {
    const double u = (max_.y() - point.y()) / resolution_ - 0.5;
    const double v = (max_.x() - point.x()) / resolution_ - 0.5;
    if (!(std::fabs(u) < kMaxSubpixelCoordinate && std::fabs(v) < kMaxSubpixelCoordinate)) {
      return false;
    }
    index->x = std::llround(u);
    index->y = std::llround(v);
    return true;
  }

  bool Contains(const SubpixelIndex& index) const {
    return index.x >= 0 && index.x < size_x_ && index.y >= 0 && index.y < size_y_;
  }

 private:
  Eigen::Vector2d max_;
  double resolution_;
  int64_t size_x_;
  int64_t size_y_;
};

Eigen::Array2i ToPixel(const SubpixelIndex& index) {
  return Eigen::Array2i(static_cast<int>(index.x / RangeDataInserter2D::kSubpixelScale),
                        static_cast<int>(index.y / RangeDataInserter2D::kSubpixelScale));
}

Eigen::Matrix<int64_t, 2, 1> ToVector(const SubpixelIndex& index) {
  return Eigen::Matrix<int64_t, 2, 1>(index.x, index.y);
}

Eigen::Array2i ToArray(const SubpixelIndex& index) {
  return Eigen::Array2i(static_cast<int>(index.x), static_cast<int>(index.y));
}

void Add(const RangeDataInsertCounts& counts, RangeDataInsertCounts* totals) {
  totals->hits_inserted += counts.hits_inserted;
  totals->hits_outside_grid += counts.hits_outside_grid;
  totals->rays_clipped += counts.rays_clipped;
  totals->rays_outside_grid += counts.rays_outside_grid;
  totals->points_invalid += counts.points_invalid;
  totals->insertions_dropped += counts.insertions_dropped;
}

}  // namespace

std::string_view ValidateRangeDataInserter2DOptions(const RangeDataInserter2DOptions& options) {
  if (!(options.hit_probability > 0.5 && options.hit_probability < 1.0)) {
    return "range_data_inserter hit_probability must be in (0.5, 1)";
  }
  if (!(options.miss_probability > 0.0 && options.miss_probability < 0.5)) {
    return "range_data_inserter miss_probability must be in (0, 0.5)";
  }
  return {};
}

RangeDataInserter2D::RangeDataInserter2D(const RangeDataInserter2DOptions& options)
    : options_(options), hit_table_(kUpdateTableSize), miss_table_(kUpdateTableSize) {
  LIMO_CHECK(ValidateRangeDataInserter2DOptions(options).empty());
  ComputeLookupTableToApplyCorrespondenceCostOdds(
      Odds(static_cast<float>(options.hit_probability)),
      std::span<uint16_t, kUpdateTableSize>(hit_table_.data(), kUpdateTableSize));
  ComputeLookupTableToApplyCorrespondenceCostOdds(
      Odds(static_cast<float>(options.miss_probability)),
      std::span<uint16_t, kUpdateTableSize>(miss_table_.data(), kUpdateTableSize));
}

RangeDataInsertCounts RangeDataInserter2D::Insert(const RangeData2D& range_data,
                                                  ProbabilityGrid2D* grid) {
  RangeDataInsertCounts counts;
  const SuperscaledLimits limits(grid->limits());
  SubpixelIndex begin;
  if (!limits.Index(range_data.origin, &begin)) {
    counts.insertions_dropped = 1;
    Add(counts, &totals_);
    return counts;
  }

  // Hits first: their markers protect them from this scan's misses.
  for (const Eigen::Vector2f& hit : range_data.returns) {
    SubpixelIndex end;
    if (!limits.Index(hit, &end)) {
      ++counts.points_invalid;
    } else if (!limits.Contains(end)) {
      ++counts.hits_outside_grid;
    } else {
      (void)grid->ApplyLookupTable(ToPixel(end), hit_table());
      ++counts.hits_inserted;
    }
  }

  if (options_.insert_free_space) {
    const auto miss_table_span = miss_table();
    auto apply_miss = [&](const Eigen::Array2i& cell) {
      (void)grid->ApplyLookupTable(cell, miss_table_span);
    };
    const int num_x = grid->limits().cell_limits().num_x_cells;
    const int num_y = grid->limits().cell_limits().num_y_cells;
    const bool begin_inside = limits.Contains(begin);
    auto cast_ray = [&](const Eigen::Vector2f& point) {
      SubpixelIndex end;
      if (!limits.Index(point, &end)) return;  // counted with the hits / misses
      const bool end_inside = limits.Contains(end);
      if (begin_inside && end_inside) {  // the common case, exactly Cartographer's mask
        internal::RayToPixelMask(ToArray(begin), ToArray(end), kSubpixelScale, apply_miss);
        return;
      }
      bool touched = false;
      internal::ClippedRayToPixelMask(ToVector(begin), ToVector(end), kSubpixelScale, num_x, num_y,
                                      [&](const Eigen::Array2i& cell) {
                                        touched = true;
                                        apply_miss(cell);
                                      });
      if (touched) {
        ++counts.rays_clipped;
      } else {
        ++counts.rays_outside_grid;
      }
    };
    for (const Eigen::Vector2f& hit : range_data.returns) cast_ray(hit);
    for (const Eigen::Vector2f& miss : range_data.misses) {
      SubpixelIndex end;
      if (!limits.Index(miss, &end)) {
        ++counts.points_invalid;
        continue;
      }
      cast_ray(miss);
    }
  }

  grid->FinishUpdate();
  Add(counts, &totals_);
  return counts;
}

}  // namespace core
