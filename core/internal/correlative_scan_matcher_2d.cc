#include "core/internal/correlative_scan_matcher_2d.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "core/check.h"

namespace core::internal {

SearchParameters2D::SearchParameters2D(double linear_search_window, double angular_search_window,
                                       std::span<const Eigen::Vector2f> point_cloud,
                                       double resolution)
    : resolution(resolution) {
  // (Beyond this, 3 res would not fit a float.)
  if (!(resolution > 0.0 && resolution <= 1e30)) {
    within_limits = false;
    return;
  }
  // As in Cartographer: r_max is a float, at least 3 res so that the acos is defined.
  float max_scan_range = static_cast<float>(3.f * resolution);
  for (const Eigen::Vector2f& point : point_cloud) {
    const float range = point.norm();
    max_scan_range = std::max(range, max_scan_range);
  }
  constexpr double kSafetyMargin = 1. - 1e-3;
  const float max_scan_range_squared = max_scan_range * max_scan_range;  // float, as Pow2
  angular_perturbation_step_size =
      kSafetyMargin * std::acos(1. - resolution * resolution / (2. * max_scan_range_squared));
  const double num_angular = std::ceil(angular_search_window / angular_perturbation_step_size);
  const double num_linear = std::ceil(linear_search_window / resolution);
  // NaN fails both tests, and so does a zero step (infinite or NaN quotient).
  if (!(num_angular >= 0.0 && num_angular <= kMaxNumAngularPerturbations) ||
      !(num_linear >= 0.0 && num_linear <= kMaxNumLinearPerturbations)) {
    within_limits = false;
    return;
  }
  num_angular_perturbations = static_cast<int>(num_angular);
  num_scans = 2 * num_angular_perturbations + 1;
  const int n = static_cast<int>(num_linear);
  linear_bounds = LinearBounds2D{-n, n, -n, n};
}

SearchParameters2D::SearchParameters2D(int num_linear_perturbations, int num_angular_perturbations,
                                       double angular_perturbation_step_size, double resolution)
    : num_angular_perturbations(num_angular_perturbations),
      angular_perturbation_step_size(angular_perturbation_step_size),
      resolution(resolution),
      num_scans(2 * num_angular_perturbations + 1),
      linear_bounds{-num_linear_perturbations, num_linear_perturbations, -num_linear_perturbations,
                    num_linear_perturbations} {
  LIMO_CHECK(num_linear_perturbations >= 0 &&
             num_linear_perturbations <= kMaxNumLinearPerturbations);
  LIMO_CHECK(num_angular_perturbations >= 0 &&
             num_angular_perturbations <= kMaxNumAngularPerturbations);
}

LinearBounds2D ShrinkToFit(const LinearBounds2D& bounds, std::span<const Eigen::Array2i> scan,
                           const CellLimits2D& cell_limits) {
  Eigen::Array2i min_bound = Eigen::Array2i::Zero();
  Eigen::Array2i max_bound = Eigen::Array2i::Zero();
  const Eigen::Array2i last(cell_limits.num_x_cells - 1, cell_limits.num_y_cells - 1);
  for (const Eigen::Array2i& xy_index : scan) {
    min_bound = min_bound.min(-xy_index);
    max_bound = max_bound.max(last - xy_index);
  }
  return LinearBounds2D{
      std::max(bounds.min_x, min_bound.x()), std::min(bounds.max_x, max_bound.x()),
      std::max(bounds.min_y, min_bound.y()), std::min(bounds.max_y, max_bound.y())};
}

namespace {

// std::lround for |value| < 2^30 (as MapLimits2D::GetCellIndex), kFarIndex otherwise. The
// truncation is exact and so is value - truncated (the fraction's bits are value's own), so
// comparing the fraction with +-0.5 rounds halves away from zero exactly as lround does.
inline int RoundCellIndex(double value) {
  if (!(value > -1073741824.0 && value < 1073741824.0)) return MapLimits2D::kFarIndex;
  const int truncated = static_cast<int>(value);
  const double fraction = value - static_cast<double>(truncated);
  return truncated + (fraction >= 0.5 ? 1 : 0) - (fraction <= -0.5 ? 1 : 0);
}

// GetCellIndex's lround(distance / resolution - 0.5) without the division where that is
// safe. Cartographer's result is floor(q) for q = distance / resolution unless q is an
// integer (a point on a cell border) or tiny (where q - 0.5 rounds). The product with the
// reciprocal differs from the quotient by a few ulp (below 2e-7 for |q| < 2^29), so when it
// lies more than kMargin from every integer its floor is the answer; otherwise (rarely) the
// division decides.
inline int CellIndexFromDistance(double distance, double resolution, double inverse_resolution) {
  constexpr double kMargin = 1e-5;
  const double q = distance * inverse_resolution;
  if (q > -536870912.0 && q < 536870912.0) [[likely]] {
    const int truncated = static_cast<int>(q);
    const int floor = truncated - (q < static_cast<double>(truncated) ? 1 : 0);
    const double fraction = q - static_cast<double>(floor);
    if (fraction > kMargin && fraction < 1.0 - kMargin) [[likely]] {
      return floor;
    }
  }
  return RoundCellIndex(distance / resolution - 0.5);
}

using Float4 = float __attribute__((vector_size(16)));
using Float8 = float __attribute__((vector_size(32)));

#if defined(__x86_64__)

// DiscretizeRotatedScan four points at a time: the same float and double operations per lane
// (a lane never sees FMA: the target has none). A group with any lane near a cell border,
// tiny or far falls back to the scalar code.
__attribute__((target("avx2"))) void DiscretizeAvx2(double max_x, double max_y, double resolution,
                                                    double inverse_resolution,
                                                    std::span<const Eigen::Vector2f> points,
                                                    const ZRotation& rotation,
                                                    const Eigen::Vector2f& translation,
                                                    std::span<Eigen::Array2i> cells) {
  constexpr double kMargin = 1e-5;
  constexpr double kLimit = 536870912.0;
  const __m128 w4 = _mm_set1_ps(rotation.w);
  const __m128 z4 = _mm_set1_ps(rotation.z);
  const __m128 tx4 = _mm_set1_ps(translation.x());
  const __m128 ty4 = _mm_set1_ps(translation.y());
  const __m128 sign = _mm_set1_ps(-0.f);
  const __m256d max_x4 = _mm256_set1_pd(max_x);
  const __m256d max_y4 = _mm256_set1_pd(max_y);
  const __m256d inverse4 = _mm256_set1_pd(inverse_resolution);
  const __m256d low_limit = _mm256_set1_pd(-kLimit);
  const __m256d high_limit = _mm256_set1_pd(kLimit);
  const __m256d low_margin = _mm256_set1_pd(kMargin);
  const __m256d high_margin = _mm256_set1_pd(1.0 - kMargin);
  std::size_t k = 0;
  for (; k + 4 <= points.size(); k += 4) {
    const float* xy = points[k].data();
    const __m128 first = _mm_loadu_ps(xy);
    const __m128 second = _mm_loadu_ps(xy + 4);
    const __m128 x = _mm_shuffle_ps(first, second, _MM_SHUFFLE(2, 0, 2, 0));
    const __m128 y = _mm_shuffle_ps(first, second, _MM_SHUFFLE(3, 1, 3, 1));
    // RotatePointZ: doubling by addition and negation by the sign bit are exact, as are
    // 2.f * t and -t.
    const __m128 zy = _mm_mul_ps(z4, y);
    const __m128 zx = _mm_mul_ps(z4, x);
    const __m128 uv_x = _mm_xor_ps(sign, _mm_add_ps(zy, zy));
    const __m128 uv_y = _mm_add_ps(zx, zx);
    const __m128 px =
        _mm_add_ps(_mm_sub_ps(_mm_add_ps(x, _mm_mul_ps(w4, uv_x)), _mm_mul_ps(z4, uv_y)), tx4);
    const __m128 py =
        _mm_add_ps(_mm_add_ps(_mm_add_ps(y, _mm_mul_ps(w4, uv_y)), _mm_mul_ps(z4, uv_x)), ty4);
    const __m256d qi = _mm256_mul_pd(_mm256_sub_pd(max_y4, _mm256_cvtps_pd(py)), inverse4);
    const __m256d qj = _mm256_mul_pd(_mm256_sub_pd(max_x4, _mm256_cvtps_pd(px)), inverse4);
    const __m256d fi = _mm256_round_pd(qi, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC);
    const __m256d fj = _mm256_round_pd(qj, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC);
    const __m256d ri = _mm256_sub_pd(qi, fi);
    const __m256d rj = _mm256_sub_pd(qj, fj);
    __m256d exact = _mm256_and_pd(_mm256_cmp_pd(qi, low_limit, _CMP_GT_OQ),
                                  _mm256_cmp_pd(qi, high_limit, _CMP_LT_OQ));
    exact = _mm256_and_pd(exact, _mm256_cmp_pd(qj, low_limit, _CMP_GT_OQ));
    exact = _mm256_and_pd(exact, _mm256_cmp_pd(qj, high_limit, _CMP_LT_OQ));
    exact = _mm256_and_pd(exact, _mm256_cmp_pd(ri, low_margin, _CMP_GT_OQ));
    exact = _mm256_and_pd(exact, _mm256_cmp_pd(ri, high_margin, _CMP_LT_OQ));
    exact = _mm256_and_pd(exact, _mm256_cmp_pd(rj, low_margin, _CMP_GT_OQ));
    exact = _mm256_and_pd(exact, _mm256_cmp_pd(rj, high_margin, _CMP_LT_OQ));
    if (_mm256_movemask_pd(exact) == 0xF) [[likely]] {
      const __m128i ii = _mm256_cvttpd_epi32(fi);  // integers already: exact
      const __m128i ij = _mm256_cvttpd_epi32(fj);
      int* out = cells[k].data();
      _mm_storeu_si128(reinterpret_cast<__m128i*>(out), _mm_unpacklo_epi32(ii, ij));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(out + 4), _mm_unpackhi_epi32(ii, ij));
      continue;
    }
    for (std::size_t m = k; m < k + 4; ++m) {
      const Eigen::Vector2f point = RotatePointZ(rotation, points[m]) + translation;
      cells[m] =
          Eigen::Array2i(CellIndexFromDistance(max_y - point.y(), resolution, inverse_resolution),
                         CellIndexFromDistance(max_x - point.x(), resolution, inverse_resolution));
    }
  }
  for (; k < points.size(); ++k) {
    const Eigen::Vector2f point = RotatePointZ(rotation, points[k]) + translation;
    cells[k] =
        Eigen::Array2i(CellIndexFromDistance(max_y - point.y(), resolution, inverse_resolution),
                       CellIndexFromDistance(max_x - point.x(), resolution, inverse_resolution));
  }
}
#endif

}  // namespace

void DiscretizeRotatedScan(SimdLevel level, const MapLimits2D& limits,
                           std::span<const Eigen::Vector2f> points, const ZRotation& rotation,
                           const Eigen::Vector2f& translation, std::span<Eigen::Array2i> cells) {
  LIMO_CHECK(cells.size() >= points.size());
  LIMO_CHECK(SimdLevelAvailable(level));
  const double max_x = limits.max().x();
  const double max_y = limits.max().y();
  const double resolution = limits.resolution();
  const double inverse_resolution = 1.0 / resolution;
#if defined(__x86_64__)
  if (level == SimdLevel::kAvx2) {
    return DiscretizeAvx2(max_x, max_y, resolution, inverse_resolution, points, rotation,
                          translation, cells);
  }
#endif
  for (std::size_t k = 0; k < points.size(); ++k) {
    // Cartographer applies Affine2f(translation), whose linear part is the identity: the
    // result is exactly the float sum.
    const Eigen::Vector2f point = RotatePointZ(rotation, points[k]) + translation;
    cells[k] =
        Eigen::Array2i(CellIndexFromDistance(max_y - point.y(), resolution, inverse_resolution),
                       CellIndexFromDistance(max_x - point.x(), resolution, inverse_resolution));
  }
}

namespace {

// The kernel body for a vector type of 4 or 8 floats. Every lane does exactly the scalar
// float operations (1 - cost, then the add), so vector width cannot change a result.
// Adds the probabilities of the block at cell (i0, j0), which lies inside the grid, to acc.
template <typename Vector, int kRows>
[[gnu::always_inline]] inline void AddInside(
    const float* cost, int nx, int i0, int j0,
    Vector (&acc)[kRows][kBlockLanes / (sizeof(Vector) / sizeof(float))]) {
  constexpr int kWidth = static_cast<int>(sizeof(Vector) / sizeof(float));
  constexpr int kVectors = kBlockLanes / kWidth;
  const Vector one = Vector{} + 1.f;
  const float* const block_cost = cost + static_cast<std::ptrdiff_t>(j0) * nx + i0;
#pragma GCC unroll 8
  for (int row = 0; row < kRows; ++row) {
#pragma GCC unroll 2
    for (int v = 0; v < kVectors; ++v) {
      Vector c;
      std::memcpy(&c, block_cost + static_cast<std::ptrdiff_t>(row) * nx + v * kWidth, sizeof(c));
      acc[row][v] += one - c;
    }
  }
}

template <typename Vector, int kRows>
[[gnu::always_inline]] inline void AccumulateBlockBody(const solvers::GridView2D& grid,
                                                       std::span<const Eigen::Array2i> cells,
                                                       int x_first, int y_first, BlockSums& sums) {
  constexpr int kWidth = static_cast<int>(sizeof(Vector) / sizeof(float));
  constexpr int kVectors = kBlockLanes / kWidth;
  static_assert(kVectors * kWidth == kBlockLanes);
  // The accumulators are only indexed by constants (fully unrolled loops), so that they
  // live in registers.
  Vector acc[kRows][kVectors] = {};
  const float* const cost = grid.correspondence_cost;
  const int nx = grid.num_x_cells;
  const int ny = grid.num_y_cells;
  // Bounds once per block where possible: when the whole scan's window lies in the grid, no
  // point needs a test.
  Eigen::Array2i low = Eigen::Array2i::Constant(std::numeric_limits<int>::max());
  Eigen::Array2i high = Eigen::Array2i::Constant(std::numeric_limits<int>::min());
  for (const Eigen::Array2i& cell : cells) {
    low = low.min(cell);
    high = high.max(cell);
  }
  if (!cells.empty() && low.x() + x_first >= 0 && high.x() + x_first <= nx - kBlockLanes &&
      low.y() + y_first >= 0 && high.y() + y_first <= ny - kRows) {
    for (const Eigen::Array2i& cell : cells) {
      AddInside<Vector, kRows>(cost, nx, cell.x() + x_first, cell.y() + y_first, acc);
    }
    for (int row = 0; row < kRows; ++row) std::memcpy(sums[row], acc[row], sizeof(acc[row]));
    return;
  }
  for (const Eigen::Array2i& cell : cells) {
    const int i0 = cell.x() + x_first;
    const int j0 = cell.y() + y_first;
    if (i0 >= 0 && i0 <= nx - kBlockLanes && j0 >= 0 && j0 <= ny - kRows) [[likely]] {
      AddInside<Vector, kRows>(cost, nx, i0, j0, acc);
    } else {
      // Near or beyond the border: each cell checked, 0.1 outside (GetProbability).
      float probability[kRows][kBlockLanes];
      for (int row = 0; row < kRows; ++row) {
        const int j = j0 + row;
        for (int lane = 0; lane < kBlockLanes; ++lane) {
          const int i = i0 + lane;
          probability[row][lane] = i >= 0 && i < nx && j >= 0 && j < ny
                                       ? 1.f - cost[static_cast<std::ptrdiff_t>(j) * nx + i]
                                       : kMinProbability;
        }
      }
#pragma GCC unroll 8
      for (int row = 0; row < kRows; ++row) {
#pragma GCC unroll 2
        for (int v = 0; v < kVectors; ++v) {
          Vector p;
          std::memcpy(&p, probability[row] + v * kWidth, sizeof(p));
          acc[row][v] += p;
        }
      }
    }
  }
  for (int row = 0; row < kRows; ++row) std::memcpy(sums[row], acc[row], sizeof(acc[row]));
}

template <int kRows>
void AccumulatePortable(const solvers::GridView2D& grid, std::span<const Eigen::Array2i> cells,
                        int x_first, int y_first, BlockSums& sums) {
  AccumulateBlockBody<Float4, kRows>(grid, cells, x_first, y_first, sums);
}

#if defined(__x86_64__)
template <int kRows>
__attribute__((target("avx2"))) void AccumulateAvx2(const solvers::GridView2D& grid,
                                                    std::span<const Eigen::Array2i> cells,
                                                    int x_first, int y_first, BlockSums& sums) {
  AccumulateBlockBody<Float8, kRows>(grid, cells, x_first, y_first, sums);
}
#endif

using AccumulateFunction = void (*)(const solvers::GridView2D&, std::span<const Eigen::Array2i>,
                                    int, int, BlockSums&);

constexpr AccumulateFunction kPortableKernels[kMaxBlockRows] = {
    AccumulatePortable<1>, AccumulatePortable<2>, AccumulatePortable<3>, AccumulatePortable<4>,
    AccumulatePortable<5>, AccumulatePortable<6>, AccumulatePortable<7>, AccumulatePortable<8>};
#if defined(__x86_64__)
constexpr AccumulateFunction kAvx2Kernels[kMaxBlockRows] = {
    AccumulateAvx2<1>, AccumulateAvx2<2>, AccumulateAvx2<3>, AccumulateAvx2<4>,
    AccumulateAvx2<5>, AccumulateAvx2<6>, AccumulateAvx2<7>, AccumulateAvx2<8>};
#endif

}  // namespace

bool SimdLevelAvailable(SimdLevel level) {
  if (level == SimdLevel::kPortable) return true;
#if defined(__x86_64__)
  static const bool has_avx2 = __builtin_cpu_supports("avx2");
  return has_avx2;
#else
  return false;
#endif
}

SimdLevel BestSimdLevel() {
  return SimdLevelAvailable(SimdLevel::kAvx2) ? SimdLevel::kAvx2 : SimdLevel::kPortable;
}

void AccumulateBlock(SimdLevel level, const solvers::GridView2D& grid,
                     std::span<const Eigen::Array2i> cells, int x_first, int y_first, int rows,
                     BlockSums& sums) {
  LIMO_CHECK(rows >= 1 && rows <= kMaxBlockRows);
  LIMO_CHECK(SimdLevelAvailable(level));
#if defined(__x86_64__)
  if (level == SimdLevel::kAvx2) return kAvx2Kernels[rows - 1](grid, cells, x_first, y_first, sums);
#endif
  kPortableKernels[rows - 1](grid, cells, x_first, y_first, sums);
}

std::vector<std::vector<Eigen::Vector2f>> GenerateRotatedScans(
    std::span<const Eigen::Vector2f> point_cloud, const SearchParameters2D& search_parameters) {
  std::vector<std::vector<Eigen::Vector2f>> rotated_scans;
  rotated_scans.reserve(search_parameters.num_scans);
  double delta_theta = -search_parameters.num_angular_perturbations *
                       search_parameters.angular_perturbation_step_size;
  for (int scan_index = 0; scan_index < search_parameters.num_scans;
       ++scan_index, delta_theta += search_parameters.angular_perturbation_step_size) {
    const Eigen::Quaternionf rotation = ScanRotation(static_cast<float>(delta_theta));
    std::vector<Eigen::Vector2f>& scan = rotated_scans.emplace_back();
    scan.reserve(point_cloud.size());
    for (const Eigen::Vector2f& point : point_cloud) scan.push_back(RotatePoint(rotation, point));
  }
  return rotated_scans;
}

std::vector<DiscreteScan2D> DiscretizeScans(const MapLimits2D& limits,
                                            const std::vector<std::vector<Eigen::Vector2f>>& scans,
                                            const Eigen::Vector2f& initial_translation) {
  std::vector<DiscreteScan2D> discrete_scans;
  discrete_scans.reserve(scans.size());
  for (const std::vector<Eigen::Vector2f>& scan : scans) {
    DiscreteScan2D& discrete_scan = discrete_scans.emplace_back();
    discrete_scan.reserve(scan.size());
    for (const Eigen::Vector2f& point : scan) {
      discrete_scan.push_back(limits.GetCellIndex(point + initial_translation));
    }
  }
  return discrete_scans;
}

std::vector<Candidate2D> GenerateExhaustiveSearchCandidates(
    const SearchParameters2D& search_parameters) {
  const LinearBounds2D& bounds = search_parameters.linear_bounds;
  std::vector<Candidate2D> candidates;
  candidates.reserve(static_cast<std::size_t>(search_parameters.num_scans) *
                     (bounds.max_x - bounds.min_x + 1) * (bounds.max_y - bounds.min_y + 1));
  for (int scan_index = 0; scan_index != search_parameters.num_scans; ++scan_index) {
    for (int x = bounds.min_x; x <= bounds.max_x; ++x) {
      for (int y = bounds.min_y; y <= bounds.max_y; ++y) {
        candidates.emplace_back(scan_index, x, y, search_parameters);
      }
    }
  }
  return candidates;
}

float ComputeCandidateScore(const ProbabilityGrid2D& grid, const DiscreteScan2D& discrete_scan,
                            int x_index_offset, int y_index_offset) {
  LIMO_CHECK(!discrete_scan.empty());
  float candidate_score = 0.f;
  for (const Eigen::Array2i& xy_index : discrete_scan) {
    candidate_score += grid.GetProbability(
        Eigen::Array2i(xy_index.x() + x_index_offset, xy_index.y() + y_index_offset));
  }
  candidate_score /= static_cast<float>(discrete_scan.size());
  return candidate_score;
}

void ScoreCandidates(const ProbabilityGrid2D& grid,
                     const std::vector<DiscreteScan2D>& discrete_scans,
                     double translation_delta_cost_weight, double rotation_delta_cost_weight,
                     std::span<Candidate2D> candidates) {
  for (Candidate2D& candidate : candidates) {
    candidate.score = ComputeCandidateScore(grid, discrete_scans[candidate.scan_index],
                                            candidate.x_index_offset, candidate.y_index_offset);
    candidate.score =
        ApplyDeltaCost(candidate.score, candidate.x, candidate.y, candidate.orientation,
                       translation_delta_cost_weight, rotation_delta_cost_weight);
  }
}

}  // namespace core::internal
