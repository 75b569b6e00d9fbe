#include "app/bench_plot.h"

#include <png.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace app {
namespace {

class Canvas {
 public:
  explicit Canvas(int size)
      : size_(size), pixels_(static_cast<std::size_t>(size) * size * 3, 255) {}

  void Set(int x, int y, const std::array<uint8_t, 3>& rgb) {
    if (x < 0 || y < 0 || x >= size_ || y >= size_) return;
    uint8_t* p = &pixels_[(static_cast<std::size_t>(y) * size_ + x) * 3];
    p[0] = rgb[0];
    p[1] = rgb[1];
    p[2] = rgb[2];
  }

  void Disc(double cx, double cy, double radius, const std::array<uint8_t, 3>& rgb) {
    const int r = static_cast<int>(std::ceil(radius));
    for (int dy = -r; dy <= r; ++dy) {
      for (int dx = -r; dx <= r; ++dx) {
        if (dx * dx + dy * dy <= radius * radius) {
          Set(static_cast<int>(std::lround(cx)) + dx, static_cast<int>(std::lround(cy)) + dy, rgb);
        }
      }
    }
  }

  void Line(double x0, double y0, double x1, double y1, const std::array<uint8_t, 3>& rgb) {
    const int steps =
        static_cast<int>(std::ceil(std::max(std::abs(x1 - x0), std::abs(y1 - y0)))) + 1;
    for (int k = 0; k <= steps; ++k) {
      const double t = static_cast<double>(k) / steps;
      const int x = static_cast<int>(std::lround(x0 + t * (x1 - x0)));
      const int y = static_cast<int>(std::lround(y0 + t * (y1 - y0)));
      Set(x, y, rgb);
      Set(x + 1, y, rgb);
      Set(x, y + 1, rgb);
    }
  }

  void Box(int x0, int y0, int x1, int y1, const std::array<uint8_t, 3>& rgb) {
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) Set(x, y, rgb);
    }
  }

  int size() const { return size_; }
  const std::vector<uint8_t>& pixels() const { return pixels_; }

 private:
  int size_;
  std::vector<uint8_t> pixels_;
};

}  // namespace

bool WritePosePlotPng(const std::string& path, const std::vector<PoseSet>& sets, int size_px,
                      std::string* error) {
  size_px = std::clamp(size_px, 64, 8192);
  double min_x = std::numeric_limits<double>::infinity();
  double min_y = min_x;
  double max_x = -min_x;
  double max_y = -min_x;
  for (const PoseSet& set : sets) {
    for (const solvers::Pose2D& p : set.poses) {
      if (!std::isfinite(p.x) || !std::isfinite(p.y)) continue;
      min_x = std::min(min_x, p.x);
      max_x = std::max(max_x, p.x);
      min_y = std::min(min_y, p.y);
      max_y = std::max(max_y, p.y);
    }
  }
  if (!(min_x <= max_x)) {
    min_x = min_y = -1.0;
    max_x = max_y = 1.0;
  }
  const double span = std::max({max_x - min_x, max_y - min_y, 1e-3});
  const double cx = 0.5 * (min_x + max_x);
  const double cy = 0.5 * (min_y + max_y);
  const double legend_px = 24.0 + 18.0 * sets.size();              // keep poses clear of the legend
  const double scale = (size_px - 2.0 * 40.0 - legend_px) / span;  // pixels per metre
  const auto to_px = [&](double x, double y) {
    return std::array<double, 2>{size_px / 2.0 + (x - cx) * scale + legend_px / 2.0,
                                 size_px / 2.0 - (y - cy) * scale + legend_px / 2.0};
  };

  Canvas canvas(size_px);
  // A light frame and cross at the centre of the poses, for orientation.
  const std::array<uint8_t, 3> grey{220, 220, 220};
  for (int k = 0; k < size_px; ++k) {
    canvas.Set(k, 0, grey);
    canvas.Set(k, size_px - 1, grey);
    canvas.Set(0, k, grey);
    canvas.Set(size_px - 1, k, grey);
  }
  for (const PoseSet& set : sets) {
    for (const solvers::Pose2D& p : set.poses) {
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.theta)) continue;
      const auto [px, py] = to_px(p.x, p.y);
      const double heading = 16.0;
      canvas.Line(px, py, px + heading * std::cos(p.theta), py - heading * std::sin(p.theta),
                  set.rgb);
      canvas.Disc(px, py, set.radius_px, set.rgb);
    }
  }
  for (std::size_t k = 0; k < sets.size(); ++k) {
    const int y = 12 + static_cast<int>(k) * 18;
    canvas.Box(11, y - 1, 35, y + 13, {0, 0, 0});
    canvas.Box(12, y, 34, y + 12, sets[k].rgb);
  }

  FILE* file = std::fopen(path.c_str(), "wb");
  if (file == nullptr) {
    *error = "cannot write " + path;
    return false;
  }
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png != nullptr ? png_create_info_struct(png) : nullptr;
  if (png == nullptr || info == nullptr || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    std::fclose(file);
    *error = "libpng failed writing " + path;
    return false;
  }
  png_init_io(png, file);
  png_set_IHDR(png, info, size_px, size_px, 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  for (int y = 0; y < size_px; ++y) {
    png_write_row(
        png, const_cast<png_bytep>(&canvas.pixels()[static_cast<std::size_t>(y) * size_px * 3]));
  }
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  if (std::fclose(file) != 0) {
    *error = "cannot finish writing " + path;
    return false;
  }
  return true;
}

}  // namespace app
