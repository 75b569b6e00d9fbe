#include "core/real_time_correlative_scan_matcher_2d.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <memory>
#include <random>
#include <vector>

#include "core/internal/correlative_scan_matcher_2d.h"
#include "core/range_data_inserter_2d.h"

namespace core {
namespace {

using internal::Candidate2D;
using internal::DiscreteScan2D;
using internal::SearchParameters2D;

constexpr internal::SimdLevel kLevels[] = {internal::SimdLevel::kPortable,
                                           internal::SimdLevel::kAvx2};

// The 7-point cloud of Cartographer's real_time_correlative_scan_matcher_2d_test.cc.
std::vector<Eigen::Vector2f> SevenPointCloud() {
  return {{0.025f, 0.175f},  {-0.025f, 0.175f}, {-0.075f, 0.175f}, {-0.125f, 0.175f},
          {-0.125f, 0.125f}, {-0.125f, 0.075f}, {-0.125f, 0.025f}};
}

MapLimits2D SevenPointLimits() {
  return MapLimits2D(0.05, Eigen::Vector2d(0.05, 0.25), CellLimits2D{6, 6});
}

// Cartographer's fixture: the cloud inserted as hits (p 0.7) with misses (p 0.4) from (0, 0).
class RealTimeCorrelativeScanMatcherTest : public ::testing::Test {
 protected:
  RealTimeCorrelativeScanMatcherTest() : grid_(SevenPointLimits()) {
    RangeDataInserter2D inserter(RangeDataInserter2DOptions{0.7, 0.4, true});
    auto range_data = std::make_unique<RangeData2D>();
    range_data->origin = Eigen::Vector2f::Zero();
    for (const Eigen::Vector2f& point : SevenPointCloud()) range_data->returns.push_back(point);
    const RangeDataInsertCounts counts = inserter.Insert(*range_data, &grid_);
    EXPECT_EQ(counts.hits_inserted, 7u);
    grid_.FinishUpdate();
  }

  // Scores the single candidate (scan 0, x_offset, y_offset) as Cartographer's test does.
  Candidate2D ScoreOne(int x_offset, int y_offset) const {
    const SearchParameters2D search(0, 0, 0., 0.);
    const std::vector<Eigen::Vector2f> cloud = SevenPointCloud();
    const auto scans = internal::GenerateRotatedScans(cloud, search);
    const auto discrete_scans =
        internal::DiscretizeScans(grid_.limits(), scans, Eigen::Vector2f::Zero());
    std::vector<Candidate2D> candidates;
    candidates.emplace_back(0, x_offset, y_offset, search);
    internal::ScoreCandidates(grid_, discrete_scans, 0.0, 0.0, candidates);
    return candidates[0];
  }

  ProbabilityGrid2D grid_;
};

// Section 6.3, ScorePerfectHighResolutionCandidateProbabilityGrid.
TEST_F(RealTimeCorrelativeScanMatcherTest, ScorePerfectHighResolutionCandidate) {
  const Candidate2D candidate = ScoreOne(0, 0);
  EXPECT_EQ(candidate.scan_index, 0);
  EXPECT_EQ(candidate.x_index_offset, 0);
  EXPECT_EQ(candidate.y_index_offset, 0);
  EXPECT_NEAR(candidate.score, 0.7, 1e-2);
}

// Section 6.3, ScorePartiallyCorrectHighResolutionCandidateProbabilityGrid.
TEST_F(RealTimeCorrelativeScanMatcherTest, ScorePartiallyCorrectHighResolutionCandidate) {
  const Candidate2D candidate = ScoreOne(0, 1);
  EXPECT_EQ(candidate.scan_index, 0);
  EXPECT_EQ(candidate.x_index_offset, 0);
  EXPECT_EQ(candidate.y_index_offset, 1);
  EXPECT_GT(candidate.score, 0.7 * 3. / 7.);
  EXPECT_LT(candidate.score, 0.7);
}

// Section 6.4, SearchParameters.
TEST(CorrelativeScanMatcherTest, SearchParameters) {
  const SearchParameters2D search(4, 5, 0.03, 0.05);
  EXPECT_EQ(search.num_angular_perturbations, 5);
  EXPECT_NEAR(search.angular_perturbation_step_size, 0.03, 1e-9);
  EXPECT_NEAR(search.resolution, 0.05, 1e-9);
  EXPECT_EQ(search.num_scans, 11);
  // Cartographer keeps 11 equal bounds; we keep the one they all equal.
  EXPECT_EQ(search.linear_bounds.min_x, -4);
  EXPECT_EQ(search.linear_bounds.max_x, 4);
  EXPECT_EQ(search.linear_bounds.min_y, -4);
  EXPECT_EQ(search.linear_bounds.max_y, 4);
  EXPECT_TRUE(search.within_limits);
}

// Section 6.4, Candidate.
TEST(CorrelativeScanMatcherTest, Candidate) {
  const SearchParameters2D search(4, 5, 0.03, 0.05);
  const Candidate2D candidate(3, 4, -5, search);
  EXPECT_EQ(candidate.scan_index, 3);
  EXPECT_EQ(candidate.x_index_offset, 4);
  EXPECT_EQ(candidate.y_index_offset, -5);
  EXPECT_NEAR(candidate.x, 0.25, 1e-9);
  EXPECT_NEAR(candidate.y, -0.2, 1e-9);
  EXPECT_NEAR(candidate.orientation, -0.06, 1e-9);
  EXPECT_NEAR(candidate.score, 0., 1e-9);

  Candidate2D bigger_candidate(3, 4, 5, search);
  bigger_candidate.score = 1.f;
  EXPECT_LT(candidate, bigger_candidate);
  EXPECT_GT(bigger_candidate, candidate);
}

// Section 6.4, GenerateRotatedScans.
TEST(CorrelativeScanMatcherTest, GenerateRotatedScans) {
  const std::vector<Eigen::Vector2f> cloud = {{-1.f, 1.f}};
  const auto scans = internal::GenerateRotatedScans(cloud, SearchParameters2D(0, 1, M_PI / 2., 0.));
  ASSERT_EQ(scans.size(), 3u);
  EXPECT_NEAR(1., scans[0][0].x(), 1e-6);
  EXPECT_NEAR(1., scans[0][0].y(), 1e-6);
  EXPECT_NEAR(-1., scans[1][0].x(), 1e-6);
  EXPECT_NEAR(1., scans[1][0].y(), 1e-6);
  EXPECT_NEAR(-1., scans[2][0].x(), 1e-6);
  EXPECT_NEAR(-1., scans[2][0].y(), 1e-6);
}

// Section 6.4, DiscretizeScans.
TEST(CorrelativeScanMatcherTest, DiscretizeScans) {
  const std::vector<std::vector<Eigen::Vector2f>> scans = {SevenPointCloud()};
  const auto discrete_scans =
      internal::DiscretizeScans(SevenPointLimits(), scans, Eigen::Vector2f::Zero());
  ASSERT_EQ(discrete_scans.size(), 1u);
  const DiscreteScan2D expected = {{1, 0}, {1, 1}, {1, 2}, {1, 3}, {2, 3}, {3, 3}, {4, 3}};
  ASSERT_EQ(discrete_scans[0].size(), expected.size());
  for (std::size_t k = 0; k < expected.size(); ++k) {
    EXPECT_EQ(discrete_scans[0][k].x(), expected[k].x()) << k;
    EXPECT_EQ(discrete_scans[0][k].y(), expected[k].y()) << k;
  }
}

// Section 4.7's table of typical sizes (res 0.05, W 0.1, A 20 degrees).
TEST(CorrelativeScanMatcherTest, SearchParametersFromWindows) {
  const RealTimeCorrelativeScanMatcherOptions2D options;
  const std::vector<Eigen::Vector2f> far = {{1.f, 2.f}, {0.f, -30.f}};
  const SearchParameters2D at_30m(options.linear_search_window, options.angular_search_window, far,
                                  0.05);
  EXPECT_NEAR(at_30m.angular_perturbation_step_size, 0.001665, 5e-7);
  EXPECT_EQ(at_30m.num_angular_perturbations, 210);
  EXPECT_EQ(at_30m.num_scans, 421);
  EXPECT_EQ(at_30m.linear_bounds.max_x, 2);
  EXPECT_EQ(at_30m.linear_bounds.min_y, -2);
  const std::vector<Eigen::Vector2f> near = {{8.f * std::cos(1.f), 8.f * std::sin(1.f)}};
  const SearchParameters2D at_8m(options.linear_search_window, options.angular_search_window, near,
                                 0.05);
  EXPECT_NEAR(at_8m.angular_perturbation_step_size, 0.006244, 5e-7);
  EXPECT_EQ(at_8m.num_angular_perturbations, 56);
  // A cloud closer than 3 cells uses r_max = 3 res: acos(1 - 1/18).
  const std::vector<Eigen::Vector2f> tiny = {{0.01f, 0.f}};
  const SearchParameters2D close(0.1, 0.2, tiny, 0.05);
  EXPECT_NEAR(close.angular_perturbation_step_size, 0.999 * std::acos(1. - 1. / 18.), 1e-6);
  // Absurd searches are refused rather than run for minutes.
  const std::vector<Eigen::Vector2f> absurd = {{1e4f, 0.f}};
  EXPECT_FALSE(SearchParameters2D(0.1, 0.35, absurd, 0.05).within_limits);
  EXPECT_FALSE(SearchParameters2D(1.0, 0.35, tiny, 1e-4).within_limits);
  EXPECT_TRUE(SearchParameters2D(0.1, 0.35, tiny, 0.05).within_limits);
  EXPECT_FALSE(SearchParameters2D(0.1, 0.35, tiny, 1e300).within_limits);
  EXPECT_FALSE(SearchParameters2D(0.1, 0.35, tiny, 0.0).within_limits);
}

// The matcher reads the float mirror as 1 - cost; it must equal GetProbability bit for bit
// for every kind of cell (unknown, set, updated with the marker pending, and after it).
TEST(CorrelativeScanMatcherTest, MirrorAgreesWithGetProbability) {
  ProbabilityGrid2D grid(MapLimits2D(0.05, Eigen::Vector2d(1.0, 1.0), CellLimits2D{40, 30}));
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> probability(0.f, 1.f);
  std::uniform_int_distribution<int> kind(0, 3);
  std::vector<uint16_t> table(kUpdateTableSize);
  ComputeLookupTableToApplyCorrespondenceCostOdds(Odds(0.62f),
                                                  std::span<uint16_t, kUpdateTableSize>(table));
  for (int j = 0; j < 30; ++j) {
    for (int i = 0; i < 40; ++i) {
      const int k = kind(rng);
      if (k == 1 || k == 2) (void)grid.SetProbability({i, j}, probability(rng));
      if (k >= 2) {
        (void)grid.ApplyLookupTable({i, j}, std::span<const uint16_t, kUpdateTableSize>(table));
      }
    }
  }
  const auto check = [&grid] {
    const solvers::GridView2D view = grid.view();
    int mismatches = 0;
    for (int j = 0; j < 30; ++j) {
      for (int i = 0; i < 40; ++i) {
        const float from_mirror = 1.f - view.correspondence_cost[j * 40 + i];
        if (std::bit_cast<uint32_t>(from_mirror) !=
            std::bit_cast<uint32_t>(grid.GetProbability({i, j}))) {
          ++mismatches;
        }
      }
    }
    return mismatches;
  };
  EXPECT_EQ(check(), 0);  // markers pending
  grid.FinishUpdate();
  EXPECT_EQ(check(), 0);
  // The one case the mirror cannot give: outside the grid is 0.1f, not 1 - 0.9f.
  EXPECT_EQ(grid.GetProbability({-1, 0}), kMinProbability);
  EXPECT_NE(1.f - kMaxCorrespondenceCost, kMinProbability);
}

// The matcher's written-out rotation and exact rounding equal Eigen's quaternion product and
// GetCellIndex (std::lround) on random points, points on cell borders (halves) and far points.
TEST(CorrelativeScanMatcherTest, FastDiscretizationEqualsEigenAndGetCellIndex) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> coordinate(-40.f, 40.f);
  std::uniform_real_distribution<float> angle(-4.f, 4.f);
  const MapLimits2D limits(0.05, Eigen::Vector2d(3.2, -1.7), CellLimits2D{300, 200});
  std::vector<Eigen::Vector2f> points;
  for (int k = 0; k < 2000; ++k) points.emplace_back(coordinate(rng), coordinate(rng));
  for (int k = -40; k <= 40; ++k) {  // cell borders: the rounding sees exact halves
    points.emplace_back(static_cast<float>(3.2 - 0.05 * k), static_cast<float>(-1.7 - 0.05 * k));
    points.emplace_back(static_cast<float>(0.05 * k), 0.f);
  }
  points.emplace_back(3e9f, -3e9f);  // indices beyond +-2^30: kFarIndex
  points.emplace_back(0.f, 0.f);
  std::vector<Eigen::Array2i> cells(points.size());
  int mismatches = 0;
  int runs = 0;
  for (int trial = 0; trial < 50; ++trial) {
    const float theta = trial == 0 ? 0.f : angle(rng);
    const Eigen::Vector2f translation =
        trial < 2 ? Eigen::Vector2f::Zero() : Eigen::Vector2f(coordinate(rng), 0.25f);
    const Eigen::Quaternionf quaternion = internal::ScanRotation(theta);
    const internal::ZRotation rotation = internal::MakeZRotation(theta);
    for (const internal::SimdLevel level : kLevels) {
      if (!internal::SimdLevelAvailable(level)) continue;
      ++runs;
      internal::DiscretizeRotatedScan(level, limits, points, rotation, translation, cells);
      for (std::size_t k = 0; k < points.size(); ++k) {
        const Eigen::Vector2f eigen = internal::RotatePoint(quaternion, points[k]);
        const Eigen::Vector2f fast = internal::RotatePointZ(rotation, points[k]);
        if (eigen.x() != fast.x() || eigen.y() != fast.y()) ++mismatches;
        const Eigen::Array2i expected = limits.GetCellIndex(eigen + translation);
        if ((cells[k] != expected).any()) ++mismatches;
      }
    }
  }
  EXPECT_EQ(mismatches, 0);
  EXPECT_GE(runs, 50);
  EXPECT_EQ(cells[points.size() - 2].x(), MapLimits2D::kFarIndex);
}

// Both block kernels give, for every row and lane, the float sum ComputeCandidateScore forms,
// bit for bit: on grids narrower than a block, with points inside, near and beyond every edge,
// and with every window inside the grid.
TEST(CorrelativeScanMatcherTest, BlockKernelsEqualScalarSums) {
  std::mt19937 rng(9);
  std::uniform_int_distribution<int> size(1, 30);
  std::uniform_real_distribution<float> probability(0.1f, 0.9f);
  int checked = 0;
  for (int trial = 0; trial < 40; ++trial) {
    // Odd trials: every window inside the grid (the path without per-point tests).
    const bool inside = trial % 2 == 1;
    const CellLimits2D cell_limits =
        inside ? CellLimits2D{40, 40} : CellLimits2D{size(rng), size(rng)};
    ProbabilityGrid2D grid(MapLimits2D(0.05, Eigen::Vector2d(0.5, 0.5), cell_limits));
    for (int j = 0; j < cell_limits.num_y_cells; ++j) {
      for (int i = 0; i < cell_limits.num_x_cells; ++i) {
        if (rng() % 4 != 0) (void)grid.SetProbability({i, j}, probability(rng));
      }
    }
    std::uniform_int_distribution<int> index(inside ? 6 : -12, inside ? 24 : 40);
    std::vector<Eigen::Array2i> cells;
    for (int k = 0; k < 37; ++k) cells.emplace_back(index(rng), index(rng));
    if (!inside) cells.emplace_back(MapLimits2D::kFarIndex, 3);
    const DiscreteScan2D discrete_scan(cells.begin(), cells.end());
    const int x_first = -static_cast<int>(rng() % 6);
    const int y_first = -static_cast<int>(rng() % 6);
    for (const internal::SimdLevel level : kLevels) {
      if (!internal::SimdLevelAvailable(level)) continue;
      for (int rows = 1; rows <= internal::kMaxBlockRows; ++rows) {
        internal::BlockSums sums;
        internal::AccumulateBlock(level, grid.view(), cells, x_first, y_first, rows, sums);
        for (int row = 0; row < rows; ++row) {
          for (int lane = 0; lane < internal::kBlockLanes; ++lane) {
            float expected = 0.f;
            for (const Eigen::Array2i& cell : discrete_scan) {
              expected += grid.GetProbability(cell + Eigen::Array2i(x_first + lane, y_first + row));
            }
            EXPECT_EQ(std::bit_cast<uint32_t>(sums[row][lane]), std::bit_cast<uint32_t>(expected))
                << "trial " << trial << " row " << row << " lane " << lane;
            ++checked;
          }
        }
      }
    }
  }
  EXPECT_GE(checked, 40 * 36 * 8);
}

struct MatchResult {
  solvers::Pose2D pose;
  double score = 0.0;
};

// Cartographer's Match as written there: every rotated scan, every candidate stored, scored
// through GetProbability, and std::max_element.
MatchResult ReferenceMatch(const RealTimeCorrelativeScanMatcherOptions2D& options,
                           const solvers::Pose2D& initial, std::span<const Eigen::Vector2f> cloud,
                           const ProbabilityGrid2D& grid) {
  const Eigen::Quaternionf rotation = internal::ScanRotation(static_cast<float>(initial.theta));
  std::vector<Eigen::Vector2f> rotated;
  for (const Eigen::Vector2f& point : cloud)
    rotated.push_back(internal::RotatePoint(rotation, point));
  const SearchParameters2D search(options.linear_search_window, options.angular_search_window,
                                  rotated, grid.limits().resolution());
  const auto scans = internal::GenerateRotatedScans(rotated, search);
  const auto discrete_scans = internal::DiscretizeScans(
      grid.limits(), scans,
      Eigen::Vector2f(static_cast<float>(initial.x), static_cast<float>(initial.y)));
  std::vector<Candidate2D> candidates = internal::GenerateExhaustiveSearchCandidates(search);
  internal::ScoreCandidates(grid, discrete_scans, options.translation_delta_cost_weight,
                            options.rotation_delta_cost_weight, candidates);
  const Candidate2D& best = *std::max_element(candidates.begin(), candidates.end());
  return {{initial.x + best.x, initial.y + best.y, initial.theta + best.orientation}, best.score};
}

MatchResult FastMatch(const RealTimeCorrelativeScanMatcherOptions2D& options,
                      const solvers::Pose2D& initial, std::span<const Eigen::Vector2f> cloud,
                      const ProbabilityGrid2D& grid) {
  RealTimeCorrelativeScanMatcher2D matcher(options, static_cast<int>(cloud.size()));
  MatchResult result;
  result.score = matcher.Match(initial, cloud, grid, &result.pose);
  return result;
}

// Bit-for-bit equality with the reference on random grids, clouds, poses and windows, with
// few distinct probabilities (many ties), tiny grids (every read bounds-checked), clouds that
// leave the grid, and windows of several blocks.
TEST(RealTimeCorrelativeScanMatcher2DTest, EqualsStoreEverythingReference) {
  std::mt19937 rng(42);
  std::uniform_int_distribution<int> cells_per_axis(1, 60);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double resolutions[] = {0.05, 0.1, 0.03};
  const double windows[] = {0.0, 0.05, 0.1, 0.12, 0.45};
  const float levels[] = {0.2f, 0.55f, 0.9f};
  constexpr int kTrials = 120;  // about 0.2 s in Release, 15 s under ASan in Debug
  int compared = 0;
  int nonzero_x = 0;
  for (int trial = 0; trial < kTrials; ++trial) {
    const double res = resolutions[trial % 3];
    const CellLimits2D cell_limits{cells_per_axis(rng), cells_per_axis(rng)};
    const Eigen::Vector2d max(unit(rng) - 0.5 + res * cell_limits.num_y_cells / 2.0,
                              unit(rng) - 0.5 + res * cell_limits.num_x_cells / 2.0);
    ProbabilityGrid2D grid(MapLimits2D(res, max, cell_limits));
    const bool quantised = trial % 2 == 0;
    for (int j = 0; j < cell_limits.num_y_cells; ++j) {
      for (int i = 0; i < cell_limits.num_x_cells; ++i) {
        if (unit(rng) < 0.25) continue;  // unknown
        const float p = quantised ? levels[static_cast<int>(unit(rng) * 3) % 3]
                                  : static_cast<float>(0.1 + 0.8 * unit(rng));
        (void)grid.SetProbability({i, j}, p);
      }
    }
    const int num_points = 1 + static_cast<int>(unit(rng) * 79);
    std::vector<Eigen::Vector2f> cloud;
    const double spread = 0.1 + 2.0 * unit(rng);
    for (int k = 0; k < num_points; ++k) {
      cloud.emplace_back(static_cast<float>(spread * (2 * unit(rng) - 1)),
                         static_cast<float>(spread * (2 * unit(rng) - 1)));
    }
    RealTimeCorrelativeScanMatcherOptions2D options;
    options.linear_search_window = windows[trial % 5];
    options.angular_search_window = 0.4 * unit(rng);
    options.translation_delta_cost_weight = trial % 3 == 0 ? 0.0 : unit(rng);
    options.rotation_delta_cost_weight = trial % 4 == 0 ? 0.0 : unit(rng);
    const solvers::Pose2D initial{2 * unit(rng) - 1, 2 * unit(rng) - 1, 6 * unit(rng) - 3};
    const MatchResult expected = ReferenceMatch(options, initial, cloud, grid);
    const MatchResult actual = FastMatch(options, initial, cloud, grid);
    EXPECT_EQ(actual.pose.x, expected.pose.x) << "trial " << trial;
    EXPECT_EQ(actual.pose.y, expected.pose.y) << "trial " << trial;
    EXPECT_EQ(actual.pose.theta, expected.pose.theta) << "trial " << trial;
    EXPECT_EQ(actual.score, expected.score) << "trial " << trial;
    if (actual.pose.x != initial.x) ++nonzero_x;
    ++compared;
  }
  EXPECT_EQ(compared, kTrials);
  EXPECT_GT(nonzero_x, kTrials / 5);  // the searches do move the pose
}

// A 360-degree scan of an 8 m x 6 m room with a box, from `pose`, in the robot frame.
std::vector<Eigen::Vector2f> RoomScanInRobotFrame(const solvers::Pose2D& pose, int beams) {
  std::vector<Eigen::Vector2f> points;
  const Eigen::Vector2f origin(static_cast<float>(pose.x), static_cast<float>(pose.y));
  const Eigen::Rotation2Df to_robot(static_cast<float>(-pose.theta));
  for (int beam = 0; beam < beams; ++beam) {
    const float angle = static_cast<float>(2.0 * M_PI * beam / beams);
    const Eigen::Vector2f d(std::cos(angle), std::sin(angle));
    float t = 1e9f;
    if (d.x() > 0) t = std::min(t, (4.f - origin.x()) / d.x());
    if (d.x() < 0) t = std::min(t, (-4.f - origin.x()) / d.x());
    if (d.y() > 0) t = std::min(t, (3.f - origin.y()) / d.y());
    if (d.y() < 0) t = std::min(t, (-3.f - origin.y()) / d.y());
    if (d.x() > 0) {
      const float tb = (1.5f - origin.x()) / d.x();
      const float y = origin.y() + tb * d.y();
      if (tb > 0 && y >= 0.5f && y <= 1.5f) t = std::min(t, tb);
    }
    if (d.y() > 0) {
      const float tb = (0.5f - origin.y()) / d.y();
      const float x = origin.x() + tb * d.x();
      if (tb > 0 && x >= 1.5f && x <= 2.5f) t = std::min(t, tb);
    }
    points.push_back(to_robot * (t * d));
  }
  return points;
}

// A submap-like grid of the room: scans from poses around `truth` inserted as local SLAM does.
ProbabilityGrid2D RoomGrid(const solvers::Pose2D& truth) {
  ProbabilityGrid2DOptions grid_options;
  grid_options.num_x_cells = 200;
  grid_options.num_y_cells = 200;
  ProbabilityGrid2D grid(CenteredMapLimits(Eigen::Vector2f::Zero(), grid_options));
  RangeDataInserter2D inserter{RangeDataInserter2DOptions{}};
  auto range_data = std::make_unique<RangeData2D>();
  for (int scan = 0; scan < 8; ++scan) {
    const solvers::Pose2D pose{truth.x + 0.03 * scan, truth.y - 0.02 * scan, truth.theta};
    const Eigen::Rotation2Df to_local(static_cast<float>(pose.theta));
    const Eigen::Vector2f origin(static_cast<float>(pose.x), static_cast<float>(pose.y));
    range_data->origin = origin;
    range_data->returns.clear();
    for (const Eigen::Vector2f& point : RoomScanInRobotFrame(pose, 360)) {
      range_data->returns.push_back(origin + to_local * point);
    }
    (void)inserter.Insert(*range_data, &grid);
  }
  return grid;
}

TEST(RealTimeCorrelativeScanMatcher2DTest, RecoversKnownOffset) {
  const solvers::Pose2D truth{0.3, -0.2, 0.25};
  const ProbabilityGrid2D grid = RoomGrid(truth);
  const std::vector<Eigen::Vector2f> scan = RoomScanInRobotFrame(truth, 300);
  RealTimeCorrelativeScanMatcher2D matcher(RealTimeCorrelativeScanMatcherOptions2D{}, 400);
  const solvers::Pose2D initial{truth.x + 0.07, truth.y - 0.04, truth.theta + 0.1};
  solvers::Pose2D result;
  const double score = matcher.Match(initial, scan, grid, &result);
  std::vector<Eigen::Vector2f> rotated;
  const Eigen::Quaternionf rotation = internal::ScanRotation(static_cast<float>(initial.theta));
  for (const Eigen::Vector2f& point : scan)
    rotated.push_back(internal::RotatePoint(rotation, point));
  const SearchParameters2D search(0.1, 0.3490658503988659, rotated, 0.05);
  EXPECT_LE(std::abs(result.x - truth.x), 0.05 + 1e-9);
  EXPECT_LE(std::abs(result.y - truth.y), 0.05 + 1e-9);
  EXPECT_LE(std::abs(result.theta - truth.theta), search.angular_perturbation_step_size + 1e-12);
  EXPECT_GT(score, 0.5);
  // And much better than where it started.
  RealTimeCorrelativeScanMatcherOptions2D no_search;
  no_search.linear_search_window = 0.0;
  no_search.angular_search_window = 0.0;
  RealTimeCorrelativeScanMatcher2D fixed(no_search, 400);
  solvers::Pose2D unchanged;
  const double initial_score = fixed.Match(initial, scan, grid, &unchanged);
  EXPECT_EQ(unchanged.x, initial.x);
  EXPECT_EQ(unchanged.theta, initial.theta);
  EXPECT_LT(initial_score, score - 0.1);
}

// The working storage carries nothing from one match to the next: a larger and a smaller
// cloud, then the larger again, give what fresh matchers give.
TEST(RealTimeCorrelativeScanMatcher2DTest, ReusedMatcherEqualsFreshOnes) {
  const solvers::Pose2D truth{0.3, -0.2, 0.25};
  const ProbabilityGrid2D grid = RoomGrid(truth);
  const std::vector<Eigen::Vector2f> large = RoomScanInRobotFrame(truth, 300);
  const std::vector<Eigen::Vector2f> small(large.begin(), large.begin() + 50);
  const solvers::Pose2D initial{truth.x - 0.05, truth.y + 0.06, truth.theta - 0.08};
  const RealTimeCorrelativeScanMatcherOptions2D options;
  RealTimeCorrelativeScanMatcher2D reused(options, 300);
  MatchResult first, second, third;
  first.score = reused.Match(initial, large, grid, &first.pose);
  second.score = reused.Match(initial, small, grid, &second.pose);
  third.score = reused.Match(initial, large, grid, &third.pose);
  const MatchResult fresh_large = FastMatch(options, initial, large, grid);
  RealTimeCorrelativeScanMatcher2D fresh_small(options, 50);
  MatchResult fresh_small_result;
  fresh_small_result.score = fresh_small.Match(initial, small, grid, &fresh_small_result.pose);
  EXPECT_EQ(first.score, fresh_large.score);
  EXPECT_EQ(third.score, fresh_large.score);
  EXPECT_EQ(third.pose.x, fresh_large.pose.x);
  EXPECT_EQ(third.pose.theta, fresh_large.pose.theta);
  EXPECT_EQ(second.score, fresh_small_result.score);
  EXPECT_EQ(second.pose.y, fresh_small_result.pose.y);
  EXPECT_EQ(second.pose.theta, fresh_small_result.pose.theta);
  EXPECT_NE(first.score, second.score);
}

// A corridor of one-cell walls along world x: every shift along x fits equally well, so with
// no delta cost the first candidate in order wins (y index offset -2: world x + 2 cells), and
// any delta cost pulls the result back to the initial pose.
TEST(RealTimeCorrelativeScanMatcher2DTest, DeltaCostPullsTowardInitialPose) {
  const MapLimits2D limits(0.05, Eigen::Vector2d(3.0, 3.0), CellLimits2D{120, 120});
  ProbabilityGrid2D grid(limits);
  const int wall_cells[] = {limits.GetCellIndex(Eigen::Vector2f(0.f, 1.01f)).x(),
                            limits.GetCellIndex(Eigen::Vector2f(0.f, -0.99f)).x()};
  for (int j = 0; j < 120; ++j) {
    for (int wall : wall_cells) (void)grid.SetProbability({wall, j}, 0.9f);
  }
  std::vector<Eigen::Vector2f> scan;
  for (int k = -20; k <= 20; ++k) {
    scan.emplace_back(0.1f * k, 1.01f);
    scan.emplace_back(0.1f * k, -0.99f);
  }
  const solvers::Pose2D initial{0.0, 0.0, 0.0};
  RealTimeCorrelativeScanMatcherOptions2D options;
  options.translation_delta_cost_weight = 0.0;
  options.rotation_delta_cost_weight = 0.0;
  solvers::Pose2D free_result;
  RealTimeCorrelativeScanMatcher2D free_matcher(options, 100);
  const double free_score = free_matcher.Match(initial, scan, grid, &free_result);
  EXPECT_NEAR(free_result.x, 0.1, 1e-12);
  EXPECT_EQ(free_result.y, 0.0);
  EXPECT_EQ(free_result.theta, 0.0);
  EXPECT_NEAR(free_score, 0.9, 1e-3);

  options.translation_delta_cost_weight = 0.1;
  options.rotation_delta_cost_weight = 0.1;
  solvers::Pose2D pulled;
  RealTimeCorrelativeScanMatcher2D pulled_matcher(options, 100);
  const double pulled_score = pulled_matcher.Match(initial, scan, grid, &pulled);
  EXPECT_EQ(pulled.x, 0.0);
  EXPECT_EQ(pulled.y, 0.0);
  EXPECT_EQ(pulled.theta, 0.0);
  EXPECT_NEAR(pulled_score, 0.9, 1e-3);

  // Heavy weights keep the initial pose even against a clearly better fit 2 cells away.
  const solvers::Pose2D shifted{0.0, 0.1, 0.0};
  options.translation_delta_cost_weight = 50.0;
  RealTimeCorrelativeScanMatcher2D heavy(options, 100);
  solvers::Pose2D held;
  (void)heavy.Match(shifted, scan, grid, &held);
  EXPECT_EQ(held.x, shifted.x);
  EXPECT_EQ(held.y, shifted.y);
  options.translation_delta_cost_weight = 0.0;
  RealTimeCorrelativeScanMatcher2D light(options, 100);
  solvers::Pose2D moved;
  (void)light.Match(shifted, scan, grid, &moved);
  EXPECT_NEAR(moved.y, 0.0, 1e-12);
}

// Exact ties: the first candidate in (scan, x offset, y offset) order wins.
TEST(RealTimeCorrelativeScanMatcher2DTest, TieBreakingOrder) {
  const MapLimits2D limits(0.05, Eigen::Vector2d(1.0, 1.0), CellLimits2D{40, 40});
  const Eigen::Array2i centre(20, 20);
  const solvers::Pose2D initial{limits.GetCellCenter(centre).x(), limits.GetCellCenter(centre).y(),
                                0.3};
  const std::vector<Eigen::Vector2f> one_point = {{0.f, 0.f}};
  RealTimeCorrelativeScanMatcherOptions2D options;
  options.angular_search_window = 0.05;  // 3 scans, all with the point in the same cell
  options.translation_delta_cost_weight = 0.0;
  options.rotation_delta_cost_weight = 0.0;
  const SearchParameters2D search(0.1, 0.05, std::span(one_point), 0.05);
  ASSERT_EQ(search.num_scans, 3);
  const double first_orientation = -search.angular_perturbation_step_size;

  // Offsets (x 0, y 2) and (x 1, y -2) tie: the smaller x offset wins although its y is larger.
  {
    ProbabilityGrid2D grid(limits);
    (void)grid.SetProbability(centre + Eigen::Array2i(0, 2), 0.8f);
    (void)grid.SetProbability(centre + Eigen::Array2i(1, -2), 0.8f);
    RealTimeCorrelativeScanMatcher2D matcher(options, 1);
    solvers::Pose2D result;
    (void)matcher.Match(initial, one_point, grid, &result);
    EXPECT_NEAR(result.x, initial.x - 2 * 0.05, 1e-12);  // world x = -y_offset res
    EXPECT_NEAR(result.y, initial.y, 1e-12);             // world y = -x_offset res
    EXPECT_NEAR(result.theta, initial.theta + first_orientation, 1e-12);
  }
  // Same x offset: the smaller y offset wins.
  {
    ProbabilityGrid2D grid(limits);
    (void)grid.SetProbability(centre + Eigen::Array2i(-1, 1), 0.8f);
    (void)grid.SetProbability(centre + Eigen::Array2i(-1, -1), 0.8f);
    RealTimeCorrelativeScanMatcher2D matcher(options, 1);
    solvers::Pose2D result;
    (void)matcher.Match(initial, one_point, grid, &result);
    EXPECT_NEAR(result.x, initial.x + 0.05, 1e-12);
    EXPECT_NEAR(result.y, initial.y + 0.05, 1e-12);
    EXPECT_NEAR(result.theta, initial.theta + first_orientation, 1e-12);
  }
  // Everything equal (all unknown): the very first candidate.
  {
    ProbabilityGrid2D grid(limits);
    RealTimeCorrelativeScanMatcher2D matcher(options, 1);
    solvers::Pose2D result;
    const double score = matcher.Match(initial, one_point, grid, &result);
    EXPECT_NEAR(result.x, initial.x + 0.1, 1e-12);
    EXPECT_NEAR(result.y, initial.y + 0.1, 1e-12);
    EXPECT_NEAR(result.theta, initial.theta + first_orientation, 1e-12);
    EXPECT_EQ(static_cast<float>(score), 1.f - kMaxCorrespondenceCost);
  }
}

TEST(RealTimeCorrelativeScanMatcher2DTest, BadInputKeepsInitialPose) {
  ProbabilityGrid2D grid(MapLimits2D(0.05, Eigen::Vector2d(1.0, 1.0), CellLimits2D{40, 40}));
  (void)grid.SetProbability({20, 20}, 0.9f);
  RealTimeCorrelativeScanMatcher2D matcher(RealTimeCorrelativeScanMatcherOptions2D{}, 3);
  const solvers::Pose2D initial{0.02, -0.01, 0.1};
  const auto expect_refused = [&](std::span<const Eigen::Vector2f> cloud,
                                  const solvers::Pose2D& start, const char* what) {
    solvers::Pose2D result{9.0, 9.0, 9.0};
    EXPECT_EQ(matcher.Match(start, cloud, grid, &result), 0.0) << what;
    EXPECT_EQ(std::bit_cast<uint64_t>(result.x), std::bit_cast<uint64_t>(start.x)) << what;
    EXPECT_EQ(std::bit_cast<uint64_t>(result.theta), std::bit_cast<uint64_t>(start.theta)) << what;
  };
  const std::vector<Eigen::Vector2f> empty;
  expect_refused(empty, initial, "empty");
  const std::vector<Eigen::Vector2f> four(4, Eigen::Vector2f(0.1f, 0.2f));
  expect_refused(four, initial, "more than max_num_points");
  const std::vector<Eigen::Vector2f> nan_point = {{0.1f, NAN}};
  expect_refused(nan_point, initial, "NaN point");
  const std::vector<Eigen::Vector2f> inf_point = {{INFINITY, 0.f}};
  expect_refused(inf_point, initial, "infinite point");
  const std::vector<Eigen::Vector2f> far_point = {{1e4f, 0.f}};
  expect_refused(far_point, initial, "a search of 10^5 rotations");
  const std::vector<Eigen::Vector2f> good = {{0.1f, 0.2f}};
  expect_refused(good, solvers::Pose2D{NAN, 0.0, 0.0}, "NaN initial x");
  expect_refused(good, solvers::Pose2D{0.0, 0.0, INFINITY}, "infinite initial theta");
  expect_refused(good, solvers::Pose2D{1e300, 0.0, 0.0}, "initial x beyond float");
  expect_refused(good, solvers::Pose2D{0.0, -2e9, 0.0}, "initial y beyond 1e9 m");
  // A valid match after all that still works, and far from the grid it scores 0.1.
  solvers::Pose2D result;
  EXPECT_GT(matcher.Match(initial, good, grid, &result), 0.0);
  EXPECT_NEAR(matcher.Match(solvers::Pose2D{1e6, 0.0, 0.0}, good, grid, &result), 0.1, 1e-6);
}

TEST(RealTimeCorrelativeScanMatcher2DTest, ValidationNamesTheBadOption) {
  const RealTimeCorrelativeScanMatcherOptions2D defaults;
  EXPECT_TRUE(ValidateRealTimeCorrelativeScanMatcherOptions2D(defaults).empty());
  EXPECT_NEAR(defaults.angular_search_window, 20.0 * M_PI / 180.0, 1e-15);
  const double bad_values[] = {-0.1, NAN, INFINITY, -INFINITY};
  for (const double bad : bad_values) {
    RealTimeCorrelativeScanMatcherOptions2D options = defaults;
    options.linear_search_window = bad;
    EXPECT_NE(ValidateRealTimeCorrelativeScanMatcherOptions2D(options).find("linear_search_window"),
              std::string_view::npos)
        << bad;
    options = defaults;
    options.angular_search_window = bad;
    EXPECT_NE(
        ValidateRealTimeCorrelativeScanMatcherOptions2D(options).find("angular_search_window"),
        std::string_view::npos)
        << bad;
    options = defaults;
    options.translation_delta_cost_weight = bad;
    EXPECT_NE(ValidateRealTimeCorrelativeScanMatcherOptions2D(options).find(
                  "translation_delta_cost_weight"),
              std::string_view::npos)
        << bad;
    options = defaults;
    options.rotation_delta_cost_weight = bad;
    EXPECT_NE(
        ValidateRealTimeCorrelativeScanMatcherOptions2D(options).find("rotation_delta_cost_weight"),
        std::string_view::npos)
        << bad;
  }
  RealTimeCorrelativeScanMatcherOptions2D too_wide = defaults;
  too_wide.angular_search_window = 4.0;
  EXPECT_NE(ValidateRealTimeCorrelativeScanMatcherOptions2D(too_wide).find("angular_search_window"),
            std::string_view::npos);
  too_wide = defaults;
  too_wide.linear_search_window = 11.0;
  EXPECT_NE(ValidateRealTimeCorrelativeScanMatcherOptions2D(too_wide).find("linear_search_window"),
            std::string_view::npos);
  // Zero windows and weights are valid (a plain scoring of the initial pose).
  EXPECT_TRUE(ValidateRealTimeCorrelativeScanMatcherOptions2D({0.0, 0.0, 0.0, 0.0}).empty());
}

}  // namespace
}  // namespace core
