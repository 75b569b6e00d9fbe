#ifndef LIMO_SIM_HAL_WORLD_2D_H_
#define LIMO_SIM_HAL_WORLD_2D_H_

// sim::World2D: a 2D world of line segments (walls, polygon outlines) that device models
// ray-cast, and sim::Trajectory2D, the pose of a sensor over time.
//
// Units: metres, radians (counter-clockwise, world frame), nanoseconds.
// Threads: a World2D is built by one thread; once built, CastRay() may be called from any
// thread (it is const and keeps no state).
// Allocates: Add*() only (the building phase); CastRay() never.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

namespace sim {

struct Vec2 {
  double x = 0.0;
  double y = 0.0;
};

struct Pose2D {
  double x = 0.0;
  double y = 0.0;
  double theta = 0.0;  // heading, counter-clockwise from the world x axis
};

// One wall. `reflectivity` in [0, 1] scales the intensity a lidar model reports.
struct Segment2D {
  Vec2 a;
  Vec2 b;
  double reflectivity = 0.8;
};

struct RayHit2D {
  double range = 0.0;  // distance from the origin, metres
  std::size_t segment = 0;
  double reflectivity = 0.0;
  double incidence_cos = 1.0;  // |cos| of the angle between the ray and the wall's normal
};

class World2D {
 public:
  void AddSegment(const Segment2D& segment);
  // The outline of a polygon (closed: the last vertex joins the first).
  void AddPolygon(std::span<const Vec2> vertices, double reflectivity = 0.8);
  // An axis-aligned rectangle outline.
  void AddBox(double min_x, double min_y, double max_x, double max_y, double reflectivity = 0.8);

  // The nearest wall along the ray from `origin` in direction `angle`, within
  // (0, max_range]; nullopt when nothing is hit.
  [[nodiscard]] std::optional<RayHit2D> CastRay(Vec2 origin, double angle, double max_range) const;

  [[nodiscard]] std::span<const Segment2D> segments() const { return segments_; }

 private:
  std::vector<Segment2D> segments_;
};

// The pose of a sensor at a time.
class Trajectory2D {
 public:
  virtual ~Trajectory2D() = default;
  [[nodiscard]] virtual Pose2D PoseAt(int64_t time_ns) const = 0;
};

// A pose that never changes.
class StaticTrajectory2D final : public Trajectory2D {
 public:
  explicit StaticTrajectory2D(const Pose2D& pose) : pose_(pose) {}
  [[nodiscard]] Pose2D PoseAt(int64_t /*time_ns*/) const override { return pose_; }

 private:
  Pose2D pose_;
};

// Constant linear and angular velocity from a start pose at time 0 (an arc, or a line when
// the angular velocity is 0).
class ConstantVelocityTrajectory2D final : public Trajectory2D {
 public:
  ConstantVelocityTrajectory2D(const Pose2D& start, double linear_mps, double angular_radps)
      : start_(start), v_(linear_mps), w_(angular_radps) {}
  [[nodiscard]] Pose2D PoseAt(int64_t time_ns) const override;

 private:
  Pose2D start_;
  double v_;
  double w_;
};

}  // namespace sim

#endif  // LIMO_SIM_HAL_WORLD_2D_H_
