#include "core/range_data_inserter_2d.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <memory>
#include <random>

namespace core {
namespace {

constexpr float kHit = 0.7f;
constexpr float kMiss = 0.4f;

class RangeDataInserter2DTest : public ::testing::Test {
 protected:
  RangeDataInserter2DTest()
      : grid_(MapLimits2D(1., Eigen::Vector2d(1., 5.), CellLimits2D{5, 5})),
        inserter_(RangeDataInserter2DOptions{kHit, kMiss, true}) {}

  void InsertPointCloud() {
    auto range_data = std::make_unique<RangeData2D>();
    range_data->returns.push_back(Eigen::Vector2f(-3.5f, 0.5f));
    range_data->returns.push_back(Eigen::Vector2f(-2.5f, 1.5f));
    range_data->returns.push_back(Eigen::Vector2f(-1.5f, 2.5f));
    range_data->returns.push_back(Eigen::Vector2f(-0.5f, 3.5f));
    range_data->origin = Eigen::Vector2f(-0.5f, 0.5f);
    last_counts_ = inserter_.Insert(*range_data, &grid_);
    grid_.FinishUpdate();
  }

  ProbabilityGrid2D grid_;
  RangeDataInserter2D inserter_;
  RangeDataInsertCounts last_counts_;
};

enum class State { kUnknown, kMiss, kHit };

// Cartographer's range_data_inserter_2d_test.cc, InsertPointCloud.
TEST_F(RangeDataInserter2DTest, InsertPointCloud) {
  InsertPointCloud();
  EXPECT_NEAR(1., grid_.limits().max().x(), 1e-9);
  EXPECT_NEAR(5., grid_.limits().max().y(), 1e-9);
  EXPECT_EQ(5, grid_.limits().cell_limits().num_x_cells);
  EXPECT_EQ(5, grid_.limits().cell_limits().num_y_cells);
  using S = State;
  // expected[y][x]
  const State expected[5][5] = {{S::kUnknown, S::kUnknown, S::kUnknown, S::kUnknown, S::kUnknown},
                                {S::kUnknown, S::kHit, S::kMiss, S::kMiss, S::kMiss},
                                {S::kUnknown, S::kUnknown, S::kHit, S::kMiss, S::kMiss},
                                {S::kUnknown, S::kUnknown, S::kUnknown, S::kHit, S::kMiss},
                                {S::kUnknown, S::kUnknown, S::kUnknown, S::kUnknown, S::kHit}};
  for (int y = 0; y < 5; ++y) {
    for (int x = 0; x < 5; ++x) {
      const Eigen::Array2i cell(x, y);
      switch (expected[y][x]) {
        case State::kUnknown:
          EXPECT_FALSE(grid_.IsKnown(cell)) << x << " " << y;
          break;
        case State::kMiss:
          EXPECT_NEAR(kMiss, grid_.GetProbability(cell), 1e-4) << x << " " << y;
          break;
        case State::kHit:
          EXPECT_NEAR(kHit, grid_.GetProbability(cell), 1e-4) << x << " " << y;
          break;
      }
    }
  }
  EXPECT_EQ(last_counts_.hits_inserted, 4u);
  EXPECT_EQ(last_counts_.hits_outside_grid, 0u);
  EXPECT_EQ(last_counts_.rays_clipped, 0u);
  EXPECT_EQ(grid_.pending_updates(), 0);
}

// Cartographer's ProbabilityProgression.
TEST_F(RangeDataInserter2DTest, ProbabilityProgression) {
  const MapLimits2D& limits = grid_.limits();
  InsertPointCloud();
  EXPECT_NEAR(kHit, grid_.GetProbability(limits.GetCellIndex(Eigen::Vector2f(-3.5f, 0.5f))), 1e-4);
  EXPECT_NEAR(kMiss, grid_.GetProbability(limits.GetCellIndex(Eigen::Vector2f(-2.5f, 0.5f))), 1e-4);
  for (int i = 0; i < 1000; ++i) InsertPointCloud();
  EXPECT_NEAR(kMaxProbability,
              grid_.GetProbability(limits.GetCellIndex(Eigen::Vector2f(-3.5f, 0.5f))), 1e-3);
  EXPECT_NEAR(kMinProbability,
              grid_.GetProbability(limits.GetCellIndex(Eigen::Vector2f(-2.5f, 0.5f))), 1e-3);
  EXPECT_EQ(inserter_.totals().hits_inserted, 4u * 1001u);
}

TEST(RangeDataInserter2DOptionsTest, DefaultsAndValidation) {
  const RangeDataInserter2DOptions defaults;
  EXPECT_EQ(defaults.hit_probability, 0.55);
  EXPECT_EQ(defaults.miss_probability, 0.49);
  EXPECT_TRUE(defaults.insert_free_space);
  EXPECT_TRUE(ValidateRangeDataInserter2DOptions(defaults).empty());
  RangeDataInserter2DOptions bad = defaults;
  bad.hit_probability = 0.5;
  EXPECT_NE(ValidateRangeDataInserter2DOptions(bad).find("hit_probability"),
            std::string_view::npos);
  bad = defaults;
  bad.miss_probability = 0.5;
  EXPECT_NE(ValidateRangeDataInserter2DOptions(bad).find("miss_probability"),
            std::string_view::npos);
  bad = defaults;
  bad.miss_probability = NAN;
  EXPECT_FALSE(ValidateRangeDataInserter2DOptions(bad).empty());
  // The default tables give Cartographer's first-update values.
  const RangeDataInserter2D inserter(defaults);
  EXPECT_EQ(inserter.hit_table()[0], 14336 + kUpdateMarker);
  EXPECT_EQ(inserter.miss_table()[0], 16794 + kUpdateMarker);
}

// With origin (-0.5, 0.5) in cell (4, 1) of the fixture's 5 x 5 grid: hits outside the grid
// are counted and dropped, and their rays are clipped at the border.
TEST_F(RangeDataInserter2DTest, OutOfGridHitsAreCountedNotWritten) {
  auto range_data = std::make_unique<RangeData2D>();
  range_data->origin = Eigen::Vector2f(-0.5f, 0.5f);
  range_data->returns.push_back(Eigen::Vector2f(-10.f, 0.5f));  // beyond cell (4, 4)
  range_data->returns.push_back(Eigen::Vector2f(5.f, 0.5f));    // beyond max x
  const RangeDataInsertCounts counts = inserter_.Insert(*range_data, &grid_);
  EXPECT_EQ(counts.hits_inserted, 0u);
  EXPECT_EQ(counts.hits_outside_grid, 2u);
  EXPECT_EQ(counts.rays_clipped, 2u);
  EXPECT_EQ(grid_.writes_outside_grid(), 0u);  // nothing outside was even attempted
  for (int y = 0; y < 5; ++y) {
    for (int x = 0; x < 5; ++x) {
      const Eigen::Array2i cell(x, y);
      if (x == 4) {
        EXPECT_NEAR(kMiss, grid_.GetProbability(cell), 1e-4) << y;  // the clipped rays
      } else {
        EXPECT_FALSE(grid_.IsKnown(cell)) << x << " " << y;
      }
    }
  }
  // No cell near the edge picked up the far hit by index truncation.
  EXPECT_LT(grid_.GetProbability(Eigen::Array2i(4, 0)), 0.5f);
  EXPECT_LT(grid_.GetProbability(Eigen::Array2i(4, 4)), 0.5f);
}

TEST_F(RangeDataInserter2DTest, RaysMissingTheGridAndInvalidPoints) {
  auto range_data = std::make_unique<RangeData2D>();
  range_data->origin = Eigen::Vector2f(-0.5f, 10.f);             // above the grid (y > 5)
  range_data->returns.push_back(Eigen::Vector2f(-3.5f, 12.f));   // ray stays outside
  range_data->returns.push_back(Eigen::Vector2f(NAN, 0.5f));     // invalid
  range_data->misses.push_back(Eigen::Vector2f(-0.5f, -10.f));   // ray crosses column j = 1
  range_data->misses.push_back(Eigen::Vector2f(INFINITY, 1.f));  // invalid
  const RangeDataInsertCounts counts = inserter_.Insert(*range_data, &grid_);
  EXPECT_EQ(counts.hits_outside_grid, 1u);
  EXPECT_EQ(counts.points_invalid, 2u);
  EXPECT_EQ(counts.rays_outside_grid, 1u);
  EXPECT_EQ(counts.rays_clipped, 1u);
  for (int y = 0; y < 5; ++y) {
    for (int x = 0; x < 5; ++x) {
      const Eigen::Array2i cell(x, y);
      if (y == 1) {
        EXPECT_NEAR(kMiss, grid_.GetProbability(cell), 1e-4) << x;
      } else {
        EXPECT_FALSE(grid_.IsKnown(cell)) << x << " " << y;
      }
    }
  }
  range_data->origin = Eigen::Vector2f(NAN, 0.f);
  EXPECT_EQ(inserter_.Insert(*range_data, &grid_).insertions_dropped, 1u);
  EXPECT_EQ(inserter_.totals().insertions_dropped, 1u);
  EXPECT_EQ(inserter_.totals().points_invalid, 2u);
}

TEST_F(RangeDataInserter2DTest, HitsWinOverMissesOfTheSameScan) {
  auto range_data = std::make_unique<RangeData2D>();
  range_data->origin = Eigen::Vector2f(-0.5f, 0.5f);
  range_data->returns.push_back(Eigen::Vector2f(-3.5f, 0.5f));  // cell (4, 4)
  range_data->returns.push_back(Eigen::Vector2f(-1.5f, 0.5f));  // cell (4, 2), on that ray
  (void)inserter_.Insert(*range_data, &grid_);
  EXPECT_NEAR(kHit, grid_.GetProbability(Eigen::Array2i(4, 2)), 1e-4);
  EXPECT_NEAR(kHit, grid_.GetProbability(Eigen::Array2i(4, 4)), 1e-4);
  EXPECT_NEAR(kMiss, grid_.GetProbability(Eigen::Array2i(4, 1)), 1e-4);  // the origin cell
  EXPECT_NEAR(kMiss, grid_.GetProbability(Eigen::Array2i(4, 3)), 1e-4);
}

TEST(RangeDataInserter2DNoFreeSpaceTest, OnlyHits) {
  ProbabilityGrid2D grid(MapLimits2D(1., Eigen::Vector2d(1., 5.), CellLimits2D{5, 5}));
  RangeDataInserter2D inserter(RangeDataInserter2DOptions{kHit, kMiss, false});
  auto range_data = std::make_unique<RangeData2D>();
  range_data->origin = Eigen::Vector2f(-0.5f, 0.5f);
  range_data->returns.push_back(Eigen::Vector2f(-3.5f, 0.5f));
  range_data->misses.push_back(Eigen::Vector2f(-0.5f, 3.5f));
  (void)inserter.Insert(*range_data, &grid);
  int known = 0;
  for (int y = 0; y < 5; ++y) {
    for (int x = 0; x < 5; ++x) known += grid.IsKnown(Eigen::Array2i(x, y)) ? 1 : 0;
  }
  EXPECT_EQ(known, 1);
  EXPECT_NEAR(kHit, grid.GetProbability(Eigen::Array2i(4, 4)), 1e-4);
}

// The fixed grid is a window on Cartographer's grown grid: a 50 x 40 cell grid inside a
// 200 x 200 one (same lattice) ends up with exactly the big grid's values in every cell,
// although most returns and rays leave it, from origins inside and outside it. (No hit or
// ray leaves the big grid, so there every ray is Cartographer's own mask.)
TEST(RangeDataInserter2DWindowTest, SmallGridEqualsTheSameCellsOfALargeOne) {
  const double resolution = 0.05;
  const MapLimits2D big_limits(resolution, Eigen::Vector2d(5.0, 5.0), CellLimits2D{200, 200});
  // Shifted by whole cells: small (i, j) is big (i + 70, j + 90).
  const MapLimits2D small_limits(resolution,
                                 Eigen::Vector2d(5.0 - 90 * resolution, 5.0 - 70 * resolution),
                                 CellLimits2D{50, 40});
  ProbabilityGrid2D big(big_limits);
  ProbabilityGrid2D small(small_limits);
  RangeDataInserter2D inserter{RangeDataInserter2DOptions{}};
  std::mt19937 rng(17);
  std::uniform_real_distribution<float> coordinate(-4.5f, 4.5f);
  std::uniform_real_distribution<float> near_origin(-0.6f, 0.6f);
  auto range_data = std::make_unique<RangeData2D>();
  uint64_t origins_outside = 0;
  for (int scan = 0; scan < 30; ++scan) {
    range_data->returns.clear();
    range_data->misses.clear();
    // The small grid spans world x in [-1.5, 0.5] and y in [-1.0, 1.5]; some origins lie
    // outside it (x beyond 0.5 or below -1.5).
    range_data->origin = Eigen::Vector2f(-0.5f + 3.f * near_origin(rng), near_origin(rng));
    if (!small_limits.Contains(small_limits.GetCellIndex(range_data->origin))) ++origins_outside;
    for (int k = 0; k < 300; ++k) {
      range_data->returns.emplace_back(coordinate(rng), coordinate(rng));
    }
    for (int k = 0; k < 40; ++k) range_data->misses.emplace_back(coordinate(rng), coordinate(rng));
    (void)inserter.Insert(*range_data, &big);
    const RangeDataInsertCounts counts = inserter.Insert(*range_data, &small);
    ASSERT_GT(counts.rays_clipped, 0u);
  }
  EXPECT_GT(origins_outside, 5u);
  EXPECT_LT(origins_outside, 25u);
  int known = 0;
  for (int j = 0; j < 40; ++j) {
    for (int i = 0; i < 50; ++i) {
      const Eigen::Array2i cell(i, j);
      ASSERT_EQ(small.GetCorrespondenceCost(cell),
                big.GetCorrespondenceCost(cell + Eigen::Array2i(70, 90)))
          << i << " " << j;
      known += small.IsKnown(cell) ? 1 : 0;
    }
  }
  EXPECT_GT(known, 1500);
}

// A 360-degree scan of a 6.05 m x 4.05 m room, 400 beams, inserted 20 times from nearby origins
// into a default-sized grid: the walls end up occupied, the room's interior free, the view
// agrees with every cell. (That Insert() does not allocate is tests/alloc_guard/core_alloc_test.)
TEST(RangeDataInserter2DRoomTest, RoomScansViewAgrees) {
  ProbabilityGrid2DOptions grid_options;
  grid_options.num_x_cells = 200;
  grid_options.num_y_cells = 200;
  ProbabilityGrid2D grid(CenteredMapLimits(Eigen::Vector2f(0.f, 0.f), grid_options));
  RangeDataInserter2D inserter{RangeDataInserter2DOptions{}};
  auto range_data = std::make_unique<RangeData2D>();
  const float half_x = 3.025f, half_y = 2.025f;  // walls through cell centres
  for (int scan = 0; scan < 20; ++scan) {
    range_data->returns.clear();
    range_data->misses.clear();
    range_data->origin = Eigen::Vector2f(0.02f * scan - 0.2f, 0.01f * scan - 0.1f);
    for (int beam = 0; beam < 400; ++beam) {
      const float angle = static_cast<float>(2.0 * M_PI * beam / 400 + 0.001 * scan);
      const Eigen::Vector2f d(std::cos(angle), std::sin(angle));
      const Eigen::Vector2f o = range_data->origin;
      float t = 1e9f;  // distance to the nearest wall along d
      if (d.x() > 0) t = std::min(t, (half_x - o.x()) / d.x());
      if (d.x() < 0) t = std::min(t, (-half_x - o.x()) / d.x());
      if (d.y() > 0) t = std::min(t, (half_y - o.y()) / d.y());
      if (d.y() < 0) t = std::min(t, (-half_y - o.y()) / d.y());
      range_data->returns.push_back(o + t * d);
    }
    const RangeDataInsertCounts counts = inserter.Insert(*range_data, &grid);
    ASSERT_EQ(counts.hits_inserted, 400u);
  }
  const MapLimits2D& limits = grid.limits();
  EXPECT_GT(grid.GetProbability(limits.GetCellIndex(Eigen::Vector2f(3.02f, 0.5f))), 0.6f);
  EXPECT_GT(grid.GetProbability(limits.GetCellIndex(Eigen::Vector2f(-1.f, -2.02f))), 0.6f);
  EXPECT_LT(grid.GetProbability(limits.GetCellIndex(Eigen::Vector2f(1.f, 1.f))), 0.4f);
  EXPECT_LT(grid.GetProbability(limits.GetCellIndex(Eigen::Vector2f(-2.f, 0.f))), 0.4f);
  EXPECT_FALSE(grid.IsKnown(limits.GetCellIndex(Eigen::Vector2f(3.5f, 0.f))));  // outside
  const solvers::GridView2D view = grid.view();
  for (int j = 0; j < view.num_y_cells; ++j) {
    for (int i = 0; i < view.num_x_cells; ++i) {
      ASSERT_EQ(view.correspondence_cost[j * view.num_x_cells + i],
                grid.GetCorrespondenceCost(Eigen::Array2i(i, j)));
    }
  }
}

}  // namespace
}  // namespace core
