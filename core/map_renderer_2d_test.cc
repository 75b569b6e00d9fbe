#include "core/map_renderer_2d.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <limits>
#include <memory>
#include <optional>
#include <random>
#include <span>
#include <utility>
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
  EXPECT_EQ(renderer.Render(std::span<const ProbabilityGrid2D* const>{}, &out),
            RenderStatus::kNothingKnown);
  EXPECT_EQ(renderer.Render(std::span<const PlacedSubmap2D>{}, &out), RenderStatus::kNothingKnown);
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

// ---- Placed submaps (each with a local-to-global transform) ----

constexpr double kPi = 3.14159265358979323846;

std::vector<PlacedSubmap2D> Identity(std::span<const ProbabilityGrid2D* const> grids) {
  std::vector<PlacedSubmap2D> placed;
  for (const ProbabilityGrid2D* grid : grids) placed.push_back(PlacedSubmap2D{grid, {}});
  return placed;
}

Eigen::Vector2d ApplyInverse(const solvers::Pose2D& pose, const Eigen::Vector2d& g) {
  const double c = std::cos(pose.theta);
  const double s = std::sin(pose.theta);
  const Eigen::Vector2d d(g.x() - pose.x, g.y() - pose.y);
  return Eigen::Vector2d(c * d.x() + s * d.y(), -s * d.x() + c * d.y());
}

// Submaps of several lattices and one of another resolution, partly known at random.
std::vector<std::unique_ptr<ProbabilityGrid2D>> RandomSubmaps(uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> centre(-2.f, 2.f);
  std::uniform_real_distribution<float> probability(0.1f, 0.9f);
  std::bernoulli_distribution known(0.5);
  std::vector<std::unique_ptr<ProbabilityGrid2D>> grids;
  for (int s = 0; s < 5; ++s) {
    grids.push_back(MakeGrid(Eigen::Vector2f(centre(rng), centre(rng)), s == 3 ? 0.1 : 0.05));
    for (int j = 3; j < 37; ++j) {
      for (int i = 2; i < 35; ++i) {
        if (known(rng)) (void)grids.back()->SetProbability(Eigen::Array2i(i, j), probability(rng));
      }
    }
  }
  return grids;
}

std::vector<const ProbabilityGrid2D*> Pointers(
    const std::vector<std::unique_ptr<ProbabilityGrid2D>>& grids) {
  std::vector<const ProbabilityGrid2D*> pointers;
  for (const auto& grid : grids) pointers.push_back(grid.get());
  return pointers;
}

TEST(MapRenderer2DTest, IdentityPlacedSubmapsRenderBitForBitAsThePlainRender) {
  const auto grids = RandomSubmaps(5);
  const std::vector<const ProbabilityGrid2D*> pointers = Pointers(grids);
  const std::vector<PlacedSubmap2D> placed = Identity(pointers);
  MapRenderer2D renderer(MapRenderer2DOptions{.margin_cells = 3});
  OccupancyGrid2D plain;
  OccupancyGrid2D identity;
  ASSERT_EQ(renderer.Render(pointers, &plain), RenderStatus::kRendered);
  ASSERT_EQ(renderer.Render(placed, &identity), RenderStatus::kRendered);
  EXPECT_EQ(identity.limits.max(), plain.limits.max());
  EXPECT_EQ(identity.limits.resolution(), plain.limits.resolution());
  EXPECT_EQ(identity.limits.cell_limits().num_x_cells, plain.limits.cell_limits().num_x_cells);
  EXPECT_EQ(identity.limits.cell_limits().num_y_cells, plain.limits.cell_limits().num_y_cells);
  ASSERT_EQ(identity.probability.size(), plain.probability.size());
  EXPECT_EQ(std::memcmp(identity.probability.data(), plain.probability.data(),
                        plain.probability.size() * sizeof(float)),
            0);
  EXPECT_GT(NumKnown(plain), 1000);
  MapLimits2D limits;
  ASSERT_EQ(renderer.ComputeLimits(placed, &limits), RenderStatus::kRendered);
  EXPECT_EQ(limits.max(), plain.limits.max());
  EXPECT_EQ(limits.num_cells(), plain.limits.num_cells());

  // A translation of a nanometre takes the transformed sampler instead: the same cells.
  std::vector<PlacedSubmap2D> nudged = placed;
  for (PlacedSubmap2D& submap : nudged) submap.local_to_global.x = 1e-9;
  OccupancyGrid2D transformed;
  ASSERT_EQ(renderer.Render(nudged, &transformed), RenderStatus::kRendered);
  EXPECT_NEAR(transformed.limits.max().x(), plain.limits.max().x(), 1e-8);
  EXPECT_NEAR(transformed.limits.max().y(), plain.limits.max().y(), 1e-12);
  ASSERT_EQ(transformed.limits.num_cells(), plain.limits.num_cells());
  for (int k = 0; k < plain.limits.num_cells(); ++k) {
    ASSERT_EQ(transformed.IsKnown(k), plain.IsKnown(k)) << k;
    ASSERT_NEAR(transformed.probability[k], plain.probability[k], 1e-6f) << k;
  }
}

TEST(MapRenderer2DTest, SubmapRotatedByNinetyDegreesAndTranslatedLandsWhereItShould) {
  auto grid = MakeGrid(Eigen::Vector2f(0.1f, -0.3f));
  // An L: a long arm along local +x (j falling), a short one along local +y (i falling), and
  // a lone cell.
  std::vector<std::pair<Eigen::Vector2d, float>> hits;
  auto hit = [&](int i, int j, float probability) {
    ASSERT_EQ(grid->SetProbability(Eigen::Array2i(i, j), probability), GridWriteStatus::kWritten);
    hits.emplace_back(grid->limits().GetCellCenter(Eigen::Array2i(i, j)).cast<double>(),
                      grid->GetProbability(Eigen::Array2i(i, j)));
  };
  for (int k = 0; k < 12; ++k) hit(25, 30 - k, 0.9f);
  for (int k = 1; k < 5; ++k) hit(25 - k, 30, 0.8f);
  hit(5, 8, 0.3f);
  const solvers::Pose2D pose{.x = 1.0, .y = 2.0, .theta = kPi / 2};
  const PlacedSubmap2D placed[] = {{grid.get(), pose}};
  MapRenderer2D renderer(MapRenderer2DOptions{.margin_cells = 1});
  OccupancyGrid2D out;
  ASSERT_EQ(renderer.Render(placed, &out), RenderStatus::kRendered);
  for (const auto& [local, probability] : hits) {
    // R(90 deg) (x, y) = (-y, x).
    const Eigen::Vector2d global(1.0 - local.y(), 2.0 + local.x());
    EXPECT_NEAR(OutAt(out, global.cast<float>()), probability, 2e-6) << local.transpose();
    // Where the opposite rotation would have put it (off the L for these cells): unknown.
    const Eigen::Array2i wrong =
        out.limits.GetCellIndex(Eigen::Vector2d(1.0 + local.y(), 2.0 - local.x()).cast<float>());
    if (out.limits.Contains(wrong)) {
      EXPECT_FALSE(out.IsKnown(out.limits.ToFlatIndex(wrong))) << local.transpose();
    }
  }
  EXPECT_EQ(NumKnown(out), static_cast<int>(hits.size()));
  // The known box spans local x over j in [8, 30] (23 cells) and local y over i in [5, 25]
  // (21 cells); rotated, world x spans 21 cells (num_y_cells) and world y 23 (num_x_cells),
  // plus one margin cell per side.
  EXPECT_EQ(out.limits.cell_limits().num_y_cells, 21 + 2);
  EXPECT_EQ(out.limits.cell_limits().num_x_cells, 23 + 2);
}

// The walls of a 3 m x 2 m room as segments, in the global frame.
constexpr double kRoom[4][4] = {
    {-1.5, -1.0, 1.5, -1.0}, {1.5, -1.0, 1.5, 1.0}, {1.5, 1.0, -1.5, 1.0}, {-1.5, 1.0, -1.5, -1.0}};

// Draws the room as seen from a submap placed at `pose`: wall cells 0.9, all others 0.1.
std::unique_ptr<ProbabilityGrid2D> RoomSubmap(const solvers::Pose2D& pose) {
  auto grid = MakeGrid(ApplyInverse(pose, Eigen::Vector2d::Zero()).cast<float>(), 0.05, 100, 100);
  for (const auto& wall : kRoom) {
    for (int k = 0; k <= 600; ++k) {
      const double t = k / 600.0;
      const Eigen::Vector2d g(wall[0] + t * (wall[2] - wall[0]), wall[1] + t * (wall[3] - wall[1]));
      const Eigen::Array2i index = grid->limits().GetCellIndex(ApplyInverse(pose, g).cast<float>());
      (void)grid->SetProbability(index, 0.9f);
    }
  }
  // Everything else free (inside and out), so that a wall one submap sees where the other
  // sees free space is not occupied in the render.
  for (int j = 0; j < 100; ++j) {
    for (int i = 0; i < 100; ++i) {
      (void)grid->SetProbability(Eigen::Array2i(i, j), 0.1f);  // kAlreadyKnown on the walls
    }
  }
  return grid;
}

double DistanceToRoomWall(const Eigen::Vector2d& p) {
  double best = 1e9;
  for (const auto& wall : kRoom) {
    const Eigen::Vector2d a(wall[0], wall[1]);
    const Eigen::Vector2d b(wall[2], wall[3]);
    const double t = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
    best = std::min(best, (a + t * (b - a) - p).norm());
  }
  return best;
}

// Of the wall sample points every 5 cm, the share with an output cell within one cell (8
// neighbours) that both submaps call occupied; and the largest distance from the wall of an
// output cell above 0.6 (both submaps must say occupied for that where both know the cell).
void WallSharpness(const OccupancyGrid2D& out, double* covered, double* farthest) {
  int samples = 0;
  int hits = 0;
  for (const auto& wall : kRoom) {
    for (int k = 0; k < 60; ++k) {
      const double t = k / 60.0;
      const Eigen::Vector2d g(wall[0] + t * (wall[2] - wall[0]), wall[1] + t * (wall[3] - wall[1]));
      const Eigen::Array2i centre = out.limits.GetCellIndex(g.cast<float>());
      bool hit = false;
      for (int dj = -1; dj <= 1; ++dj) {
        for (int di = -1; di <= 1; ++di) {
          const Eigen::Array2i index = centre + Eigen::Array2i(di, dj);
          if (out.limits.Contains(index) &&
              out.probability[out.limits.ToFlatIndex(index)] > 0.85f) {
            hit = true;
          }
        }
      }
      ++samples;
      hits += hit ? 1 : 0;
    }
  }
  *covered = static_cast<double>(hits) / samples;
  *farthest = 0.0;
  for (int j = 0; j < out.limits.cell_limits().num_y_cells; ++j) {
    for (int i = 0; i < out.limits.cell_limits().num_x_cells; ++i) {
      const Eigen::Array2i index(i, j);
      if (out.probability[out.limits.ToFlatIndex(index)] <= 0.6f) continue;
      const Eigen::Vector2d centre = out.limits.GetCellCenter(index).cast<double>();
      *farthest = std::max(*farthest, DistanceToRoomWall(centre));
    }
  }
}

TEST(MapRenderer2DTest, TwoSubmapsOfTheSameWallsAtTheirPosesRenderOneCrispWall) {
  const solvers::Pose2D pose_b{.x = 0.37, .y = -0.21, .theta = 0.43};
  auto a = RoomSubmap({});
  auto b = RoomSubmap(pose_b);
  MapRenderer2D renderer;
  double covered = 0.0;
  double farthest = 0.0;
  OccupancyGrid2D out;
  const PlacedSubmap2D at_poses[] = {{a.get(), {}}, {b.get(), pose_b}};
  ASSERT_EQ(renderer.Render(at_poses, &out), RenderStatus::kRendered);
  WallSharpness(out, &covered, &farthest);
  std::printf("placed: %.3f of the wall covered, farthest occupied cell %.3f m off\n", covered,
              farthest);
  // One wall, where it is: occupied cells (both submaps agree) along all of it, and none more
  // than a cell diagonal and a half from it.
  EXPECT_GT(covered, 0.97);
  EXPECT_LT(farthest, 0.075);
  // Every cell either submap knows the room's inside to be free is free in the render too:
  // the walls of b do not fall inside a's room.
  const Eigen::Array2i inside = out.limits.GetCellIndex(Eigen::Vector2f(0.9f, 0.5f));
  EXPECT_LT(out.probability[out.limits.ToFlatIndex(inside)], 0.15f);

  // Both left in their own frames (b's pose ignored): two rooms, no common wall.
  const PlacedSubmap2D uncorrected[] = {{a.get(), {}}, {b.get(), {}}};
  ASSERT_EQ(renderer.Render(uncorrected, &out), RenderStatus::kRendered);
  WallSharpness(out, &covered, &farthest);
  std::printf("uncorrected: %.3f of the wall covered\n", covered);
  EXPECT_LT(covered, 0.3);
}

TEST(MapRenderer2DTest, PlacedSubmapsFarAwayAreTooLargeAndEmptyOnesNothingKnown) {
  auto a = MakeGrid(Eigen::Vector2f(0.f, 0.f));
  SetAt(a.get(), Eigen::Vector2f(0.f, 0.f), 0.9f);
  auto empty = MakeGrid(Eigen::Vector2f(0.f, 0.f));
  MapRenderer2D renderer;
  OccupancyGrid2D out;
  const PlacedSubmap2D near[] = {{a.get(), {}}, {a.get(), {.x = 30.0, .y = -20.0, .theta = 1.0}}};
  ASSERT_EQ(renderer.Render(near, &out), RenderStatus::kRendered);
  EXPECT_EQ(NumKnown(out), 2);
  // The same grid 3 km away: 60 000 x 60 000 cells.
  const PlacedSubmap2D far[] = {{a.get(), {}}, {a.get(), {.x = 3000.0, .y = 3000.0}}};
  EXPECT_EQ(renderer.Render(far, &out), RenderStatus::kTooLarge);
  EXPECT_EQ(out.limits.num_cells(), 0);
  EXPECT_TRUE(out.probability.empty());
  // Alone but 1e30 m away (no double has a 5 cm lattice there).
  const PlacedSubmap2D very_far[] = {{a.get(), {.x = 1e30, .y = 0.0, .theta = 0.5}}};
  EXPECT_EQ(renderer.Render(very_far, &out), RenderStatus::kTooLarge);
  EXPECT_TRUE(out.probability.empty());
  MapLimits2D limits;
  EXPECT_EQ(renderer.ComputeLimits(very_far, &limits), RenderStatus::kTooLarge);
  EXPECT_EQ(limits.num_cells(), 0);
  // No known cell anywhere, whatever the pose.
  const PlacedSubmap2D nothing[] = {{empty.get(), {.x = 5.0, .y = 1.0, .theta = 2.0}}};
  EXPECT_EQ(renderer.Render(nothing, &out), RenderStatus::kNothingKnown);
  EXPECT_EQ(out.limits.num_cells(), 0);
  EXPECT_TRUE(out.probability.empty());
}

TEST(MapRenderer2DTest, NonFinitePoseIsABadPose) {
  auto a = MakeGrid(Eigen::Vector2f(0.f, 0.f));
  SetAt(a.get(), Eigen::Vector2f(0.f, 0.f), 0.9f);
  auto empty = MakeGrid(Eigen::Vector2f(0.f, 0.f));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  MapRenderer2D renderer;
  for (const solvers::Pose2D& bad : {solvers::Pose2D{.theta = nan}, solvers::Pose2D{.x = nan},
                                     solvers::Pose2D{.y = -inf}, solvers::Pose2D{.theta = inf}}) {
    OccupancyGrid2D out;
    out.probability.assign(4, 0.5f);
    const PlacedSubmap2D submaps[] = {{a.get(), {}}, {a.get(), bad}};
    EXPECT_EQ(renderer.Render(submaps, &out), RenderStatus::kBadPose);
    EXPECT_EQ(out.limits.num_cells(), 0);
    EXPECT_TRUE(out.probability.empty());
    MapLimits2D limits;
    EXPECT_EQ(renderer.ComputeLimits(submaps, &limits), RenderStatus::kBadPose);
    // Even on a submap that knows nothing: the caller's poses are broken.
    const PlacedSubmap2D on_empty[] = {{a.get(), {}}, {empty.get(), bad}};
    EXPECT_EQ(renderer.Render(on_empty, &out), RenderStatus::kBadPose);
  }
}

// The render of one output cell by definition: every submap's cell containing the centre,
// mapped into the submap's frame; nullopt when the centre is within 1e-6 cells of a submap
// cell edge (either cell is right there).
std::optional<float> ReferenceCell(std::span<const PlacedSubmap2D> submaps,
                                   const MapLimits2D& limits, const Eigen::Array2i& index) {
  const double r = limits.resolution();
  const Eigen::Vector2d g(limits.max().x() - (index.y() + 0.5) * r,
                          limits.max().y() - (index.x() + 0.5) * r);
  double sum = 0.0;
  int count = 0;
  for (const PlacedSubmap2D& submap : submaps) {
    const Eigen::Vector2d p = ApplyInverse(submap.local_to_global, g);
    const MapLimits2D& sub = submap.grid->limits();
    const double ui = (sub.max().y() - p.y()) / sub.resolution();
    const double uj = (sub.max().x() - p.x()) / sub.resolution();
    for (const double u : {ui, uj}) {
      if (std::abs(u - std::round(u)) < 1e-6) return std::nullopt;
    }
    const Eigen::Array2i cell(static_cast<int>(std::floor(ui)), static_cast<int>(std::floor(uj)));
    if (!sub.Contains(cell) || !submap.grid->IsKnown(cell)) continue;
    sum += Logit(submap.grid->GetProbability(cell));
    ++count;
  }
  return count == 0 ? kUnknownOccupancy : static_cast<float>(Sigmoid(sum / count));
}

TEST(MapRenderer2DTest, PlacedSubmapsMatchTheRenderByDefinition) {
  const auto grids = RandomSubmaps(9);
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> shift(-1.5, 1.5);
  std::uniform_real_distribution<double> angle(-kPi, kPi);
  std::vector<PlacedSubmap2D> placed;
  for (const auto& grid : grids) {
    placed.push_back({grid.get(), {.x = shift(rng), .y = shift(rng), .theta = angle(rng)}});
  }
  placed[1].local_to_global = {};  // one in the global frame, amid the others
  MapRenderer2D renderer(MapRenderer2DOptions{.margin_cells = 2});
  OccupancyGrid2D out;
  ASSERT_EQ(renderer.Render(placed, &out), RenderStatus::kRendered);
  int compared = 0;
  int known = 0;
  for (int j = 0; j < out.limits.cell_limits().num_y_cells; ++j) {
    for (int i = 0; i < out.limits.cell_limits().num_x_cells; ++i) {
      const std::optional<float> expected = ReferenceCell(placed, out.limits, Eigen::Array2i(i, j));
      if (!expected) continue;
      const float p = out.probability[out.limits.ToFlatIndex(Eigen::Array2i(i, j))];
      ASSERT_NEAR(p, *expected, 1e-5f) << i << " " << j;
      ++compared;
      known += *expected >= 0.f ? 1 : 0;
    }
  }
  EXPECT_GT(compared, out.limits.num_cells() * 9 / 10);
  EXPECT_GT(known, 2000);
  // The margin is unknown on every side: the box is not too small.
  const int nx = out.limits.cell_limits().num_x_cells;
  const int ny = out.limits.cell_limits().num_y_cells;
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      if (i < 2 || j < 2 || i >= nx - 2 || j >= ny - 2) {
        ASSERT_FALSE(out.IsKnown(out.limits.ToFlatIndex(Eigen::Array2i(i, j)))) << i << " " << j;
      }
    }
  }
}

// A loop of 200 submaps of 300 x 300 cells (15 m), every cell known, each at its own angle,
// their centres on a circle of 15 m. 20 distinct grids keep memory and set-up low; the work
// per listed submap is the same. Unoptimized builds take 20 submaps of 100 cells and do not
// time. The bound is on the thread's CPU time.
TEST(MapRenderer2DTest, RendersTwoHundredPlacedSubmapsOf300CellsWellUnderASecond) {
  const int listed = kOptimizedBuild ? 200 : 20;
  const int cells = kOptimizedBuild ? 300 : 100;
  std::mt19937 rng(8);
  std::uniform_real_distribution<float> probability(0.1f, 0.9f);
  std::uniform_real_distribution<float> offset(-0.3f, 0.3f);
  std::vector<std::unique_ptr<ProbabilityGrid2D>> grids;
  for (int g = 0; g < 20; ++g) {
    grids.push_back(MakeGrid(Eigen::Vector2f(offset(rng), offset(rng)), 0.05, cells, cells));
    for (int j = 0; j < cells; ++j) {
      for (int i = 0; i < cells; ++i) {
        (void)grids.back()->SetProbability(Eigen::Array2i(i, j), probability(rng));
      }
    }
  }
  const double radius = cells * 0.05;
  std::vector<PlacedSubmap2D> placed;
  for (int k = 0; k < listed; ++k) {
    const double phi = 2.0 * kPi * k / listed;
    placed.push_back({grids[k % grids.size()].get(),
                      {.x = radius * std::cos(phi),
                       .y = radius * std::sin(phi),
                       .theta = phi + 0.3 * std::sin(7.0 * k)}});
  }
  MapRenderer2D renderer;
  OccupancyGrid2D out;
  const double cpu_start = ThreadCpuSeconds();
  const auto start = std::chrono::steady_clock::now();
  ASSERT_EQ(renderer.Render(placed, &out), RenderStatus::kRendered);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double cpu_seconds = ThreadCpuSeconds() - cpu_start;
  std::printf("Render of %d placed submaps of %d x %d into %d x %d cells: %.1f ms (CPU %.1f ms)\n",
              listed, cells, cells, out.limits.cell_limits().num_x_cells,
              out.limits.cell_limits().num_y_cells, 1e3 * seconds, 1e3 * cpu_seconds);
  // Cells sampled across the map agree with the render by definition.
  std::uniform_int_distribution<int> pick_i(0, out.limits.cell_limits().num_x_cells - 1);
  std::uniform_int_distribution<int> pick_j(0, out.limits.cell_limits().num_y_cells - 1);
  int compared = 0;
  int known = 0;
  for (int n = 0; n < 300; ++n) {
    const Eigen::Array2i index(pick_i(rng), pick_j(rng));
    const std::optional<float> expected = ReferenceCell(placed, out.limits, index);
    if (!expected) continue;
    ASSERT_NEAR(out.probability[out.limits.ToFlatIndex(index)], *expected, 1e-4f)
        << index.transpose();
    ++compared;
    known += *expected >= 0.f ? 1 : 0;
  }
  EXPECT_GT(compared, 250);
  EXPECT_GT(known, 100);
  if (kOptimizedBuild) {
    EXPECT_LT(cpu_seconds, 0.5);
  }
}

}  // namespace
}  // namespace core
