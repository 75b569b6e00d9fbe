#ifndef LIMO_CORE_RANGE_DATA_2D_H_
#define LIMO_CORE_RANGE_DATA_2D_H_

// core::RangeData2D: Cartographer's RangeData restricted to the plane: the origin the rays
// start from, the returns (obstacle hits) and the misses (rays without a return, shortened
// to missing_data_ray_length), all in one frame (tracking or local), metres.
//
// Owns its points in fixed-capacity buffers (kMaxRangeDataPoints each; about 64 KiB in
// all, so keep it out of small stacks). Allocates: never.

#include <Eigen/Core>
#include <boost/container/static_vector.hpp>
#include <cstddef>
#include <span>

namespace core {

// Capacity of each point set: two T-mini Pro revolutions (kMaxBeamsPerScan = 2048 each).
inline constexpr std::size_t kMaxRangeDataPoints = 4096;

using PointSet2D = boost::container::static_vector<Eigen::Vector2f, kMaxRangeDataPoints>;

// static_vector's iterators are not contiguous iterators, so std::span needs this.
inline std::span<const Eigen::Vector2f> AsSpan(const PointSet2D& points) {
  return std::span<const Eigen::Vector2f>(points.data(), points.size());
}

struct RangeData2D {
  Eigen::Vector2f origin = Eigen::Vector2f::Zero();
  PointSet2D returns;
  PointSet2D misses;
};

}  // namespace core

#endif  // LIMO_CORE_RANGE_DATA_2D_H_
