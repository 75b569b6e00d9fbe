#include "core/fast_correlative_scan_matcher_2d.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <random>
#include <thread>
#include <vector>

#include "core/internal/correlative_scan_matcher_2d.h"
#include "core/range_data_inserter_2d.h"

namespace core {
namespace {

using internal::PrecomputationGrid2D;

// A 2D rigid transform as Cartographer's Rigid2d: p -> R(theta) p + t.
struct Rigid2 {
  double x = 0.0;
  double y = 0.0;
  double theta = 0.0;

  Eigen::Vector2f operator*(const Eigen::Vector2f& p) const {
    const double c = std::cos(theta);
    const double s = std::sin(theta);
    return Eigen::Vector2f(static_cast<float>(c * p.x() - s * p.y() + x),
                           static_cast<float>(s * p.x() + c * p.y() + y));
  }
  Rigid2 operator*(const Rigid2& o) const {
    const double c = std::cos(theta);
    const double s = std::sin(theta);
    return Rigid2{c * o.x - s * o.y + x, s * o.x + c * o.y + y, theta + o.theta};
  }
  Rigid2 inverse() const {
    const double c = std::cos(theta);
    const double s = std::sin(theta);
    return Rigid2{-(c * x + s * y), -(-s * x + c * y), -theta};
  }
};

// Cartographer's IsNearly for Rigid2d: the two 3 x 3 affine matrices (float) are
// isApprox with precision eps, i.e. |A - B| <= eps min(|A|, |B|) (Frobenius norms).
void ExpectNearly(const Rigid2& expected, const solvers::Pose2D& actual, double eps) {
  const auto to_eigen = [](double x, double y, double theta) {
    return Eigen::Transform<float, 2, Eigen::Affine>(
        Eigen::Translation2f(static_cast<float>(x), static_cast<float>(y)) *
        Eigen::Rotation2Df(static_cast<float>(theta)));
  };
  EXPECT_TRUE(
      to_eigen(actual.x, actual.y, actual.theta)
          .isApprox(to_eigen(expected.x, expected.y, expected.theta), static_cast<float>(eps)))
      << "expected (" << expected.x << ", " << expected.y << ", " << expected.theta << "), got ("
      << actual.x << ", " << actual.y << ", " << actual.theta << ")";
}

// Inserts `returns` seen from `origin` as hits (0.7) with misses (0.4), as Cartographer's
// tests do.
void Insert(const std::vector<Eigen::Vector2f>& returns, const Eigen::Vector2f& origin,
            ProbabilityGrid2D* grid) {
  RangeDataInserter2D inserter(RangeDataInserter2DOptions{0.7, 0.4, true});
  auto range_data = std::make_unique<RangeData2D>();
  range_data->origin = origin;
  for (const Eigen::Vector2f& point : returns) range_data->returns.push_back(point);
  const RangeDataInsertCounts counts = inserter.Insert(*range_data, grid);
  EXPECT_EQ(counts.hits_inserted, returns.size());
  grid->FinishUpdate();
}

// Section 6.5 PrecomputationGridTest: ToScore(GetValue) is the maximum probability over the
// w x w block (0.1 for unknown or outside cells), for every wide cell; 0 outside the wide
// grid.
void CheckPrecomputationGrid(const ProbabilityGrid2D& grid, int width) {
  const PrecomputationGrid2D precomputation(grid, width);
  const int nx = grid.limits().cell_limits().num_x_cells;
  const int ny = grid.limits().cell_limits().num_y_cells;
  int failures = 0;
  for (int y = -width - 1; y <= ny + 1; ++y) {
    for (int x = -width - 1; x <= nx + 1; ++x) {
      const int value = precomputation.GetValue(Eigen::Array2i(x, y));
      const bool inside_wide = x >= -width + 1 && x < nx && y >= -width + 1 && y < ny;
      if (!inside_wide) {
        if (value != 0) ++failures;
        continue;
      }
      float max_probability = 0.f;
      // Cells outside the grid count as 0.1, which no cell inside is below, and the block
      // always holds a cell inside: the block's part inside the grid decides.
      for (int j = std::max(y, 0); j < std::min(y + width, ny); ++j) {
        for (int i = std::max(x, 0); i < std::min(x + width, nx); ++i) {
          max_probability = std::max(max_probability, grid.GetProbability(Eigen::Array2i(i, j)));
        }
      }
      if (std::abs(PrecomputationGrid2D::ToScore(static_cast<float>(value)) - max_probability) >
          1e-4f) {
        if (++failures < 5) {
          ADD_FAILURE() << "width " << width << " cell (" << x << ", " << y
                        << "): " << PrecomputationGrid2D::ToScore(static_cast<float>(value))
                        << " vs " << max_probability;
        }
      }
    }
  }
  EXPECT_EQ(failures, 0) << "width " << width;
}

TEST(PrecomputationGridTest, CorrectValues) {
  ProbabilityGrid2D grid(MapLimits2D(0.05, Eigen::Vector2d(5.0, 5.0), CellLimits2D{250, 250}));
  std::mt19937 prng(42);
  std::uniform_int_distribution<int> distribution(0, 255);
  for (int y = 50; y < 250; ++y) {
    for (int x = 50; x < 250; ++x) {
      ASSERT_EQ(grid.SetProbability(
                    Eigen::Array2i(x, y),
                    PrecomputationGrid2D::ToScore(static_cast<float>(distribution(prng)))),
                GridWriteStatus::kWritten);
    }
  }
  for (const int width : {1, 2, 3, 8}) CheckPrecomputationGrid(grid, width);
}

TEST(PrecomputationGridTest, TinyProbabilityGrid) {
  ProbabilityGrid2D grid(MapLimits2D(0.05, Eigen::Vector2d(0.1, 0.1), CellLimits2D{4, 4}));
  std::mt19937 prng(42);
  std::uniform_int_distribution<int> distribution(0, 255);
  for (int y = 0; y < 4; ++y) {
    for (int x = 0; x < 4; ++x) {
      ASSERT_EQ(grid.SetProbability(
                    Eigen::Array2i(x, y),
                    PrecomputationGrid2D::ToScore(static_cast<float>(distribution(prng)))),
                GridWriteStatus::kWritten);
    }
  }
  for (const int width : {1, 2, 3, 8, 200}) CheckPrecomputationGrid(grid, width);
}

TEST(PrecomputationGridTest, CellValueRounding) {
  // lround((p - 0.1) 255 / 0.8), clamped: the ends and a half-way value.
  EXPECT_EQ(PrecomputationGrid2D::ComputeCellValue(PrecomputationGrid2D::kMinScore), 0);
  EXPECT_EQ(PrecomputationGrid2D::ComputeCellValue(PrecomputationGrid2D::kMaxScore), 255);
  EXPECT_EQ(PrecomputationGrid2D::ComputeCellValue(0.f), 0);
  EXPECT_EQ(PrecomputationGrid2D::ComputeCellValue(1.f), 255);
  for (int v = 0; v <= 255; ++v) {
    EXPECT_EQ(PrecomputationGrid2D::ComputeCellValue(
                  PrecomputationGrid2D::ToScore(static_cast<float>(v))),
              v);
  }
  // Against std::lround itself, clamped, over the whole float range that matters.
  std::mt19937 prng(11);
  std::uniform_real_distribution<float> probability(0.05f, 0.95f);
  for (int k = 0; k < 100000; ++k) {
    const float p = probability(prng);
    const long expected = std::clamp(
        std::lround((p - PrecomputationGrid2D::kMinScore) *
                    (255.f / (PrecomputationGrid2D::kMaxScore - PrecomputationGrid2D::kMinScore))),
        0L, 255L);
    ASSERT_EQ(PrecomputationGrid2D::ComputeCellValue(p), expected) << p;
  }
  // Exact halves round away from zero: value 0.5 (p = 0.1 + 0.4 / 255 nearly) and so on.
  for (int v = 0; v < 255; ++v) {
    const float half = static_cast<float>(v) + 0.5f;
    const float p =
        PrecomputationGrid2D::kMinScore +
        half / (255.f / (PrecomputationGrid2D::kMaxScore - PrecomputationGrid2D::kMinScore));
    const float value =
        (p - PrecomputationGrid2D::kMinScore) *
        (255.f / (PrecomputationGrid2D::kMaxScore - PrecomputationGrid2D::kMinScore));
    EXPECT_EQ(PrecomputationGrid2D::ComputeCellValue(p), std::clamp(std::lround(value), 0L, 255L));
  }
  EXPECT_NEAR(PrecomputationGrid2D::ToScore(255.f), 0.9f, 1e-6f);
  EXPECT_NEAR(PrecomputationGrid2D::ToScore(0.f), 0.1f, 1e-6f);
}

// The scoring kernel of every code path sums GetValue exactly, for cells inside, near and
// far outside the grid (where the clamping into the zero border must give 0).
TEST(PrecomputationGridTest, SumPrecomputedValuesEqualsGetValueSums) {
  std::mt19937 prng(5);
  ProbabilityGrid2D grid(MapLimits2D(0.05, Eigen::Vector2d(1.0, 1.0), CellLimits2D{37, 23}));
  std::uniform_real_distribution<float> probability(0.1f, 0.9f);
  for (int y = 0; y < 23; ++y) {
    for (int x = 0; x < 37; ++x) {
      if ((x + 2 * y) % 3 != 0) (void)grid.SetProbability(Eigen::Array2i(x, y), probability(prng));
    }
  }
  std::uniform_int_distribution<int> near(-20, 60);
  std::uniform_int_distribution<int> far(-(1 << 30) + 1, (1 << 30) - 1);
  std::uniform_int_distribution<int> offset(-40, 40);
  for (const int width : {1, 4, 16}) {
    const PrecomputationGrid2D precomputation(grid, width);
    for (int trial = 0; trial < 200; ++trial) {
      std::vector<Eigen::Array2i> cells;
      const int num_points = 1 + trial % 29;
      // Every fifth trial keeps all cells well inside (the portable path's untested case).
      const bool inside = trial % 5 == 1;
      for (int k = 0; k < num_points; ++k) {
        if (inside) {
          cells.emplace_back(near(prng) / 4 + 5, near(prng) / 8 + 5);
        } else {
          cells.emplace_back(k % 11 == 5 ? far(prng) : near(prng),
                             k % 13 == 7 ? far(prng) : near(prng));
        }
      }
      if (trial % 4 == 0 && !inside)
        cells.emplace_back(MapLimits2D::kFarIndex, MapLimits2D::kFarIndex);
      const int x_offset = inside ? offset(prng) / 8 : offset(prng);
      const int y_offset = inside ? offset(prng) / 8 : offset(prng);
      int expected = 0;
      for (const Eigen::Array2i& cell : cells) {
        expected += precomputation.GetValue(cell + Eigen::Array2i(x_offset, y_offset));
      }
      for (const internal::SimdLevel level :
           {internal::SimdLevel::kPortable, internal::SimdLevel::kAvx2}) {
        if (!internal::SimdLevelAvailable(level)) continue;
        EXPECT_EQ(internal::SumPrecomputedValues(level, precomputation, cells, x_offset, y_offset),
                  expected)
            << "width " << width << " trial " << trial << " level " << static_cast<int>(level);
      }
    }
  }
}

FastCorrelativeScanMatcherOptions2D TestOptions(int depth) {
  FastCorrelativeScanMatcherOptions2D options;
  options.linear_search_window = 3.0;
  options.angular_search_window = 1.0;
  options.branch_and_bound_depth = depth;
  return options;
}

TEST(FastCorrelativeScanMatcherTest, CorrectPose) {
  std::mt19937 prng(42);
  std::uniform_real_distribution<float> distribution(-1.f, 1.f);
  const FastCorrelativeScanMatcherOptions2D options = TestOptions(3);
  constexpr float kMinScore = 0.1f;
  const std::vector<Eigen::Vector2f> cloud = {{-2.5f, 0.5f}, {-2.f, 0.5f}, {0.f, -0.5f},
                                              {0.5f, -1.6f}, {2.5f, 0.5f}, {2.5f, 1.7f}};
  for (int trial = 0; trial < 50; ++trial) {
    const Rigid2 expected{2. * distribution(prng), 2. * distribution(prng),
                          0.5 * distribution(prng)};
    ProbabilityGrid2D grid(MapLimits2D(0.05, Eigen::Vector2d(5.0, 5.0), CellLimits2D{200, 200}));
    std::vector<Eigen::Vector2f> returns;
    for (const Eigen::Vector2f& point : cloud) returns.push_back(expected * point);
    Insert(returns, Eigen::Vector2f(expected.x, expected.y), &grid);

    const FastCorrelativeScanMatcher2D matcher(grid, options);
    float score = 0.f;
    solvers::Pose2D pose;
    ASSERT_TRUE(matcher.Match(solvers::Pose2D{}, cloud, kMinScore, &score, &pose)) << trial;
    EXPECT_GT(score, kMinScore);
    EXPECT_LE(score, 0.9f);
    ExpectNearly(expected, pose, 0.03);
  }
}

TEST(FastCorrelativeScanMatcherTest, FullSubmapMatching) {
  std::mt19937 prng(42);
  std::uniform_real_distribution<float> distribution(-1.f, 1.f);
  const FastCorrelativeScanMatcherOptions2D options = TestOptions(6);
  constexpr float kMinScore = 0.1f;
  const std::vector<Eigen::Vector2f> unperturbed = {{-2.5f, 0.5f}, {-2.25f, 0.5f}, {0.f, 0.5f},
                                                    {0.25f, 1.6f}, {2.5f, 0.5f},   {2.f, 1.8f}};
  for (int trial = 0; trial < 20; ++trial) {
    const Rigid2 perturbation{10. * distribution(prng), 10. * distribution(prng),
                              1.6 * distribution(prng)};
    std::vector<Eigen::Vector2f> cloud;
    for (const Eigen::Vector2f& point : unperturbed) cloud.push_back(perturbation * point);
    const Rigid2 expected =
        Rigid2{2. * distribution(prng), 2. * distribution(prng), 0.5 * distribution(prng)} *
        perturbation.inverse();
    ProbabilityGrid2D grid(MapLimits2D(0.05, Eigen::Vector2d(5.0, 5.0), CellLimits2D{200, 200}));
    std::vector<Eigen::Vector2f> returns;
    for (const Eigen::Vector2f& point : cloud) returns.push_back(expected * point);
    const Rigid2 origin = expected * perturbation;
    Insert(returns, Eigen::Vector2f(origin.x, origin.y), &grid);

    const FastCorrelativeScanMatcher2D matcher(grid, options);
    float score = 0.f;
    solvers::Pose2D pose;
    ASSERT_TRUE(matcher.MatchFullSubmap(cloud, kMinScore, &score, &pose)) << trial;
    EXPECT_GT(score, kMinScore);
    ExpectNearly(expected, pose, 0.03);
  }
}

// --- Reference searches -------------------------------------------------------------------

struct ReferenceCandidate {
  int scan_index = 0;
  int x = 0;
  int y = 0;
  float score = 0.f;
};

struct ReferenceSearch {
  internal::SearchParameters2D search;
  std::vector<internal::DiscreteScan2D> scans;
  std::vector<internal::LinearBounds2D> bounds;
};

// Cartographer's steps 1-3 with the whole-search helpers (GenerateRotatedScans,
// DiscretizeScans, ShrinkToFit).
ReferenceSearch MakeReferenceSearch(const ProbabilityGrid2D& grid,
                                    const FastCorrelativeScanMatcherOptions2D& options,
                                    const solvers::Pose2D& initial,
                                    const std::vector<Eigen::Vector2f>& cloud) {
  const double resolution = grid.limits().resolution();
  internal::SearchParameters2D search(0.0, options.angular_search_window, cloud, resolution);
  const int n = static_cast<int>(std::ceil(options.linear_search_window / resolution));
  std::vector<Eigen::Vector2f> rotated;
  const Eigen::Quaternionf rotation = internal::ScanRotation(static_cast<float>(initial.theta));
  for (const Eigen::Vector2f& point : cloud)
    rotated.push_back(internal::RotatePoint(rotation, point));
  const auto rotated_scans = internal::GenerateRotatedScans(rotated, search);
  ReferenceSearch result{search,
                         internal::DiscretizeScans(grid.limits(), rotated_scans,
                                                   Eigen::Vector2f(initial.x, initial.y)),
                         {}};
  for (const internal::DiscreteScan2D& scan : result.scans) {
    result.bounds.push_back(internal::ShrinkToFit(internal::LinearBounds2D{-n, n, -n, n}, scan,
                                                  grid.limits().cell_limits()));
  }
  return result;
}

float ReferenceScore(const PrecomputationGrid2D& grid, const internal::DiscreteScan2D& scan, int x,
                     int y) {
  int sum = 0;
  for (const Eigen::Array2i& cell : scan) sum += grid.GetValue(cell + Eigen::Array2i(x, y));
  return PrecomputationGrid2D::ToScore(static_cast<float>(sum) / static_cast<float>(scan.size()));
}

// Cartographer's BranchAndBound as written there (vectors, std::sort, the min_score passed
// in as the stopping test).
ReferenceCandidate ReferenceBranchAndBound(const std::vector<PrecomputationGrid2D>& grids,
                                           const ReferenceSearch& ref,
                                           const std::vector<ReferenceCandidate>& candidates,
                                           int depth, float min_score) {
  if (depth == 0) return candidates.front();
  ReferenceCandidate best{0, 0, 0, min_score};
  for (const ReferenceCandidate& candidate : candidates) {
    if (candidate.score <= min_score) break;
    std::vector<ReferenceCandidate> children;
    const int half_width = 1 << (depth - 1);
    for (const int x_offset : {0, half_width}) {
      if (candidate.x + x_offset > ref.bounds[candidate.scan_index].max_x) break;
      for (const int y_offset : {0, half_width}) {
        if (candidate.y + y_offset > ref.bounds[candidate.scan_index].max_y) break;
        children.push_back(ReferenceCandidate{candidate.scan_index, candidate.x + x_offset,
                                              candidate.y + y_offset, 0.f});
      }
    }
    for (ReferenceCandidate& child : children) {
      child.score = ReferenceScore(grids[depth - 1], ref.scans[child.scan_index], child.x, child.y);
    }
    std::sort(children.begin(), children.end(),
              [](const auto& a, const auto& b) { return a.score > b.score; });
    const ReferenceCandidate child_best =
        ReferenceBranchAndBound(grids, ref, children, depth - 1, best.score);
    if (best.score < child_best.score) best = child_best;
  }
  return best;
}

// Cartographer's Match, literally, on the matcher's own precomputation grids.
bool ReferenceMatch(const ProbabilityGrid2D& grid,
                    const FastCorrelativeScanMatcherOptions2D& options,
                    const solvers::Pose2D& initial, const std::vector<Eigen::Vector2f>& cloud,
                    float min_score, float* score, solvers::Pose2D* pose) {
  std::vector<PrecomputationGrid2D> grids;
  for (int level = 0; level < options.branch_and_bound_depth; ++level) {
    grids.emplace_back(grid, 1 << level);
  }
  const ReferenceSearch ref = MakeReferenceSearch(grid, options, initial, cloud);
  const int depth = options.branch_and_bound_depth;
  const int step = 1 << (depth - 1);
  std::vector<ReferenceCandidate> candidates;
  for (int scan_index = 0; scan_index < ref.search.num_scans; ++scan_index) {
    const internal::LinearBounds2D& b = ref.bounds[scan_index];
    for (int x = b.min_x; x <= b.max_x; x += step) {
      for (int y = b.min_y; y <= b.max_y; y += step) {
        candidates.push_back(ReferenceCandidate{
            scan_index, x, y, ReferenceScore(grids[depth - 1], ref.scans[scan_index], x, y)});
      }
    }
  }
  std::sort(candidates.begin(), candidates.end(),
            [](const auto& a, const auto& b) { return a.score > b.score; });
  const ReferenceCandidate best =
      ReferenceBranchAndBound(grids, ref, candidates, depth - 1, min_score);
  if (!(best.score > min_score)) return false;
  const internal::Candidate2D c(best.scan_index, best.x, best.y, ref.search);
  *score = best.score;
  *pose = solvers::Pose2D{initial.x + c.x, initial.y + c.y, initial.theta + c.orientation};
  return true;
}

// The best full-resolution score of every candidate in the window, scored with the cell
// values computed here from GetProbability (not from the matcher's grids).
float ExhaustiveBestScore(const ProbabilityGrid2D& grid,
                          const FastCorrelativeScanMatcherOptions2D& options,
                          const solvers::Pose2D& initial,
                          const std::vector<Eigen::Vector2f>& cloud) {
  const ReferenceSearch ref = MakeReferenceSearch(grid, options, initial, cloud);
  const int n =
      static_cast<int>(std::ceil(options.linear_search_window / grid.limits().resolution()));
  float best = -1.f;
  for (const internal::DiscreteScan2D& scan : ref.scans) {
    for (int x = -n; x <= n; ++x) {
      for (int y = -n; y <= n; ++y) {
        int sum = 0;
        for (const Eigen::Array2i& cell : scan) {
          const Eigen::Array2i index = cell + Eigen::Array2i(x, y);
          sum += grid.limits().Contains(index)
                     ? PrecomputationGrid2D::ComputeCellValue(grid.GetProbability(index))
                     : 0;
        }
        best = std::max(best, PrecomputationGrid2D::ToScore(static_cast<float>(sum) /
                                                            static_cast<float>(scan.size())));
      }
    }
  }
  return best;
}

// A grid of random cells with few distinct values (so that ties are common).
ProbabilityGrid2D RandomGrid(std::mt19937& prng, int nx, int ny) {
  ProbabilityGrid2D grid(MapLimits2D(0.05, Eigen::Vector2d(1.0, 2.0), CellLimits2D{nx, ny}));
  std::uniform_int_distribution<int> kind(0, 9);
  const float values[] = {0.2f, 0.5f, 0.9f};
  for (int y = 0; y < ny; ++y) {
    for (int x = 0; x < nx; ++x) {
      const int k = kind(prng);
      if (k < 3) (void)grid.SetProbability(Eigen::Array2i(x, y), values[k]);
    }
  }
  return grid;
}

TEST(FastCorrelativeScanMatcherTest, BranchAndBoundEqualsExhaustiveSearch) {
  std::mt19937 prng(7);
  std::uniform_real_distribution<float> unit(-1.f, 1.f);
  for (int trial = 0; trial < 8; ++trial) {
    const ProbabilityGrid2D grid = RandomGrid(prng, 40 + 7 * trial, 50 - 3 * trial);
    FastCorrelativeScanMatcherOptions2D options;
    options.linear_search_window = 0.3 + 0.1 * (trial % 3);
    options.angular_search_window = 0.2;
    options.branch_and_bound_depth = 1 + trial % 5;
    std::vector<Eigen::Vector2f> cloud;
    for (int k = 0; k < 5 + 3 * trial; ++k)
      cloud.emplace_back(1.2f * unit(prng), 1.2f * unit(prng));
    const solvers::Pose2D initial{-1.0 + 0.3 * unit(prng), 0.6 + 0.3 * unit(prng),
                                  0.5 * unit(prng)};
    const FastCorrelativeScanMatcher2D matcher(grid, options);
    float score = 0.f;
    solvers::Pose2D pose;
    ASSERT_TRUE(matcher.Match(initial, cloud, 0.f, &score, &pose)) << trial;
    EXPECT_EQ(score, ExhaustiveBestScore(grid, options, initial, cloud)) << trial;
    // And the same pose as Cartographer's literal search, ties included.
    float reference_score = 0.f;
    solvers::Pose2D reference_pose;
    ASSERT_TRUE(
        ReferenceMatch(grid, options, initial, cloud, 0.f, &reference_score, &reference_pose));
    EXPECT_EQ(score, reference_score) << trial;
    EXPECT_EQ(pose.x, reference_pose.x) << trial;
    EXPECT_EQ(pose.y, reference_pose.y) << trial;
    EXPECT_EQ(pose.theta, reference_pose.theta) << trial;
    // With min_score just at the best, nothing better exists.
    EXPECT_FALSE(matcher.Match(initial, cloud, score, &score, &pose)) << trial;
  }
}

// A room: walls of an 8 m x 6 m rectangle with a box face, as points every 5 cm, all on
// cell centres of RoomGrid (so that a small rotation leaves them in their cells).
std::vector<Eigen::Vector2f> RoomWalls() {
  const auto at = [](int cells) { return static_cast<float>(0.025 + 0.05 * cells); };
  std::vector<Eigen::Vector2f> points;
  for (int i = -80; i <= 79; ++i) {
    points.emplace_back(at(i), at(-60));
    points.emplace_back(at(i), at(59));
  }
  for (int i = -60; i <= 59; ++i) {
    points.emplace_back(at(-80), at(i));
    points.emplace_back(at(79), at(i));
  }
  for (int i = 10; i <= 30; ++i) points.emplace_back(at(30), at(i));
  return points;
}

ProbabilityGrid2D RoomGrid() {
  ProbabilityGrid2D grid(MapLimits2D(0.05, Eigen::Vector2d(5.0, 4.0), CellLimits2D{160, 200}));
  Insert(RoomWalls(), Eigen::Vector2f(0.f, 0.f), &grid);
  return grid;
}

TEST(FastCorrelativeScanMatcherTest, CloudFromAnotherRoomDoesNotMatch) {
  const ProbabilityGrid2D grid = RoomGrid();
  const FastCorrelativeScanMatcher2D matcher(grid, FastCorrelativeScanMatcherOptions2D{});
  // A round room of radius 1.3 m: no placement puts most of it on the rectangle's walls.
  std::vector<Eigen::Vector2f> round_room;
  for (int k = 0; k < 180; ++k) {
    const double angle = 2.0 * M_PI * k / 180;
    round_room.emplace_back(1.3f * std::cos(angle), 1.3f * std::sin(angle));
  }
  float score = -1.f;
  solvers::Pose2D pose{9.0, 9.0, 9.0};
  EXPECT_FALSE(matcher.Match(solvers::Pose2D{0.2, -0.1, 0.05}, round_room, 0.55f, &score, &pose));
  EXPECT_EQ(score, -1.f);
  EXPECT_EQ(pose.x, 9.0);
  // The room's own walls, seen from an offset start, do match at 0.55.
  std::vector<Eigen::Vector2f> own;
  const std::vector<Eigen::Vector2f> walls = RoomWalls();
  for (std::size_t k = 0; k < walls.size(); k += 4) own.push_back(walls[k]);
  const Rigid2 truth{0.0, 0.0, 0.0};
  ASSERT_TRUE(matcher.Match(solvers::Pose2D{0.5, -0.4, 0.08}, own, 0.55f, &score, &pose));
  EXPECT_GT(score, 0.55f);
  ExpectNearly(truth, pose, 0.03);
}

TEST(FastCorrelativeScanMatcherTest, BadInputReturnsFalse) {
  const ProbabilityGrid2D grid = RoomGrid();
  const FastCorrelativeScanMatcher2D matcher(grid, FastCorrelativeScanMatcherOptions2D{});
  std::vector<Eigen::Vector2f> cloud;
  const std::vector<Eigen::Vector2f> walls = RoomWalls();
  for (std::size_t k = 0; k < walls.size(); k += 4) cloud.push_back(walls[k]);
  float score = -1.f;
  solvers::Pose2D pose{9.0, 9.0, 9.0};
  const float nan = std::numeric_limits<float>::quiet_NaN();
  // The good case succeeds, so the failures below are the bad input's.
  ASSERT_TRUE(matcher.Match(solvers::Pose2D{}, cloud, 0.55f, &score, &pose));
  score = -1.f;
  pose = solvers::Pose2D{9.0, 9.0, 9.0};
  EXPECT_FALSE(matcher.Match(solvers::Pose2D{}, {}, 0.55f, &score, &pose));
  EXPECT_FALSE(matcher.MatchFullSubmap({}, 0.55f, &score, &pose));
  std::vector<Eigen::Vector2f> with_nan = cloud;
  with_nan[3].x() = nan;
  EXPECT_FALSE(matcher.Match(solvers::Pose2D{}, with_nan, 0.55f, &score, &pose));
  EXPECT_FALSE(matcher.MatchFullSubmap(with_nan, 0.55f, &score, &pose));
  with_nan[3].x() = std::numeric_limits<float>::infinity();
  EXPECT_FALSE(matcher.Match(solvers::Pose2D{}, with_nan, 0.55f, &score, &pose));
  const double dnan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(matcher.Match(solvers::Pose2D{dnan, 0.0, 0.0}, cloud, 0.55f, &score, &pose));
  EXPECT_FALSE(matcher.Match(solvers::Pose2D{0.0, dnan, 0.0}, cloud, 0.55f, &score, &pose));
  EXPECT_FALSE(matcher.Match(solvers::Pose2D{0.0, 0.0, dnan}, cloud, 0.55f, &score, &pose));
  EXPECT_FALSE(matcher.Match(solvers::Pose2D{1e12, 0.0, 0.0}, cloud, 0.55f, &score, &pose));
  EXPECT_FALSE(matcher.Match(solvers::Pose2D{}, cloud, nan, &score, &pose));
  // A point absurdly far away makes the angular search too large to run.
  std::vector<Eigen::Vector2f> far = cloud;
  far[0] = Eigen::Vector2f(1e5f, 0.f);
  EXPECT_FALSE(matcher.Match(solvers::Pose2D{}, far, 0.55f, &score, &pose));
  EXPECT_FALSE(matcher.MatchFullSubmap(far, 0.55f, &score, &pose));
  // Nothing was written by the failures.
  EXPECT_EQ(score, -1.f);
  EXPECT_EQ(pose.x, 9.0);
  // A pose far from the grid is fine (no crash) and finds nothing.
  EXPECT_FALSE(matcher.Match(solvers::Pose2D{1e6, -1e6, 0.0}, cloud, 0.55f, &score, &pose));
}

TEST(FastCorrelativeScanMatcherTest, ValidateOptions) {
  EXPECT_TRUE(ValidateFastCorrelativeScanMatcherOptions2D({}).empty());
  FastCorrelativeScanMatcherOptions2D options;
  options.linear_search_window = -1.0;
  EXPECT_NE(ValidateFastCorrelativeScanMatcherOptions2D(options).find("linear_search_window"),
            std::string_view::npos);
  options = {};
  options.angular_search_window = std::nan("");
  EXPECT_NE(ValidateFastCorrelativeScanMatcherOptions2D(options).find("angular_search_window"),
            std::string_view::npos);
  options = {};
  options.angular_search_window = 4.0;
  EXPECT_FALSE(ValidateFastCorrelativeScanMatcherOptions2D(options).empty());
  for (const int depth : {0, -1, 13}) {
    options = {};
    options.branch_and_bound_depth = depth;
    EXPECT_NE(ValidateFastCorrelativeScanMatcherOptions2D(options).find("branch_and_bound_depth"),
              std::string_view::npos);
  }
}

TEST(FastCorrelativeScanMatcherTest, MemoryIsTheGridsSize) {
  const ProbabilityGrid2D grid = RoomGrid();
  const FastCorrelativeScanMatcher2D matcher(grid, FastCorrelativeScanMatcherOptions2D{});
  std::size_t expected = 0;
  for (int level = 0; level < 7; ++level) {
    const int w = 1 << level;
    expected += static_cast<std::size_t>(160 + w + 1) * static_cast<std::size_t>(200 + w + 1) +
                PrecomputationGrid2D::kSpareBytes;
  }
  EXPECT_EQ(matcher.memory_bytes(), expected);
}

TEST(FastCorrelativeScanMatcherTest, ConcurrentMatchesAgree) {
  const ProbabilityGrid2D grid = RoomGrid();
  const FastCorrelativeScanMatcher2D matcher(grid, FastCorrelativeScanMatcherOptions2D{});
  std::vector<Eigen::Vector2f> cloud;
  const std::vector<Eigen::Vector2f> walls = RoomWalls();
  for (std::size_t k = 0; k < walls.size(); k += 3) cloud.push_back(walls[k]);
  std::vector<solvers::Pose2D> starts;
  for (int k = 0; k < 4; ++k) starts.push_back(solvers::Pose2D{0.3 * k - 0.5, 0.2 * k, 0.04 * k});
  std::vector<float> expected_scores(starts.size());
  std::vector<solvers::Pose2D> expected_poses(starts.size());
  for (std::size_t k = 0; k < starts.size(); ++k) {
    ASSERT_TRUE(matcher.Match(starts[k], cloud, 0.5f, &expected_scores[k], &expected_poses[k]))
        << k;
  }
  std::vector<int> mismatches(starts.size(), 0);
  std::vector<std::thread> threads;
  for (std::size_t k = 0; k < starts.size(); ++k) {
    threads.emplace_back([&, k] {
      for (int repeat = 0; repeat < 3; ++repeat) {
        float score = 0.f;
        solvers::Pose2D pose;
        const bool ok = matcher.Match(starts[k], cloud, 0.5f, &score, &pose);
        if (!ok || score != expected_scores[k] || pose.x != expected_poses[k].x ||
            pose.y != expected_poses[k].y || pose.theta != expected_poses[k].theta) {
          ++mismatches[k];
        }
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  for (std::size_t k = 0; k < starts.size(); ++k) EXPECT_EQ(mismatches[k], 0) << k;
}

}  // namespace
}  // namespace core
