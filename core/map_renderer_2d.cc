#include "core/map_renderer_2d.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/check.h"

namespace core {
namespace {

// Tolerance, in cells, for a known box edge that sits on the output lattice up to rounding.
constexpr double kLatticeTolerance = 1e-6;

bool SameResolution(double a, double b) { return std::abs(a - b) <= 1e-9 * std::abs(b); }

// World extent of a submap's known cells: cell (i, j) spans x in
// [max.x - (j + 1) res, max.x - j res] and y in [max.y - (i + 1) res, max.y - i res].
struct WorldBox {
  double x_lo, x_hi, y_lo, y_hi;
};

WorldBox KnownWorldBox(const ProbabilityGrid2D& grid) {
  const MapLimits2D& limits = grid.limits();
  const double r = limits.resolution();
  const Eigen::AlignedBox2i& box = grid.known_cells_box();
  return WorldBox{limits.max().x() - (box.max().y() + 1) * r, limits.max().x() - box.min().y() * r,
                  limits.max().y() - (box.max().x() + 1) * r, limits.max().y() - box.min().x() * r};
}

}  // namespace

std::string_view ValidateMapRenderer2DOptions(const MapRenderer2DOptions& options) {
  if (options.margin_cells < 0 || options.margin_cells > 1000) {
    return "map renderer margin_cells must be in [0, 1000]";
  }
  if (options.max_num_cells < 1 || options.max_num_cells > std::numeric_limits<int>::max()) {
    return "map renderer max_num_cells must be in [1, 2^31 - 1]";
  }
  return {};
}

MapRenderer2D::MapRenderer2D(const MapRenderer2DOptions& options)
    : options_(options), log_odds_(kValueTableSize, 0.f) {
  LIMO_CHECK(ValidateMapRenderer2DOptions(options).empty());
  for (int value = 0; value < kValueTableSize; ++value) {
    const uint16_t plain = static_cast<uint16_t>(value & ~kUpdateMarker);
    if (plain == kUnknownCorrespondenceValue) continue;
    const double p = CorrespondenceCostToProbability(ValueToCorrespondenceCost(plain));
    log_odds_[value] = static_cast<float>(std::log(p / (1.0 - p)));
  }
}

RenderStatus MapRenderer2D::ComputeLimits(std::span<const ProbabilityGrid2D* const> submaps,
                                          MapLimits2D* limits) const {
  const ProbabilityGrid2D* reference = nullptr;
  WorldBox all{std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
               std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  for (const ProbabilityGrid2D* submap : submaps) {
    LIMO_CHECK(submap != nullptr);
    if (submap->known_cells_box().isEmpty()) continue;
    if (reference == nullptr) reference = submap;
    const WorldBox box = KnownWorldBox(*submap);
    all.x_lo = std::min(all.x_lo, box.x_lo);
    all.x_hi = std::max(all.x_hi, box.x_hi);
    all.y_lo = std::min(all.y_lo, box.y_lo);
    all.y_hi = std::max(all.y_hi, box.y_hi);
  }
  *limits = MapLimits2D();
  if (reference == nullptr) return RenderStatus::kNothingKnown;

  // Lattice lines of the reference submap: max - k res. The output's max corner is the first
  // line at or above the union's top edge, its min corner the last at or below the bottom.
  const double r = reference->limits().resolution();
  const Eigen::Vector2d& lattice = reference->limits().max();
  const double top_x = std::floor((lattice.x() - all.x_hi) / r + kLatticeTolerance);
  const double bottom_x = std::ceil((lattice.x() - all.x_lo) / r - kLatticeTolerance);
  const double top_y = std::floor((lattice.y() - all.y_hi) / r + kLatticeTolerance);
  const double bottom_y = std::ceil((lattice.y() - all.y_lo) / r - kLatticeTolerance);
  const double margin = options_.margin_cells;
  const double cells_along_x = bottom_x - top_x + 2.0 * margin;  // index y (num_y_cells)
  const double cells_along_y = bottom_y - top_y + 2.0 * margin;  // index x (num_x_cells)
  if (!(cells_along_x >= 1.0 && cells_along_y >= 1.0 &&
        cells_along_x * cells_along_y <= static_cast<double>(options_.max_num_cells))) {
    return RenderStatus::kTooLarge;
  }
  const Eigen::Vector2d max(lattice.x() - (top_x - margin) * r, lattice.y() - (top_y - margin) * r);
  *limits = MapLimits2D(
      r, max, CellLimits2D{static_cast<int>(cells_along_y), static_cast<int>(cells_along_x)});
  return RenderStatus::kRendered;
}

RenderStatus MapRenderer2D::Render(std::span<const ProbabilityGrid2D* const> submaps,
                                   OccupancyGrid2D* out) {
  const RenderStatus status = ComputeLimits(submaps, &out->limits);
  if (status != RenderStatus::kRendered) {
    out->probability.clear();
    return status;
  }
  const MapLimits2D& limits = out->limits;
  const int out_nx = limits.cell_limits().num_x_cells;
  const int out_ny = limits.cell_limits().num_y_cells;
  const double r = limits.resolution();
  std::vector<float>& sums = out->probability;  // log-odds sums until the last pass
  sums.assign(static_cast<std::size_t>(limits.num_cells()), 0.f);
  counts_.assign(static_cast<std::size_t>(limits.num_cells()), 0);
  const float* log_odds = log_odds_.data();

  for (const ProbabilityGrid2D* submap : submaps) {
    if (submap->known_cells_box().isEmpty()) continue;
    const MapLimits2D& sub = submap->limits();
    const int sub_nx = sub.cell_limits().num_x_cells;
    const uint16_t* cells = submap->correspondence_cost_cells().data();
    const Eigen::Array2i box_min = submap->known_cells_box().min().array();
    const Eigen::Array2i box_max = submap->known_cells_box().max().array();

    if (SameResolution(sub.resolution(), r)) {
      // The centre of output cell (i, j) lies in submap cell (i + offset_i, j + offset_j):
      // (sub.max - (out.max - (index + 0.5) r)) / r - 0.5 = index + (sub.max - out.max) / r.
      const int offset_i = static_cast<int>(std::lround((sub.max().y() - limits.max().y()) / r));
      const int offset_j = static_cast<int>(std::lround((sub.max().x() - limits.max().x()) / r));
      const int i_lo = std::max(box_min.x(), offset_i);
      const int i_hi = std::min(box_max.x(), offset_i + out_nx - 1);
      const int j_lo = std::max(box_min.y(), offset_j);
      const int j_hi = std::min(box_max.y(), offset_j + out_ny - 1);
      const int length = i_hi - i_lo + 1;
      for (int j = j_lo; j <= j_hi && length > 0; ++j) {
        const uint16_t* src = cells + static_cast<std::size_t>(j) * sub_nx + i_lo;
        const std::size_t dst = static_cast<std::size_t>(j - offset_j) * out_nx +
                                static_cast<std::size_t>(i_lo - offset_i);
        float* sum = sums.data() + dst;
        uint32_t* count = counts_.data() + dst;
        for (int k = 0; k < length; ++k) {
          const uint16_t value = src[k];
          sum[k] += log_odds[value];  // 0 for unknown
          count[k] += value != kUnknownCorrespondenceValue ? 1u : 0u;
        }
      }
      continue;
    }

    // Another resolution: the submap cell containing each output cell centre, one by one,
    // over the output cells whose centres can fall in the submap's known box.
    const WorldBox box = KnownWorldBox(*submap);
    const int out_i_lo =
        std::max(0, static_cast<int>(std::floor((limits.max().y() - box.y_hi) / r)));
    const int out_i_hi =
        std::min(out_nx - 1, static_cast<int>(std::ceil((limits.max().y() - box.y_lo) / r)));
    const int out_j_lo =
        std::max(0, static_cast<int>(std::floor((limits.max().x() - box.x_hi) / r)));
    const int out_j_hi =
        std::min(out_ny - 1, static_cast<int>(std::ceil((limits.max().x() - box.x_lo) / r)));
    const double sub_r = sub.resolution();
    for (int j = out_j_lo; j <= out_j_hi; ++j) {
      const double x = limits.max().x() - (j + 0.5) * r;
      const long sub_j = std::lround((sub.max().x() - x) / sub_r - 0.5);
      if (sub_j < box_min.y() || sub_j > box_max.y()) continue;
      for (int i = out_i_lo; i <= out_i_hi; ++i) {
        const double y = limits.max().y() - (i + 0.5) * r;
        const long sub_i = std::lround((sub.max().y() - y) / sub_r - 0.5);
        if (sub_i < box_min.x() || sub_i > box_max.x()) continue;
        const uint16_t value = cells[static_cast<std::size_t>(sub_j) * sub_nx + sub_i];
        if (value == kUnknownCorrespondenceValue) continue;
        const std::size_t flat = static_cast<std::size_t>(j) * out_nx + i;
        sums[flat] += log_odds[value];
        ++counts_[flat];
      }
    }
  }

  // Mean log-odds back to a probability.
  const std::size_t n = sums.size();
  for (std::size_t k = 0; k < n; ++k) {
    const uint32_t count = counts_[k];
    sums[k] = count == 0 ? kUnknownOccupancy
                         : 1.f / (1.f + std::exp(-sums[k] / static_cast<float>(count)));
  }
  return RenderStatus::kRendered;
}

}  // namespace core
