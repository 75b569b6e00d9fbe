#ifndef LIMO_CORE_INTERNAL_RAY_TO_PIXEL_MASK_H_
#define LIMO_CORE_INTERNAL_RAY_TO_PIXEL_MASK_H_

// core::internal::RayToPixelMask: Cartographer's exact supercover of a segment between two
// subpixel points (mapping/internal/2d/ray_to_pixel_mask.cc; reference cartographer_2d.md
// section 2.4). The end points are cell indices scaled by `subpixel_scale`; the visitor is
// called with every full pixel the segment touches, both end pixels included, ordered by
// increasing x (the end points are swapped when begin.x > end.x), without repeats. A
// crossing exactly through a pixel corner steps diagonally and skips the corner-adjacent
// pixels, as Cartographer does.
//
// Instead of returning a std::vector it calls `visit(const Eigen::Array2i&)`, so nothing is
// allocated. Precondition (checked): after the swap, begin.x, begin.y and end.y are >= 0.
//
// Any thread. Allocates: never.

#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <type_traits>

#include "core/check.h"

namespace core::internal {

namespace ray_to_pixel_mask_detail {

// Calls `visit` for `pixel` unless it equals the last pixel visited.
template <typename Visit>
class Emitter {
 public:
  Emitter(Visit& visit, const Eigen::Array2i& first) : visit_(visit), last_(first) {
    visit_(last_);
  }
  void operator()(const Eigen::Array2i& pixel) {
    if ((pixel != last_).any()) {
      last_ = pixel;
      visit_(last_);
    }
  }

 private:
  Visit& visit_;
  Eigen::Array2i last_;
};

}  // namespace ray_to_pixel_mask_detail

template <typename Visit>
void RayToPixelMask(const Eigen::Array2i& scaled_begin_in, const Eigen::Array2i& scaled_end_in,
                    int subpixel_scale, Visit&& visit) {
  const bool swap = scaled_begin_in.x() > scaled_end_in.x();
  const Eigen::Array2i begin = swap ? scaled_end_in : scaled_begin_in;
  const Eigen::Array2i end = swap ? scaled_begin_in : scaled_end_in;
  LIMO_CHECK(begin.x() >= 0 && begin.y() >= 0 && end.y() >= 0 && subpixel_scale >= 1);
  const int64_t scale = subpixel_scale;

  // Both ends in the same full-pixel column: a vertical run of full pixels.
  if (begin.x() / subpixel_scale == end.x() / subpixel_scale) {
    const int x = begin.x() / subpixel_scale;
    const int y_first = std::min(begin.y(), end.y()) / subpixel_scale;
    const int y_last = std::max(begin.y(), end.y()) / subpixel_scale;
    for (int y = y_first; y <= y_last; ++y) visit(Eigen::Array2i(x, y));
    return;
  }

  const int64_t dx = end.x() - begin.x();  // > 0
  const int64_t dy = end.y() - begin.y();
  // y inside a pixel is tracked as sub_y / denominator in (0, 1], the unit being
  // 1 / (2 * scale * dx): the factor 2 lets us start at a subpixel centre.
  const int64_t denominator = 2 * scale * dx;
  Eigen::Array2i current = begin / subpixel_scale;
  ray_to_pixel_mask_detail::Emitter<std::remove_reference_t<Visit>> emit(visit, current);

  int64_t sub_y = (2 * (begin.y() % scale) + 1) * dx;
  // Half-subpixels from begin to the right border of its pixel, and from the left border of
  // the end pixel to end.
  const int64_t first_pixel = 2 * scale - 2 * (begin.x() % scale) - 1;
  const int64_t last_pixel = 2 * (end.x() % scale) + 1;
  const int end_x = end.x() / subpixel_scale;

  sub_y += dy * first_pixel;
  if (dy > 0) {
    while (true) {
      emit(current);
      while (sub_y > denominator) {
        sub_y -= denominator;
        ++current.y();
        emit(current);
      }
      ++current.x();
      if (sub_y == denominator) {  // through a corner: step diagonally
        sub_y -= denominator;
        ++current.y();
      }
      if (current.x() == end_x) break;
      sub_y += dy * 2 * scale;  // one full pixel to the right
    }
    sub_y += dy * last_pixel;
    emit(current);
    while (sub_y > denominator) {
      sub_y -= denominator;
      ++current.y();
      emit(current);
    }
    return;
  }

  // Non-ascending lines, mirrored.
  while (true) {
    emit(current);
    while (sub_y < 0) {
      sub_y += denominator;
      --current.y();
      emit(current);
    }
    ++current.x();
    if (sub_y == 0) {  // through a corner: step diagonally
      sub_y += denominator;
      --current.y();
    }
    if (current.x() == end_x) break;
    sub_y += dy * 2 * scale;
  }
  sub_y += dy * last_pixel;
  emit(current);
  while (sub_y < 0) {
    sub_y += denominator;
    --current.y();
    emit(current);
  }
}

// The pixels of RayToPixelMask(begin, end, subpixel_scale) that lie in the grid
// [0, num_x) x [0, num_y), for end points anywhere (64-bit subpixel coordinates, each within
// 2^52 of the grid). Exact: the very pixels the full mask has inside the grid, found without
// walking the parts outside, so the work is bounded by the grid size (num_x + num_y steps).
// The visiting order is not the full mask's, which does not matter to a caller that updates
// each pixel once.
//
// It relies on the full mask being the set of pixels whose open interior the segment between
// the two subpixel centres meets (ray_to_pixel_mask_test checks this), a set that mirroring
// the grid in x or y maps onto itself. So it mirrors the segment until it runs towards +x and
// +y, starts at the first column inside the grid with Cartographer's exact state there
// (the row and the 1/(2 scale dx) position in it), and walks Cartographer's ascending case
// in 128-bit arithmetic, skipping whole runs of rows at a time.
template <typename Visit>
void ClippedRayToPixelMask(const Eigen::Matrix<int64_t, 2, 1>& begin_in,
                           const Eigen::Matrix<int64_t, 2, 1>& end_in, int subpixel_scale,
                           int num_x, int num_y, Visit&& visit) {
  __extension__ typedef __int128 Int128;
  auto floor_div = [](Int128 a, Int128 b) {  // b > 0
    Int128 q = a / b;
    if (a % b != 0 && a < 0) --q;
    return q;
  };
  const int64_t scale = subpixel_scale;
  const int64_t size_x = int64_t{num_x} * scale, size_y = int64_t{num_y} * scale;
  const bool mirror_x = end_in.x() < begin_in.x();
  const bool mirror_y = end_in.y() < begin_in.y();
  const int64_t bx = mirror_x ? size_x - 1 - begin_in.x() : begin_in.x();
  const int64_t ex = mirror_x ? size_x - 1 - end_in.x() : end_in.x();
  const int64_t by = mirror_y ? size_y - 1 - begin_in.y() : begin_in.y();
  const int64_t ey = mirror_y ? size_y - 1 - end_in.y() : end_in.y();
  // Now bx <= ex and by <= ey; nothing to do if the segment's box misses the grid.
  if (ex < 0 || ey < 0 || bx >= size_x || by >= size_y) return;
  auto emit = [&](Int128 px, Int128 py) {
    if (py < 0) return;
    visit(Eigen::Array2i(static_cast<int>(mirror_x ? num_x - 1 - px : px),
                         static_cast<int>(mirror_y ? num_y - 1 - py : py)));
  };
  const Int128 end_x = ex / scale;  // ex >= 0
  const Int128 first_x = floor_div(bx, scale);
  if (first_x == end_x) {  // one column: a vertical run
    const Int128 y_last = std::min<Int128>(ey / scale, num_y - 1);
    for (Int128 y = std::max<Int128>(floor_div(by, scale), 0); y <= y_last; ++y) emit(end_x, y);
    return;
  }
  const Int128 dx = Int128{ex} - bx;  // > 0
  const Int128 dy = Int128{ey} - by;  // >= 0
  const Int128 pixel = 2 * scale;     // a pixel in half-subpixel units
  const Int128 denominator = pixel * dx;
  const Int128 last_pixel = dy * (2 * (ex % scale) + 1);  // left border of end_x to the end
  Int128 x = 0, y = 0, sub_y = 0;
  if (first_x >= 0) {  // Cartographer's start at `begin`
    x = first_x;
    y = floor_div(by, scale);
    sub_y = (2 * (Int128{by} - y * scale) + 1) * dx;
    emit(x, y);
    sub_y += dy * (pixel - 2 * (bx % scale) - 1);  // to the right border of column x
  } else {  // enter at the left border of column 0, in Cartographer's state there
    // y * dx at X = 0, in half-subpixel units, for the line through the subpixel centres.
    const Int128 n = (2 * Int128{by} + 1) * dx - (2 * Int128{bx} + 1) * dy;
    x = 0;
    y = floor_div(n, denominator);
    sub_y = n - y * denominator;
    if (y >= num_y) return;
    emit(x, y);
    sub_y += x == end_x ? last_pixel : dy * pixel;
  }
  // Rows crossed up to the current sub_y (Cartographer's inner while loop, a run at a time).
  auto advance_rows = [&]() {
    if (sub_y <= denominator) return true;
    const Int128 n = (sub_y - 1) / denominator;
    const Int128 last = std::min<Int128>(y + n, num_y - 1);
    for (Int128 row = std::max<Int128>(y + 1, 0); row <= last; ++row) emit(x, row);
    y += n;
    sub_y -= n * denominator;
    return y < num_y;
  };
  if (x == end_x) {
    advance_rows();
    return;
  }
  while (true) {
    if (!advance_rows()) return;
    ++x;
    if (sub_y == denominator) {  // through a corner: step diagonally
      sub_y -= denominator;
      ++y;
    }
    if (x >= num_x || y >= num_y) return;
    emit(x, y);
    if (x == end_x) {
      sub_y += last_pixel;
      advance_rows();
      return;
    }
    sub_y += dy * pixel;
  }
}

}  // namespace core::internal

#endif  // LIMO_CORE_INTERNAL_RAY_TO_PIXEL_MASK_H_
