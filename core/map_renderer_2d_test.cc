#include "core/map_renderer_2d.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <memory>
#include <random>
#include <vector>

namespace core {
namespace {

ProbabilityGrid2DOptions GridOptions(double resolution, int num_x_cells, int num_y_cells) {
  ProbabilityGrid2DOptions options;
  options.resolution = resolution;
  options.num_x_cells = num_x_cells;
  options.num_y_cells = num_y_cells;
  return options;
}

std::unique_ptr<ProbabilityGrid2D> MakeGrid(const Eigen::Vector2f& centre, double resolution = 0.05,
                                            int num_x_cells = 40, int num_y_cells = 40) {
  return std::make_unique<ProbabilityGrid2D>(
      CenteredMapLimits(centre, GridOptions(resolution, num_x_cells, num_y_cells)));
}

// Sets the cell containing world `xy`; returns its index.
Eigen::Array2i SetAt(ProbabilityGrid2D* grid, const Eigen::Vector2f& xy, float probability) {
  const Eigen::Array2i index = grid->limits().GetCellIndex(xy);
  EXPECT_EQ(grid->SetProbability(index, probability), GridWriteStatus::kWritten);
  return index;
}

double ThreadCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

double Logit(double p) { return std::log(p / (1.0 - p)); }
double Sigmoid(double l) { return 1.0 / (1.0 + std::exp(-l)); }

float OutAt(const OccupancyGrid2D& out, const Eigen::Vector2f& xy) {
  const Eigen::Array2i index = out.limits.GetCellIndex(xy);
  EXPECT_TRUE(out.limits.Contains(index)) << xy.transpose();
  if (!out.limits.Contains(index)) return -2.f;
  return out.probability[out.limits.ToFlatIndex(index)];
}

int NumKnown(const OccupancyGrid2D& out) {
  int known = 0;
  for (int k = 0; k < out.limits.num_cells(); ++k) known += out.IsKnown(k) ? 1 : 0;
  return known;
}

TEST(MapRenderer2DTest, OneSubmapRendersToItself) {
  auto grid = MakeGrid(Eigen::Vector2f(0.3f, -0.2f));
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> probability(0.1f, 0.9f);
  std::bernoulli_distribution known(0.6);
  // Cells i in [5, 20], j in [8, 30], some of them left unknown.
  for (int j = 8; j <= 30; ++j) {
    for (int i = 5; i <= 20; ++i) {
      if (known(rng) || i == 5 || i == 20 || j == 8 || j == 30) {
        ASSERT_EQ(grid->SetProbability(Eigen::Array2i(i, j), probability(rng)),
                  GridWriteStatus::kWritten);
      }
    }
  }
  const ProbabilityGrid2D* submaps[] = {grid.get()};
  MapRenderer2D renderer(MapRenderer2DOptions{.margin_cells = 3});
  OccupancyGrid2D out;
  ASSERT_EQ(renderer.Render(submaps, &out), RenderStatus::kRendered);

  EXPECT_DOUBLE_EQ(out.limits.resolution(), 0.05);
  EXPECT_EQ(out.limits.cell_limits().num_x_cells, 16 + 6);
  EXPECT_EQ(out.limits.cell_limits().num_y_cells, 23 + 6);
  ASSERT_EQ(out.probability.size(), static_cast<std::size_t>(out.limits.num_cells()));
  // Same lattice: output cell (i, j) is submap cell (i + 5 - 3, j + 8 - 3).
  EXPECT_NEAR(out.limits.max().x(), grid->limits().max().x() - 5 * 0.05, 1e-9);
  EXPECT_NEAR(out.limits.max().y(), grid->limits().max().y() - 2 * 0.05, 1e-9);
  int compared = 0;
  for (int j = 0; j < out.limits.cell_limits().num_y_cells; ++j) {
    for (int i = 0; i < out.limits.cell_limits().num_x_cells; ++i) {
      const Eigen::Array2i sub(i + 2, j + 5);
      const Eigen::Vector2f centre = out.limits.GetCellCenter(Eigen::Array2i(i, j));
      ASSERT_LT((grid->limits().GetCellCenter(sub) - centre).norm(), 1e-5f);
      const float p = out.probability[out.limits.ToFlatIndex(Eigen::Array2i(i, j))];
      if (grid->IsKnown(sub)) {
        EXPECT_NEAR(p, grid->GetProbability(sub), 2e-6f) << i << " " << j;
        ++compared;
      } else {
        EXPECT_EQ(p, kUnknownOccupancy) << i << " " << j;
      }
    }
  }
  EXPECT_GT(compared, 16 * 2 + 23 * 2);
}

TEST(MapRenderer2DTest, TwoOverlappingSubmapsTakeTheMeanOfLogOdds) {
  // 0.5 m and 0.25 m are whole cells apart: the two submaps share a lattice.
  auto a = MakeGrid(Eigen::Vector2f(0.f, 0.f));
  auto b = MakeGrid(Eigen::Vector2f(0.5f, 0.25f));
  const Eigen::Vector2f both(0.125f, 0.075f);
  const Eigen::Vector2f only_a(-0.525f, -0.325f);
  const Eigen::Vector2f only_b(1.025f, 0.875f);
  const Eigen::Array2i a_both = SetAt(a.get(), both, 0.8f);
  const Eigen::Array2i b_both = SetAt(b.get(), both, 0.3f);
  const Eigen::Array2i a_only = SetAt(a.get(), only_a, 0.7f);
  const Eigen::Array2i b_only = SetAt(b.get(), only_b, 0.2f);

  const ProbabilityGrid2D* submaps[] = {a.get(), b.get()};
  MapRenderer2D renderer;
  OccupancyGrid2D out;
  ASSERT_EQ(renderer.Render(submaps, &out), RenderStatus::kRendered);
  const double expected =
      Sigmoid(0.5 * (Logit(a->GetProbability(a_both)) + Logit(b->GetProbability(b_both))));
  EXPECT_NEAR(OutAt(out, both), expected, 1e-5);
  // Neither the mean of the probabilities nor the Bayes product of the two.
  EXPECT_GT(std::abs(expected - 0.55), 0.01);
  EXPECT_NEAR(OutAt(out, only_a), a->GetProbability(a_only), 2e-6);
  EXPECT_NEAR(OutAt(out, only_b), b->GetProbability(b_only), 2e-6);
  EXPECT_EQ(NumKnown(out), 3);

  // The order of the submaps does not matter.
  const ProbabilityGrid2D* reversed[] = {b.get(), a.get()};
  OccupancyGrid2D out_reversed;
  ASSERT_EQ(renderer.Render(reversed, &out_reversed), RenderStatus::kRendered);
  EXPECT_NEAR(OutAt(out_reversed, both), expected, 1e-5);
  EXPECT_EQ(out_reversed.limits.num_cells(), out.limits.num_cells());
}

TEST(MapRenderer2DTest, UnknownStaysUnknown) {
  auto grid = MakeGrid(Eigen::Vector2f(0.f, 0.f));
  // A ring of known cells around an unknown hole.
  for (int j = 10; j <= 20; ++j) {
    for (int i = 10; i <= 20; ++i) {
      if (i == 10 || i == 20 || j == 10 || j == 20) {
        ASSERT_EQ(grid->SetProbability(Eigen::Array2i(i, j), 0.9f), GridWriteStatus::kWritten);
      }
    }
  }
  auto empty = MakeGrid(Eigen::Vector2f(5.f, 5.f));
  const ProbabilityGrid2D* submaps[] = {empty.get(), grid.get()};
  MapRenderer2D renderer;
  OccupancyGrid2D out;
  ASSERT_EQ(renderer.Render(submaps, &out), RenderStatus::kRendered);
  // The empty submap adds nothing, not even to the box: 11 cells plus 2 margins.
  EXPECT_EQ(out.limits.cell_limits().num_x_cells, 15);
  EXPECT_EQ(out.limits.cell_limits().num_y_cells, 15);
  EXPECT_EQ(NumKnown(out), 40);
  for (int j = 0; j < 15; ++j) {
    for (int i = 0; i < 15; ++i) {
      const bool ring =
          (i == 2 || i == 12 || j == 2 || j == 12) && i >= 2 && i <= 12 && j >= 2 && j <= 12;
      const float p = out.probability[out.limits.ToFlatIndex(Eigen::Array2i(i, j))];
      if (ring) {
        EXPECT_GT(p, 0.89f) << i << " " << j;
      } else {
        EXPECT_EQ(p, kUnknownOccupancy) << i << " " << j;
      }
    }
  }

  // Nothing known at all: no cells, and an empty list likewise.
  const ProbabilityGrid2D* nothing[] = {empty.get()};
  EXPECT_EQ(renderer.Render(nothing, &out), RenderStatus::kNothingKnown);
  EXPECT_EQ(out.limits.num_cells(), 0);
  EXPECT_TRUE(out.probability.empty());
  EXPECT_EQ(renderer.Render({}, &out), RenderStatus::kNothingKnown);
}

TEST(MapRenderer2DTest, OutputBoxCoversEveryKnownCellTightly) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> centre(-6.f, 6.f);
  std::uniform_int_distribution<int> cell(0, 39);
  std::vector<std::unique_ptr<ProbabilityGrid2D>> grids;
  std::vector<const ProbabilityGrid2D*> submaps;
  double x_lo = 1e9, x_hi = -1e9, y_lo = 1e9, y_hi = -1e9;
  for (int s = 0; s < 6; ++s) {
    // Arbitrary centres: these submaps do not share a lattice.
    grids.push_back(MakeGrid(Eigen::Vector2f(centre(rng), centre(rng))));
    for (int k = 0; k < 30; ++k) {
      const Eigen::Array2i index(cell(rng), cell(rng));
      if (grids.back()->SetProbability(index, 0.8f) != GridWriteStatus::kWritten) continue;
      const Eigen::Vector2f c = grids.back()->limits().GetCellCenter(index);
      x_lo = std::min<double>(x_lo, c.x() - 0.025);
      x_hi = std::max<double>(x_hi, c.x() + 0.025);
      y_lo = std::min<double>(y_lo, c.y() - 0.025);
      y_hi = std::max<double>(y_hi, c.y() + 0.025);
    }
    submaps.push_back(grids.back().get());
  }
  MapRenderer2D renderer(MapRenderer2DOptions{.margin_cells = 1});
  OccupancyGrid2D out;
  ASSERT_EQ(renderer.Render(submaps, &out), RenderStatus::kRendered);
  for (const auto& grid : grids) {
    const Eigen::AlignedBox2i& box = grid->known_cells_box();
    for (int j = box.min().y(); j <= box.max().y(); ++j) {
      for (int i = box.min().x(); i <= box.max().x(); ++i) {
        if (!grid->IsKnown(Eigen::Array2i(i, j))) continue;
        const Eigen::Vector2f c = grid->limits().GetCellCenter(Eigen::Array2i(i, j));
        const Eigen::Array2i index = out.limits.GetCellIndex(c);
        ASSERT_TRUE(out.limits.Contains(index)) << c.transpose();
        EXPECT_GT(out.probability[out.limits.ToFlatIndex(index)], 0.79f) << c.transpose();
      }
    }
  }
  // Tight: the union grown to the lattice (< 1 cell per side) plus the margin.
  const double r = 0.05;
  const double out_x_lo = out.limits.max().x() - out.limits.cell_limits().num_y_cells * r;
  const double out_y_lo = out.limits.max().y() - out.limits.cell_limits().num_x_cells * r;
  EXPECT_LE(out.limits.max().x() - x_hi, 2 * r + 1e-6);
  EXPECT_GE(out.limits.max().x() - x_hi, 1 * r - 1e-6);
  EXPECT_LE(x_lo - out_x_lo, 2 * r + 1e-6);
  EXPECT_GE(x_lo - out_x_lo, 1 * r - 1e-6);
  EXPECT_LE(out.limits.max().y() - y_hi, 2 * r + 1e-6);
  EXPECT_LE(y_lo - out_y_lo, 2 * r + 1e-6);
  EXPECT_GE(y_lo - out_y_lo, 1 * r - 1e-6);
}

TEST(MapRenderer2DTest, SubmapsAtDifferentOriginsLandAtTheirWorldPositions) {
  auto a = MakeGrid(Eigen::Vector2f(3.0f, -2.0f));
  auto b = MakeGrid(Eigen::Vector2f(-5.123f, 7.771f));   // off a's lattice
  auto c = MakeGrid(Eigen::Vector2f(-1.0f, 1.0f), 0.1);  // another resolution
  const Eigen::Vector2f hit_a(3.4f, -1.7f);
  const Eigen::Vector2f hit_b(-5.5f, 7.2f);
  const Eigen::Vector2f hit_c(-1.33f, 0.61f);
  // Hits at the centre of the submap cell, so the output cell containing the point samples it.
  const Eigen::Vector2f at_a = a->limits().GetCellCenter(SetAt(a.get(), hit_a, 0.9f));
  const Eigen::Vector2f at_b = b->limits().GetCellCenter(SetAt(b.get(), hit_b, 0.9f));
  const Eigen::Array2i c_index = SetAt(c.get(), hit_c, 0.9f);
  const ProbabilityGrid2D* submaps[] = {a.get(), b.get(), c.get()};
  MapRenderer2D renderer;
  OccupancyGrid2D out;
  ASSERT_EQ(renderer.Render(submaps, &out), RenderStatus::kRendered);
  EXPECT_GT(OutAt(out, at_a), 0.89f);
  EXPECT_GT(OutAt(out, at_b), 0.89f);
  // The 10 cm cell of c covers 2 x 2 output cells of 5 cm.
  const Eigen::Vector2f c_centre = c->limits().GetCellCenter(c_index);
  for (const Eigen::Vector2f& d :
       {Eigen::Vector2f(-0.025f, -0.025f), Eigen::Vector2f(0.025f, -0.025f),
        Eigen::Vector2f(-0.025f, 0.025f), Eigen::Vector2f(0.025f, 0.025f)}) {
    EXPECT_GT(OutAt(out, c_centre + d), 0.89f) << d.transpose();
  }
  EXPECT_EQ(NumKnown(out), 1 + 1 + 4);
}

TEST(MapRenderer2DTest, RefusesAnOutputAboveTheCellLimit) {
  auto a = MakeGrid(Eigen::Vector2f(0.f, 0.f));
  auto b = MakeGrid(Eigen::Vector2f(3000.f, 3000.f));
  SetAt(a.get(), Eigen::Vector2f(0.f, 0.f), 0.9f);
  SetAt(b.get(), Eigen::Vector2f(3000.f, 3000.f), 0.9f);
  const ProbabilityGrid2D* submaps[] = {a.get(), b.get()};
  MapRenderer2D renderer;
  OccupancyGrid2D out;
  EXPECT_EQ(renderer.Render(submaps, &out), RenderStatus::kTooLarge);
  EXPECT_EQ(out.limits.num_cells(), 0);
  EXPECT_TRUE(out.probability.empty());
  MapRenderer2D big(MapRenderer2DOptions{.max_num_cells = (1ll << 31) - 1});
  // 60 000 x 60 000 cells is above any int-indexed grid as well.
  EXPECT_EQ(big.Render(submaps, &out), RenderStatus::kTooLarge);
}

TEST(MapRenderer2DTest, ValidatesOptions) {
  EXPECT_TRUE(ValidateMapRenderer2DOptions({}).empty());
  EXPECT_FALSE(ValidateMapRenderer2DOptions({.margin_cells = -1}).empty());
  EXPECT_FALSE(ValidateMapRenderer2DOptions({.max_num_cells = 0}).empty());
  EXPECT_FALSE(ValidateMapRenderer2DOptions({.max_num_cells = 1ll << 31}).empty());
}

#if defined(NDEBUG) && !defined(__SANITIZE_ADDRESS__)
constexpr bool kOptimizedBuild = true;
#else
constexpr bool kOptimizedBuild = false;
#endif

// Intel-sized: 80 submaps of 640 x 640 cells, every cell known (the worst case), off each
// other's lattice. 16 distinct grids (4 x 4, 6.3 m apart) listed 5 times keep memory low;
// the work per listed submap is the same. Unoptimized builds (sanitizers) take 2 x 2 grids
// of 160 cells once, and do not time. The bound is on the thread's CPU time, so that a
// loaded machine does not fail it.
TEST(MapRenderer2DTest, RendersEightySubmapsOf640CellsWellUnderASecond) {
  std::vector<std::unique_ptr<ProbabilityGrid2D>> grids;
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> probability(0.1f, 0.9f);
  const int side = kOptimizedBuild ? 4 : 2;
  const int cells = kOptimizedBuild ? 640 : 160;
  const double size = cells * 0.05;  // metres
  const float dx = static_cast<float>(6.31 / 32 * size);
  const float dy = static_cast<float>(6.29 / 32 * size);
  for (int g = 0; g < side * side; ++g) {
    grids.push_back(
        MakeGrid(Eigen::Vector2f(dx * (g % side), dy * (g / side)), 0.05, cells, cells));
    const float base = probability(rng);
    for (int j = 0; j < cells; ++j) {
      for (int i = 0; i < cells; ++i) {
        (void)grids.back()->SetProbability(Eigen::Array2i(i, j), base + 1e-4f * ((i + j) % 50));
      }
    }
  }
  const int listed = kOptimizedBuild ? 80 : side * side;
  std::vector<const ProbabilityGrid2D*> submaps;
  for (int k = 0; k < listed; ++k) submaps.push_back(grids[k % grids.size()].get());
  MapRenderer2D renderer;
  OccupancyGrid2D out;
  const double cpu_start = ThreadCpuSeconds();
  const auto start = std::chrono::steady_clock::now();
  ASSERT_EQ(renderer.Render(submaps, &out), RenderStatus::kRendered);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double cpu_seconds = ThreadCpuSeconds() - cpu_start;
  std::printf("Render of %d submaps of %d x %d into %d x %d cells: %.1f ms (CPU %.1f ms)\n", listed,
              cells, cells, out.limits.cell_limits().num_x_cells,
              out.limits.cell_limits().num_y_cells, 1e3 * seconds, 1e3 * cpu_seconds);
  // side x side grids, 0.2 of their size apart, plus the margins.
  EXPECT_NEAR(out.limits.cell_limits().num_y_cells, ((side - 1) * dx + size) / 0.05 + 4, 2);
  EXPECT_NEAR(out.limits.cell_limits().num_x_cells, ((side - 1) * dy + size) / 0.05 + 4, 2);
  // A cell known by every grid: the mean of their log-odds.
  double sum = 0.0;
  const Eigen::Vector2f shared(dx * (side - 1) * 0.5f + 0.013f, dy * (side - 1) * 0.5f + 0.011f);
  for (const auto& grid : grids) {
    sum += Logit(grid->GetProbability(grid->limits().GetCellIndex(shared)));
  }
  EXPECT_NEAR(OutAt(out, shared), Sigmoid(sum / grids.size()), 1e-4);
  // Every cell inside the union is known (the union is one rectangle); the margin is not,
  // and the outermost row or column may not be where the union's edge is off the lattice.
  const int nx = out.limits.cell_limits().num_x_cells;
  const int ny = out.limits.cell_limits().num_y_cells;
  EXPECT_LE(NumKnown(out), (nx - 4) * (ny - 4));
  EXPECT_GE(NumKnown(out), (nx - 6) * (ny - 6));
  if (kOptimizedBuild) {
    EXPECT_LT(cpu_seconds, 0.5);
  }
}

}  // namespace
}  // namespace core
