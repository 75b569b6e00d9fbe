#include "sim_hal/world_2d.h"

#include <cmath>

namespace sim {

void World2D::AddSegment(const Segment2D& segment) { segments_.push_back(segment); }

void World2D::AddPolygon(std::span<const Vec2> vertices, double reflectivity) {
  if (vertices.size() < 2) {
    return;
  }
  for (std::size_t i = 0; i < vertices.size(); ++i) {
    const Vec2& a = vertices[i];
    const Vec2& b = vertices[(i + 1) % vertices.size()];
    if (vertices.size() == 2 && i == 1) {
      break;  // two vertices: one segment
    }
    segments_.push_back({a, b, reflectivity});
  }
}

void World2D::AddBox(double min_x, double min_y, double max_x, double max_y, double reflectivity) {
  const Vec2 v[] = {{min_x, min_y}, {max_x, min_y}, {max_x, max_y}, {min_x, max_y}};
  AddPolygon(v, reflectivity);
}

std::optional<RayHit2D> World2D::CastRay(Vec2 origin, double angle, double max_range) const {
  const double dx = std::cos(angle);
  const double dy = std::sin(angle);
  std::optional<RayHit2D> best;
  double best_t = max_range;
  for (std::size_t i = 0; i < segments_.size(); ++i) {
    const Segment2D& s = segments_[i];
    const double ex = s.b.x - s.a.x;
    const double ey = s.b.y - s.a.y;
    const double denom = dx * ey - dy * ex;  // cross(d, e)
    if (std::abs(denom) < 1e-12) {
      continue;  // parallel
    }
    const double wx = s.a.x - origin.x;
    const double wy = s.a.y - origin.y;
    const double t = (wx * ey - wy * ex) / denom;  // along the ray
    const double u = (wx * dy - wy * dx) / denom;  // along the segment
    if (t <= 1e-9 || t > best_t || u < 0.0 || u > 1.0) {
      continue;
    }
    best_t = t;
    const double len = std::hypot(ex, ey);
    best = RayHit2D{t, i, s.reflectivity, std::abs(denom) / len};
  }
  return best;
}

Pose2D ConstantVelocityTrajectory2D::PoseAt(int64_t time_ns) const {
  const double t = static_cast<double>(time_ns) * 1e-9;
  Pose2D p;
  p.theta = start_.theta + w_ * t;
  if (std::abs(w_) < 1e-12) {
    p.x = start_.x + v_ * t * std::cos(start_.theta);
    p.y = start_.y + v_ * t * std::sin(start_.theta);
  } else {
    const double r = v_ / w_;
    p.x = start_.x + r * (std::sin(p.theta) - std::sin(start_.theta));
    p.y = start_.y - r * (std::cos(p.theta) - std::cos(start_.theta));
  }
  return p;
}

}  // namespace sim
