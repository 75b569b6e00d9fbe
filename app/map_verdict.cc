#include "app/map_verdict.h"

#include <cstdio>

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

}  // namespace app
