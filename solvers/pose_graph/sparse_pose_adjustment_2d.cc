#include "solvers/pose_graph/sparse_pose_adjustment_2d.h"

#include <Eigen/OrderingMethods>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <utility>

namespace solvers::pose_graph {
namespace {

// Ceres 2.1 Solver::Options defaults that Cartographer keeps.
constexpr double kInitialTrustRegionRadius = 1e4;
constexpr double kMaxTrustRegionRadius = 1e16;
constexpr double kMinTrustRegionRadius = 1e-32;
constexpr double kMinRelativeDecrease = 1e-3;
constexpr double kMinLmDiagonal = 1e-6;
constexpr double kMaxLmDiagonal = 1e32;
constexpr int kMaxNumConsecutiveInvalidSteps = 5;

using RowMatrix3d = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;

bool Finite(const Pose2D& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.theta);
}

// ceres::HuberLoss(a) on s = |r|^2: rho(s) and rho'(s). For Huber, Ceres' Corrector scales
// residual and Jacobian by sqrt(rho') (rho'' is 0 inside and negative outside, where the
// corrector's alpha is 0), so J^T J and J^T f are weighted by rho'.
void Huber(double a, double s, double* rho, double* rho1) {
  const double b = a * a;
  if (s > b) {
    const double r = std::sqrt(s);
    *rho = 2.0 * a * r - b;
    *rho1 = std::max(std::numeric_limits<double>::min(), a / r);
  } else {
    *rho = s;
    *rho1 = 1.0;
  }
}

// The residual of section 5.5 and, if asked, the Jacobians (row-major).
inline void Residual(const Constraint2D& c, const Pose2D& start, const Pose2D& end, double r[3],
                     RowMatrix3d* js, RowMatrix3d* je) {
  const double cs = std::cos(start.theta);
  const double sn = std::sin(start.theta);
  const double dx = end.x - start.x;
  const double dy = end.y - start.y;
  const double hx = cs * dx + sn * dy;
  const double hy = -sn * dx + cs * dy;
  const double wt = c.translation_weight;
  const double wr = c.rotation_weight;
  // The shape's rows times the weight: r_xy = (wt S) e_xy.
  const double axx = wt * c.shape_xx;
  const double axy = wt * c.shape_xy;
  const double ayy = wt * c.shape_yy;
  const double ex = c.relative.x - hx;
  const double ey = c.relative.y - hy;
  r[0] = axx * ex + axy * ey;
  r[1] = axy * ex + ayy * ey;
  r[2] = wr * NormalizeAngleDifference(c.relative.theta - (end.theta - start.theta));
  if (js != nullptr) {
    // d e_x / d start = (cs, sn, -hy), d e_y / d start = (-sn, cs, hx); the end's are the
    // negated rotation and no theta term.
    *js << axx * cs - axy * sn, axx * sn + axy * cs, -axx * hy + axy * hx,  //
        axy * cs - ayy * sn, axy * sn + ayy * cs, -axy * hy + ayy * hx,     //
        0.0, 0.0, wr;
    *je << -axx * cs + axy * sn, -axx * sn - axy * cs, 0.0,  //
        -axy * cs + ayy * sn, -axy * sn - ayy * cs, 0.0,     //
        0.0, 0.0, -wr;
  }
}

Pose2D PoseAt(const Eigen::VectorXd& x, int block) {
  return Pose2D{x[3 * block], x[3 * block + 1], x[3 * block + 2]};
}

// Dynamic covariance scaling as a loss (see RobustKernel2D): rho' = min(1, 2 phi/(phi + s))^2.
void Dcs(double phi, double s, double* rho, double* rho1) {
  if (s > phi) {
    const double d = phi + s;
    *rho = 3.0 * phi - 4.0 * phi * phi / d;
    const double scale = 2.0 * phi / d;
    *rho1 = std::max(std::numeric_limits<double>::min(), scale * scale);
  } else {
    *rho = s;
    *rho1 = 1.0;
  }
}

double SquaredNorm(const double r[3]) { return r[0] * r[0] + r[1] * r[1] + r[2] * r[2]; }

}  // namespace

void SparsePoseAdjustment2D::Robust(double s, double* rho, double* rho1) const {
  if (robust_kernel_ == RobustKernel2D::kDcs) {
    Dcs(dcs_phi_, s, rho, rho1);
  } else {
    Huber(huber_scale_, s, rho, rho1);
  }
}

// One constraint's cost, 1/2 rho(|r|^2) (rho the identity without use_huber).
double SparsePoseAdjustment2D::ConstraintCost(const Constraint2D& c, const Pose2D& start,
                                              const Pose2D& end) const {
  double r[3];
  Residual(c, start, end, r, nullptr, nullptr);
  const double sq = SquaredNorm(r);
  if (!c.use_huber) return 0.5 * sq;
  double rho, rho1;
  Robust(sq, &rho, &rho1);
  return 0.5 * rho;
}

void SparsePoseAdjustment2D::CountRobust(std::span<const Pose2D> poses, SpaSummary* out) const {
  out->robust_constraints = out->robust_downweighted = out->robust_rejected = 0;
  for (const Constraint2D& c : constraints_) {
    if (!c.use_huber) continue;
    double r[3];
    Residual(c, poses[c.start], poses[c.end], r, nullptr, nullptr);
    double rho, rho1;
    Robust(SquaredNorm(r), &rho, &rho1);
    ++out->robust_constraints;
    if (rho1 < 1.0) ++out->robust_downweighted;
    if (rho1 < kRejectedRobustWeight) ++out->robust_rejected;
  }
}

double NormalizeAngleDifference(double difference) {
  constexpr double kPi = std::numbers::pi;
  if (std::abs(difference) > 16.0 * kPi) difference = std::remainder(difference, 2.0 * kPi);
  while (difference > kPi) difference -= 2.0 * kPi;
  while (difference < -kPi) difference += 2.0 * kPi;
  return difference;
}

void EvaluateSpaResidual2D(const Constraint2D& c, const Pose2D& start, const Pose2D& end,
                           double residual[3], double jacobian_start[9], double jacobian_end[9]) {
  RowMatrix3d js;
  RowMatrix3d je;
  Residual(c, start, end, residual, &js, &je);
  if (jacobian_start != nullptr) Eigen::Map<RowMatrix3d>{jacobian_start} = js;
  if (jacobian_end != nullptr) Eigen::Map<RowMatrix3d>{jacobian_end} = je;
}

SparsePoseAdjustment2D::SparsePoseAdjustment2D(int max_num_poses, int max_num_constraints)
    : max_num_poses_(std::max(0, max_num_poses)),
      max_num_constraints_(std::max(0, max_num_constraints)) {
  pattern_fixed_.reserve(max_num_poses_);
  pattern_ends_.reserve(2 * static_cast<size_t>(max_num_constraints_));
  block_of_pose_.reserve(max_num_poses_);
  pose_of_block_.reserve(max_num_poses_);
  active_.reserve(max_num_constraints_);
  fixed_only_.reserve(max_num_constraints_);
  slots_.reserve(max_num_constraints_);
  diagonal_slot_.reserve(3 * static_cast<size_t>(max_num_poses_));
  scalar_diagonal_.reserve(3 * static_cast<size_t>(max_num_poses_));
  const Eigen::Index n = 3 * static_cast<Eigen::Index>(max_num_poses_);
  for (Eigen::VectorXd* v : {&x_, &candidate_x_, &gradient_, &scaled_gradient_, &scale_, &diagonal_,
                             &step_, &delta_, &product_}) {
    v->resize(n);
  }
}

bool IsValidSpaProblem2D(std::span<const Pose2D> poses, std::span<const uint8_t> fixed,
                         std::span<const Constraint2D> constraints, const SpaOptions& options) {
  if (poses.size() != fixed.size()) return false;
  if (options.max_num_iterations < 0 || !(options.huber_scale > 0.0) ||
      !std::isfinite(options.huber_scale) || !(options.dcs_phi > 0.0) ||
      !std::isfinite(options.dcs_phi) ||
      (options.robust_kernel != RobustKernel2D::kHuber &&
       options.robust_kernel != RobustKernel2D::kDcs) ||
      !(options.function_tolerance >= 0.0) || !(options.gradient_tolerance >= 0.0) ||
      !(options.parameter_tolerance >= 0.0)) {
    return false;
  }
  for (const Pose2D& p : poses) {
    if (!Finite(p)) return false;
  }
  const int n = static_cast<int>(poses.size());
  for (const Constraint2D& c : constraints) {
    if (c.start < 0 || c.start >= n || c.end < 0 || c.end >= n || c.start == c.end) return false;
    if (!Finite(c.relative) || !std::isfinite(c.translation_weight) ||
        !std::isfinite(c.rotation_weight) || c.translation_weight < 0.0 ||
        c.rotation_weight < 0.0 || !std::isfinite(c.shape_xx) || !std::isfinite(c.shape_xy) ||
        !std::isfinite(c.shape_yy)) {
      return false;
    }
  }
  return true;
}

bool SparsePoseAdjustment2D::SamePattern(std::span<const uint8_t> fixed,
                                         std::span<const Constraint2D> constraints) const {
  if (!analyzed_ || fixed.size() != pattern_fixed_.size() ||
      2 * constraints.size() != pattern_ends_.size()) {
    return false;
  }
  for (size_t i = 0; i < fixed.size(); ++i) {
    if ((fixed[i] != 0) != (pattern_fixed_[i] != 0)) return false;
  }
  for (size_t k = 0; k < constraints.size(); ++k) {
    if (constraints[k].start != pattern_ends_[2 * k] ||
        constraints[k].end != pattern_ends_[2 * k + 1]) {
      return false;
    }
  }
  return true;
}

void SparsePoseAdjustment2D::Analyze(std::span<const uint8_t> fixed,
                                     std::span<const Constraint2D> constraints) {
  const int num_poses = static_cast<int>(fixed.size());
  pattern_fixed_.assign(fixed.begin(), fixed.end());
  pattern_ends_.clear();
  for (const Constraint2D& c : constraints) {
    pattern_ends_.push_back(c.start);
    pattern_ends_.push_back(c.end);
  }

  // The minimiser's constraints and poses, as Ceres' preprocessor leaves them.
  active_.clear();
  fixed_only_.clear();
  block_of_pose_.assign(num_poses, -1);
  for (int k = 0; k < static_cast<int>(constraints.size()); ++k) {
    const Constraint2D& c = constraints[k];
    const bool start_free = fixed[c.start] == 0;
    const bool end_free = fixed[c.end] == 0;
    if (!start_free && !end_free) {
      fixed_only_.push_back(k);
      continue;
    }
    active_.push_back(k);
    if (start_free) block_of_pose_[c.start] = 0;
    if (end_free) block_of_pose_[c.end] = 0;
  }
  pose_of_block_.clear();
  for (int i = 0; i < num_poses; ++i) {
    if (block_of_pose_[i] == 0) {
      block_of_pose_[i] = static_cast<int>(pose_of_block_.size());
      pose_of_block_.push_back(i);
    }
  }
  num_blocks_ = static_cast<int>(pose_of_block_.size());
  const int nb = num_blocks_;

  // Block pairs of the upper triangle (in the unpermuted block order first).
  std::vector<std::pair<int, int>> pairs;  // (column, row), row < column
  pairs.reserve(active_.size());
  for (int k : active_) {
    const int a = block_of_pose_[constraints[k].start];
    const int b = block_of_pose_[constraints[k].end];
    if (a >= 0 && b >= 0) pairs.emplace_back(std::max(a, b), std::min(a, b));
  }

  // AMD on the block graph.
  {
    std::vector<Eigen::Triplet<double, int>> triplets;
    triplets.reserve(2 * pairs.size() + nb);
    for (int b = 0; b < nb; ++b) triplets.emplace_back(b, b, 1.0);
    for (const auto& [col, row] : pairs) {
      triplets.emplace_back(row, col, 1.0);
      triplets.emplace_back(col, row, 1.0);
    }
    SparseMatrix graph(nb, nb);
    graph.setFromTriplets(triplets.begin(), triplets.end());
    Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> order;
    Eigen::AMDOrdering<int> amd;
    amd(graph, order);
    // order.indices()[new] = old.
    std::vector<int> pose_of_old(pose_of_block_);
    for (int b = 0; b < nb; ++b) {
      const int pose = pose_of_old[order.indices()[b]];
      pose_of_block_[b] = pose;
      block_of_pose_[pose] = b;
    }
  }
  // The pairs again, in the permuted order.
  pairs.clear();
  for (int k : active_) {
    const int a = block_of_pose_[constraints[k].start];
    const int b = block_of_pose_[constraints[k].end];
    if (a >= 0 && b >= 0) pairs.emplace_back(std::max(a, b), std::min(a, b));
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());

  // Scalar structure of the upper triangle: column 3q + c holds the three rows of every
  // block row p < q, then rows 3q .. 3q + c.
  const int n = 3 * nb;
  std::vector<int> rows_before(nb + 1, 0);  // prefix: pairs with column < q
  for (const auto& [col, row] : pairs) ++rows_before[col + 1];
  for (int q = 0; q < nb; ++q) rows_before[q + 1] += rows_before[q];
  hessian_.resize(n, n);
  int nnz = 0;
  for (int q = 0; q < nb; ++q) {
    const int k_q = rows_before[q + 1] - rows_before[q];
    nnz += 3 * (3 * k_q) + 6;
  }
  hessian_.resizeNonZeros(nnz);
  int* outer = hessian_.outerIndexPtr();
  int* inner = hessian_.innerIndexPtr();
  diagonal_slot_.assign(3 * static_cast<size_t>(nb), 0);
  scalar_diagonal_.assign(n, 0);
  int pos = 0;
  for (int q = 0; q < nb; ++q) {
    const int first = rows_before[q];
    const int k_q = rows_before[q + 1] - first;
    for (int c = 0; c < 3; ++c) {
      outer[3 * q + c] = pos;
      for (int k = 0; k < k_q; ++k) {
        const int p = pairs[first + k].second;
        inner[pos++] = 3 * p;
        inner[pos++] = 3 * p + 1;
        inner[pos++] = 3 * p + 2;
      }
      diagonal_slot_[3 * q + c] = pos;
      for (int r = 0; r <= c; ++r) inner[pos++] = 3 * q + r;
      scalar_diagonal_[3 * q + c] = pos - 1;
    }
  }
  outer[n] = pos;

  slots_.clear();
  for (int k : active_) {
    ConstraintSlots s;
    s.start_block = block_of_pose_[constraints[k].start];
    s.end_block = block_of_pose_[constraints[k].end];
    if (s.start_block >= 0 && s.end_block >= 0) {
      const int col = std::max(s.start_block, s.end_block);
      const int row = std::min(s.start_block, s.end_block);
      const auto it =
          std::lower_bound(pairs.begin() + rows_before[col], pairs.begin() + rows_before[col + 1],
                           std::make_pair(col, row));
      s.offdiagonal =
          outer[3 * col] + 3 * static_cast<int>(it - (pairs.begin() + rows_before[col]));
    }
    slots_.push_back(s);
  }

  std::fill(hessian_.valuePtr(), hessian_.valuePtr() + nnz, 0.0);
  augmented_ = hessian_;
  factor_.analyzePattern(augmented_);
  analyzed_ = true;
}

bool SparsePoseAdjustment2D::EvaluateCost(const Eigen::VectorXd& x, double* cost) const {
  double sum = 0.0;
  for (size_t i = 0; i < active_.size(); ++i) {
    const Constraint2D& c = constraints_[active_[i]];
    const ConstraintSlots& s = slots_[i];
    const Pose2D start = s.start_block >= 0 ? PoseAt(x, s.start_block) : poses_[c.start];
    const Pose2D end = s.end_block >= 0 ? PoseAt(x, s.end_block) : poses_[c.end];
    sum += ConstraintCost(c, start, end);
  }
  *cost = sum;
  return std::isfinite(sum);
}

bool SparsePoseAdjustment2D::Linearize(const Eigen::VectorXd& x, double* cost) {
  const int n = 3 * num_blocks_;
  double* values = hessian_.valuePtr();
  std::fill(values, values + hessian_.nonZeros(), 0.0);
  gradient_.head(n).setZero();
  const int* outer = hessian_.outerIndexPtr();
  double sum = 0.0;
  RowMatrix3d js;
  RowMatrix3d je;
  // Adds w * a^T b to the diagonal block of `block` (upper part only).
  const auto add_diagonal = [&](int block, const RowMatrix3d& a, double w) {
    const Eigen::Matrix3d m = w * (a.transpose() * a);
    for (int c = 0; c < 3; ++c) {
      double* column = values + diagonal_slot_[3 * block + c];
      for (int r = 0; r <= c; ++r) column[r] += m(r, c);
    }
  };
  for (size_t i = 0; i < active_.size(); ++i) {
    const Constraint2D& c = constraints_[active_[i]];
    const ConstraintSlots& s = slots_[i];
    const Pose2D start = s.start_block >= 0 ? PoseAt(x, s.start_block) : poses_[c.start];
    const Pose2D end = s.end_block >= 0 ? PoseAt(x, s.end_block) : poses_[c.end];
    double r[3];
    Residual(c, start, end, r, &js, &je);
    const double sq = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    double w = 1.0;
    if (c.use_huber) {
      double rho;
      Robust(sq, &rho, &w);
      sum += 0.5 * rho;
    } else {
      sum += 0.5 * sq;
    }
    const Eigen::Map<const Eigen::Vector3d> rv(r);
    if (s.start_block >= 0) {
      gradient_.segment<3>(3 * s.start_block) += w * (js.transpose() * rv);
      add_diagonal(s.start_block, js, w);
    }
    if (s.end_block >= 0) {
      gradient_.segment<3>(3 * s.end_block) += w * (je.transpose() * rv);
      add_diagonal(s.end_block, je, w);
    }
    if (s.offdiagonal >= 0) {
      // Block (row, col) of the upper triangle: J_row^T J_col.
      const bool start_is_row = s.start_block < s.end_block;
      const Eigen::Matrix3d m = start_is_row ? Eigen::Matrix3d(w * (js.transpose() * je))
                                             : Eigen::Matrix3d(w * (je.transpose() * js));
      const int col = std::max(s.start_block, s.end_block);
      for (int cc = 0; cc < 3; ++cc) {
        double* column = values + (outer[3 * col + cc] - outer[3 * col]) + s.offdiagonal;
        column[0] += m(0, cc);
        column[1] += m(1, cc);
        column[2] += m(2, cc);
      }
    }
  }
  *cost = sum;
  return std::isfinite(sum) && gradient_.head(n).allFinite();
}

double SparsePoseAdjustment2D::FixedCost(std::span<const Pose2D> poses) const {
  double sum = 0.0;
  for (int k : fixed_only_) {
    const Constraint2D& c = constraints_[k];
    sum += ConstraintCost(c, poses[c.start], poses[c.end]);
  }
  return sum;
}

SpaStatus SparsePoseAdjustment2D::Solve(std::span<Pose2D> poses, std::span<const uint8_t> fixed,
                                        std::span<const Constraint2D> constraints,
                                        const SpaOptions& options, SpaSummary* summary) {
  const auto t0 = std::chrono::steady_clock::now();
  SpaSummary local;
  SpaSummary& out = summary != nullptr ? *summary : local;
  out = SpaSummary();
  const auto finish = [&](SpaStatus status) {
    out.status = status;
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return status;
  };
  if (poses.size() > static_cast<size_t>(max_num_poses_) ||
      constraints.size() > static_cast<size_t>(max_num_constraints_)) {
    return finish(SpaStatus::kCapacityExceeded);
  }
  if (!IsValidSpaProblem2D(poses, fixed, constraints, options)) {
    return finish(SpaStatus::kInvalidProblem);
  }

  robust_kernel_ = options.robust_kernel;
  huber_scale_ = options.huber_scale;
  dcs_phi_ = options.dcs_phi;
  constraints_ = constraints;
  poses_ = poses;
  if (SamePattern(fixed, constraints)) {
    out.reused_symbolic = true;
  } else {
    Analyze(fixed, constraints);
  }
  const double fixed_cost = FixedCost(poses);
  const int nb = num_blocks_;
  const int n = 3 * nb;
  if (nb == 0) {
    // Ceres: "No non-constant parameter blocks found", CONVERGENCE without iterations.
    out.initial_cost = out.final_cost = fixed_cost;
    CountRobust(poses, &out);
    return finish(std::isfinite(fixed_cost) ? SpaStatus::kConverged : SpaStatus::kInvalidProblem);
  }

  auto x = x_.head(n);
  auto candidate_x = candidate_x_.head(n);
  for (int b = 0; b < nb; ++b) {
    const Pose2D& p = poses[pose_of_block_[b]];
    x.segment<3>(3 * b) << p.x, p.y, p.theta;
  }

  // Iteration 0.
  double cost = 0.0;
  if (!Linearize(x_, &cost)) return finish(SpaStatus::kInvalidProblem);
  out.initial_cost = fixed_cost + cost;
  out.final_cost = out.initial_cost;
  double* values = hessian_.valuePtr();
  const int* outer = hessian_.outerIndexPtr();
  const int* inner = hessian_.innerIndexPtr();
  const int nnz = static_cast<int>(hessian_.nonZeros());
  auto scale = scale_.head(n);
  for (int j = 0; j < n; ++j) scale[j] = 1.0 / (1.0 + std::sqrt(values[scalar_diagonal_[j]]));
  double gradient_max_norm = 0.0;
  const auto scale_current = [&]() {
    for (int j = 0; j < n; ++j) {
      const double sj = scale[j];
      for (int k = outer[j]; k < outer[j + 1]; ++k) values[k] *= scale[inner[k]] * sj;
    }
    scaled_gradient_.head(n) = scale.cwiseProduct(gradient_.head(n));
    gradient_max_norm = (x - (x - gradient_.head(n))).cwiseAbs().maxCoeff();
  };
  scale_current();

  double radius = kInitialTrustRegionRadius;
  double inverse_radius = 1.0 / radius;
  double decrease_factor = 2.0;
  bool reuse_diagonal = false;
  int num_consecutive_invalid_steps = 0;
  double x_norm = -1.0;
  auto diagonal = diagonal_.head(n);
  auto step = step_.head(n);
  auto delta = delta_.head(n);
  auto product = product_.head(n);
  const auto scaled_gradient = scaled_gradient_.head(n);

  const auto done = [&](SpaStatus status) {
    for (int b = 0; b < nb; ++b) {
      poses[pose_of_block_[b]] = PoseAt(x_, b);
    }
    out.final_cost = fixed_cost + cost;
    CountRobust(poses, &out);
    return finish(status);
  };

  int iteration = 0;
  for (;;) {
    ++out.iterations;
    if (iteration >= options.max_num_iterations) return done(SpaStatus::kMaxIterations);
    if (gradient_max_norm <= options.gradient_tolerance) return done(SpaStatus::kConverged);
    if (radius <= kMinTrustRegionRadius) return done(SpaStatus::kConverged);
    ++iteration;

    if (!reuse_diagonal) {
      for (int j = 0; j < n; ++j) {
        diagonal[j] = std::clamp(values[scalar_diagonal_[j]], kMinLmDiagonal, kMaxLmDiagonal);
      }
    }
    reuse_diagonal = true;
    std::memcpy(augmented_.valuePtr(), values, sizeof(double) * nnz);
    double* augmented = augmented_.valuePtr();
    for (int j = 0; j < n; ++j) augmented[scalar_diagonal_[j]] += diagonal[j] * inverse_radius;
    factor_.factorize(augmented_);
    bool solved = factor_.info() == Eigen::Success && factor_.vectorD().minCoeff() > 0.0;
    if (solved) {
      step = -factor_.solve(scaled_gradient);
      solved = step.allFinite();
    }
    double model_cost_change = 0.0;
    if (solved) {
      product.noalias() = hessian_.selfadjointView<Eigen::Upper>() * step;
      model_cost_change = -(step.dot(scaled_gradient) + 0.5 * step.dot(product));
    }
    if (!solved || !(model_cost_change > 0.0)) {
      if (++num_consecutive_invalid_steps >= kMaxNumConsecutiveInvalidSteps) {
        return done(SpaStatus::kLinearSolveFailed);
      }
      radius /= decrease_factor;
      inverse_radius *= decrease_factor;
      decrease_factor *= 2.0;
      continue;
    }
    num_consecutive_invalid_steps = 0;

    delta = step.cwiseProduct(scale);
    candidate_x = x + delta;
    double candidate_cost = std::numeric_limits<double>::max();
    double evaluated = 0.0;
    if (EvaluateCost(candidate_x_, &evaluated)) candidate_cost = evaluated;

    const double step_norm = (x - candidate_x).norm();
    if (step_norm <= options.parameter_tolerance * (x_norm + options.parameter_tolerance)) {
      return done(SpaStatus::kConverged);
    }
    if (std::abs(cost - candidate_cost) <= options.function_tolerance * cost) {
      return done(SpaStatus::kConverged);
    }
    const double rho = candidate_cost >= std::numeric_limits<double>::max()
                           ? std::numeric_limits<double>::lowest()
                           : (cost - candidate_cost) / model_cost_change;
    if (rho > kMinRelativeDecrease) {
      x = candidate_x;
      x_norm = x.norm();
      double linearized_cost = 0.0;
      if (!Linearize(x_, &linearized_cost)) return done(SpaStatus::kLinearSolveFailed);
      cost = candidate_cost;
      scale_current();
      const double t = 2.0 * rho - 1.0;
      const double factor = std::max(1.0 / 3.0, 1.0 - t * t * t);
      const double grown = radius / factor;
      if (grown < kMaxTrustRegionRadius) {
        radius = grown;
        inverse_radius *= factor;
      } else {
        radius = kMaxTrustRegionRadius;
        inverse_radius = 1.0 / radius;
      }
      decrease_factor = 2.0;
      reuse_diagonal = false;
    } else {
      radius /= decrease_factor;
      inverse_radius *= decrease_factor;
      decrease_factor *= 2.0;
    }
  }
}

}  // namespace solvers::pose_graph
