#include "core/probability_grid_2d.h"

#include <algorithm>
#include <cmath>

#include "core/check.h"

namespace core {
namespace {

bool ValidLimits(const MapLimits2D& limits) {
  const CellLimits2D& cells = limits.cell_limits();
  return std::isfinite(limits.resolution()) && limits.resolution() > 0.0 &&
         limits.max().allFinite() && cells.num_x_cells >= 1 &&
         cells.num_x_cells <= kMaxGridCellsPerAxis && cells.num_y_cells >= 1 &&
         cells.num_y_cells <= kMaxGridCellsPerAxis;
}

}  // namespace

std::string_view ValidateProbabilityGrid2DOptions(const ProbabilityGrid2DOptions& options) {
  if (!(std::isfinite(options.resolution) && options.resolution > 0.0)) {
    return "grid resolution must be a positive number of metres";
  }
  if (options.num_x_cells < 1 || options.num_x_cells > kMaxGridCellsPerAxis) {
    return "grid num_x_cells must be in [1, 16384]";
  }
  if (options.num_y_cells < 1 || options.num_y_cells > kMaxGridCellsPerAxis) {
    return "grid num_y_cells must be in [1, 16384]";
  }
  return {};
}

MapLimits2D CenteredMapLimits(const Eigen::Vector2f& centre,
                              const ProbabilityGrid2DOptions& options) {
  // Index y runs along world x, so world x spans num_y_cells cells, world y num_x_cells.
  const Eigen::Vector2d max =
      centre.cast<double>() +
      0.5 * options.resolution * Eigen::Vector2d(options.num_y_cells, options.num_x_cells);
  return MapLimits2D(options.resolution, max,
                     CellLimits2D{options.num_x_cells, options.num_y_cells});
}

ProbabilityGrid2D::ProbabilityGrid2D(const MapLimits2D& limits)
    : limits_(limits), value_to_cost_(ValueToCorrespondenceCostTable()) {
  LIMO_CHECK(ValidLimits(limits));
  const std::size_t num_cells = static_cast<std::size_t>(limits.num_cells());
  cells_.assign(num_cells, kUnknownCorrespondenceValue);
  mirror_.assign(num_cells, value_to_cost_[kUnknownCorrespondenceValue]);
  update_indices_.assign(num_cells, 0);
}

ProbabilityGrid2D::ProbabilityGrid2D(const MapLimits2D& limits, std::span<const uint16_t> cells)
    : ProbabilityGrid2D(limits) {
  LIMO_CHECK(cells.size() == cells_.size());
  const int num_x = limits.cell_limits().num_x_cells;
  for (std::size_t flat = 0; flat < cells.size(); ++flat) {
    const uint16_t value = static_cast<uint16_t>(cells[flat] & ~kUpdateMarker);
    cells_[flat] = value;
    mirror_[flat] = value_to_cost_[value];
    freest_value_ = std::max(freest_value_, value);
    if (value != kUnknownCorrespondenceValue) {
      known_cells_box_.extend(
          Eigen::Vector2i(static_cast<int>(flat) % num_x, static_cast<int>(flat) / num_x));
    }
  }
}

void ProbabilityGrid2D::Reset(const MapLimits2D& limits) {
  LIMO_CHECK(ValidLimits(limits));
  LIMO_CHECK(limits.cell_limits().num_x_cells == limits_.cell_limits().num_x_cells &&
             limits.cell_limits().num_y_cells == limits_.cell_limits().num_y_cells);
  limits_ = limits;
  std::fill(cells_.begin(), cells_.end(), kUnknownCorrespondenceValue);
  std::fill(mirror_.begin(), mirror_.end(), value_to_cost_[kUnknownCorrespondenceValue]);
  num_update_indices_ = 0;
  known_cells_box_.setEmpty();
  freest_value_ = kUnknownCorrespondenceValue;
  writes_outside_grid_ = 0;
}

GridWriteStatus ProbabilityGrid2D::SetProbability(const Eigen::Array2i& cell_index,
                                                  float probability) {
  if (!limits_.Contains(cell_index)) {
    ++writes_outside_grid_;
    return GridWriteStatus::kOutsideGrid;
  }
  const int flat = limits_.ToFlatIndex(cell_index);
  if (cells_[flat] != kUnknownCorrespondenceValue) return GridWriteStatus::kAlreadyKnown;
  cells_[flat] = CorrespondenceCostToValue(ProbabilityToCorrespondenceCost(probability));
  mirror_[flat] = value_to_cost_[cells_[flat]];
  freest_value_ = std::max(freest_value_, cells_[flat]);
  known_cells_box_.extend(cell_index.matrix());
  return GridWriteStatus::kWritten;
}

void ProbabilityGrid2D::FinishUpdate() {
  for (int k = 0; k < num_update_indices_; ++k) {
    uint16_t& cell = cells_[update_indices_[k]];
    LIMO_CHECK(cell >= kUpdateMarker);
    cell = static_cast<uint16_t>(cell - kUpdateMarker);
  }
  num_update_indices_ = 0;
}

float ProbabilityGrid2D::GetProbability(const Eigen::Array2i& cell_index) const {
  if (!limits_.Contains(cell_index)) return kMinProbability;
  return CorrespondenceCostToProbability(value_to_cost_[cells_[limits_.ToFlatIndex(cell_index)]]);
}

float ProbabilityGrid2D::GetCorrespondenceCost(const Eigen::Array2i& cell_index) const {
  if (!limits_.Contains(cell_index)) return kMaxCorrespondenceCost;
  return value_to_cost_[cells_[limits_.ToFlatIndex(cell_index)]];
}

bool ProbabilityGrid2D::IsKnown(const Eigen::Array2i& cell_index) const {
  return limits_.Contains(cell_index) &&
         cells_[limits_.ToFlatIndex(cell_index)] != kUnknownCorrespondenceValue;
}

void ProbabilityGrid2D::ComputeCroppedLimits(Eigen::Array2i* offset, CellLimits2D* limits) const {
  if (known_cells_box_.isEmpty()) {
    *offset = Eigen::Array2i::Zero();
    *limits = CellLimits2D{1, 1};
    return;
  }
  *offset = known_cells_box_.min().array();
  const Eigen::Vector2i size = known_cells_box_.sizes();
  *limits = CellLimits2D{size.x() + 1, size.y() + 1};
}

float ProbabilityGrid2D::UnknownCostFromFreeSpace() const {
  // The freest value the encoding holds: CorrespondenceCostToValue(kMaxCorrespondenceCost).
  constexpr uint16_t kFreestValue = 32767;
  if (freest_value_ == kUnknownCorrespondenceValue || freest_value_ >= kFreestValue) {
    return kMaxCorrespondenceCost;
  }
  return std::max(0.5f, value_to_cost_[freest_value_]);
}

solvers::GridView2D ProbabilityGrid2D::view() const {
  solvers::GridView2D view;
  view.correspondence_cost = mirror_.data();
  view.num_x_cells = limits_.cell_limits().num_x_cells;
  view.num_y_cells = limits_.cell_limits().num_y_cells;
  view.resolution = limits_.resolution();
  view.max_x = limits_.max().x();
  view.max_y = limits_.max().y();
  return view;
}

}  // namespace core
