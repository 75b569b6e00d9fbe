#ifndef LIMO_CORE_INTERNAL_CORRELATIVE_SCAN_MATCHER_2D_H_
#define LIMO_CORE_INTERNAL_CORRELATIVE_SCAN_MATCHER_2D_H_

// The helpers of Cartographer's correlative scan matchers (correlative_scan_matcher_2d.{h,cc}
// and the scoring of real_time_correlative_scan_matcher_2d.cc; reference cartographer_2d.md
// sections 4.7 and 6.4): the search parameters, the candidate, rotating and discretising
// scans, generating and scoring the exhaustive candidates.
//
// Two kinds of functions live here:
//   * the per-scan pieces that RealTimeCorrelativeScanMatcher2D runs (SearchParameters2D,
//     MakeZRotation, RotatePointZ, DiscretizeRotatedScan, AccumulateBlock, ApplyDeltaCost),
//     with a portable and an AVX2 path (SimdLevel) of equal results: Allocates: never;
//   * Cartographer's whole-search helpers (GenerateRotatedScans, DiscretizeScans,
//     GenerateExhaustiveSearchCandidates, ScoreCandidates), which store every rotated scan and
//     every candidate as Cartographer does. They are the straightforward reference the
//     matcher is tested against, and are not for the run phase. Allocates: on every call.
//
// Points are in metres (Cartographer's 3D points restricted to the plane; a rotation about Z
// never mixes z into x and y). Any thread; no state.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <span>
#include <vector>

#include "core/map_limits_2d.h"
#include "core/probability_grid_2d.h"

namespace core::internal {

// Cartographer's DiscreteScan2D: the cell index of every point of one scan.
using DiscreteScan2D = std::vector<Eigen::Array2i>;

// Search windows larger than these (in steps) are refused by SearchParameters2D (they would
// take minutes, or overflow index arithmetic): within_limits is then false.
inline constexpr int kMaxNumAngularPerturbations = 1 << 14;
inline constexpr int kMaxNumLinearPerturbations = 256;

// Cartographer's LinearBounds: the inclusive range of index offsets in x and in y.
struct LinearBounds2D {
  int min_x = 0;
  int max_x = 0;
  int min_y = 0;
  int max_y = 0;
};

// Cartographer's SearchParameters. Cartographer keeps one LinearBounds per scan; without
// ShrinkToFit (which the real-time matcher never calls) they are all equal, so one is kept.
struct SearchParameters2D {
  // From the windows (metres, radians), the cloud (already rotated by the initial angle) and
  // the grid resolution: r_max = max(3 res, max |p|) in float, step = (1 - 1e-3)
  // acos(1 - res^2 / (2 r_max^2)), n_theta = ceil(angular / step), n_lin = ceil(linear / res).
  SearchParameters2D(double linear_search_window, double angular_search_window,
                     std::span<const Eigen::Vector2f> point_cloud, double resolution);
  // Cartographer's test constructor.
  SearchParameters2D(int num_linear_perturbations, int num_angular_perturbations,
                     double angular_perturbation_step_size, double resolution);

  int num_angular_perturbations = 0;
  double angular_perturbation_step_size = 0.0;
  double resolution = 0.0;
  int num_scans = 1;             // 2 num_angular_perturbations + 1
  LinearBounds2D linear_bounds;  // the bounds of every scan
  // False when the windows exceed the limits above, or are not finite, or the resolution is
  // not in (0, 1e30]; the counts are then 0.
  bool within_limits = true;
};

// Cartographer's SearchParameters::ShrinkToFit for one scan: `bounds` clamped to
// min >= min(0, -max index) and max <= max(0, (num cells - 1) - min index), per axis, which
// removes offsets that would push every point off the grid on one side. Allocates: never.
LinearBounds2D ShrinkToFit(const LinearBounds2D& bounds, std::span<const Eigen::Array2i> scan,
                           const CellLimits2D& cell_limits);

// Cartographer's Candidate2D: scan `scan_index`, index offsets, and the world offsets they
// stand for (note the axis swap: x = -y_index_offset res, y = -x_index_offset res).
struct Candidate2D {
  Candidate2D(int scan_index, int x_index_offset, int y_index_offset,
              const SearchParameters2D& search_parameters)
      : scan_index(scan_index),
        x_index_offset(x_index_offset),
        y_index_offset(y_index_offset),
        x(-y_index_offset * search_parameters.resolution),
        y(-x_index_offset * search_parameters.resolution),
        orientation((scan_index - search_parameters.num_angular_perturbations) *
                    search_parameters.angular_perturbation_step_size) {}

  int scan_index = 0;
  int x_index_offset = 0;
  int y_index_offset = 0;
  double x = 0.0;            // metres
  double y = 0.0;            // metres
  double orientation = 0.0;  // radians
  float score = 0.f;         // float, as in Cartographer

  bool operator<(const Candidate2D& other) const { return score < other.score; }
  bool operator>(const Candidate2D& other) const { return score > other.score; }
};

// The rotation Cartographer applies for an angle: Rigid3f::Rotation(AngleAxisf(angle, Z)).
inline Eigen::Quaternionf ScanRotation(float angle) {
  return Eigen::Quaternionf(Eigen::AngleAxisf(angle, Eigen::Vector3f::UnitZ()));
}

// A point rotated as Cartographer's TransformPointCloud does (quaternion times 3D point).
inline Eigen::Vector2f RotatePoint(const Eigen::Quaternionf& rotation,
                                   const Eigen::Vector2f& point) {
  return (rotation * Eigen::Vector3f(point.x(), point.y(), 0.f)).head<2>();
}

// Code paths with the same results: vector width never changes a float operation.
enum class SimdLevel {
  kPortable,  // GCC vector extensions, 4 floats (SSE2 on x86-64)
  kAvx2,      // 8 floats; only where the CPU has AVX2
};

// The fastest level this CPU runs.
SimdLevel BestSimdLevel();
bool SimdLevelAvailable(SimdLevel level);

// A rotation about Z as the (w, z) of ScanRotation(angle) (x and y are exactly 0).
struct ZRotation {
  float w = 1.f;
  float z = 0.f;
};

inline ZRotation MakeZRotation(float angle) {
  const Eigen::Quaternionf rotation = ScanRotation(angle);
  return ZRotation{rotation.w(), rotation.z()};
}

// RotatePoint for a ZRotation with Eigen's float operations (uv = q.vec x v, uv += uv,
// v + w uv + q.vec x uv) written out for z = 0: the same result, bit for bit, up to the sign
// of a zero coordinate (which no later step can see).
inline Eigen::Vector2f RotatePointZ(const ZRotation& rotation, const Eigen::Vector2f& point) {
  const float uv_x = -(2.f * (rotation.z * point.y()));
  const float uv_y = 2.f * (rotation.z * point.x());
  return Eigen::Vector2f((point.x() + rotation.w * uv_x) - rotation.z * uv_y,
                         (point.y() + rotation.w * uv_y) + rotation.z * uv_x);
}

// One scan of GenerateRotatedScans followed by DiscretizeScans: each point rotated by
// `rotation` (RotatePointZ), translated by `translation` (float) and given its cell index,
// equal to MapLimits2D::GetCellIndex's (the division by the resolution becomes a product
// with its reciprocal wherever that cannot change the index, i.e. away from cell borders).
// `cells` must have room for every point. Allocates: never.
void DiscretizeRotatedScan(SimdLevel level, const MapLimits2D& limits,
                           std::span<const Eigen::Vector2f> points, const ZRotation& rotation,
                           const Eigen::Vector2f& translation, std::span<Eigen::Array2i> cells);

// Scoring in blocks: kBlockLanes x offsets (contiguous cells of a grid row) by up to
// kMaxBlockRows y offsets (rows), so that the sums stay in registers and a window of any size
// needs fixed storage only.
inline constexpr int kBlockLanes = 8;
inline constexpr int kMaxBlockRows = 8;
using BlockSums = float[kMaxBlockRows][kBlockLanes];

// For every point cell (i, j) of `cells`, in order, adds to sums[row][lane] the probability
// (1 - the mirror's cost; 0.1 outside the grid) of cell (i + x_first + lane, j + y_first +
// row), for row < rows (1..kMaxBlockRows) and every lane. Each sum is thus the float sum that
// ComputeCandidateScore forms for offset (x_first + lane, y_first + row), bit for bit. Lanes
// past the caller's window hold sums of neighbouring cells, to be ignored. Cell indices must
// be within +-2^30, offsets within +-kMaxNumLinearPerturbations. Allocates: never.
void AccumulateBlock(SimdLevel level, const solvers::GridView2D& grid,
                     std::span<const Eigen::Array2i> cells, int x_first, int y_first, int rows,
                     BlockSums& sums);

// Cartographer's delta cost: score (float) times exp(-(hypot(x, y) w_t + |orientation| w_r)^2)
// in double, stored back in float.
inline float ApplyDeltaCost(float score, double x, double y, double orientation,
                            double translation_delta_cost_weight,
                            double rotation_delta_cost_weight) {
  const double cost = std::hypot(x, y) * translation_delta_cost_weight +
                      std::abs(orientation) * rotation_delta_cost_weight;
  return static_cast<float>(score * std::exp(-(cost * cost)));
}

// Cartographer's GenerateRotatedScans: num_scans copies of the cloud, scan k rotated by
// -n_theta step + k step (accumulated in double, applied as a float angle).
std::vector<std::vector<Eigen::Vector2f>> GenerateRotatedScans(
    std::span<const Eigen::Vector2f> point_cloud, const SearchParameters2D& search_parameters);

// Cartographer's DiscretizeScans: every point translated (float) and given its cell index.
std::vector<DiscreteScan2D> DiscretizeScans(const MapLimits2D& limits,
                                            const std::vector<std::vector<Eigen::Vector2f>>& scans,
                                            const Eigen::Vector2f& initial_translation);

// Cartographer's GenerateExhaustiveSearchCandidates: scan, then x offset, then y offset.
std::vector<Candidate2D> GenerateExhaustiveSearchCandidates(
    const SearchParameters2D& search_parameters);

// Cartographer's ComputeCandidateScore for a probability grid: the float mean, summed in
// point order, of GetProbability(cell + offset). The scan must not be empty.
float ComputeCandidateScore(const ProbabilityGrid2D& grid, const DiscreteScan2D& discrete_scan,
                            int x_index_offset, int y_index_offset);

// Cartographer's RealTimeCorrelativeScanMatcher2D::ScoreCandidates (probability grid): each
// candidate's score is ComputeCandidateScore times the delta cost (ApplyDeltaCost).
void ScoreCandidates(const ProbabilityGrid2D& grid,
                     const std::vector<DiscreteScan2D>& discrete_scans,
                     double translation_delta_cost_weight, double rotation_delta_cost_weight,
                     std::span<Candidate2D> candidates);

}  // namespace core::internal

#endif  // LIMO_CORE_INTERNAL_CORRELATIVE_SCAN_MATCHER_2D_H_
