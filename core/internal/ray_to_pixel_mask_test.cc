#include "core/internal/ray_to_pixel_mask.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <utility>
#include <vector>

#include "core/map_limits_2d.h"

namespace core::internal {
namespace {

using ::testing::ElementsAre;

std::vector<Eigen::Array2i> Ray(const Eigen::Array2i& begin, const Eigen::Array2i& end,
                                int scale = 1) {
  std::vector<Eigen::Array2i> pixels;
  RayToPixelMask(begin, end, scale, [&](const Eigen::Array2i& p) { pixels.push_back(p); });
  return pixels;
}

MATCHER_P2(Px, x, y, "") { return arg.x() == x && arg.y() == y; }

// Cartographer's ray_to_pixel_mask_test.cc.
TEST(RayToPixelMaskTest, SingleCell) { EXPECT_THAT(Ray({1, 1}, {1, 1}), ElementsAre(Px(1, 1))); }

TEST(RayToPixelMaskTest, AxisAlignedX) {
  EXPECT_THAT(Ray({1, 1}, {3, 1}), ElementsAre(Px(1, 1), Px(2, 1), Px(3, 1)));
  EXPECT_THAT(Ray({3, 1}, {1, 1}), ElementsAre(Px(1, 1), Px(2, 1), Px(3, 1)));
}

TEST(RayToPixelMaskTest, AxisAlignedY) {
  EXPECT_THAT(Ray({1, 1}, {1, 3}), ElementsAre(Px(1, 1), Px(1, 2), Px(1, 3)));
  EXPECT_THAT(Ray({1, 3}, {1, 1}), ElementsAre(Px(1, 1), Px(1, 2), Px(1, 3)));
}

TEST(RayToPixelMaskTest, Diagonal) {
  EXPECT_THAT(Ray({1, 1}, {3, 3}), ElementsAre(Px(1, 1), Px(2, 2), Px(3, 3)));
  EXPECT_THAT(Ray({3, 3}, {1, 1}), ElementsAre(Px(1, 1), Px(2, 2), Px(3, 3)));
  EXPECT_THAT(Ray({1, 3}, {3, 1}), ElementsAre(Px(1, 3), Px(2, 2), Px(3, 1)));
  EXPECT_THAT(Ray({3, 1}, {1, 3}), ElementsAre(Px(1, 3), Px(2, 2), Px(3, 1)));
}

TEST(RayToPixelMaskTest, SteepLine) {
  EXPECT_THAT(Ray({1, 1}, {2, 5}),
              ElementsAre(Px(1, 1), Px(1, 2), Px(1, 3), Px(2, 3), Px(2, 4), Px(2, 5)));
  EXPECT_THAT(Ray({1, 1}, {2, 4}), ElementsAre(Px(1, 1), Px(1, 2), Px(2, 3), Px(2, 4)));
}

TEST(RayToPixelMaskTest, FlatLine) {
  EXPECT_THAT(Ray({1, 1}, {5, 2}),
              ElementsAre(Px(1, 1), Px(2, 1), Px(3, 1), Px(3, 2), Px(4, 2), Px(5, 2)));
  EXPECT_THAT(Ray({1, 1}, {4, 2}), ElementsAre(Px(1, 1), Px(2, 1), Px(3, 2), Px(4, 2)));
}

MapLimits2D Superscaled(int scale) {
  return MapLimits2D(0.1 / scale, Eigen::Vector2d(1.0, 1.0), CellLimits2D{20 * scale, 20 * scale});
}

TEST(RayToPixelMaskTest, MultiScaleAxisAlignedX) {
  for (int scale = 1; scale < 10000; scale *= 2) {
    const MapLimits2D limits = Superscaled(scale);
    const Eigen::Array2i begin = limits.GetCellIndex(Eigen::Vector2f(0.05f, 0.05f));
    const Eigen::Array2i end = limits.GetCellIndex(Eigen::Vector2f(0.35f, 0.05f));
    EXPECT_THAT(Ray(begin, end, scale), ElementsAre(Px(9, 6), Px(9, 7), Px(9, 8), Px(9, 9)))
        << "scale " << scale;
  }
}

TEST(RayToPixelMaskTest, MultiScaleSkewedLine) {
  {
    const MapLimits2D limits = Superscaled(1);
    EXPECT_THAT(Ray(limits.GetCellIndex(Eigen::Vector2f(0.01f, 0.09f)),
                    limits.GetCellIndex(Eigen::Vector2f(0.21f, 0.19f)), 1),
                ElementsAre(Px(8, 7), Px(8, 8), Px(9, 8), Px(9, 9)));
  }
  {
    const MapLimits2D limits = Superscaled(20);
    EXPECT_THAT(Ray(limits.GetCellIndex(Eigen::Vector2f(0.01f, 0.09f)),
                    limits.GetCellIndex(Eigen::Vector2f(0.21f, 0.19f)), 20),
                ElementsAre(Px(8, 7), Px(8, 8), Px(8, 9), Px(9, 9)));
  }
}

// Properties on random rays at the inserter's scale: the pixels are 4- or 8-connected
// (8 only through an exact corner), ordered by x, contain both end pixels, never repeat, and
// every pixel is touched by the segment (checked by dense sampling of the segment).
TEST(RayToPixelMaskTest, RandomRaysAreConnectedAndCoverTheSegment) {
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> coordinate(0, 40000);
  constexpr int kScale = 1000;
  for (int trial = 0; trial < 300; ++trial) {
    const Eigen::Array2i a(coordinate(rng), coordinate(rng));
    const Eigen::Array2i b(coordinate(rng), coordinate(rng));
    const std::vector<Eigen::Array2i> pixels = Ray(a, b, kScale);
    ASSERT_FALSE(pixels.empty());
    const Eigen::Array2i lo = a.x() <= b.x() ? a : b;
    const Eigen::Array2i hi = a.x() <= b.x() ? b : a;
    if (lo.x() / kScale != hi.x() / kScale) {
      EXPECT_TRUE((pixels.front() == lo / kScale).all());
      EXPECT_TRUE((pixels.back() == hi / kScale).all());
    }
    for (std::size_t k = 1; k < pixels.size(); ++k) {
      const Eigen::Array2i step = pixels[k] - pixels[k - 1];
      ASSERT_GE(step.x(), 0);
      ASSERT_LE(step.x(), 1);
      ASSERT_LE(std::abs(step.y()), 1);
      ASSERT_FALSE((step == 0).all());
    }
    // Every sampled subpixel centre on the segment lies in an emitted pixel.
    for (int s = 0; s <= 200; ++s) {
      const double t = s / 200.0;
      const double x = (a.x() + 0.5) + t * (b.x() - a.x());
      const double y = (a.y() + 0.5) + t * (b.y() - a.y());
      const Eigen::Array2i p(static_cast<int>(x / kScale), static_cast<int>(y / kScale));
      // Skip samples within a subpixel of a pixel border, where rounding decides.
      const double fx = x - p.x() * kScale, fy = y - p.y() * kScale;
      if (fx < 1.0 || fx > kScale - 1.0 || fy < 1.0 || fy > kScale - 1.0) continue;
      bool found = false;
      for (const Eigen::Array2i& q : pixels) found = found || (q == p).all();
      ASSERT_TRUE(found) << "trial " << trial << " sample " << s;
    }
  }
}

// An independent definition: the pixels whose open interior meets the segment between the
// two subpixel centres (so a line through a corner skips the corner-adjacent pixels), by
// exact integer arithmetic in half-subpixel units.
struct Fraction {  // num / den with den > 0
  int64_t num;
  int64_t den;
};
bool Less(const Fraction& a, const Fraction& b) {
  __extension__ typedef __int128 Int128;  // far end points overflow 64-bit products
  return Int128{a.num} * b.den < Int128{b.num} * a.den;
}

bool MeetsOpenPixel(int64_t ax, int64_t ay, int64_t bx, int64_t by, int64_t px, int64_t py,
                    int64_t pixel) {
  Fraction lower{0, 1}, upper{1, 1};
  auto restrict_axis = [&](int64_t a, int64_t b, int64_t low, int64_t high) {
    const int64_t d = b - a;
    if (d == 0) return low < a && a < high;
    Fraction t0{low - a, d}, t1{high - a, d};
    if (d < 0) {
      t0 = {a - low, -d};
      t1 = {a - high, -d};
      std::swap(t0, t1);
    }
    if (Less(lower, t0)) lower = t0;
    if (Less(t1, upper)) upper = t1;
    return true;
  };
  if (!restrict_axis(ax, bx, px * pixel, (px + 1) * pixel)) return false;
  if (!restrict_axis(ay, by, py * pixel, (py + 1) * pixel)) return false;
  return Less(lower, upper);
}

TEST(RayToPixelMaskTest, EqualsOpenInteriorSupercover) {
  std::mt19937 rng(11);
  for (const int scale : {1, 2, 3, 10, 1000}) {
    std::uniform_int_distribution<int> coordinate(0, 12 * scale - 1);
    for (int trial = 0; trial < 400; ++trial) {
      Eigen::Array2i a(coordinate(rng), coordinate(rng));
      Eigen::Array2i b(coordinate(rng), coordinate(rng));
      if (trial % 4 == 0) b.y() = a.y() + (b.x() - a.x());  // exact diagonals hit corners
      if (b.y() < 0 || b.y() >= 12 * scale) b.y() = a.y();
      const std::vector<Eigen::Array2i> pixels = Ray(a, b, scale);
      std::vector<Eigen::Array2i> expected;
      const int64_t pixel = 2 * scale;
      for (int px = 0; px < 12; ++px) {
        for (int py = 0; py < 12; ++py) {
          if (MeetsOpenPixel(2 * a.x() + 1, 2 * a.y() + 1, 2 * b.x() + 1, 2 * b.y() + 1, px, py,
                             pixel)) {
            expected.emplace_back(px, py);
          }
        }
      }
      auto sorted = pixels;
      auto key = [](const Eigen::Array2i& p) { return p.x() * 1000 + p.y(); };
      std::sort(sorted.begin(), sorted.end(),
                [&](const auto& l, const auto& r) { return key(l) < key(r); });
      ASSERT_EQ(sorted.size(), expected.size())
          << "scale " << scale << " (" << a.transpose() << ") -> (" << b.transpose() << ")";
      for (std::size_t k = 0; k < sorted.size(); ++k) {
        ASSERT_TRUE((sorted[k] == expected[k]).all()) << "scale " << scale << " pixel " << k;
      }
    }
  }
}

// ClippedRayToPixelMask gives exactly the pixels of the full mask inside the grid, for end
// points inside, outside and far outside the grid, including exact diagonals through corners.
TEST(RayToPixelMaskTest, ClippedEqualsTheFullMaskCutToTheGrid) {
  std::mt19937 rng(23);
  for (const int scale : {1, 3, 1000}) {
    const int num_x = 7, num_y = 5;
    std::uniform_int_distribution<int> coordinate(-8 * scale, 16 * scale);
    std::uniform_int_distribution<int> pick(0, 9);
    int far = 0, outside_both = 0;
    for (int trial = 0; trial < 3000; ++trial) {
      Eigen::Matrix<int64_t, 2, 1> a(coordinate(rng), coordinate(rng));
      Eigen::Matrix<int64_t, 2, 1> b(coordinate(rng), coordinate(rng));
      const int kind = pick(rng);
      if (kind == 0) b.y() = a.y() + (b.x() - a.x());  // through corners
      if (kind == 1) b.y() = a.y() - (b.x() - a.x());
      if (kind == 2) b.x() = a.x();  // vertical
      if (kind == 3) b.y() = a.y();  // horizontal
      if (kind == 4) {               // far away
        b = a + Eigen::Matrix<int64_t, 2, 1>(int64_t{coordinate(rng)} << 30,
                                             int64_t{coordinate(rng)} << 29);
        ++far;
      }
      std::vector<Eigen::Array2i> expected;
      if (kind != 4) {  // the full mask, shifted by whole pixels to non-negative coordinates
        const Eigen::Array2i sa(static_cast<int>(a.x() + 40 * scale),
                                static_cast<int>(a.y() + 40 * scale));
        const Eigen::Array2i sb(static_cast<int>(b.x() + 40 * scale),
                                static_cast<int>(b.y() + 40 * scale));
        for (const Eigen::Array2i& p : Ray(sa, sb, scale)) {
          const Eigen::Array2i q = p - 40;
          if (q.x() >= 0 && q.x() < num_x && q.y() >= 0 && q.y() < num_y) expected.push_back(q);
        }
      } else {  // too long to walk: the open-interior definition, in exact arithmetic
        for (int px = 0; px < num_x; ++px) {
          for (int py = 0; py < num_y; ++py) {
            if (MeetsOpenPixel(2 * a.x() + 1, 2 * a.y() + 1, 2 * b.x() + 1, 2 * b.y() + 1, px, py,
                               2 * scale)) {
              expected.emplace_back(px, py);
            }
          }
        }
      }
      const bool a_inside =
          a.x() >= 0 && a.x() < num_x * scale && a.y() >= 0 && a.y() < num_y * scale;
      const bool b_inside =
          b.x() >= 0 && b.x() < num_x * scale && b.y() >= 0 && b.y() < num_y * scale;
      if (!a_inside && !b_inside && !expected.empty()) ++outside_both;
      std::vector<Eigen::Array2i> clipped;
      ClippedRayToPixelMask(a, b, scale, num_x, num_y,
                            [&](const Eigen::Array2i& p) { clipped.push_back(p); });
      auto key = [](const Eigen::Array2i& p) { return p.x() * 1000 + p.y(); };
      auto by_key = [&](const Eigen::Array2i& l, const Eigen::Array2i& r) {
        return key(l) < key(r);
      };
      std::sort(expected.begin(), expected.end(), by_key);
      std::sort(clipped.begin(), clipped.end(), by_key);
      ASSERT_EQ(clipped.size(), expected.size())
          << "scale " << scale << " trial " << trial << " (" << a.transpose() << ") -> ("
          << b.transpose() << ")";
      for (std::size_t k = 0; k < clipped.size(); ++k) {
        ASSERT_TRUE((clipped[k] == expected[k]).all())
            << "scale " << scale << " trial " << trial << " pixel " << k;
      }
    }
    EXPECT_GT(far, 100);
    EXPECT_GT(outside_both, 100);
  }
}

}  // namespace
}  // namespace core::internal
