#include "core/probability_grid_2d.h"

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace core {
namespace {

std::vector<uint16_t> Table(float probability) {
  std::vector<uint16_t> table(kUpdateTableSize);
  ComputeLookupTableToApplyCorrespondenceCostOdds(
      Odds(probability), std::span<uint16_t, kUpdateTableSize>(table.data(), kUpdateTableSize));
  return table;
}

std::span<const uint16_t, kUpdateTableSize> Span(const std::vector<uint16_t>& table) {
  return std::span<const uint16_t, kUpdateTableSize>(table.data(), kUpdateTableSize);
}

// Cartographer's probability_grid_test.cc, ApplyOdds.
TEST(ProbabilityGrid2DTest, ApplyOdds) {
  ProbabilityGrid2D grid(MapLimits2D(1., Eigen::Vector2d(1., 1.), CellLimits2D{2, 2}));
  const MapLimits2D& limits = grid.limits();
  for (const Eigen::Array2i& cell :
       {Eigen::Array2i(0, 0), Eigen::Array2i(0, 1), Eigen::Array2i(1, 0), Eigen::Array2i(1, 1)}) {
    EXPECT_TRUE(limits.Contains(cell));
    EXPECT_FALSE(grid.IsKnown(cell));
  }

  EXPECT_EQ(grid.SetProbability(Eigen::Array2i(1, 0), 0.5f), GridWriteStatus::kWritten);
  EXPECT_EQ(grid.ApplyLookupTable(Eigen::Array2i(1, 0), Span(Table(0.9f))),
            GridWriteStatus::kWritten);
  grid.FinishUpdate();
  EXPECT_GT(grid.GetProbability(Eigen::Array2i(1, 0)), 0.5f);

  EXPECT_EQ(grid.SetProbability(Eigen::Array2i(0, 1), 0.5f), GridWriteStatus::kWritten);
  EXPECT_EQ(grid.ApplyLookupTable(Eigen::Array2i(0, 1), Span(Table(0.1f))),
            GridWriteStatus::kWritten);
  grid.FinishUpdate();
  EXPECT_LT(grid.GetProbability(Eigen::Array2i(0, 1)), 0.5f);

  // Tests adding odds to an unknown cell.
  EXPECT_EQ(grid.ApplyLookupTable(Eigen::Array2i(1, 1), Span(Table(0.42f))),
            GridWriteStatus::kWritten);
  EXPECT_NEAR(grid.GetProbability(Eigen::Array2i(1, 1)), 0.42f, 1e-4f);

  // Tests that further updates are ignored if FinishUpdate() isn't called.
  EXPECT_EQ(grid.ApplyLookupTable(Eigen::Array2i(1, 1), Span(Table(0.9f))),
            GridWriteStatus::kAlreadyUpdated);
  EXPECT_NEAR(grid.GetProbability(Eigen::Array2i(1, 1)), 0.42f, 1e-4f);
  grid.FinishUpdate();
  EXPECT_EQ(grid.ApplyLookupTable(Eigen::Array2i(1, 1), Span(Table(0.9f))),
            GridWriteStatus::kWritten);
  EXPECT_GT(grid.GetProbability(Eigen::Array2i(1, 1)), 0.42f);
}

// The unknown cost from free space: none known, Cartographer's 0.9; one miss, the miss's cost;
// only a hit, no information (0.5); the freest cell at the bound, 0.9 exactly again. The view
// keeps Cartographer's 0.9 whatever the grid holds.
TEST(ProbabilityGrid2DTest, UnknownCostFromFreeSpaceFollowsTheFreestCellToTheBound) {
  ProbabilityGrid2D grid(MapLimits2D(1., Eigen::Vector2d(2., 2.), CellLimits2D{2, 2}));
  EXPECT_EQ(grid.UnknownCostFromFreeSpace(), kMaxCorrespondenceCost);
  EXPECT_EQ(grid.freest_known_cost(), kMaxCorrespondenceCost);
  const std::vector<uint16_t> hit = Table(0.55f);
  const std::vector<uint16_t> miss = Table(0.49f);
  ASSERT_EQ(grid.ApplyLookupTable(Eigen::Array2i(0, 0), Span(hit)), GridWriteStatus::kWritten);
  grid.FinishUpdate();
  EXPECT_NEAR(grid.freest_known_cost(), 0.45f, 1e-4f);
  EXPECT_EQ(grid.UnknownCostFromFreeSpace(), 0.5f);
  ASSERT_EQ(grid.ApplyLookupTable(Eigen::Array2i(1, 1), Span(miss)), GridWriteStatus::kWritten);
  grid.FinishUpdate();
  EXPECT_NEAR(grid.UnknownCostFromFreeSpace(), 0.51f, 1e-4f);
  EXPECT_EQ(grid.view().unknown_cost, kMaxCorrespondenceCost);
  // Missed again and again: the cost climbs with every miss until the bound.
  int misses = 1;
  float previous = grid.UnknownCostFromFreeSpace();
  while (grid.UnknownCostFromFreeSpace() < kMaxCorrespondenceCost && misses < 200) {
    ASSERT_EQ(grid.ApplyLookupTable(Eigen::Array2i(1, 1), Span(miss)), GridWriteStatus::kWritten);
    grid.FinishUpdate();
    ++misses;
    EXPECT_GT(grid.UnknownCostFromFreeSpace(), previous) << misses;
    previous = grid.UnknownCostFromFreeSpace();
  }
  EXPECT_EQ(grid.UnknownCostFromFreeSpace(), kMaxCorrespondenceCost);
  EXPECT_GE(misses, 50);
  EXPECT_LE(misses, 60);
  // A hit on the freest cell later does not lower it (the freest cell the grid has held).
  ASSERT_EQ(grid.ApplyLookupTable(Eigen::Array2i(1, 1), Span(hit)), GridWriteStatus::kWritten);
  grid.FinishUpdate();
  EXPECT_EQ(grid.UnknownCostFromFreeSpace(), kMaxCorrespondenceCost);
  // A grid made from cells knows the freest of them; Reset forgets it.
  const std::vector<uint16_t> cells(grid.correspondence_cost_cells().begin(),
                                    grid.correspondence_cost_cells().end());
  const ProbabilityGrid2D copy(grid.limits(), cells);
  EXPECT_LT(copy.freest_known_cost(), kMaxCorrespondenceCost);
  EXPECT_EQ(copy.UnknownCostFromFreeSpace(), copy.freest_known_cost());
  grid.Reset(grid.limits());
  EXPECT_EQ(grid.UnknownCostFromFreeSpace(), kMaxCorrespondenceCost);
  EXPECT_EQ(grid.freest_known_cost(), kMaxCorrespondenceCost);
  ASSERT_EQ(grid.SetProbability(Eigen::Array2i(0, 1), 0.4f), GridWriteStatus::kWritten);
  EXPECT_NEAR(grid.UnknownCostFromFreeSpace(), 0.6f, 1e-4f);
}

// Cartographer's GetProbability.
TEST(ProbabilityGrid2DTest, GetProbability) {
  ProbabilityGrid2D grid(MapLimits2D(1., Eigen::Vector2d(1., 2.), CellLimits2D{2, 2}));
  const MapLimits2D& limits = grid.limits();
  EXPECT_EQ(limits.max(), Eigen::Vector2d(1., 2.));
  const Eigen::Array2i cell = limits.GetCellIndex(Eigen::Vector2f(-0.5f, 0.5f));
  EXPECT_EQ(grid.SetProbability(cell, kMaxProbability), GridWriteStatus::kWritten);
  EXPECT_NEAR(grid.GetProbability(cell), kMaxProbability, 1e-6);
  for (const Eigen::Vector2f& point :
       {Eigen::Vector2f(-0.5f, 1.5f), Eigen::Vector2f(0.5f, 0.5f), Eigen::Vector2f(0.5f, 1.5f)}) {
    EXPECT_TRUE(limits.Contains(limits.GetCellIndex(point)));
    EXPECT_FALSE(grid.IsKnown(limits.GetCellIndex(point)));
  }
  // A known cell cannot be set again.
  EXPECT_EQ(grid.SetProbability(cell, 0.3f), GridWriteStatus::kAlreadyKnown);
  EXPECT_NEAR(grid.GetProbability(cell), kMaxProbability, 1e-6);
}

// Cartographer's GetCellIndex.
TEST(ProbabilityGrid2DTest, GetCellIndex) {
  ProbabilityGrid2D grid(MapLimits2D(2., Eigen::Vector2d(8., 14.), CellLimits2D{14, 8}));
  const MapLimits2D& limits = grid.limits();
  EXPECT_EQ(limits.cell_limits().num_x_cells, 14);
  EXPECT_EQ(limits.cell_limits().num_y_cells, 8);
  auto index = [&](float x, float y) { return limits.GetCellIndex(Eigen::Vector2f(x, y)); };
  EXPECT_TRUE((Eigen::Array2i(0, 0) == index(7.f, 13.f)).all());
  EXPECT_TRUE((Eigen::Array2i(13, 0) == index(7.f, -13.f)).all());
  EXPECT_TRUE((Eigen::Array2i(0, 7) == index(-7.f, 13.f)).all());
  EXPECT_TRUE((Eigen::Array2i(13, 7) == index(-7.f, -13.f)).all());
  // Check around the origin.
  EXPECT_TRUE((Eigen::Array2i(6, 3) == index(0.5f, 0.5f)).all());
  EXPECT_TRUE((Eigen::Array2i(6, 3) == index(1.5f, 1.5f)).all());
  EXPECT_TRUE((Eigen::Array2i(7, 3) == index(0.5f, -0.5f)).all());
  EXPECT_TRUE((Eigen::Array2i(6, 4) == index(-0.5f, 0.5f)).all());
  EXPECT_TRUE((Eigen::Array2i(7, 4) == index(-0.5f, -0.5f)).all());
}

TEST(ProbabilityGrid2DTest, CellCentreAndFlatIndex) {
  const MapLimits2D limits(0.05, Eigen::Vector2d(3.0, -1.0), CellLimits2D{40, 30});
  for (int j = 0; j < 30; ++j) {
    for (int i = 0; i < 40; ++i) {
      const Eigen::Array2i cell(i, j);
      const Eigen::Vector2f centre = limits.GetCellCenter(cell);
      EXPECT_NEAR(centre.x(), 3.0 - 0.05 * (j + 0.5), 1e-5);
      EXPECT_NEAR(centre.y(), -1.0 - 0.05 * (i + 0.5), 1e-5);
      ASSERT_TRUE((limits.GetCellIndex(centre) == cell).all()) << i << " " << j;
      ASSERT_EQ(limits.ToFlatIndex(cell), j * 40 + i);
    }
  }
  EXPECT_FALSE(limits.Contains(Eigen::Array2i(-1, 0)));
  EXPECT_FALSE(limits.Contains(Eigen::Array2i(40, 0)));
  EXPECT_FALSE(limits.Contains(Eigen::Array2i(0, 30)));
  // Far and non-finite points map outside every grid instead of overflowing.
  EXPECT_FALSE(limits.Contains(limits.GetCellIndex(Eigen::Vector2f(1e30f, 0.f))));
  EXPECT_FALSE(limits.Contains(limits.GetCellIndex(Eigen::Vector2f(NAN, 0.f))));
  EXPECT_FALSE(limits.Contains(limits.GetCellIndex(Eigen::Vector2f(0.f, -INFINITY))));
}

// Cartographer's CorrectCropping (ComputeCroppedLimits).
TEST(ProbabilityGrid2DTest, CorrectCropping) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<float> value_distribution(kMinProbability, kMaxProbability);
  ProbabilityGrid2D grid(MapLimits2D(0.05, Eigen::Vector2d(10., 10.), CellLimits2D{400, 400}));
  Eigen::Array2i offset;
  CellLimits2D limits;
  grid.ComputeCroppedLimits(&offset, &limits);
  EXPECT_TRUE((offset == Eigen::Array2i(0, 0)).all());
  EXPECT_EQ(limits.num_x_cells, 1);
  EXPECT_EQ(limits.num_y_cells, 1);
  for (int y = 100; y < 300; ++y) {
    for (int x = 100; x < 300; ++x) {
      ASSERT_EQ(grid.SetProbability(Eigen::Array2i(x, y), value_distribution(rng)),
                GridWriteStatus::kWritten);
    }
  }
  grid.ComputeCroppedLimits(&offset, &limits);
  EXPECT_TRUE((offset == Eigen::Array2i(100, 100)).all());
  EXPECT_EQ(limits.num_x_cells, 200);
  EXPECT_EQ(limits.num_y_cells, 200);
}

TEST(ProbabilityGrid2DTest, OutsideWritesAreCountedAndDropped) {
  ProbabilityGrid2D grid(MapLimits2D(1., Eigen::Vector2d(1., 1.), CellLimits2D{3, 2}));
  const std::vector<uint16_t> hit = Table(0.55f);
  EXPECT_EQ(grid.ApplyLookupTable(Eigen::Array2i(3, 0), Span(hit)), GridWriteStatus::kOutsideGrid);
  EXPECT_EQ(grid.ApplyLookupTable(Eigen::Array2i(0, -1), Span(hit)), GridWriteStatus::kOutsideGrid);
  EXPECT_EQ(grid.SetProbability(Eigen::Array2i(-1, 0), 0.7f), GridWriteStatus::kOutsideGrid);
  EXPECT_EQ(grid.writes_outside_grid(), 3u);
  EXPECT_EQ(grid.pending_updates(), 0);
  EXPECT_TRUE(grid.known_cells_box().isEmpty());
  for (uint16_t value : grid.correspondence_cost_cells()) EXPECT_EQ(value, 0);
}

TEST(ProbabilityGrid2DTest, CenteredLimitsAndValidation) {
  ProbabilityGrid2DOptions options;
  options.resolution = 0.05;
  options.num_x_cells = 100;
  options.num_y_cells = 60;
  EXPECT_TRUE(ValidateProbabilityGrid2DOptions(options).empty());
  const MapLimits2D limits = CenteredMapLimits(Eigen::Vector2f(1.f, 2.f), options);
  EXPECT_NEAR(limits.max().x(), 1.0 + 1.5, 1e-9);  // 60 cells of world x
  EXPECT_NEAR(limits.max().y(), 2.0 + 2.5, 1e-9);  // 100 cells of world y
  // The centre lies on a cell corner: the four cells around it are the middle ones.
  EXPECT_TRUE((limits.GetCellIndex(Eigen::Vector2f(1.01f, 2.01f)) == Eigen::Array2i(49, 29)).all());
  EXPECT_TRUE((limits.GetCellIndex(Eigen::Vector2f(0.99f, 1.99f)) == Eigen::Array2i(50, 30)).all());

  ProbabilityGrid2DOptions bad = options;
  bad.resolution = 0.0;
  EXPECT_NE(ValidateProbabilityGrid2DOptions(bad).find("resolution"), std::string_view::npos);
  bad = options;
  bad.num_x_cells = 0;
  EXPECT_NE(ValidateProbabilityGrid2DOptions(bad).find("num_x_cells"), std::string_view::npos);
  bad = options;
  bad.num_y_cells = kMaxGridCellsPerAxis + 1;
  EXPECT_NE(ValidateProbabilityGrid2DOptions(bad).find("num_y_cells"), std::string_view::npos);
}

// The float mirror behind view() agrees with GetCorrespondenceCost on every cell, through
// SetProbability, ApplyLookupTable (marked and finished) and Reset.
TEST(ProbabilityGrid2DTest, ViewAgreesWithEveryCell) {
  const MapLimits2D limits(0.05, Eigen::Vector2d(2.0, 1.5), CellLimits2D{37, 23});
  ProbabilityGrid2D grid(limits);
  const std::vector<uint16_t> hit = Table(0.55f);
  const std::vector<uint16_t> miss = Table(0.49f);
  auto expect_agreement = [&] {
    const solvers::GridView2D view = grid.view();
    ASSERT_EQ(view.num_x_cells, 37);
    ASSERT_EQ(view.num_y_cells, 23);
    EXPECT_EQ(view.resolution, 0.05);
    EXPECT_EQ(view.max_x, 2.0);
    EXPECT_EQ(view.max_y, 1.5);
    for (int j = 0; j < view.num_y_cells; ++j) {
      for (int i = 0; i < view.num_x_cells; ++i) {
        ASSERT_EQ(view.correspondence_cost[j * view.num_x_cells + i],
                  grid.GetCorrespondenceCost(Eigen::Array2i(i, j)))
            << i << " " << j;
      }
    }
  };
  expect_agreement();
  EXPECT_EQ(grid.view().correspondence_cost[0], kMaxCorrespondenceCost);  // unknown reads 0.9

  std::mt19937 rng(7);
  std::uniform_int_distribution<int> ix(0, 36), iy(0, 22), pick(0, 3);
  std::uniform_real_distribution<float> probability(0.f, 1.f);
  for (int round = 0; round < 30; ++round) {
    for (int k = 0; k < 200; ++k) {
      const Eigen::Array2i cell(ix(rng), iy(rng));
      switch (pick(rng)) {
        case 0:
          (void)grid.SetProbability(cell, probability(rng));
          break;
        case 1:
          (void)grid.ApplyLookupTable(cell, Span(hit));
          break;
        default:
          (void)grid.ApplyLookupTable(cell, Span(miss));
          break;
      }
    }
    expect_agreement();  // with markers pending
    grid.FinishUpdate();
    expect_agreement();
  }
  // The view's cell centre convention is the grid's.
  const solvers::GridView2D view = grid.view();
  const Eigen::Vector2f centre = limits.GetCellCenter(Eigen::Array2i(5, 9));
  EXPECT_NEAR(centre.x(), view.max_x - (9 + 0.5) * view.resolution, 1e-6);
  EXPECT_NEAR(centre.y(), view.max_y - (5 + 0.5) * view.resolution, 1e-6);

  grid.Reset(MapLimits2D(0.05, Eigen::Vector2d(5.0, 5.0), CellLimits2D{37, 23}));
  EXPECT_TRUE(grid.known_cells_box().isEmpty());
  EXPECT_EQ(grid.view().max_x, 5.0);
  for (int j = 0; j < 23; ++j) {
    for (int i = 0; i < 37; ++i) {
      ASSERT_FALSE(grid.IsKnown(Eigen::Array2i(i, j)));
      ASSERT_EQ(grid.view().correspondence_cost[j * 37 + i], kMaxCorrespondenceCost);
    }
  }
}

}  // namespace
}  // namespace core
