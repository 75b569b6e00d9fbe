#include "core/voxel_filter_2d.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <memory>
#include <random>
#include <vector>

namespace core {
namespace {

template <typename Point>
std::vector<Point> Kept(VoxelFilter2D* filter, const std::vector<Point>& points, float edge,
                        std::vector<int>* indices = nullptr) {
  std::unique_ptr<bool[]> keep(new bool[points.size() + 1]);
  int num_kept = -1;
  EXPECT_EQ(filter->Select(std::span<const Point>(points), edge,
                           std::span<bool>(keep.get(), points.size()), &num_kept),
            VoxelFilterStatus::kOk);
  std::vector<Point> result;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (keep[i]) {
      result.push_back(points[i]);
      if (indices != nullptr) indices->push_back(static_cast<int>(i));
    }
  }
  EXPECT_EQ(num_kept, static_cast<int>(result.size()));
  return result;
}

bool Contains(const std::vector<Eigen::Vector3f>& points, const Eigen::Vector3f& point) {
  return std::find(points.begin(), points.end(), point) != points.end();
}

// Cartographer's voxel_filter_test.cc.
TEST(VoxelFilter2DTest, ReturnsOnePointInEachVoxel) {
  const std::vector<Eigen::Vector3f> points = {
      {0.f, 0.f, 0.f}, {0.1f, -0.1f, 0.1f}, {0.3f, -0.1f, 0.f}, {0.f, 0.f, 0.1f}};
  VoxelFilter2D filter;
  const std::vector<Eigen::Vector3f> result = Kept(&filter, points, 0.3f);
  ASSERT_EQ(result.size(), 2u);
  EXPECT_TRUE(Contains(points, result[0]));
  EXPECT_TRUE(Contains(points, result[1]));
  EXPECT_TRUE(Contains(result, points[2]));
}

TEST(VoxelFilter2DTest, CorrectIntensities) {
  std::vector<Eigen::Vector3f> points;
  std::vector<float> intensities;
  for (int i = 0; i < 100; ++i) {
    const float value = 0.1f * i;
    points.emplace_back(-100.f, 0.3f, value);
    intensities.push_back(value);
  }
  VoxelFilter2D filter;
  std::vector<int> indices;
  const std::vector<Eigen::Vector3f> result = Kept(&filter, points, 0.3f, &indices);
  ASSERT_EQ(result.size(), indices.size());
  ASSERT_GT(result.size(), 1u);
  for (std::size_t k = 0; k < result.size(); ++k) {
    EXPECT_NEAR(result[k].z(), intensities[indices[k]], 1e-6);
  }
}

TEST(VoxelFilter2DTest, HandlesLargeCoordinates) {
  const std::vector<Eigen::Vector3f> points = {{100000.f, 0.f, 0.f},
                                               {100000.001f, -0.0001f, 0.0001f},
                                               {100000.003f, -0.0001f, 0.f},
                                               {-200000.f, 0.f, 0.f}};
  VoxelFilter2D filter;
  const std::vector<Eigen::Vector3f> result = Kept(&filter, points, 0.01f);
  EXPECT_EQ(result.size(), 2u);
  EXPECT_TRUE(Contains(result, points[3]));
}

TEST(VoxelFilter2DTest, IgnoresTime) {
  // Cartographer's timed points all at (-100, 0.3, 0.4) with times 0..99: the time plays no
  // part, so the cloud is 100 copies of one point.
  const std::vector<Eigen::Vector3f> points(100, Eigen::Vector3f(-100.f, 0.3f, 0.4f));
  VoxelFilter2D filter;
  const std::vector<Eigen::Vector3f> result = Kept(&filter, points, 0.3f);
  ASSERT_EQ(result.size(), 1u);
  EXPECT_TRUE(Contains(points, result[0]));
}

// An independent transcription of Cartographer's reservoir sampling over std::map, to check
// that the fixed hash table chooses the very same points (same draws, same keys).
std::vector<int> ReferenceIndices(const std::vector<Eigen::Vector2f>& points, float edge) {
  std::minstd_rand0 generator;
  std::map<uint64_t, std::pair<int, int>> voxels;  // key -> (count, chosen)
  for (std::size_t i = 0; i < points.size(); ++i) {
    const uint64_t kx = static_cast<uint64_t>(static_cast<int>(std::lround(points[i].x() / edge)));
    const uint64_t ky = static_cast<uint64_t>(static_cast<int>(std::lround(points[i].y() / edge)));
    auto& voxel = voxels[(kx << 42) + (ky << 21)];
    ++voxel.first;
    if (voxel.first == 1) {
      voxel.second = static_cast<int>(i);
    } else if (std::uniform_int_distribution<>(1, voxel.first)(generator) == voxel.first) {
      voxel.second = static_cast<int>(i);
    }
  }
  std::vector<int> indices;
  for (const auto& [key, voxel] : voxels) indices.push_back(voxel.second);
  std::sort(indices.begin(), indices.end());
  return indices;
}

std::vector<Eigen::Vector2f> RandomCloud(int n, float spread, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> coordinate(0.f, spread);
  std::vector<Eigen::Vector2f> points;
  for (int i = 0; i < n; ++i) points.emplace_back(coordinate(rng), coordinate(rng));
  return points;
}

TEST(VoxelFilter2DTest, MatchesReferenceSelection) {
  VoxelFilter2D filter;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    const std::vector<Eigen::Vector2f> points = RandomCloud(50 + 200 * seed, 1.5f, seed);
    for (const float edge : {0.025f, 0.1f, 0.5f}) {
      std::vector<int> indices;
      Kept(&filter, points, edge, &indices);
      ASSERT_EQ(indices, ReferenceIndices(points, edge)) << seed << " " << edge;
    }
  }
}

TEST(VoxelFilter2DTest, FilterWritesKeptPointsInOrderAndRefusesTooMany) {
  const std::vector<Eigen::Vector2f> points = RandomCloud(1000, 1.f, 5);
  VoxelFilter2D filter;
  auto out = std::make_unique<PointSet2D>();
  ASSERT_EQ(filter.Filter(points, 0.1f, out.get()), VoxelFilterStatus::kOk);
  const std::vector<int> indices = ReferenceIndices(points, 0.1f);
  ASSERT_EQ(out->size(), indices.size());
  for (std::size_t k = 0; k < indices.size(); ++k) EXPECT_EQ((*out)[k], points[indices[k]]);
  const std::vector<Eigen::Vector2f> too_many(kMaxRangeDataPoints + 1, Eigen::Vector2f::Zero());
  EXPECT_EQ(filter.Filter(too_many, 0.1f, out.get()), VoxelFilterStatus::kTooManyPoints);
  EXPECT_TRUE(out->empty());
  // A PointSet2D passes through AsSpan.
  auto again = std::make_unique<PointSet2D>();
  ASSERT_EQ(filter.Filter(AsSpan(*out), 0.1f, again.get()), VoxelFilterStatus::kOk);
  EXPECT_TRUE(again->empty());
  ASSERT_EQ(filter.Filter(points, 0.1f, out.get()), VoxelFilterStatus::kOk);
  ASSERT_EQ(filter.Filter(AsSpan(*out), 0.1f, again.get()), VoxelFilterStatus::kOk);
  EXPECT_EQ(again->size(), out->size());  // one point per voxel stays one point per voxel
}

// Reference adaptive filter, transcribed from the description (section 4.4) on top of the
// reference selection.
std::vector<Eigen::Vector2f> ReferenceAdaptive(const std::vector<Eigen::Vector2f>& input,
                                               const AdaptiveVoxelFilterOptions& options) {
  std::vector<Eigen::Vector2f> cloud;
  for (const auto& p : input) {
    if (p.norm() <= options.max_range) cloud.push_back(p);
  }
  const std::size_t min_points = static_cast<std::size_t>(options.min_num_points);
  if (cloud.size() <= min_points) return cloud;
  auto filtered = [&](float edge) {
    std::vector<Eigen::Vector2f> out;
    for (int i : ReferenceIndices(cloud, edge)) out.push_back(cloud[i]);
    return out;
  };
  std::vector<Eigen::Vector2f> result = filtered(options.max_length);
  if (result.size() >= min_points) return result;
  for (float high = options.max_length; high > 1e-2f * options.max_length; high /= 2.f) {
    float low = high / 2.f;
    result = filtered(low);
    if (result.size() >= min_points) {
      while ((high - low) / low > 1e-1f) {
        const float mid = (low + high) / 2.f;
        std::vector<Eigen::Vector2f> candidate = filtered(mid);
        if (candidate.size() >= min_points) {
          low = mid;
          result = candidate;
        } else {
          high = mid;
        }
      }
      return result;
    }
  }
  return result;
}

TEST(AdaptiveVoxelFilter2DTest, MatchesReference) {
  AdaptiveVoxelFilter2D filter{AdaptiveVoxelFilterOptions{}};
  auto out = std::make_unique<PointSet2D>();
  for (unsigned seed = 1; seed <= 12; ++seed) {
    const std::vector<Eigen::Vector2f> points = RandomCloud(100 * seed, 0.3f * seed, seed);
    ASSERT_EQ(filter.Filter(points, out.get()), VoxelFilterStatus::kOk);
    const std::vector<Eigen::Vector2f> expected = ReferenceAdaptive(points, filter.options());
    ASSERT_EQ(std::vector<Eigen::Vector2f>(out->begin(), out->end()), expected) << seed;
    if (points.size() > 200) {
      EXPECT_GE(out->size(), 200u) << seed;
      EXPECT_LT(out->size(), points.size()) << seed;
    }
  }
}

TEST(AdaptiveVoxelFilter2DTest, SparseCloudPassesAndFarPointsDrop) {
  AdaptiveVoxelFilterOptions options;
  options.max_range = 5.f;
  AdaptiveVoxelFilter2D filter(options);
  std::vector<Eigen::Vector2f> points = RandomCloud(150, 0.01f, 9);  // all in one voxel
  points.emplace_back(6.f, 0.f);
  points.emplace_back(0.f, -5.f);  // exactly at max_range: kept
  auto out = std::make_unique<PointSet2D>();
  ASSERT_EQ(filter.Filter(points, out.get()), VoxelFilterStatus::kOk);
  ASSERT_EQ(out->size(), 151u);  // <= min_num_points after the range cut: unfiltered
  EXPECT_EQ(out->back(), Eigen::Vector2f(0.f, -5.f));
  EXPECT_EQ(std::count(out->begin(), out->end(), Eigen::Vector2f(6.f, 0.f)), 0);
}

// That both filters do not allocate is tests/alloc_guard/core_alloc_test.

TEST(AdaptiveVoxelFilter2DTest, Validation) {
  EXPECT_TRUE(ValidateAdaptiveVoxelFilterOptions(AdaptiveVoxelFilterOptions{}).empty());
  EXPECT_NE(ValidateAdaptiveVoxelFilterOptions({0.f, 200, 50.f}).find("max_length"),
            std::string_view::npos);
  EXPECT_NE(ValidateAdaptiveVoxelFilterOptions({0.5f, -1, 50.f}).find("min_num_points"),
            std::string_view::npos);
  EXPECT_NE(ValidateAdaptiveVoxelFilterOptions({0.5f, 200, NAN}).find("max_range"),
            std::string_view::npos);
}

}  // namespace
}  // namespace core
