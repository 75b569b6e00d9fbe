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

}  // namespace core::internal

#endif  // LIMO_CORE_INTERNAL_RAY_TO_PIXEL_MASK_H_
