#ifndef LIMO_CORE_RIGID_2D_H_
#define LIMO_CORE_RIGID_2D_H_

// Rigid 2D transforms on solvers::Pose2D (x, y, theta): a pose is also the transform that
// takes points of its own frame into its parent's, p_parent = R(theta) p + (x, y).
// Units: metres, radians. A value library; any thread. Allocates: never.

#include <cmath>

#include "solvers/scan_match_problem.h"

namespace core {

// theta wrapped to [-pi, pi].
inline double NormalizeAngle2D(double theta) { return std::remainder(theta, 2.0 * M_PI); }

// a * b: b given in a's frame, expressed in a's parent frame.
inline solvers::Pose2D Compose2D(const solvers::Pose2D& a, const solvers::Pose2D& b) {
  const double c = std::cos(a.theta);
  const double s = std::sin(a.theta);
  return {a.x + c * b.x - s * b.y, a.y + s * b.x + c * b.y, NormalizeAngle2D(a.theta + b.theta)};
}

inline solvers::Pose2D Inverse2D(const solvers::Pose2D& a) {
  const double c = std::cos(a.theta);
  const double s = std::sin(a.theta);
  return {-(c * a.x + s * a.y), s * a.x - c * a.y, NormalizeAngle2D(-a.theta)};
}

// a^-1 * b: b seen from a.
inline solvers::Pose2D Between2D(const solvers::Pose2D& a, const solvers::Pose2D& b) {
  return Compose2D(Inverse2D(a), b);
}

// The point p of frame `pose` in the parent frame.
inline void TransformPoint2D(const solvers::Pose2D& pose, double px, double py, double* x,
                             double* y) {
  const double c = std::cos(pose.theta);
  const double s = std::sin(pose.theta);
  *x = pose.x + c * px - s * py;
  *y = pose.y + s * px + c * py;
}

// Linear interpolation of translation and of the shortest angle, f in [0, 1].
inline solvers::Pose2D Interpolate2D(const solvers::Pose2D& a, const solvers::Pose2D& b, double f) {
  return {a.x + f * (b.x - a.x), a.y + f * (b.y - a.y),
          NormalizeAngle2D(a.theta + f * NormalizeAngle2D(b.theta - a.theta))};
}

inline bool IsFinite2D(const solvers::Pose2D& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.theta);
}

}  // namespace core

#endif  // LIMO_CORE_RIGID_2D_H_
