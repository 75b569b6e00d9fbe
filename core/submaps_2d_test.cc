#include "core/submaps_2d.h"

#include <gtest/gtest.h>

#include <set>

namespace core {
namespace {

SubmapsOptions2D SmallOptions(int num_range_data, int pool) {
  SubmapsOptions2D options;
  options.num_range_data = num_range_data;
  options.grid_options_2d.num_x_cells = 64;
  options.grid_options_2d.num_y_cells = 64;
  options.max_num_finished_submaps = pool;
  return options;
}

RangeData2D OneHit(float x, float y) {
  RangeData2D range_data;
  range_data.origin = Eigen::Vector2f(x, y);
  range_data.returns.push_back(Eigen::Vector2f(x + 0.5f, y));
  return range_data;
}

// Cartographer's TheRightNumberOfRangeDataAreInserted: num_range_data 10, 1000 insertions.
TEST(ActiveSubmaps2DTest, TheRightNumberOfRangeDataAreInserted) {
  constexpr int kNumRangeData = 10;
  ActiveSubmaps2D submaps(SmallOptions(kNumRangeData, 1000));
  for (int i = 0; i < 1000; ++i) {
    submaps.InsertRangeData(RangeData2D{});
    if (submaps.num_active() == 2) {
      EXPECT_GE(submaps.view(submaps.num_views() - 2).num_range_data, kNumRangeData);
    }
  }
  EXPECT_EQ(submaps.num_active(), 2);
  EXPECT_EQ(submaps.num_submaps_created(), 100);
  int holding_10 = 0;
  std::set<int> indices;
  for (int i = 0; i < submaps.num_views(); ++i) {
    const SubmapView2D view = submaps.view(i);
    EXPECT_TRUE(indices.insert(view.index).second) << "submap " << view.index << " twice";
    if (view.num_range_data == kNumRangeData) {
      ++holding_10;
      EXPECT_FALSE(view.finished);
    } else {
      EXPECT_EQ(view.num_range_data, 2 * kNumRangeData);
      EXPECT_TRUE(view.finished);
    }
  }
  EXPECT_EQ(holding_10, 1);
  EXPECT_EQ(submaps.num_views(), 100);
  EXPECT_EQ(submaps.finished_submaps_dropped(), 0u);
}

// The front (older) submap is the matching one, and a new submap starts at the range
// data's origin.
TEST(ActiveSubmaps2DTest, NewSubmapsStartAtTheOrigin) {
  ActiveSubmaps2D submaps(SmallOptions(2, 4));
  submaps.InsertRangeData(OneHit(0.f, 0.f));
  submaps.InsertRangeData(OneHit(0.f, 0.f));
  submaps.InsertRangeData(OneHit(1.f, 0.5f));  // the third starts submap 1 at (1, 0.5)
  ASSERT_EQ(submaps.num_active(), 2);
  EXPECT_EQ(submaps.active_index(0), 0);
  EXPECT_EQ(&submaps.matching_grid(), &submaps.active_grid(0));
  const SubmapView2D second = submaps.view(1);
  EXPECT_EQ(second.index, 1);
  EXPECT_FLOAT_EQ(second.origin.x(), 1.f);
  EXPECT_FLOAT_EQ(second.origin.y(), 0.5f);
  // Its grid is centred there: the hit at (1.5, 0.5) is in it.
  const ProbabilityGrid2D& grid = submaps.active_grid(1);
  EXPECT_TRUE(grid.IsKnown(grid.limits().GetCellIndex(Eigen::Vector2f(1.5f, 0.5f))));
}

// A finished submap keeps exactly its known cells, at the same world positions.
TEST(ActiveSubmaps2DTest, FinishedSubmapsAreCroppedCopies) {
  ActiveSubmaps2D submaps(SmallOptions(1, 4));
  submaps.InsertRangeData(OneHit(0.f, 0.f));
  // Copy the front grid's known cells before it finishes.
  const ProbabilityGrid2D& front = submaps.active_grid(0);
  std::vector<std::pair<Eigen::Vector2f, uint16_t>> known;
  for (int j = 0; j < 64; ++j) {
    for (int i = 0; i < 64; ++i) {
      const Eigen::Array2i cell(i, j);
      if (front.IsKnown(cell)) {
        known.emplace_back(front.limits().GetCellCenter(cell),
                           front.correspondence_cost_cells()[front.limits().ToFlatIndex(cell)]);
      }
    }
  }
  ASSERT_GT(known.size(), 5u);
  submaps.InsertRangeData(OneHit(0.2f, 0.f));  // the front reaches 2 and finishes
  ASSERT_EQ(submaps.num_finished_kept(), 1);
  const SubmapView2D finished = submaps.view(0);
  EXPECT_TRUE(finished.finished);
  EXPECT_LT(finished.limits.num_cells(), 64 * 64);
  // The second insertion changed cells too; every cell known before is still known.
  for (const auto& [centre, value] : known) {
    const Eigen::Array2i cell = finished.limits.GetCellIndex(centre);
    ASSERT_TRUE(finished.limits.Contains(cell));
    EXPECT_NE(finished.cells[finished.limits.ToFlatIndex(cell)], 0u);
  }
  EXPECT_EQ(submaps.num_views(), 2);  // the finished one once, and the newer active one
}

TEST(ActiveSubmaps2DTest, FullPoolDropsTheOldestAndCounts) {
  ActiveSubmaps2D submaps(SmallOptions(1, 2));
  for (int i = 0; i < 10; ++i) submaps.InsertRangeData(OneHit(0.1f * i, 0.f));
  EXPECT_EQ(submaps.num_submaps_created(), 10);
  EXPECT_EQ(submaps.num_finished_kept(), 2);
  EXPECT_EQ(submaps.finished_submaps_dropped(), 7u);  // 9 finished, 2 kept
  EXPECT_EQ(submaps.view(0).index, 7);
  EXPECT_EQ(submaps.view(1).index, 8);
}

TEST(ActiveSubmaps2DTest, ValidatesOptions) {
  SubmapsOptions2D options;
  options.num_range_data = 0;
  EXPECT_NE(ValidateSubmapsOptions2D(options).find("num_range_data"), std::string_view::npos);
  options = {};
  options.max_num_finished_submaps = -1;
  EXPECT_NE(ValidateSubmapsOptions2D(options).find("max_num_finished_submaps"),
            std::string_view::npos);
  options = {};
  options.range_data_inserter.hit_probability = 0.4;
  EXPECT_FALSE(ValidateSubmapsOptions2D(options).empty());
  EXPECT_TRUE(ValidateSubmapsOptions2D({}).empty());
}

}  // namespace
}  // namespace core
