#include "core/fast_correlative_scan_matcher_2d.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "core/check.h"

namespace core {
namespace {

// Finite, and small enough for float (the cloud is rotated and translated in float).
bool PoseIsUsable(const solvers::Pose2D& pose) {
  constexpr double kMaxMagnitude = 1e9;
  return std::abs(pose.x) <= kMaxMagnitude && std::abs(pose.y) <= kMaxMagnitude &&
         std::abs(pose.theta) <= kMaxMagnitude;
}

// Linear offsets beyond this many cells are cut (ShrinkToFit cuts them to the grid anyway).
constexpr double kMaxLinearCells = 1 << 24;

// The sliding-window maximum of Cartographer's PrecomputationGrid2D, with a monotonic
// deque (indices of non-ascending values) held in `deque` (room for `n` indices):
// out[k] = max of values[j] for j in [k - w + 1, k] within [0, n), for k in [0, n + w - 1).
// The window is never empty. Allocates: never.
template <typename T>
void SlidingWindowMaximum(std::span<const T> values, int width, std::span<int> deque,
                          std::span<T> out) {
  const int n = static_cast<int>(values.size());
  int head = 0;
  int tail = 0;
  for (int k = 0; k < n + width - 1; ++k) {
    if (k < n) {
      // Cartographer drops the maxima that the new value exceeds, and keeps equal ones.
      while (tail > head && values[static_cast<std::size_t>(k)] >
                                values[static_cast<std::size_t>(deque[tail - 1])]) {
        --tail;
      }
      deque[static_cast<std::size_t>(tail++)] = k;
    }
    // The window start moved by one: at most the oldest index leaves.
    if (deque[static_cast<std::size_t>(head)] < k - width + 1) ++head;
    out[static_cast<std::size_t>(k)] = values[static_cast<std::size_t>(deque[head])];
  }
}

// A candidate as Cartographer's Candidate2D, without the world offsets (computed for the
// winner only). 16 bytes.
struct Candidate {
  int scan_index;
  int x_index_offset;
  int y_index_offset;
  float score;
};

// Cartographer sorts with std::greater<Candidate2D> (score > score): the same comparisons
// give the same order whatever else a candidate carries.
bool GreaterScore(const Candidate& a, const Candidate& b) { return a.score > b.score; }

// Sorts up to 4 children by descending score, equal scores kept in order: what std::sort
// does for fewer than 16 elements (an insertion sort), without its generic code.
inline void SortChildren(std::array<Candidate, 4>& children, int num_children) {
  for (int i = 1; i < num_children; ++i) {
    const Candidate moving = children[static_cast<std::size_t>(i)];
    int j = i;
    for (; j > 0 && GreaterScore(moving, children[static_cast<std::size_t>(j - 1)]); --j) {
      children[static_cast<std::size_t>(j)] = children[static_cast<std::size_t>(j - 1)];
    }
    children[static_cast<std::size_t>(j)] = moving;
  }
}

// One discretised scan's search bounds (after ShrinkToFit) and the box of its cell indices.
struct ScanInfo {
  internal::LinearBounds2D bounds;
  int min_x = 0;
  int max_x = 0;
  int min_y = 0;
  int max_y = 0;
};

// Per-thread working storage of Match, grown on demand and reused.
struct Scratch {
  std::vector<Eigen::Vector2f> rotated;  // the cloud rotated by the initial angle
  std::vector<Eigen::Array2i> cells;     // every rotated scan, discretised, scan after scan
  std::vector<ScanInfo> scans;
  std::vector<Candidate> candidates;  // the lowest-resolution candidates
};

Scratch& ThreadScratch() {
  thread_local Scratch scratch;
  return scratch;
}

template <typename T>
void EnsureSize(std::vector<T>& vector, std::size_t size) {
  if (vector.size() < size) vector.resize(size);
}

// The sum of the grid's values at every cell of a scan shifted by (x_offset, y_offset),
// i.e. Cartographer's sum of GetValue. The grid's zero border makes clamping exact, and
// when the scan's whole box lies in the bordered grid (the usual case) no point is tested.
inline int SumValues(const internal::PrecomputationGrid2D& grid, const ScanInfo& scan,
                     const Eigen::Array2i* cells, int num_points, int x_offset, int y_offset) {
  const uint8_t* const origin = grid.origin();
  const std::ptrdiff_t stride = grid.stride();
  const int low = -grid.width();
  const int high_x = grid.num_x_cells();
  const int high_y = grid.num_y_cells();
  int sum = 0;
  if (scan.min_x + x_offset >= low && scan.max_x + x_offset <= high_x &&
      scan.min_y + y_offset >= low && scan.max_y + y_offset <= high_y) [[likely]] {
    const uint8_t* const base = origin + y_offset * stride + x_offset;
    for (int k = 0; k < num_points; ++k) {
      sum += base[cells[k].y() * stride + cells[k].x()];
    }
    return sum;
  }
  for (int k = 0; k < num_points; ++k) {
    const int x = std::clamp(cells[k].x() + x_offset, low, high_x);
    const int y = std::clamp(cells[k].y() + y_offset, low, high_y);
    sum += origin[y * stride + x];
  }
  return sum;
}

#if defined(__x86_64__)
// SumValues eight points at a time: both cell indices offset and clamped to the bordered
// grid (always: in vector form the clamp costs little), turned into byte offsets and
// gathered four bytes at a time (the grid keeps 3 spare bytes at its end), of which the low
// byte is the cell. The sum is of integers, so its order does not matter: the result is
// SumValues', exactly.
__attribute__((target("avx2"))) int SumValuesAvx2(const internal::PrecomputationGrid2D& grid,
                                                  const Eigen::Array2i* cells, int num_points,
                                                  int x_offset, int y_offset) {
  static_assert(sizeof(Eigen::Array2i) == 2 * sizeof(int));
  const uint8_t* const origin = grid.origin();
  const int stride = grid.stride();
  const int low = -grid.width();
  const int high_x = grid.num_x_cells();
  const int high_y = grid.num_y_cells();
  const __m256i offset = _mm256_setr_epi32(x_offset, y_offset, x_offset, y_offset, x_offset,
                                           y_offset, x_offset, y_offset);
  const __m256i lower = _mm256_set1_epi32(low);
  const __m256i upper =
      _mm256_setr_epi32(high_x, high_y, high_x, high_y, high_x, high_y, high_x, high_y);
  const __m256i scale = _mm256_setr_epi32(1, stride, 1, stride, 1, stride, 1, stride);
  const __m256i byte_mask = _mm256_set1_epi32(0xFF);
  __m256i acc = _mm256_setzero_si256();
  int k = 0;
  for (; k + 8 <= num_points; k += 8) {
    __m256i a = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(cells + k));
    __m256i b = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(cells + k + 4));
    a = _mm256_min_epi32(_mm256_max_epi32(_mm256_add_epi32(a, offset), lower), upper);
    b = _mm256_min_epi32(_mm256_max_epi32(_mm256_add_epi32(b, offset), lower), upper);
    // (x, y) -> x + y stride, for the eight points (in a shuffled order).
    const __m256i index =
        _mm256_hadd_epi32(_mm256_mullo_epi32(a, scale), _mm256_mullo_epi32(b, scale));
    const __m256i values = _mm256_i32gather_epi32(reinterpret_cast<const int*>(origin), index, 1);
    acc = _mm256_add_epi32(acc, _mm256_and_si256(values, byte_mask));
  }
  __m128i sum128 = _mm_add_epi32(_mm256_castsi256_si128(acc), _mm256_extracti128_si256(acc, 1));
  sum128 = _mm_add_epi32(sum128, _mm_shuffle_epi32(sum128, _MM_SHUFFLE(1, 0, 3, 2)));
  sum128 = _mm_add_epi32(sum128, _mm_shuffle_epi32(sum128, _MM_SHUFFLE(2, 3, 0, 1)));
  int sum = _mm_cvtsi128_si32(sum128);
  for (; k < num_points; ++k) {
    const int x = std::clamp(cells[k].x() + x_offset, low, high_x);
    const int y = std::clamp(cells[k].y() + y_offset, low, high_y);
    sum += origin[static_cast<std::ptrdiff_t>(y) * stride + x];
  }
  return sum;
}
#endif

// The state of one search: the grids, the discretised scans and their bounds.
class BranchAndBoundSearch {
 public:
  BranchAndBoundSearch(std::span<const internal::PrecomputationGrid2D> grids,
                       const Eigen::Array2i* cells, const ScanInfo* scans, int num_points,
                       internal::SimdLevel simd)
      : avx2_(simd == internal::SimdLevel::kAvx2),
        grids_(grids),
        cells_(cells),
        scans_(scans),
        num_points_(num_points),
        num_points_float_(static_cast<float>(num_points)) {}

  // Cartographer's ScoreCandidates for one candidate with grid `level`.
  float Score(int level, int scan_index, int x_offset, int y_offset) const {
    const internal::PrecomputationGrid2D& grid = grids_[static_cast<std::size_t>(level)];
    const Eigen::Array2i* const cells =
        cells_ + static_cast<std::ptrdiff_t>(scan_index) * num_points_;
#if defined(__x86_64__)
    const int sum =
        avx2_ ? SumValuesAvx2(grid, cells, num_points_, x_offset, y_offset)
              : SumValues(grid, scans_[scan_index], cells, num_points_, x_offset, y_offset);
#else
    const int sum = SumValues(grid, scans_[scan_index], cells, num_points_, x_offset, y_offset);
#endif
    return internal::PrecomputationGrid2D::ToScore(static_cast<float>(sum) / num_points_float_);
  }

  const ScanInfo& scan(int scan_index) const { return scans_[scan_index]; }

  // Cartographer's BranchAndBound. `candidates` are sorted by descending score and were
  // scored with grid `depth`.
  //
  // One difference in the work, none in the result: Cartographer stops at the first
  // candidate at or below the min_score passed in; this also stops at the first candidate
  // at or below the best score found so far. A child's window lies inside its parent's, so
  // no descendant scores above its ancestor, and a candidate at or below best.score could
  // only give children that do not beat best (ties keep the earlier best).
  Candidate BranchAndBound(std::span<const Candidate> candidates, int depth,
                           float min_score) const {
    if (depth == 0) return candidates.front();
    Candidate best{0, 0, 0, min_score};
    const int half_width = 1 << (depth - 1);
    for (const Candidate& candidate : candidates) {
      if (candidate.score <= best.score) break;  // best.score >= min_score
      const internal::LinearBounds2D& bounds = scans_[candidate.scan_index].bounds;
      std::array<Candidate, 4> children;
      int num_children = 0;
      for (const int x_step : {0, half_width}) {
        const int x = candidate.x_index_offset + x_step;
        if (x > bounds.max_x) break;
        for (const int y_step : {0, half_width}) {
          const int y = candidate.y_index_offset + y_step;
          if (y > bounds.max_y) break;
          children[static_cast<std::size_t>(num_children++)] =
              Candidate{candidate.scan_index, x, y, Score(depth - 1, candidate.scan_index, x, y)};
        }
      }
      SortChildren(children, num_children);
      const Candidate child_best = BranchAndBound(
          std::span<const Candidate>(children.data(), static_cast<std::size_t>(num_children)),
          depth - 1, best.score);
      if (best.score < child_best.score) best = child_best;  // std::max keeps ties
    }
    return best;
  }

 private:
  bool avx2_;
  std::span<const internal::PrecomputationGrid2D> grids_;
  const Eigen::Array2i* cells_;
  const ScanInfo* scans_;
  int num_points_;
  float num_points_float_;
};

}  // namespace

std::string_view ValidateFastCorrelativeScanMatcherOptions2D(
    const FastCorrelativeScanMatcherOptions2D& options) {
  if (!(options.linear_search_window >= 0.0 &&
        options.linear_search_window <= kMaxFastLinearSearchWindow)) {
    return "fast_correlative_scan_matcher.linear_search_window must be in [0, 1e4] metres";
  }
  if (!(options.angular_search_window >= 0.0 && options.angular_search_window <= M_PI)) {
    return "fast_correlative_scan_matcher.angular_search_window must be in [0, pi] radians";
  }
  if (!(options.branch_and_bound_depth >= 1 &&
        options.branch_and_bound_depth <= kMaxBranchAndBoundDepth)) {
    return "fast_correlative_scan_matcher.branch_and_bound_depth must be in [1, 12]";
  }
  return {};
}

namespace internal {

uint8_t PrecomputationGrid2D::ComputeCellValue(float probability) {
  const float value = (probability - kMinScore) * (255.f / (kMaxScore - kMinScore));
  // lround without the library call: for 0 < value < 255.5, floor(value + 0.5) in double
  // (exact for a float) is lround's halves-away-from-zero result; below 0 lround gives 0 or
  // less, and NaN fails the first test, both clamped to 0 as are values above 255.
  if (!(value > 0.f)) return 0;
  if (value >= 255.f) return 255;
  return static_cast<uint8_t>(static_cast<int>(static_cast<double>(value) + 0.5));
}

PrecomputationGrid2D::PrecomputationGrid2D(const ProbabilityGrid2D& grid, int width,
                                           std::vector<uint8_t>* reusable)
    : width_(width),
      num_x_cells_(grid.limits().cell_limits().num_x_cells),
      num_y_cells_(grid.limits().cell_limits().num_y_cells),
      stride_(num_x_cells_ + width + 1) {
  LIMO_CHECK(width >= 1 && width <= (1 << (kMaxBranchAndBoundDepth - 1)));
  LIMO_CHECK(num_x_cells_ >= 1 && num_y_cells_ >= 1);
  const int nx = num_x_cells_;
  const int ny = num_y_cells_;
  const int wide_x = nx + width - 1;
  const int wide_y = ny + width - 1;
  // Three spare bytes at the end for the matcher's four-byte gathers.
  cells_.assign(
      static_cast<std::size_t>(ny + width + 1) * static_cast<std::size_t>(stride_) + kSpareBytes,
      0);

  // The maxima are taken over the cell values (uint8) rather than the probabilities:
  // ComputeCellValue never decreases as the probability grows, so the value of the maximum
  // probability is the maximum of the values, exactly, and bytes are cheaper to slide over.
  const solvers::GridView2D view = grid.view();
  std::vector<uint8_t> own_intermediate;
  std::vector<uint8_t>& intermediate = reusable != nullptr ? *reusable : own_intermediate;
  EnsureSize(intermediate, static_cast<std::size_t>(wide_x) * static_cast<std::size_t>(ny));
  std::vector<int> deque(static_cast<std::size_t>(std::max(nx, ny)));
  std::vector<uint8_t> in(static_cast<std::size_t>(nx));
  std::vector<uint8_t> out(static_cast<std::size_t>(std::max(wide_x, wide_y)));

  // Along x: intermediate(k, y) = max over x in [k - w + 1, k] of the value of 1 - |cost(x, y)|
  // (the probability; 0.1 where unknown), stored column after column (index k ny + y).
  for (int y = 0; y < ny; ++y) {
    const float* const cost = view.correspondence_cost + static_cast<std::ptrdiff_t>(y) * nx;
    for (int x = 0; x < nx; ++x) {
      in[static_cast<std::size_t>(x)] = ComputeCellValue(1.f - std::abs(cost[x]));
    }
    SlidingWindowMaximum<uint8_t>(in, width, deque,
                                  std::span<uint8_t>(out.data(), static_cast<std::size_t>(wide_x)));
    for (int k = 0; k < wide_x; ++k) {
      intermediate[static_cast<std::size_t>(k) * static_cast<std::size_t>(ny) +
                   static_cast<std::size_t>(y)] = out[static_cast<std::size_t>(k)];
    }
  }
  // Along y, one wide column at a time; wide cell (k - w + 1, m - w + 1) lands in row m + 1,
  // column k + 1 (row and column 0 and the last ones are the zero border).
  for (int k = 0; k < wide_x; ++k) {
    SlidingWindowMaximum<uint8_t>(
        std::span<const uint8_t>(intermediate.data() + static_cast<std::ptrdiff_t>(k) * ny,
                                 static_cast<std::size_t>(ny)),
        width, deque, std::span<uint8_t>(out.data(), static_cast<std::size_t>(wide_y)));
    uint8_t* const column = cells_.data() + stride_ + k + 1;
    for (int m = 0; m < wide_y; ++m) {
      column[static_cast<std::ptrdiff_t>(m) * stride_] = out[static_cast<std::size_t>(m)];
    }
  }
}

int SumPrecomputedValues(SimdLevel level, const PrecomputationGrid2D& grid,
                         std::span<const Eigen::Array2i> cells, int x_offset, int y_offset) {
  LIMO_CHECK(SimdLevelAvailable(level));
  const int num_points = static_cast<int>(cells.size());
  if (num_points == 0) return 0;
#if defined(__x86_64__)
  if (level == SimdLevel::kAvx2) {
    return SumValuesAvx2(grid, cells.data(), num_points, x_offset, y_offset);
  }
#endif
  ScanInfo scan;
  Eigen::Array2i low = cells[0];
  Eigen::Array2i high = cells[0];
  for (const Eigen::Array2i& cell : cells) {
    low = low.min(cell);
    high = high.max(cell);
  }
  scan.min_x = low.x();
  scan.max_x = high.x();
  scan.min_y = low.y();
  scan.max_y = high.y();
  return SumValues(grid, scan, cells.data(), num_points, x_offset, y_offset);
}

}  // namespace internal

FastCorrelativeScanMatcher2D::FastCorrelativeScanMatcher2D(
    const ProbabilityGrid2D& grid, const FastCorrelativeScanMatcherOptions2D& options)
    : options_(options), limits_(grid.limits()) {
  LIMO_CHECK(ValidateFastCorrelativeScanMatcherOptions2D(options).empty());
  grids_.reserve(static_cast<std::size_t>(options.branch_and_bound_depth));
  // Widest first, so that the shared working storage is sized once.
  std::vector<uint8_t> intermediate;
  for (int level = options.branch_and_bound_depth - 1; level >= 0; --level) {
    grids_.emplace_back(grid, 1 << level, &intermediate);
  }
  std::reverse(grids_.begin(), grids_.end());
}

std::size_t FastCorrelativeScanMatcher2D::memory_bytes() const {
  std::size_t bytes = 0;
  for (const internal::PrecomputationGrid2D& grid : grids_) bytes += grid.memory_bytes();
  return bytes;
}

bool FastCorrelativeScanMatcher2D::Match(const solvers::Pose2D& initial_pose_estimate,
                                         std::span<const Eigen::Vector2f> point_cloud,
                                         float min_score, float* score,
                                         solvers::Pose2D* pose_estimate) const {
  return MatchWithSearchParameters(options_.linear_search_window, options_.angular_search_window,
                                   initial_pose_estimate, point_cloud, min_score, score,
                                   pose_estimate);
}

bool FastCorrelativeScanMatcher2D::MatchFullSubmap(std::span<const Eigen::Vector2f> point_cloud,
                                                   float min_score, float* score,
                                                   solvers::Pose2D* pose_estimate) const {
  // A window of 1e6 cells each way (all of the grid after ShrinkToFit), 180 degrees each way,
  // around the grid's centre.
  const double resolution = limits_.resolution();
  const CellLimits2D& cells = limits_.cell_limits();
  const solvers::Pose2D centre{limits_.max().x() - 0.5 * resolution * cells.num_y_cells,
                               limits_.max().y() - 0.5 * resolution * cells.num_x_cells, 0.0};
  return MatchWithSearchParameters(1e6 * resolution, M_PI, centre, point_cloud, min_score, score,
                                   pose_estimate);
}

bool FastCorrelativeScanMatcher2D::MatchWithSearchParameters(
    double linear_search_window, double angular_search_window,
    const solvers::Pose2D& initial_pose_estimate, std::span<const Eigen::Vector2f> point_cloud,
    float min_score, float* score, solvers::Pose2D* pose_estimate) const {
  LIMO_CHECK(score != nullptr && pose_estimate != nullptr);
  const std::size_t num_points = point_cloud.size();
  if (num_points == 0 || !std::isfinite(min_score) || !PoseIsUsable(initial_pose_estimate)) {
    return false;
  }
  for (const Eigen::Vector2f& point : point_cloud) {
    if (!point.allFinite()) return false;
  }

  // 1. Search parameters from the cloud as given (Cartographer builds them before rotating);
  // the linear bounds are set here, since ShrinkToFit bounds them by the grid.
  const double resolution = limits_.resolution();
  const internal::SearchParameters2D search(0.0, angular_search_window, point_cloud, resolution);
  const double num_linear = std::ceil(linear_search_window / resolution);
  if (!search.within_limits || !(num_linear >= 0.0)) return false;
  const int linear = static_cast<int>(std::min(num_linear, kMaxLinearCells));
  const std::size_t num_scans = static_cast<std::size_t>(search.num_scans);
  if (num_scans * num_points > kMaxRotatedScanCells) return false;

  Scratch& scratch = ThreadScratch();
  EnsureSize(scratch.rotated, num_points);
  EnsureSize(scratch.cells, num_scans * num_points);
  EnsureSize(scratch.scans, num_scans);

  // 2. The cloud rotated by the initial angle (float), then every rotated scan discretised
  // with the initial translation.
  const Eigen::Quaternionf initial_rotation =
      internal::ScanRotation(static_cast<float>(initial_pose_estimate.theta));
  for (std::size_t k = 0; k < num_points; ++k) {
    scratch.rotated[k] = internal::RotatePoint(initial_rotation, point_cloud[k]);
  }
  const std::span<const Eigen::Vector2f> rotated(scratch.rotated.data(), num_points);
  const Eigen::Vector2f translation(static_cast<float>(initial_pose_estimate.x),
                                    static_cast<float>(initial_pose_estimate.y));
  const internal::SimdLevel simd = internal::BestSimdLevel();
  const CellLimits2D& cell_limits = limits_.cell_limits();
  const int depth = options_.branch_and_bound_depth;
  const int step = 1 << (depth - 1);
  std::size_t num_candidates = 0;
  double delta_theta = -search.num_angular_perturbations * search.angular_perturbation_step_size;
  for (std::size_t scan_index = 0; scan_index < num_scans;
       ++scan_index, delta_theta += search.angular_perturbation_step_size) {
    const std::span<Eigen::Array2i> cells(scratch.cells.data() + scan_index * num_points,
                                          num_points);
    internal::DiscretizeRotatedScan(simd, limits_, rotated,
                                    internal::MakeZRotation(static_cast<float>(delta_theta)),
                                    translation, cells);
    // 3. ShrinkToFit, and the box of the scan's cells for the scoring.
    ScanInfo& info = scratch.scans[scan_index];
    info.bounds = internal::ShrinkToFit(internal::LinearBounds2D{-linear, linear, -linear, linear},
                                        cells, cell_limits);
    info.min_x = info.max_x = cells[0].x();
    info.min_y = info.max_y = cells[0].y();
    for (const Eigen::Array2i& cell : cells) {
      info.min_x = std::min(info.min_x, cell.x());
      info.max_x = std::max(info.max_x, cell.x());
      info.min_y = std::min(info.min_y, cell.y());
      info.max_y = std::max(info.max_y, cell.y());
    }
    const std::size_t num_x =
        static_cast<std::size_t>((info.bounds.max_x - info.bounds.min_x + step) / step);
    const std::size_t num_y =
        static_cast<std::size_t>((info.bounds.max_y - info.bounds.min_y + step) / step);
    num_candidates += num_x * num_y;
    if (num_candidates > kMaxLowestResolutionCandidates) return false;
  }

  // 4. The lowest-resolution candidates (step 2^(depth - 1)), scored with the widest grid and
  // sorted by descending score.
  EnsureSize(scratch.candidates, num_candidates);
  const BranchAndBoundSearch bnb(grids_, scratch.cells.data(), scratch.scans.data(),
                                 static_cast<int>(num_points), simd);
  std::size_t count = 0;
  for (int scan_index = 0; scan_index < search.num_scans; ++scan_index) {
    const internal::LinearBounds2D& bounds = bnb.scan(scan_index).bounds;
    for (int x = bounds.min_x; x <= bounds.max_x; x += step) {
      for (int y = bounds.min_y; y <= bounds.max_y; y += step) {
        scratch.candidates[count++] =
            Candidate{scan_index, x, y, bnb.Score(depth - 1, scan_index, x, y)};
      }
    }
  }
  LIMO_CHECK(count == num_candidates);
  std::sort(scratch.candidates.data(), scratch.candidates.data() + count, GreaterScore);

  // 5. Branch and bound.
  const Candidate best = bnb.BranchAndBound(
      std::span<const Candidate>(scratch.candidates.data(), count), depth - 1, min_score);

  // 6. The pose of the best candidate (note the axis swap in Candidate2D).
  if (!(best.score > min_score)) return false;
  const internal::Candidate2D result(best.scan_index, best.x_index_offset, best.y_index_offset,
                                     search);
  *score = best.score;
  pose_estimate->x = initial_pose_estimate.x + result.x;
  pose_estimate->y = initial_pose_estimate.y + result.y;
  pose_estimate->theta = initial_pose_estimate.theta + result.orientation;
  return true;
}

}  // namespace core
