#include "app/map_verdict.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>

namespace app {

std::string MapVerdictJson(const core::MapVerdict2D& v, int max_places) {
  std::string json;
  char buffer[512];
  std::snprintf(buffer, sizeof(buffer),
                "{\"consistent\": %s, \"sentence\": \"%s\", \"scans\": %d, "
                "\"mean_agreement\": %.4f, \"point_agreement\": %.4f, "
                "\"disagreeing_scans\": %d, \"disagreeing_share\": %.4f, "
                "\"scattered_disagreeing_scans\": %d, \"num_places\": %zu, \"places\": [",
                v.consistent ? "true" : "false", v.sentence.c_str(), v.scans, v.mean_agreement,
                v.point_agreement, v.disagreeing_scans, v.disagreeing_share,
                v.scattered_disagreeing_scans, v.places.size());
  json += buffer;
  for (std::size_t i = 0; i < v.places.size() && static_cast<int>(i) < max_places; ++i) {
    const core::MapVerdictPlace2D& p = v.places[i];
    std::snprintf(buffer, sizeof(buffer),
                  "%s{\"x\": %.2f, \"y\": %.2f, \"first_scan\": %d, \"last_scan\": %d, "
                  "\"scans\": %d, \"nearby_scans\": %d, \"mean_agreement\": %.4f}",
                  i == 0 ? "" : ", ", p.x, p.y, p.first_scan, p.last_scan, p.num_scans,
                  p.nearby_scans, p.mean_agreement);
    json += buffer;
  }
  json += "]}";
  return json;
}

std::vector<Eigen::Vector3d> VerdictRings(const core::MapVerdict2D& verdict) {
  std::vector<Eigen::Vector3d> rings;
  for (const core::MapVerdictPlace2D& p : verdict.places) {
    rings.emplace_back(p.x, p.y, core::MapVerdictOptions2D{}.place_radius_m);
  }
  return rings;
}

core::MapVerdictStatus JudgeAgainstOtherPasses(std::span<const core::PlacedSubmap2D> submaps,
                                               std::span<const int> submap_indices,
                                               std::span<const core::MapVerdictScan2D> scans,
                                               std::span<const int> scan_submaps,
                                               core::MapVerdict2D* verdict) {
  *verdict = core::MapVerdict2D{};
  verdict->consistent = true;
  verdict->sentence = "no other pass to judge against";
  core::MapVerdictOptions2D options;
  options.unknown_is_miss = false;
  options.free_probability = kOtherPassesFreeProbability;
  options.min_scan_agreement = kOtherPassesMinAgreement;
  options.tolerance_cells = kOtherPassesToleranceCells;
  int num_passes = 0;
  for (const int index : submap_indices)
    num_passes = std::max(num_passes, index / kPassSubmaps + 1);
  // One pass at a time: its scans against the map of the others (one map held at a time).
  core::MapVerdict2D all;
  all.scan_points_on.assign(scans.size(), 0);
  all.scan_points_judged.assign(scans.size(), 0);
  core::MapRenderer2D renderer;
  std::vector<core::PlacedSubmap2D> others;
  std::vector<core::MapVerdictScan2D> pass_scans;
  std::vector<std::size_t> pass_index;
  bool any = false;
  for (int k = 0; k < num_passes; ++k) {
    pass_scans.clear();
    pass_index.clear();
    for (std::size_t s = 0; s < scans.size() && s < scan_submaps.size(); ++s) {
      if (scan_submaps[s] < 0 || scan_submaps[s] / kPassSubmaps != k) continue;
      pass_scans.push_back(scans[s]);
      pass_scans.back().map = 0;
      pass_index.push_back(s);
    }
    if (pass_scans.empty()) continue;
    // The other submaps that can reach this pass's endpoints: the pass's box (its scans'
    // positions, grown by their farthest point) against each submap's grid circle.
    Eigen::AlignedBox2d box;
    double reach = 0.0;
    for (const core::MapVerdictScan2D& scan : pass_scans) {
      box.extend(Eigen::Vector2d(scan.pose.x, scan.pose.y));
      for (const Eigen::Vector2f& p : scan.points) {
        reach = std::max(reach, static_cast<double>(p.norm()));
      }
    }
    others.clear();
    for (std::size_t i = 0; i < submaps.size() && i < submap_indices.size(); ++i) {
      if (submap_indices[i] / kPassSubmaps == k || submaps[i].grid == nullptr) continue;
      const core::MapLimits2D& limits = submaps[i].grid->limits();
      const double half_x = 0.5 * limits.resolution() * limits.cell_limits().num_y_cells;
      const double half_y = 0.5 * limits.resolution() * limits.cell_limits().num_x_cells;
      const Eigen::Vector2d centre_local = limits.max() - Eigen::Vector2d(half_x, half_y);
      const solvers::Pose2D& g = submaps[i].local_to_global;
      const Eigen::Vector2d centre(
          g.x + std::cos(g.theta) * centre_local.x() - std::sin(g.theta) * centre_local.y(),
          g.y + std::sin(g.theta) * centre_local.x() + std::cos(g.theta) * centre_local.y());
      const double radius = std::hypot(half_x, half_y) + reach;
      const Eigen::Vector2d nearest = centre.cwiseMax(box.min()).cwiseMin(box.max());
      if ((nearest - centre).norm() <= radius) others.push_back(submaps[i]);
    }
    core::OccupancyGrid2D map;
    if (others.empty() || renderer.Render(std::span<const core::PlacedSubmap2D>(others), &map) !=
                              core::RenderStatus::kRendered) {
      continue;
    }
    core::MapVerdict2D pass;
    const core::MapVerdictStatus status =
        core::ComputeMapVerdict2D(map, pass_scans, options, &pass);
    if (status == core::MapVerdictStatus::kBadInput) {
      *verdict = pass;
      return status;
    }
    if (pass.scan_points_on.size() != pass_scans.size()) continue;
    for (std::size_t q = 0; q < pass_index.size(); ++q) {
      all.scan_points_on[pass_index[q]] = pass.scan_points_on[q];
      all.scan_points_judged[pass_index[q]] = pass.scan_points_judged[q];
    }
    any = true;
  }
  if (!any) return core::MapVerdictStatus::kNoScans;
  const core::MapVerdictStatus status = core::ConcludeMapVerdict2D(scans, options, &all);
  if (status == core::MapVerdictStatus::kNoScans) return status;  // no evidence against it
  *verdict = std::move(all);
  return status;
}

}  // namespace app
