#ifndef LIMO_SOLVERS_STATIC_LM_LEVENBERG_MARQUARDT_H_
#define LIMO_SOLVERS_STATIC_LM_LEVENBERG_MARQUARDT_H_

// solvers::static_lm::LevenbergMarquardt<Problem>: a static-memory reproduction of the Ceres
// 2.1 trust-region Levenberg-Marquardt loop that Cartographer's CeresScanMatcher2D runs
// (reference cartographer_2d.md section 1.6; Ceres' trust_region_minimizer.cc,
// levenberg_marquardt_strategy.cc, trust_region_step_evaluator.cc): Jacobi column scaling
// fixed at iteration 0, the clamped LM diagonal reused after rejected steps, the radius
// schedule (accept: radius / max(1/3, 1 - (2 rho - 1)^3); reject: divide by 2, 4, 8, ...),
// acceptance at rho > min_relative_decrease, the parameter and function tolerances that end
// the solve without taking the candidate, and optional non-monotonic steps (Conn, Gould and
// Toint, Trust Region Methods, Algorithm 10.1.2). Written in the manner of Ceres'
// tiny_solver.h: a template over the problem with a compile-time parameter count, Options /
// Summary / Status, all working storage in members.
//
// The step: Ceres solves [J_s; D] y = [f; 0] by dense QR. In exact arithmetic that is the
// normal-equation system (J_s^T J_s + D^2) y = J_s^T f, solved here by a 3x3 (N x N) LDL^T,
// so a solve never touches an (num_residuals + N) x N matrix.
//
// Problem must provide:
//   static constexpr int kNumParameters;   // N, compile time
//   static constexpr int kMaxNumResiduals; // the bound on the residual count
//   int NumResiduals() const;
//   bool Evaluate(const Eigen::Matrix<double, N, 1>& x, NormalEquations<N>* out) const;
//     // J^T J, J^T f, 0.5 |f|^2 at x (unscaled); false if anything is not finite.
//
// Units: the problem's. One solver object per thread; Solve() is not reentrant.
// Allocates: never (fixed-size Eigen members; EIGEN_RUNTIME_NO_MALLOC-clean).

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>

#include "solvers/static_lm/normal_equations.h"

namespace solvers::static_lm {

struct LevenbergMarquardtOptions {
  int max_num_iterations = 20;
  double function_tolerance = 1e-6;
  double gradient_tolerance = 1e-10;
  double parameter_tolerance = 1e-8;
  double initial_trust_region_radius = 1e4;
  double max_trust_region_radius = 1e16;
  double min_trust_region_radius = 1e-32;
  double min_relative_decrease = 1e-3;
  double min_lm_diagonal = 1e-6;
  double max_lm_diagonal = 1e32;
  int max_num_consecutive_invalid_steps = 5;
  bool jacobi_scaling = true;
  bool use_nonmonotonic_steps = false;
  int max_consecutive_nonmonotonic_steps = 5;
};

enum class LevenbergMarquardtStatus {
  kNotRun,
  kGradientTolerance,     // CONVERGENCE: max-norm of the gradient below gradient_tolerance
  kFunctionTolerance,     // CONVERGENCE: |cost change| <= function_tolerance * cost
  kParameterTolerance,    // CONVERGENCE: |step| <= parameter_tolerance * (|x| + tol)
  kMinTrustRegionRadius,  // CONVERGENCE: the radius fell below min_trust_region_radius
  kMaxIterations,         // NO_CONVERGENCE: max_num_iterations reached
  kNonFiniteInitialCost,  // FAILURE: the cost or its Jacobian at the start is not finite
  kLinearSolveFailed,     // FAILURE: too many consecutive steps where the LDLT failed
  kInvalidSteps,          // FAILURE: too many consecutive non-finite or non-descent steps
  kTooManyResiduals,      // FAILURE: the problem exceeds kMaxNumResiduals
  kInvalidOptions,        // FAILURE: an option out of range
  kInvalidProblem,        // FAILURE: the problem's data are unusable (set by the caller)
};

enum class TerminationType { kConvergence, kNoConvergence, kFailure };

constexpr TerminationType TerminationOf(LevenbergMarquardtStatus status) {
  switch (status) {
    case LevenbergMarquardtStatus::kGradientTolerance:
    case LevenbergMarquardtStatus::kFunctionTolerance:
    case LevenbergMarquardtStatus::kParameterTolerance:
    case LevenbergMarquardtStatus::kMinTrustRegionRadius:
      return TerminationType::kConvergence;
    case LevenbergMarquardtStatus::kMaxIterations:
      return TerminationType::kNoConvergence;
    default:
      return TerminationType::kFailure;
  }
}

constexpr const char* ToString(LevenbergMarquardtStatus status) {
  switch (status) {
    case LevenbergMarquardtStatus::kNotRun:
      return "not run";
    case LevenbergMarquardtStatus::kGradientTolerance:
      return "gradient tolerance";
    case LevenbergMarquardtStatus::kFunctionTolerance:
      return "function tolerance";
    case LevenbergMarquardtStatus::kParameterTolerance:
      return "parameter tolerance";
    case LevenbergMarquardtStatus::kMinTrustRegionRadius:
      return "minimum trust region radius";
    case LevenbergMarquardtStatus::kMaxIterations:
      return "maximum iterations";
    case LevenbergMarquardtStatus::kNonFiniteInitialCost:
      return "non-finite initial cost";
    case LevenbergMarquardtStatus::kLinearSolveFailed:
      return "linear solve failed";
    case LevenbergMarquardtStatus::kInvalidSteps:
      return "invalid steps";
    case LevenbergMarquardtStatus::kTooManyResiduals:
      return "too many residuals";
    case LevenbergMarquardtStatus::kInvalidOptions:
      return "invalid options";
    case LevenbergMarquardtStatus::kInvalidProblem:
      return "invalid problem";
  }
  return "unknown";
}

struct LevenbergMarquardtSummary {
  LevenbergMarquardtStatus status = LevenbergMarquardtStatus::kNotRun;
  TerminationType termination = TerminationType::kFailure;
  // Ceres' summary.iterations.size(): iteration 0 plus every completed iteration (accepted,
  // rejected or invalid), not the final trial that met the function or parameter tolerance.
  int iterations = 0;
  int num_successful_steps = 0;    // iteration 0 included, as Ceres counts
  int num_unsuccessful_steps = 0;  // rejected and invalid steps
  int num_residual_evaluations = 0;
  double initial_cost = 0.0;  // 0.5 * |f|^2 at the start
  double final_cost = 0.0;    // of the returned (minimum-cost accepted) point
  double gradient_max_norm = 0.0;
  double trust_region_radius = 0.0;

  bool IsSolutionUsable() const { return termination != TerminationType::kFailure; }
};

template <typename Problem>
class LevenbergMarquardt {
 public:
  static constexpr int N = Problem::kNumParameters;
  using Vector = Eigen::Matrix<double, N, 1>;
  using Matrix = Eigen::Matrix<double, N, N>;
  using Options = LevenbergMarquardtOptions;
  using Summary = LevenbergMarquardtSummary;
  using Status = LevenbergMarquardtStatus;

  explicit LevenbergMarquardt(const Options& options = Options()) : options_(options) {}

  const Options& options() const { return options_; }

  // Minimises from *x and writes the minimum-cost accepted point back to *x.
  [[nodiscard]] const Summary& Solve(const Problem& problem, Vector* x) {
    summary_ = Summary();
    if (!OptionsValid()) return Finish(Status::kInvalidOptions);
    if (problem.NumResiduals() > Problem::kMaxNumResiduals) {
      return Finish(Status::kTooManyResiduals);
    }

    // Iteration 0.
    x_ = *x;
    if (!Evaluate(problem, x_, &current_)) return Finish(Status::kNonFiniteInitialCost);
    summary_.initial_cost = current_.cost;
    cost_ = current_.cost;
    x_norm_ = -1.0;  // no accepted step yet: the parameter tolerance cannot fire
    for (int j = 0; j < N; ++j) {
      scale_[j] = options_.jacobi_scaling ? 1.0 / (1.0 + std::sqrt(current_.jtj(j, j))) : 1.0;
    }
    ScaleCurrent();
    radius_ = options_.initial_trust_region_radius;
    inverse_radius_ = 1.0 / radius_;
    decrease_factor_ = 2.0;
    reuse_diagonal_ = false;
    num_consecutive_invalid_steps_ = 0;
    StepEvaluatorReset(cost_);
    minimum_cost_ = cost_;
    *x = x_;
    summary_.final_cost = cost_;

    int iteration = 0;
    bool step_is_successful = true;
    for (;;) {
      // Ceres' FinalizeIterationAndCheckIfMinimizerCanContinue.
      if (step_is_successful) {
        ++summary_.num_successful_steps;
        if (cost_ < minimum_cost_) {
          minimum_cost_ = cost_;
          *x = x_;
        }
      } else {
        ++summary_.num_unsuccessful_steps;
      }
      ++summary_.iterations;
      summary_.trust_region_radius = radius_;
      if (iteration >= options_.max_num_iterations) return Finish(Status::kMaxIterations);
      if (step_is_successful && gradient_max_norm_ <= options_.gradient_tolerance) {
        return Finish(Status::kGradientTolerance);
      }
      if (radius_ <= options_.min_trust_region_radius) {
        return Finish(Status::kMinTrustRegionRadius);
      }

      ++iteration;
      step_is_successful = false;

      // The LM step (levenberg_marquardt_strategy.cc), on the scaled system.
      if (!reuse_diagonal_) {
        for (int j = 0; j < N; ++j) {
          diagonal_[j] =
              std::clamp(scaled_jtj_(j, j), options_.min_lm_diagonal, options_.max_lm_diagonal);
        }
      }
      reuse_diagonal_ = true;
      // Ceres' D = sqrt(diag / radius) enters the normal equations as D^2.
      augmented_ = scaled_jtj_;
      // 1 / radius is kept alongside the radius, so no division waits here.
      augmented_.diagonal() += diagonal_ * inverse_radius_;
      bool solved = CholeskySolve(augmented_, scaled_jtf_, &step_);
      if (solved) {
        step_ = -step_;
        solved = step_.allFinite();
      }
      double model_cost_change = 0.0;
      if (solved) {
        // -(J_s s)^T (f + J_s s / 2) from the normal equations.
        model_cost_change = -(step_.dot(scaled_jtf_) + 0.5 * step_.dot(scaled_jtj_ * step_));
      }
      if (!solved || !(model_cost_change > 0.0)) {
        // Ceres' HandleInvalidStep: the radius shrinks as for a rejected step.
        if (++num_consecutive_invalid_steps_ >= options_.max_num_consecutive_invalid_steps) {
          return Finish(solved ? Status::kInvalidSteps : Status::kLinearSolveFailed);
        }
        RejectStep();
        continue;
      }
      num_consecutive_invalid_steps_ = 0;

      // The ratio's divisor is known before the candidate is evaluated: its reciprocal is
      // taken here, off the chain that waits for the candidate's cost.
      const double inverse_model_cost_change = 1.0 / model_cost_change;
      delta_ = step_.cwiseProduct(scale_);
      candidate_x_ = x_ + delta_;
      double candidate_cost = std::numeric_limits<double>::max();
      if (Evaluate(problem, candidate_x_, &candidate_)) candidate_cost = candidate_.cost;

      const double step_norm = (x_ - candidate_x_).norm();
      if (step_norm <= options_.parameter_tolerance * (x_norm_ + options_.parameter_tolerance)) {
        return Finish(Status::kParameterTolerance);
      }
      if (std::abs(cost_ - candidate_cost) <= options_.function_tolerance * cost_) {
        return Finish(Status::kFunctionTolerance);
      }
      const double rho = StepQuality(candidate_cost, model_cost_change, inverse_model_cost_change);
      if (rho > options_.min_relative_decrease) {
        x_ = candidate_x_;
        x_norm_ = x_.norm();
        cost_ = candidate_cost;
        current_ = candidate_;
        ScaleCurrent();
        step_is_successful = true;
        // Ceres: 1 - pow(2 rho - 1, 3); the cube by multiplication (within an ulp).
        // The new 1 / radius by a multiplication (within an ulp of the reciprocal of the
        // new radius), so the next step does not wait for a second division.
        const double t = 2.0 * rho - 1.0;
        const double factor = std::max(1.0 / 3.0, 1.0 - t * t * t);
        const double grown = radius_ / factor;
        if (grown < options_.max_trust_region_radius) {
          radius_ = grown;
          inverse_radius_ *= factor;
        } else {
          radius_ = options_.max_trust_region_radius;
          inverse_radius_ = 1.0 / radius_;
        }
        decrease_factor_ = 2.0;
        reuse_diagonal_ = false;
        StepEvaluatorAccepted(cost_, model_cost_change);
      } else {
        RejectStep();
      }
    }
  }

  const Summary& summary() const { return summary_; }

  // Solves a * y = b for symmetric positive definite a by an unpivoted L D L^T
  // factorisation (one reciprocal per pivot, no square roots: a short dependency chain).
  // False if a pivot is not positive, i.e. a is not numerically positive definite.
  static bool CholeskySolve(const Matrix& a, const Vector& b, Vector* y) {
    Matrix l = Matrix::Identity();
    Vector diagonal;
    Vector inverse_d;
    for (int j = 0; j < N; ++j) {
      double d = a(j, j);
      for (int k = 0; k < j; ++k) d -= l(j, k) * l(j, k) * diagonal[k];
      if (!(d > 0.0)) return false;
      diagonal[j] = d;
      inverse_d[j] = 1.0 / d;
      for (int i = j + 1; i < N; ++i) {
        double e = a(i, j);
        for (int k = 0; k < j; ++k) e -= l(i, k) * l(j, k) * diagonal[k];
        l(i, j) = e * inverse_d[j];
      }
    }
    Vector z;
    for (int i = 0; i < N; ++i) {
      double e = b[i];
      for (int k = 0; k < i; ++k) e -= l(i, k) * z[k];
      z[i] = e;
    }
    for (int i = N - 1; i >= 0; --i) {
      double e = z[i] * inverse_d[i];
      for (int k = i + 1; k < N; ++k) e -= l(k, i) * (*y)[k];
      (*y)[i] = e;
    }
    return true;
  }

 private:
  bool OptionsValid() const {
    return options_.max_num_iterations >= 0 && options_.function_tolerance >= 0.0 &&
           options_.gradient_tolerance >= 0.0 && options_.parameter_tolerance >= 0.0 &&
           options_.initial_trust_region_radius > 0.0 &&
           options_.max_trust_region_radius >= options_.initial_trust_region_radius &&
           options_.min_trust_region_radius >= 0.0 && options_.min_lm_diagonal > 0.0 &&
           options_.max_lm_diagonal >= options_.min_lm_diagonal &&
           options_.max_num_consecutive_invalid_steps > 0 &&
           options_.max_consecutive_nonmonotonic_steps >= 0;
  }

  bool Evaluate(const Problem& problem, const Vector& x, NormalEquations<N>* out) {
    ++summary_.num_residual_evaluations;
    out->SetZero();
    return problem.Evaluate(x, out) && std::isfinite(out->cost);
  }

  // Scaled J^T J and J^T f at the current point, and the gradient max-norm (Ceres:
  // |x - Plus(x, -g)|_inf with the unscaled gradient).
  void ScaleCurrent() {
    scaled_jtj_ = scale_.asDiagonal() * current_.jtj * scale_.asDiagonal();
    scaled_jtf_ = scale_.cwiseProduct(current_.jtf);
    gradient_max_norm_ = (x_ - (x_ - current_.jtf)).cwiseAbs().maxCoeff();
    summary_.gradient_max_norm = gradient_max_norm_;
  }

  void RejectStep() {
    radius_ /= decrease_factor_;
    inverse_radius_ *= decrease_factor_;  // a power of two: exact
    decrease_factor_ *= 2.0;
  }

  // trust_region_step_evaluator.cc.
  void StepEvaluatorReset(double cost) {
    reference_cost_ = cost;
    current_reference_cost_ = cost;
    candidate_cost_ = cost;
    step_minimum_cost_ = cost;
    accumulated_reference_model_cost_change_ = 0.0;
    accumulated_candidate_model_cost_change_ = 0.0;
    num_consecutive_nonmonotonic_steps_ = 0;
  }

  double StepQuality(double cost, double model_cost_change,
                     double inverse_model_cost_change) const {
    if (cost >= std::numeric_limits<double>::max()) return std::numeric_limits<double>::lowest();
    const double relative_decrease = (current_reference_cost_ - cost) * inverse_model_cost_change;
    // Monotonic: the reference is the current point and its accumulated change is zero, so
    // the historical ratio equals the relative one exactly.
    if (!options_.use_nonmonotonic_steps) return relative_decrease;
    const double historical_relative_decrease =
        (reference_cost_ - cost) / (accumulated_reference_model_cost_change_ + model_cost_change);
    return std::max(relative_decrease, historical_relative_decrease);
  }

  void StepEvaluatorAccepted(double cost, double model_cost_change) {
    const int max_nonmonotonic =
        options_.use_nonmonotonic_steps ? options_.max_consecutive_nonmonotonic_steps : 0;
    current_reference_cost_ = cost;
    accumulated_candidate_model_cost_change_ += model_cost_change;
    accumulated_reference_model_cost_change_ += model_cost_change;
    if (current_reference_cost_ < step_minimum_cost_) {
      step_minimum_cost_ = current_reference_cost_;
      num_consecutive_nonmonotonic_steps_ = 0;
      candidate_cost_ = current_reference_cost_;
      accumulated_candidate_model_cost_change_ = 0.0;
    } else {
      ++num_consecutive_nonmonotonic_steps_;
      if (current_reference_cost_ > candidate_cost_) {
        candidate_cost_ = current_reference_cost_;
        accumulated_candidate_model_cost_change_ = 0.0;
      }
    }
    if (num_consecutive_nonmonotonic_steps_ == max_nonmonotonic) {
      reference_cost_ = candidate_cost_;
      accumulated_reference_model_cost_change_ = accumulated_candidate_model_cost_change_;
    }
  }

  const Summary& Finish(Status status) {
    summary_.status = status;
    summary_.termination = TerminationOf(status);
    summary_.final_cost = summary_.iterations > 0 ? minimum_cost_ : summary_.initial_cost;
    return summary_;
  }

  const Options options_;
  Summary summary_;

  // Working storage, all fixed size.
  NormalEquations<N> current_;
  NormalEquations<N> candidate_;
  Vector x_ = Vector::Zero();
  Vector candidate_x_ = Vector::Zero();
  Vector scale_ = Vector::Ones();
  Vector diagonal_ = Vector::Zero();
  Vector step_ = Vector::Zero();
  Vector delta_ = Vector::Zero();
  Vector scaled_jtf_ = Vector::Zero();
  Matrix scaled_jtj_ = Matrix::Zero();
  Matrix augmented_ = Matrix::Zero();
  double cost_ = 0.0;
  double minimum_cost_ = 0.0;
  double x_norm_ = -1.0;
  double gradient_max_norm_ = 0.0;
  double radius_ = 0.0;
  double inverse_radius_ = 0.0;
  double decrease_factor_ = 2.0;
  bool reuse_diagonal_ = false;
  int num_consecutive_invalid_steps_ = 0;

  // The step evaluator's state (Conn, Gould and Toint, Algorithm 10.1.2).
  double reference_cost_ = 0.0;
  double current_reference_cost_ = 0.0;
  double candidate_cost_ = 0.0;
  double step_minimum_cost_ = 0.0;
  double accumulated_reference_model_cost_change_ = 0.0;
  double accumulated_candidate_model_cost_change_ = 0.0;
  int num_consecutive_nonmonotonic_steps_ = 0;
};

}  // namespace solvers::static_lm

#endif  // LIMO_SOLVERS_STATIC_LM_LEVENBERG_MARQUARDT_H_
