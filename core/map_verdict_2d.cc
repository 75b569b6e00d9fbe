#include "core/map_verdict_2d.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace core {
namespace {

// Cells occupied or within `radius` cells (Chebyshev) of an occupied one: a separable max
// filter, rows then columns.
std::vector<uint8_t> DilatedOccupancy(const OccupancyGrid2D& map, double threshold, int radius) {
  const int nx = map.limits.cell_limits().num_x_cells;
  const int ny = map.limits.cell_limits().num_y_cells;
  const std::size_t n = static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny);
  std::vector<uint8_t> occupied(n, 0);
  for (std::size_t k = 0; k < n; ++k) {
    occupied[k] = map.probability[k] > static_cast<float>(threshold) ? 1 : 0;
  }
  if (radius <= 0) return occupied;
  std::vector<uint8_t> rows(n, 0);
  // Along i (x fastest in the flat order: flat = j * nx + i).
  for (int j = 0; j < ny; ++j) {
    const uint8_t* in = &occupied[static_cast<std::size_t>(j) * nx];
    uint8_t* out = &rows[static_cast<std::size_t>(j) * nx];
    for (int i = 0; i < nx; ++i) {
      if (!in[i]) continue;
      for (int d = std::max(0, i - radius); d <= std::min(nx - 1, i + radius); ++d) out[d] = 1;
    }
  }
  std::fill(occupied.begin(), occupied.end(), 0);
  for (int j = 0; j < ny; ++j) {
    const uint8_t* in = &rows[static_cast<std::size_t>(j) * nx];
    for (int i = 0; i < nx; ++i) {
      if (!in[i]) continue;
      for (int d = std::max(0, j - radius); d <= std::min(ny - 1, j + radius); ++d) {
        occupied[static_cast<std::size_t>(d) * nx + i] = 1;
      }
    }
  }
  return occupied;
}

bool Finite(const solvers::Pose2D& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.theta);
}

std::string Format(const char* format, double value) {
  char buffer[128];
  std::snprintf(buffer, sizeof(buffer), format, value);
  return buffer;
}

}  // namespace

std::string_view ValidateMapVerdictOptions2D(const MapVerdictOptions2D& options) {
  if (!(options.occupied_probability > 0.0 && options.occupied_probability < 1.0)) {
    return "occupied_probability must be in (0, 1)";
  }
  if (options.tolerance_cells < 0 || options.tolerance_cells > 16) {
    return "tolerance_cells must be in [0, 16]";
  }
  if (!(options.min_scan_agreement >= 0.0 && options.min_scan_agreement <= 1.0)) {
    return "min_scan_agreement must be in [0, 1]";
  }
  if (!(options.place_radius_m > 0.0 && std::isfinite(options.place_radius_m))) {
    return "place_radius_m must be positive";
  }
  if (options.min_place_scans < 1) return "min_place_scans must be at least 1";
  if (!(options.min_place_share >= 0.0 && options.min_place_share <= 1.0)) {
    return "min_place_share must be in [0, 1]";
  }
  if (!(options.max_disagreeing_share >= 0.0 && options.max_disagreeing_share <= 1.0)) {
    return "max_disagreeing_share must be in [0, 1]";
  }
  if (!(options.free_probability >= 0.0 && options.free_probability <= 1.0)) {
    return "free_probability must be in [0, 1]";
  }
  if (options.min_points < 1) return "min_points must be at least 1";
  if (!(options.max_range_m >= 0.0 && std::isfinite(options.max_range_m))) {
    return "max_range_m must be 0 or positive";
  }
  return {};
}

MapVerdictStatus ComputeMapVerdict2D(const OccupancyGrid2D& map,
                                     std::span<const MapVerdictScan2D> scans,
                                     const MapVerdictOptions2D& options, MapVerdict2D* verdict) {
  const OccupancyGrid2D* maps[1] = {&map};
  std::vector<MapVerdictScan2D> on_map(scans.begin(), scans.end());
  for (MapVerdictScan2D& scan : on_map) scan.map = 0;
  return ComputeMapVerdict2D(maps, on_map, options, verdict);
}

MapVerdictStatus ComputeMapVerdict2D(std::span<const OccupancyGrid2D* const> maps,
                                     std::span<const MapVerdictScan2D> scans,
                                     const MapVerdictOptions2D& options, MapVerdict2D* verdict) {
  *verdict = MapVerdict2D{};
  verdict->scan_agreement.assign(scans.size(), -1.f);
  bool any_cells = false;
  for (const OccupancyGrid2D* map : maps) {
    if (map->probability.size() != static_cast<std::size_t>(std::max(0, map->limits.num_cells()))) {
      verdict->sentence = "no verdict: a map's cells do not match its limits";
      return MapVerdictStatus::kBadInput;
    }
    any_cells = any_cells || map->limits.num_cells() > 0;
  }
  if (!any_cells) {
    verdict->sentence = "no verdict: the map is empty";
    return MapVerdictStatus::kNoMap;
  }
  for (const MapVerdictScan2D& scan : scans) {
    if (!Finite(scan.pose) || scan.map < 0 || scan.map >= static_cast<int>(maps.size())) {
      verdict->sentence = "no verdict: a scan pose is not finite or its map is out of range";
      return MapVerdictStatus::kBadInput;
    }
  }
  std::vector<std::vector<uint8_t>> on_wall;
  for (const OccupancyGrid2D* map : maps) {
    on_wall.push_back(
        DilatedOccupancy(*map, options.occupied_probability, options.tolerance_cells));
  }

  // Endpoints per scan.
  verdict->scan_points_on.assign(scans.size(), 0);
  verdict->scan_points_judged.assign(scans.size(), 0);
  for (std::size_t s = 0; s < scans.size(); ++s) {
    const MapVerdictScan2D& scan = scans[s];
    const OccupancyGrid2D& map = *maps[static_cast<std::size_t>(scan.map)];
    const std::vector<uint8_t>& wall = on_wall[static_cast<std::size_t>(scan.map)];
    if (static_cast<int>(scan.points.size()) < options.min_points) continue;
    const float c = static_cast<float>(std::cos(scan.pose.theta));
    const float sn = static_cast<float>(std::sin(scan.pose.theta));
    const Eigen::Vector2f t(static_cast<float>(scan.pose.x), static_cast<float>(scan.pose.y));
    int on = 0;
    int n = 0;
    const float max_range2 = static_cast<float>(options.max_range_m * options.max_range_m);
    for (const Eigen::Vector2f& p : scan.points) {
      if (!std::isfinite(p.x()) || !std::isfinite(p.y())) {
        verdict->sentence = "no verdict: a scan point is not finite";
        verdict->scan_points_on.clear();
        verdict->scan_points_judged.clear();
        return MapVerdictStatus::kBadInput;
      }
      if (max_range2 > 0.f && p.squaredNorm() > max_range2) continue;
      const Eigen::Vector2f w(c * p.x() - sn * p.y() + t.x(), sn * p.x() + c * p.y() + t.y());
      const Eigen::Array2i cell = map.limits.GetCellIndex(w);
      if (!map.limits.Contains(cell)) {
        n += options.unknown_is_miss ? 1 : 0;
        continue;
      }
      const std::size_t flat = static_cast<std::size_t>(map.limits.ToFlatIndex(cell));
      if (wall[flat]) {
        ++on;
        ++n;
      } else if (map.probability[flat] < 0.f ? options.unknown_is_miss
                                             : map.probability[flat] <= options.free_probability) {
        ++n;  // no wall within the tolerance
      }
    }
    verdict->scan_points_on[s] = on;
    verdict->scan_points_judged[s] = n;
  }
  return ConcludeMapVerdict2D(scans, options, verdict);
}

MapVerdictStatus ConcludeMapVerdict2D(std::span<const MapVerdictScan2D> scans,
                                      const MapVerdictOptions2D& options, MapVerdict2D* verdict) {
  verdict->scans = 0;
  verdict->scans_skipped = 0;
  verdict->places.clear();
  verdict->scattered_disagreeing_scans = 0;
  verdict->consistent = false;
  verdict->scan_agreement.assign(scans.size(), -1.f);
  if (verdict->scan_points_on.size() != scans.size() ||
      verdict->scan_points_judged.size() != scans.size()) {
    verdict->sentence = "no verdict: the scans' counts do not match the scans";
    return MapVerdictStatus::kBadInput;
  }
  uint64_t points_on = 0;
  uint64_t points_all = 0;
  double agreement_sum = 0.0;
  std::vector<int> disagreeing;
  for (std::size_t s = 0; s < scans.size(); ++s) {
    const int on = verdict->scan_points_on[s];
    const int n = verdict->scan_points_judged[s];
    if (n < options.min_points) {
      ++verdict->scans_skipped;
      continue;
    }
    const double agreement = static_cast<double>(on) / n;
    verdict->scan_agreement[s] = static_cast<float>(agreement);
    points_on += static_cast<uint64_t>(on);
    points_all += static_cast<uint64_t>(n);
    agreement_sum += agreement;
    ++verdict->scans;
    if (agreement < options.min_scan_agreement) disagreeing.push_back(static_cast<int>(s));
  }
  if (verdict->scans == 0) {
    verdict->sentence = "no verdict: no scan has enough points";
    return MapVerdictStatus::kNoScans;
  }
  verdict->mean_agreement = agreement_sum / verdict->scans;
  verdict->point_agreement = static_cast<double>(points_on) / static_cast<double>(points_all);
  verdict->disagreeing_scans = static_cast<int>(disagreeing.size());
  verdict->disagreeing_share = static_cast<double>(disagreeing.size()) / verdict->scans;

  // Places: each disagreeing scan, in order, joins the nearest place whose centre is within
  // place_radius_m, or starts one.
  struct Group {
    double sum_x = 0.0, sum_y = 0.0, sum_agreement = 0.0;
    int first = 0, last = 0, count = 0;
  };
  std::vector<Group> groups;
  const double r2 = options.place_radius_m * options.place_radius_m;
  for (const int s : disagreeing) {
    const solvers::Pose2D& pose = scans[static_cast<std::size_t>(s)].pose;
    int best = -1;
    double best_d2 = r2;
    for (std::size_t g = 0; g < groups.size(); ++g) {
      const double dx = groups[g].sum_x / groups[g].count - pose.x;
      const double dy = groups[g].sum_y / groups[g].count - pose.y;
      const double d2 = dx * dx + dy * dy;
      if (d2 <= best_d2) {
        best_d2 = d2;
        best = static_cast<int>(g);
      }
    }
    if (best < 0) {
      groups.push_back(Group{0.0, 0.0, 0.0, s, s, 0});
      best = static_cast<int>(groups.size()) - 1;
    }
    Group& group = groups[static_cast<std::size_t>(best)];
    group.sum_x += pose.x;
    group.sum_y += pose.y;
    group.sum_agreement += verdict->scan_agreement[static_cast<std::size_t>(s)];
    group.last = s;
    ++group.count;
  }
  for (const Group& g : groups) {
    const double cx = g.sum_x / g.count;
    const double cy = g.sum_y / g.count;
    int nearby = 0;  // judged scans within place_radius_m of the centre
    for (std::size_t s = 0; s < scans.size(); ++s) {
      if (verdict->scan_agreement[s] < 0.f) continue;
      const double dx = scans[s].pose.x - cx;
      const double dy = scans[s].pose.y - cy;
      if (dx * dx + dy * dy <= r2) ++nearby;
    }
    const double share = static_cast<double>(g.count) / std::max(nearby, g.count);
    if (g.count < options.min_place_scans || share < options.min_place_share) {
      verdict->scattered_disagreeing_scans += g.count;
      continue;
    }
    verdict->places.push_back(
        MapVerdictPlace2D{cx, cy, g.first, g.last, g.count, nearby, g.sum_agreement / g.count});
  }

  verdict->consistent =
      verdict->places.empty() && verdict->disagreeing_share <= options.max_disagreeing_share;
  if (verdict->consistent) {
    verdict->sentence =
        Format("consistent: %.1f %% of scan points on walls", 100.0 * verdict->point_agreement);
  } else if (!verdict->places.empty()) {
    const std::size_t k = verdict->places.size();
    verdict->sentence = std::to_string(k) + (k == 1 ? " place disagrees" : " places disagree") +
                        "; drive through " + (k == 1 ? "it" : "them") + " again";
  } else {
    verdict->sentence = Format("%.1f %% of scans disagree; drive through the map again",
                               100.0 * verdict->disagreeing_share);
  }
  return MapVerdictStatus::kJudged;
}

}  // namespace core
