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

// Exactly the identity: such a submap takes the same-frame path, untouched by any arithmetic.
bool IsIdentity(const solvers::Pose2D& pose) {
  return pose.x == 0.0 && pose.y == 0.0 && pose.theta == 0.0;
}

bool IsFinite(const solvers::Pose2D& pose) {
  return std::isfinite(pose.x) && std::isfinite(pose.y) && std::isfinite(pose.theta);
}

Eigen::Vector2d Transform(const solvers::Pose2D& pose, const Eigen::Vector2d& p) {
  const double c = std::cos(pose.theta);
  const double s = std::sin(pose.theta);
  return Eigen::Vector2d(c * p.x() - s * p.y() + pose.x, s * p.x() + c * p.y() + pose.y);
}

// Axis-aligned bounds, in the global frame, of `box` (local frame) placed by `pose`.
WorldBox TransformedBounds(const WorldBox& box, const solvers::Pose2D& pose) {
  WorldBox out{std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
               std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  for (const Eigen::Vector2d& corner :
       {Eigen::Vector2d(box.x_lo, box.y_lo), Eigen::Vector2d(box.x_hi, box.y_lo),
        Eigen::Vector2d(box.x_lo, box.y_hi), Eigen::Vector2d(box.x_hi, box.y_hi)}) {
    const Eigen::Vector2d p = Transform(pose, corner);
    out.x_lo = std::min(out.x_lo, p.x());
    out.x_hi = std::max(out.x_hi, p.x());
    out.y_lo = std::min(out.y_lo, p.y());
    out.y_hi = std::max(out.y_hi, p.y());
  }
  return out;
}

// Placed submaps farther than this many cells from the origin are refused (kTooLarge), as
// MapLimits2D refuses such indices (kFarIndex).
constexpr double kMaxCellsFromOrigin = 1073741824.0;  // 2^30

// The plain grids of Render(span of grids): every one in the global frame.
struct PlainSubmaps {
  std::span<const ProbabilityGrid2D* const> submaps;
  std::size_t size() const { return submaps.size(); }
  const ProbabilityGrid2D* grid(std::size_t k) const { return submaps[k]; }
  solvers::Pose2D pose(std::size_t) const { return {}; }
};

struct PlacedSubmaps {
  std::span<const PlacedSubmap2D> submaps;
  std::size_t size() const { return submaps.size(); }
  const ProbabilityGrid2D* grid(std::size_t k) const { return submaps[k].grid; }
  solvers::Pose2D pose(std::size_t k) const { return submaps[k].local_to_global; }
};

// Adds the log-odds of `submap` (in the output's frame) to sums and counts (output flat order).
void AccumulateSameFrame(const ProbabilityGrid2D& submap, const MapLimits2D& limits,
                         const float* log_odds, float* sums, uint32_t* counts) {
  const int out_nx = limits.cell_limits().num_x_cells;
  const int out_ny = limits.cell_limits().num_y_cells;
  const double r = limits.resolution();
  const MapLimits2D& sub = submap.limits();
  const int sub_nx = sub.cell_limits().num_x_cells;
  const uint16_t* cells = submap.correspondence_cost_cells().data();
  const Eigen::Array2i box_min = submap.known_cells_box().min().array();
  const Eigen::Array2i box_max = submap.known_cells_box().max().array();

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
      float* sum = sums + dst;
      uint32_t* count = counts + dst;
      for (int k = 0; k < length; ++k) {
        const uint16_t value = src[k];
        sum[k] += log_odds[value];  // 0 for unknown
        count[k] += value != kUnknownCorrespondenceValue ? 1u : 0u;
      }
    }
    return;
  }

  // Another resolution: the submap cell containing each output cell centre, one by one,
  // over the output cells whose centres can fall in the submap's known box.
  const WorldBox box = KnownWorldBox(submap);
  const int out_i_lo = std::max(0, static_cast<int>(std::floor((limits.max().y() - box.y_hi) / r)));
  const int out_i_hi =
      std::min(out_nx - 1, static_cast<int>(std::ceil((limits.max().y() - box.y_lo) / r)));
  const int out_j_lo = std::max(0, static_cast<int>(std::floor((limits.max().x() - box.x_hi) / r)));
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
      ++counts[flat];
    }
  }
}

// Narrows [*lo, *hi] to the i where f0 + i * slope lies in [bound_lo, bound_hi) (up to
// rounding: the caller widens the result by a cell and checks each cell).
void NarrowRange(double f0, double slope, double bound_lo, double bound_hi, double* lo,
                 double* hi) {
  if (slope > 0.0) {
    *lo = std::max(*lo, (bound_lo - f0) / slope);
    *hi = std::min(*hi, (bound_hi - f0) / slope);
  } else if (slope < 0.0) {
    *lo = std::max(*lo, (bound_hi - f0) / slope);
    *hi = std::min(*hi, (bound_lo - f0) / slope);
  } else if (!(f0 >= bound_lo && f0 < bound_hi)) {
    *hi = *lo - 1.0;
  }
}

// Adds the log-odds of `submap`, placed in the output's frame by `pose` (finite, not the
// identity), to sums and counts: each output cell centre, mapped back into the submap's frame,
// takes the submap cell containing it. Visits only the output cells of the transformed known
// box's bounds, and along each output row (fixed j, i rising) only those whose centres can
// fall in the known box; the submap position steps by a constant per cell along the row.
void AccumulatePlaced(const ProbabilityGrid2D& submap, const solvers::Pose2D& pose,
                      const MapLimits2D& limits, const float* log_odds, float* sums,
                      uint32_t* counts) {
  const int out_nx = limits.cell_limits().num_x_cells;
  const int out_ny = limits.cell_limits().num_y_cells;
  const double r = limits.resolution();
  const MapLimits2D& sub = submap.limits();
  const int sub_nx = sub.cell_limits().num_x_cells;
  const double sub_r = sub.resolution();
  const uint16_t* cells = submap.correspondence_cost_cells().data();
  const Eigen::AlignedBox2i& known = submap.known_cells_box();
  // Continuous submap index u (cell floor(u)) bounds of the known box.
  const double ui_lo = known.min().x();
  const double ui_hi = known.max().x() + 1.0;
  const double uj_lo = known.min().y();
  const double uj_hi = known.max().y() + 1.0;

  const WorldBox box = TransformedBounds(KnownWorldBox(submap), pose);
  const int out_i_lo = std::max(0, static_cast<int>(std::floor((limits.max().y() - box.y_hi) / r)));
  const int out_i_hi =
      std::min(out_nx - 1, static_cast<int>(std::ceil((limits.max().y() - box.y_lo) / r)));
  const int out_j_lo = std::max(0, static_cast<int>(std::floor((limits.max().x() - box.x_hi) / r)));
  const int out_j_hi =
      std::min(out_ny - 1, static_cast<int>(std::ceil((limits.max().x() - box.x_lo) / r)));

  // Output cell (i, j) has its centre at g = (out.max.x - (j + 0.5) r, out.max.y - (i + 0.5) r);
  // in the submap frame p = R(-theta) (g - t), and u = ((sub.max.y - p.y), (sub.max.x - p.x))
  // / sub_r. One step of i moves g by (0, -r), so u by (c, s) r / sub_r.
  const double c = std::cos(pose.theta);
  const double s = std::sin(pose.theta);
  const double ui_step = c * r / sub_r;
  const double uj_step = s * r / sub_r;
  const double dy0 = limits.max().y() - 0.5 * r - pose.y;  // g.y - t.y at i = 0
  for (int j = out_j_lo; j <= out_j_hi; ++j) {
    const double dx = limits.max().x() - (j + 0.5) * r - pose.x;
    const double ui0 = (sub.max().y() - (-s * dx + c * dy0)) / sub_r;  // at i = 0
    const double uj0 = (sub.max().x() - (c * dx + s * dy0)) / sub_r;
    double lo = out_i_lo;
    double hi = out_i_hi;
    NarrowRange(ui0, ui_step, ui_lo, ui_hi, &lo, &hi);
    NarrowRange(uj0, uj_step, uj_lo, uj_hi, &lo, &hi);
    if (!(lo <= hi)) continue;
    const int i_begin = std::max(out_i_lo, static_cast<int>(std::floor(lo)) - 1);
    const int i_end = std::min(out_i_hi, static_cast<int>(std::ceil(hi)) + 1);
    double ui = ui0 + i_begin * ui_step;
    double uj = uj0 + i_begin * uj_step;
    float* sum = sums + static_cast<std::size_t>(j) * out_nx;
    uint32_t* count = counts + static_cast<std::size_t>(j) * out_nx;
    for (int i = i_begin; i <= i_end; ++i, ui += ui_step, uj += uj_step) {
      if (!(ui >= ui_lo && ui < ui_hi && uj >= uj_lo && uj < uj_hi)) continue;
      // Both non-negative here, so truncation is floor.
      const uint16_t value = cells[static_cast<std::size_t>(static_cast<int>(uj)) * sub_nx +
                                   static_cast<std::size_t>(static_cast<int>(ui))];
      sum[i] += log_odds[value];  // 0 for unknown
      count[i] += value != kUnknownCorrespondenceValue ? 1u : 0u;
    }
  }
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

template <typename Submaps>
RenderStatus MapRenderer2D::ComputeLimitsOf(const Submaps& submaps, MapLimits2D* limits) const {
  *limits = MapLimits2D();
  for (std::size_t k = 0; k < submaps.size(); ++k) {
    LIMO_CHECK(submaps.grid(k) != nullptr);
    if (!IsFinite(submaps.pose(k))) return RenderStatus::kBadPose;
  }
  const ProbabilityGrid2D* reference = nullptr;
  Eigen::Vector2d lattice = Eigen::Vector2d::Zero();  // the reference's max corner, placed
  WorldBox all{std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
               std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  for (std::size_t k = 0; k < submaps.size(); ++k) {
    const ProbabilityGrid2D* submap = submaps.grid(k);
    if (submap->known_cells_box().isEmpty()) continue;
    const solvers::Pose2D pose = submaps.pose(k);
    const bool identity = IsIdentity(pose);
    const WorldBox box =
        identity ? KnownWorldBox(*submap) : TransformedBounds(KnownWorldBox(*submap), pose);
    if (!identity) {
      const double far = kMaxCellsFromOrigin * submap->limits().resolution();
      if (!(box.x_lo >= -far && box.x_hi <= far && box.y_lo >= -far && box.y_hi <= far)) {
        return RenderStatus::kTooLarge;
      }
    }
    if (reference == nullptr) {
      reference = submap;
      lattice = identity ? submap->limits().max() : Transform(pose, submap->limits().max());
    }
    all.x_lo = std::min(all.x_lo, box.x_lo);
    all.x_hi = std::max(all.x_hi, box.x_hi);
    all.y_lo = std::min(all.y_lo, box.y_lo);
    all.y_hi = std::max(all.y_hi, box.y_hi);
  }
  if (reference == nullptr) return RenderStatus::kNothingKnown;

  // Lattice lines of the reference submap: max - k res. The output's max corner is the first
  // line at or above the union's top edge, its min corner the last at or below the bottom.
  const double r = reference->limits().resolution();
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

template <typename Submaps>
RenderStatus MapRenderer2D::RenderOf(const Submaps& submaps, OccupancyGrid2D* out) {
  const RenderStatus status = ComputeLimitsOf(submaps, &out->limits);
  if (status != RenderStatus::kRendered) {
    out->probability.clear();
    return status;
  }
  const MapLimits2D& limits = out->limits;
  std::vector<float>& sums = out->probability;  // log-odds sums until the last pass
  sums.assign(static_cast<std::size_t>(limits.num_cells()), 0.f);
  counts_.assign(static_cast<std::size_t>(limits.num_cells()), 0);
  for (std::size_t k = 0; k < submaps.size(); ++k) {
    const ProbabilityGrid2D* submap = submaps.grid(k);
    if (submap->known_cells_box().isEmpty()) continue;
    const solvers::Pose2D pose = submaps.pose(k);
    if (IsIdentity(pose)) {
      AccumulateSameFrame(*submap, limits, log_odds_.data(), sums.data(), counts_.data());
    } else {
      AccumulatePlaced(*submap, pose, limits, log_odds_.data(), sums.data(), counts_.data());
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

RenderStatus MapRenderer2D::ComputeLimits(std::span<const ProbabilityGrid2D* const> submaps,
                                          MapLimits2D* limits) const {
  return ComputeLimitsOf(PlainSubmaps{submaps}, limits);
}

RenderStatus MapRenderer2D::Render(std::span<const ProbabilityGrid2D* const> submaps,
                                   OccupancyGrid2D* out) {
  return RenderOf(PlainSubmaps{submaps}, out);
}

RenderStatus MapRenderer2D::ComputeLimits(std::span<const PlacedSubmap2D> submaps,
                                          MapLimits2D* limits) const {
  return ComputeLimitsOf(PlacedSubmaps{submaps}, limits);
}

RenderStatus MapRenderer2D::Render(std::span<const PlacedSubmap2D> submaps, OccupancyGrid2D* out) {
  return RenderOf(PlacedSubmaps{submaps}, out);
}

}  // namespace core
