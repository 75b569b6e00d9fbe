#ifndef LIMO_SOLVERS_STATIC_LM_STATIC_LM_SCAN_MATCHER_2D_H_
#define LIMO_SOLVERS_STATIC_LM_STATIC_LM_SCAN_MATCHER_2D_H_

// solvers::static_lm::StaticLmScanMatcher2D: Cartographer's CeresScanMatcher2D::Match solved
// by the static-memory LevenbergMarquardt in g2o's vocabulary: one VertexPose2D and the
// edges EdgeOccupiedSpace (the whole cloud), EdgeTranslationDelta and EdgeRotationDelta.
// The seed paper (Qiu and Lau, "g2o vs. Ceres: Optimizing Scan Matching in Cartographer
// SLAM") ported this matcher to g2o; this is the same problem with Ceres' exact LM loop.
//
// Units: metres, radians. The problem's points and grid belong to the caller and are read
// only during Solve(). One matcher per thread. Allocates: never (the working storage, about
// 153 KB, is inside the object, so make it at start-up, not on a small stack; the point
// count is bounded by kMaxNumPoints; clouds above OccupiedSpacePatchCache::kCapacity = 1024
// points are solved without the patch cache, exactly but more slowly).

#include <Eigen/Core>
#include <cmath>

#include "solvers/scan_match_problem.h"
#include "solvers/static_lm/edge_occupied_space_2d.h"
#include "solvers/static_lm/edge_rotation_delta_2d.h"
#include "solvers/static_lm/edge_translation_delta_2d.h"
#include "solvers/static_lm/levenberg_marquardt.h"
#include "solvers/static_lm/normal_equations.h"

namespace solvers::static_lm {

// The least-squares problem of one Match call, as LevenbergMarquardt sees it.
class ScanMatchLmProblem {
 public:
  static constexpr int kNumParameters = 3;
  static constexpr int kMaxNumPoints = 16384;
  static constexpr int kMaxNumResiduals = kMaxNumPoints + 3;

  // cache (optional) is the occupied-space edge's working storage; see
  // OccupiedSpacePatchCache.
  explicit ScanMatchLmProblem(const ScanMatchProblem& problem,
                              OccupiedSpacePatchCache* cache = nullptr)
      : occupied_space_(problem.weights.occupied_space_weight, problem.points, problem.grid, cache),
        translation_delta_(problem.weights.translation_weight, problem.target_translation),
        rotation_delta_(problem.weights.rotation_weight, problem.initial_pose.theta),
        base_theta_(problem.initial_pose.theta),
        base_cos_(std::cos(base_theta_)),
        base_sin_(std::sin(base_theta_)) {}

  int NumResiduals() const { return occupied_space_.num_residuals() + 3; }

  bool Evaluate(const Eigen::Vector3d& x, NormalEquations<3>* out) const {
    const VertexPose2D vertex(x);
    double c, s;
    CosSin(x[2], &c, &s);
    if (!occupied_space_.AccumulateRotated(x, c, s, out)) return false;
    Eigen::Vector2d t;
    translation_delta_.Evaluate(vertex, &t, nullptr);
    const double wt = translation_delta_.weight();
    out->jtj(0, 0) += wt * wt;
    out->jtj(1, 1) += wt * wt;
    out->jtf[0] += wt * t[0];
    out->jtf[1] += wt * t[1];
    double r = 0.0;
    rotation_delta_.Evaluate(vertex, &r, nullptr);
    const double wr = rotation_delta_.weight();
    out->jtj(2, 2) += wr * wr;
    out->jtf[2] += wr * r;
    out->cost += 0.5 * (t.squaredNorm() + r * r);
    return std::isfinite(out->cost);
  }

  // cos and sin of theta. Near the initial angle (where the solver stays) by angle addition
  // from the initial angle's std::cos and std::sin, with Taylor polynomials for the small
  // difference (their truncation error is below 1e-18 for |d| <= 1/16): within a few ulps
  // of std::cos and std::sin, and without the library call on the solver's dependency chain.
  void CosSin(double theta, double* c, double* s) const {
    const double d = theta - base_theta_;
    if (!(std::abs(d) <= 0.0625)) {
      *c = std::cos(theta);
      *s = std::sin(theta);
      return;
    }
    if (d == 0.0) {
      *c = base_cos_;
      *s = base_sin_;
      return;
    }
    const double d2 = d * d;
    // sin d = d (1 - d^2/3! + d^4/5! - d^6/7! + d^8/9!), cos d = 1 - d^2/2! + ... + d^8/8!.
    const double sin_d =
        d +
        d * d2 * (-1.0 / 6.0 + d2 * (1.0 / 120.0 + d2 * (-1.0 / 5040.0 + d2 * (1.0 / 362880.0))));
    const double cos_d =
        1.0 + d2 * (-0.5 + d2 * (1.0 / 24.0 + d2 * (-1.0 / 720.0 + d2 * (1.0 / 40320.0))));
    *c = base_cos_ * cos_d - base_sin_ * sin_d;
    *s = base_sin_ * cos_d + base_cos_ * sin_d;
  }

  const EdgeOccupiedSpace& occupied_space() const { return occupied_space_; }
  const EdgeTranslationDelta& translation_delta() const { return translation_delta_; }
  const EdgeRotationDelta& rotation_delta() const { return rotation_delta_; }

 private:
  EdgeOccupiedSpace occupied_space_;
  EdgeTranslationDelta translation_delta_;
  EdgeRotationDelta rotation_delta_;
  double base_theta_;
  double base_cos_;
  double base_sin_;
};

struct StaticLmScanMatchResult {
  Pose2D pose;  // the initial pose unless summary.IsSolutionUsable()
  LevenbergMarquardtSummary summary;
};

class StaticLmScanMatcher2D {
 public:
  using Options = LevenbergMarquardtOptions;

  explicit StaticLmScanMatcher2D(const Options& options = Options()) : solver_(options) {}

  // Refuses (status kInvalidProblem) a null or empty grid, a non-positive resolution or
  // weight, non-finite targets, and more than kMaxNumPoints points.
  [[nodiscard]] StaticLmScanMatchResult Solve(const ScanMatchProblem& problem);

  const Options& options() const { return solver_.options(); }

 private:
  LevenbergMarquardt<ScanMatchLmProblem> solver_;
  OccupiedSpacePatchCache cache_;
};

}  // namespace solvers::static_lm

#endif  // LIMO_SOLVERS_STATIC_LM_STATIC_LM_SCAN_MATCHER_2D_H_
