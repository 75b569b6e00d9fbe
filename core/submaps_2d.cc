#include "core/submaps_2d.h"

#include <algorithm>
#include <cmath>

#include "core/check.h"

namespace core {

std::string_view ValidateSubmapsOptions2D(const SubmapsOptions2D& options) {
  if (!(options.num_range_data >= 1 && options.num_range_data <= 1000000)) {
    return "submaps.num_range_data must be in [1, 1000000]";
  }
  if (!(options.max_num_finished_submaps >= 0 && options.max_num_finished_submaps <= 100000)) {
    return "submaps.max_num_finished_submaps must be in [0, 100000]";
  }
  if (const std::string_view error = ValidateProbabilityGrid2DOptions(options.grid_options_2d);
      !error.empty()) {
    return error;
  }
  return ValidateRangeDataInserter2DOptions(options.range_data_inserter);
}

ActiveSubmaps2D::ActiveSubmaps2D(const SubmapsOptions2D& options)
    : options_(options), inserter_(options.range_data_inserter) {
  LIMO_CHECK(ValidateSubmapsOptions2D(options).empty());
  const MapLimits2D limits = CenteredMapLimits(Eigen::Vector2f::Zero(), options.grid_options_2d);
  for (Active& active : active_) active.grid = std::make_unique<ProbabilityGrid2D>(limits);
  finished_.resize(static_cast<std::size_t>(options.max_num_finished_submaps));
  for (Finished& finished : finished_) {
    finished.cells.reserve(static_cast<std::size_t>(limits.num_cells()));
  }
}

ActiveSubmaps2D::~ActiveSubmaps2D() = default;

const ProbabilityGrid2D& ActiveSubmaps2D::active_grid(int i) const {
  LIMO_CHECK(i >= 0 && i < num_active_);
  return *active_[static_cast<std::size_t>(i)].grid;
}

int ActiveSubmaps2D::active_index(int i) const {
  LIMO_CHECK(i >= 0 && i < num_active_);
  return active_[static_cast<std::size_t>(i)].index;
}

void ActiveSubmaps2D::InsertRangeData(const RangeData2D& range_data) {
  if (num_active_ == 0 || active_[static_cast<std::size_t>(num_active_ - 1)].num_range_data ==
                              options_.num_range_data) {
    AddSubmap(range_data.origin);
  }
  for (int i = 0; i < num_active_; ++i) {
    Active& active = active_[static_cast<std::size_t>(i)];
    inserter_.Insert(range_data, active.grid.get());
    ++active.num_range_data;
  }
  if (active_[0].num_range_data == 2 * options_.num_range_data) FinishFront();
}

void ActiveSubmaps2D::AddSubmap(const Eigen::Vector2f& origin) {
  if (num_active_ == 2) {
    // The front one was finished when it reached 2 num_range_data; recycle its grid.
    std::swap(active_[0], active_[1]);
    std::swap(active_[1], active_[2]);
    num_active_ = 1;
    front_finished_ = false;
  }
  Active& fresh = active_[static_cast<std::size_t>(num_active_)];
  // The grid is centred on the lattice point nearest the origin, so that every submap's
  // cells sit on one common lattice (the map renderer then merges them without resampling).
  const float resolution = static_cast<float>(options_.grid_options_2d.resolution);
  const Eigen::Vector2f centre(std::round(origin.x() / resolution) * resolution,
                               std::round(origin.y() / resolution) * resolution);
  fresh.grid->Reset(CenteredMapLimits(centre, options_.grid_options_2d));
  fresh.index = next_index_++;
  fresh.origin = origin;
  fresh.num_range_data = 0;
  ++num_active_;
}

void ActiveSubmaps2D::FinishFront() {
  front_finished_ = true;
  if (finished_.empty()) {
    ++finished_dropped_;
    return;
  }
  const Active& front = active_[0];
  const ProbabilityGrid2D& grid = *front.grid;
  Eigen::Array2i offset;
  CellLimits2D cropped;
  grid.ComputeCroppedLimits(&offset, &cropped);
  const MapLimits2D& limits = grid.limits();
  const int slot_count = static_cast<int>(finished_.size());
  if (num_finished_ == slot_count) {
    finished_head_ = (finished_head_ + 1) % slot_count;
    --num_finished_;
    ++finished_dropped_;
  }
  Finished& slot =
      finished_[static_cast<std::size_t>((finished_head_ + num_finished_) % slot_count)];
  slot.limits = MapLimits2D(
      limits.resolution(),
      limits.max() - limits.resolution() * Eigen::Vector2d(offset.y(), offset.x()), cropped);
  slot.index = front.index;
  slot.origin = front.origin;
  slot.num_range_data = front.num_range_data;
  const std::span<const uint16_t> cells = grid.correspondence_cost_cells();
  const int stride = limits.cell_limits().num_x_cells;
  slot.cells.clear();
  for (int j = 0; j < cropped.num_y_cells; ++j) {
    const uint16_t* row = cells.data() + static_cast<std::ptrdiff_t>(j + offset.y()) * stride;
    slot.cells.insert(slot.cells.end(), row + offset.x(), row + offset.x() + cropped.num_x_cells);
  }
  ++num_finished_;
}

SubmapView2D ActiveSubmaps2D::view(int i) const {
  LIMO_CHECK(i >= 0 && i < num_views());
  SubmapView2D view;
  if (i < num_finished_) {
    const Finished& slot = finished_[static_cast<std::size_t>((finished_head_ + i) %
                                                              static_cast<int>(finished_.size()))];
    view.index = slot.index;
    view.origin = slot.origin;
    view.num_range_data = slot.num_range_data;
    view.finished = true;
    view.limits = slot.limits;
    view.cells = std::span<const uint16_t>(slot.cells.data(), slot.cells.size());
    return view;
  }
  // A finished front submap is already in the pool.
  const int first_active = front_finished_ && !finished_.empty() ? 1 : 0;
  const Active& active = active_[static_cast<std::size_t>(i - num_finished_ + first_active)];
  view.index = active.index;
  view.origin = active.origin;
  view.num_range_data = active.num_range_data;
  view.finished = active.num_range_data >= 2 * options_.num_range_data;
  view.limits = active.grid->limits();
  view.cells = active.grid->correspondence_cost_cells();
  return view;
}

}  // namespace core
