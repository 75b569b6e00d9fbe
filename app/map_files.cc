#include "app/map_files.h"

#include "app/atomic_file.h"

#include <png.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

namespace app {

std::string TooLargeMapError(std::span<const core::PlacedSubmap2D> submaps) {
  double x_lo = INFINITY;
  double x_hi = -INFINITY;
  double y_lo = INFINITY;
  double y_hi = -INFINITY;
  double resolution = 0.0;
  for (const core::PlacedSubmap2D& s : submaps) {
    const core::MapLimits2D& limits = s.grid->limits();
    if (resolution == 0.0) resolution = limits.resolution();
    // Cartographer's cells: x indices run along world -y, y indices along world -x.
    const double width = limits.cell_limits().num_y_cells * limits.resolution();
    const double height = limits.cell_limits().num_x_cells * limits.resolution();
    const double c = std::cos(s.local_to_global.theta);
    const double sn = std::sin(s.local_to_global.theta);
    for (const double dx : {0.0, -width}) {
      for (const double dy : {0.0, -height}) {
        const double px = limits.max().x() + dx;
        const double py = limits.max().y() + dy;
        const double gx = s.local_to_global.x + c * px - sn * py;
        const double gy = s.local_to_global.y + sn * px + c * py;
        x_lo = std::min(x_lo, gx);
        x_hi = std::max(x_hi, gx);
        y_lo = std::min(y_lo, gy);
        y_hi = std::max(y_hi, gy);
      }
    }
  }
  char text[320];
  std::snprintf(text, sizeof(text),
                "the map is too large to render: its %zu submaps reach over %.4g x %.4g m, "
                "from (%.4g, %.4g) to (%.4g, %.4g) (at most %lld cells of %.3g m; global SLAM "
                "placed a submap far off)",
                submaps.size(), x_hi - x_lo, y_hi - y_lo, x_lo, y_lo, x_hi, y_hi,
                static_cast<long long>(core::MapRenderer2DOptions{}.max_num_cells), resolution);
  return text;
}
namespace {

namespace fs = std::filesystem;

// Largest image we build in memory (RGB: 192 MiB).
constexpr int64_t kMaxImagePixels = int64_t{1} << 26;

std::string Number(double value) {
  if (value == 0.0) value = 0.0;  // no "-0"
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  std::string text(buffer, result.ptr);
  // Keep it a float in YAML's eyes.
  if (text.find_first_of(".eEn") == std::string::npos) text += ".0";
  return text;
}

bool ValidGrid(const core::OccupancyGrid2D& grid, std::string* error) {
  const core::MapLimits2D& limits = grid.limits;
  if (!(std::isfinite(limits.resolution()) && limits.resolution() > 0.0)) {
    *error = "map resolution " + Number(limits.resolution()) + " is not a positive number";
    return false;
  }
  if (!limits.max().allFinite()) {
    *error = "map corner is not finite";
    return false;
  }
  if (limits.cell_limits().num_x_cells < 1 || limits.cell_limits().num_y_cells < 1) {
    *error = "map has no cells (nothing known?)";
    return false;
  }
  if (grid.probability.size() != static_cast<std::size_t>(limits.num_cells())) {
    *error = "map has " + std::to_string(grid.probability.size()) + " probabilities for " +
             std::to_string(limits.num_cells()) + " cells";
    return false;
  }
  return true;
}

int ImageWidth(const core::OccupancyGrid2D& grid) { return grid.limits.cell_limits().num_y_cells; }
int ImageHeight(const core::OccupancyGrid2D& grid) { return grid.limits.cell_limits().num_x_cells; }
// Probability of image pixel (col, row): cell (i = row, j = W - 1 - col).
float PixelProbability(const core::OccupancyGrid2D& grid, int col, int row) {
  const int j = ImageWidth(grid) - 1 - col;
  return grid.probability[static_cast<std::size_t>(j) * ImageHeight(grid) + row];
}

uint8_t ShadeValue(float probability) {
  if (!(probability >= 0.f)) return 128;  // unknown (or NaN)
  const double shade = 255.0 * (core::kMaxProbability - probability) /
                       (core::kMaxProbability - core::kMinProbability);
  return static_cast<uint8_t>(std::lround(std::clamp(shade, 0.0, 255.0)));
}

// The image the ROS pair's YAML at `yaml_path` names, or empty (no YAML, or none named).
std::string ImageNamedBy(const fs::path& yaml_path) {
  std::ifstream yaml(yaml_path);
  std::string line;
  for (int lines = 0; lines < 64 && std::getline(yaml, line); ++lines) {
    if (line.rfind("image:", 0) != 0) continue;
    std::string value = line.substr(6);
    value.erase(0, value.find_first_not_of(" \t"));
    value.erase(value.find_last_not_of(" \t\r") + 1);
    return value;
  }
  return {};
}

bool WriteBytes(std::FILE* file, const void* data, std::size_t size) {
  return std::fwrite(data, 1, size, file) == size;
}

// libpng with setjmp error handling: no C++ object lives across the setjmp.
bool WritePng(std::FILE* file, const uint8_t* pixels, int width, int height, bool rgb) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png != nullptr ? png_create_info_struct(png) : nullptr;
  if (png == nullptr || info == nullptr || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_init_io(png, file);
  png_set_IHDR(png, info, width, height, 8, rgb ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_GRAY,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  const std::size_t stride = static_cast<std::size_t>(width) * (rgb ? 3 : 1);
  for (int y = 0; y < height; ++y) {
    png_write_row(png, const_cast<png_bytep>(pixels + static_cast<std::size_t>(y) * stride));
  }
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return true;
}

bool ValidStem(const std::string& stem, std::string* error) {
  const bool bad_char = std::any_of(stem.begin(), stem.end(), [](char c) {
    return c == '/' || static_cast<unsigned char>(c) < 0x20;
  });
  if (stem.empty() || stem == "." || stem == ".." || bad_char) {
    *error = "bad map name '" + stem + "': it must be a file name without '/'";
    return false;
  }
  return true;
}

class RgbImage {
 public:
  RgbImage(int width, int height)
      : width_(width), height_(height), pixels_(static_cast<std::size_t>(width) * height * 3) {}

  void Set(int x, int y, const std::array<uint8_t, 3>& rgb) {
    if (x < 0 || y < 0 || x >= width_ || y >= height_) return;
    std::memcpy(&pixels_[(static_cast<std::size_t>(y) * width_ + x) * 3], rgb.data(), 3);
  }

  void Square(double cx, double cy, int half_width, const std::array<uint8_t, 3>& rgb) {
    const int x0 = static_cast<int>(std::floor(cx));
    const int y0 = static_cast<int>(std::floor(cy));
    for (int dy = -half_width; dy <= half_width; ++dy) {
      for (int dx = -half_width; dx <= half_width; ++dx) Set(x0 + dx, y0 + dy, rgb);
    }
  }

  void Disc(double cx, double cy, double radius, const std::array<uint8_t, 3>& rgb) {
    const int r = static_cast<int>(std::ceil(radius));
    for (int dy = -r; dy <= r; ++dy) {
      for (int dx = -r; dx <= r; ++dx) {
        if (dx * dx + dy * dy <= radius * radius) {
          Set(static_cast<int>(std::floor(cx)) + dx, static_cast<int>(std::floor(cy)) + dy, rgb);
        }
      }
    }
  }

  // A segment clipped (Liang-Barsky) to the image grown by a few pixels, so that points far
  // outside cost nothing.
  void Segment(double x0, double y0, double x1, double y1, int half_width,
               const std::array<uint8_t, 3>& rgb) {
    // Far points can overflow to infinity in pixels; such segments are not drawn.
    if (!std::isfinite(x0) || !std::isfinite(y0) || !std::isfinite(x1) || !std::isfinite(y1)) {
      return;
    }
    const double lo_x = -8.0, hi_x = width_ + 8.0, lo_y = -8.0, hi_y = height_ + 8.0;
    double t0 = 0.0, t1 = 1.0;
    const double dx = x1 - x0, dy = y1 - y0;
    const double p[4] = {-dx, dx, -dy, dy};
    const double q[4] = {x0 - lo_x, hi_x - x0, y0 - lo_y, hi_y - y0};
    for (int k = 0; k < 4; ++k) {
      if (p[k] == 0.0) {
        if (q[k] < 0.0) return;
        continue;
      }
      const double t = q[k] / p[k];
      if (p[k] < 0.0) {
        t0 = std::max(t0, t);
      } else {
        t1 = std::min(t1, t);
      }
      if (t0 > t1) return;
    }
    const double ax = x0 + t0 * dx, ay = y0 + t0 * dy;
    const double bx = x0 + t1 * dx, by = y0 + t1 * dy;
    const int steps = static_cast<int>(std::ceil(std::max(std::abs(bx - ax), std::abs(by - ay))));
    for (int k = 0; k <= steps; ++k) {
      const double t = steps == 0 ? 0.0 : static_cast<double>(k) / steps;
      Square(ax + t * (bx - ax), ay + t * (by - ay), half_width, rgb);
    }
  }

  int width() const { return width_; }
  int height() const { return height_; }
  const uint8_t* data() const { return pixels_.data(); }

 private:
  int width_;
  int height_;
  std::vector<uint8_t> pixels_;
};

}  // namespace

uint8_t RosTrinaryValue(float probability) {
  if (!(probability >= 0.f)) return kRosUnknownValue;
  if (probability > kRosOccupiedThreshold) return kRosOccupiedValue;
  if (probability < kRosFreeThreshold) return kRosFreeValue;
  return kRosUnknownValue;
}

bool WriteRosMap(const core::OccupancyGrid2D& grid, const std::string& dir, const std::string& stem,
                 std::string* error) {
  if (!ValidStem(stem, error) || !ValidGrid(grid, error)) return false;
  const int width = ImageWidth(grid);
  const int height = ImageHeight(grid);
  std::vector<uint8_t> pixels(static_cast<std::size_t>(width) * height);
  for (int row = 0; row < height; ++row) {
    for (int col = 0; col < width; ++col) {
      pixels[static_cast<std::size_t>(row) * width + col] =
          RosTrinaryValue(PixelProbability(grid, col, row));
    }
  }
  const std::string header =
      "P5\n" + std::to_string(width) + " " + std::to_string(height) + "\n255\n";
  const fs::path base(dir.empty() ? "." : dir);
  // The lower-left corner of the image: smallest world x and y of the grid.
  const double res = grid.limits.resolution();
  // Rounded to the nanometre, so that the lattice's float noise does not reach the file
  // (-3.9, not -3.900000000000002).
  const auto nanometres = [](double v) { return std::round(v * 1e9) / 1e9; };
  const double origin_x = nanometres(grid.limits.max().x() - width * res);
  const double origin_y = nanometres(grid.limits.max().y() - height * res);
  // The pair changes as one: the new image goes to the one of stem.pgm and stem-b.pgm that the
  // current YAML does not name, and the YAML, renamed last, names it. A crash at any step
  // leaves the old YAML beside the image it names (untouched), or the new pair. Both files
  // are complete on disk before either is renamed (a full disk leaves the old pair as it was).
  const fs::path yaml_path = base / (stem + ".yaml");
  std::string image = stem + ".pgm";
  if (ImageNamedBy(yaml_path) == image) image = stem + "-b.pgm";
  const fs::path pgm_path = base / image;
  const std::string yaml = "image: " + image + "\n" + "mode: trinary\n" +
                           "resolution: " + Number(res) + "\n" + "origin: [" + Number(origin_x) +
                           ", " + Number(origin_y) + ", 0.0]\n" + "negate: 0\n" +
                           "occupied_thresh: " + Number(kRosOccupiedThreshold) + "\n" +
                           "free_thresh: " + Number(kRosFreeThreshold) + "\n";
  std::string pgm_temp;
  std::string yaml_temp;
  if (!WriteTemporaryFile(
          pgm_path.string(),
          [&](std::FILE* file) {
            return WriteBytes(file, header.data(), header.size()) &&
                   WriteBytes(file, pixels.data(), pixels.size());
          },
          &pgm_temp, error)) {
    return false;
  }
  if (!WriteTemporaryFile(
          yaml_path.string(),
          [&](std::FILE* file) { return WriteBytes(file, yaml.data(), yaml.size()); }, &yaml_temp,
          error)) {
    unlink(pgm_temp.c_str());
    return false;
  }
  if (!RenameIntoPlace(pgm_temp, pgm_path.string(), error)) {
    unlink(yaml_temp.c_str());
    return false;
  }
  return RenameIntoPlace(yaml_temp, yaml_path.string(), error);
}

// Circles (x, y, radius; world metres) on the image; to_px takes world metres to pixels,
// px_per_metre scales the radius (at least 4 px). Non-finite rings and rings far outside are
// skipped.
template <typename ToPx>
void DrawRings(std::span<const Eigen::Vector3d> rings, const ToPx& to_px, double px_per_metre,
               int half_width, const std::array<uint8_t, 3>& rgb, RgbImage* image) {
  for (const Eigen::Vector3d& ring : rings) {
    if (!ring.allFinite()) continue;
    const Eigen::Vector2d c = to_px(Eigen::Vector2d(ring.head<2>()));
    const double r = std::max(4.0, ring.z() * px_per_metre);
    if (std::abs(c.x()) > 1e6 || std::abs(c.y()) > 1e6 || r > 1e5) continue;
    constexpr int kSides = 64;
    for (int k = 0; k < kSides; ++k) {
      const double a0 = 2.0 * M_PI * k / kSides;
      const double a1 = 2.0 * M_PI * (k + 1) / kSides;
      image->Segment(c.x() + r * std::cos(a0), c.y() + r * std::sin(a0), c.x() + r * std::cos(a1),
                     c.y() + r * std::sin(a1), half_width, rgb);
    }
  }
}

bool WriteMapPng(const core::OccupancyGrid2D& grid, const std::string& path, std::string* error,
                 std::span<const Eigen::Vector3d> rings, const std::array<uint8_t, 3>& ring_rgb) {
  if (!ValidGrid(grid, error)) return false;
  const int width = ImageWidth(grid);
  const int height = ImageHeight(grid);
  if (static_cast<int64_t>(width) * height > kMaxImagePixels) {
    *error = "map of " + std::to_string(width) + " x " + std::to_string(height) +
             " cells is too large for " + path;
    return false;
  }
  if (!rings.empty()) {
    RgbImage image(width, height);
    for (int row = 0; row < height; ++row) {
      for (int col = 0; col < width; ++col) {
        const uint8_t shade = ShadeValue(PixelProbability(grid, col, row));
        image.Set(col, row, {shade, shade, shade});
      }
    }
    const double res = grid.limits.resolution();
    const double left = grid.limits.max().x() - width * res;
    const double top = grid.limits.max().y();
    const auto to_px = [&](const Eigen::Vector2d& p) {
      return Eigen::Vector2d((p.x() - left) / res, (top - p.y()) / res);
    };
    DrawRings(rings, to_px, 1.0 / res, 2, ring_rgb, &image);
    return WriteFileAtomically(
        path,
        [&](std::FILE* file) {
          return WritePng(file, image.data(), image.width(), image.height(), true);
        },
        error);
  }
  std::vector<uint8_t> pixels(static_cast<std::size_t>(width) * height);
  for (int row = 0; row < height; ++row) {
    for (int col = 0; col < width; ++col) {
      pixels[static_cast<std::size_t>(row) * width + col] =
          ShadeValue(PixelProbability(grid, col, row));
    }
  }
  return WriteFileAtomically(
      path, [&](std::FILE* file) { return WritePng(file, pixels.data(), width, height, false); },
      error);
}

bool WriteTrajectoryPng(const core::OccupancyGrid2D& grid,
                        std::span<const Eigen::Vector2d> trajectory, const std::string& path,
                        std::string* error, std::span<const Eigen::Vector2d> ground_truth,
                        const TrajectoryPngOptions& options) {
  if (!ValidGrid(grid, error)) return false;
  if (options.min_long_side_px < 1 || options.min_long_side_px > 16384) {
    *error = "trajectory image size " + std::to_string(options.min_long_side_px) +
             " px is outside [1, 16384]";
    return false;
  }
  const int width = ImageWidth(grid);
  const int height = ImageHeight(grid);
  int scale = std::max(
      1, (options.min_long_side_px + std::max(width, height) - 1) / std::max(width, height));
  while (scale > 1 && static_cast<int64_t>(width) * height * scale * scale > kMaxImagePixels) {
    --scale;
  }
  if (static_cast<int64_t>(width) * height > kMaxImagePixels) {
    *error = "map of " + std::to_string(width) + " x " + std::to_string(height) +
             " cells is too large for " + path;
    return false;
  }
  RgbImage image(width * scale, height * scale);
  for (int y = 0; y < image.height(); ++y) {
    for (int x = 0; x < image.width(); ++x) {
      const uint8_t shade = ShadeValue(PixelProbability(grid, x / scale, y / scale));
      image.Set(x, y, {shade, shade, shade});
    }
  }
  // World metres to image pixels (continuous; pixel (X, Y) spans [X, X + 1) x [Y, Y + 1)).
  const double res = grid.limits.resolution();
  const double left = grid.limits.max().x() - width * res;
  const double top = grid.limits.max().y();
  const auto to_px = [&](const Eigen::Vector2d& p) {
    return Eigen::Vector2d((p.x() - left) / res * scale, (top - p.y()) / res * scale);
  };
  const int half_width = std::clamp(scale / 4, 1, 3);
  const auto draw = [&](std::span<const Eigen::Vector2d> points,
                        const std::array<uint8_t, 3>& rgb) {
    const Eigen::Vector2d* previous = nullptr;
    for (const Eigen::Vector2d& point : points) {
      if (!point.allFinite()) {
        previous = nullptr;
        continue;
      }
      const Eigen::Vector2d a = to_px(previous != nullptr ? *previous : point);
      const Eigen::Vector2d b = to_px(point);
      image.Segment(a.x(), a.y(), b.x(), b.y(), half_width, rgb);
      previous = &point;
    }
  };
  draw(ground_truth, options.ground_truth_rgb);
  draw(trajectory, options.trajectory_rgb);
  DrawRings(options.other_rings, to_px, scale / res, half_width + 1, options.other_ring_rgb,
            &image);
  DrawRings(options.rings, to_px, scale / res, half_width + 1, options.ring_rgb, &image);
  const auto first = std::find_if(trajectory.begin(), trajectory.end(),
                                  [](const Eigen::Vector2d& p) { return p.allFinite(); });
  const auto last = std::find_if(trajectory.rbegin(), trajectory.rend(),
                                 [](const Eigen::Vector2d& p) { return p.allFinite(); });
  const double radius = std::max(6.0, 3.0 * half_width);
  for (const auto& [point, rgb] :
       {std::pair{first != trajectory.end() ? &*first : nullptr, options.start_rgb},
        std::pair{last != trajectory.rend() ? &*last : nullptr, options.end_rgb}}) {
    if (point == nullptr) continue;
    const Eigen::Vector2d c = to_px(*point);
    if (std::abs(c.x()) > 1e6 || std::abs(c.y()) > 1e6) continue;  // far outside
    image.Disc(c.x(), c.y(), radius + 1.5, {0, 0, 0});
    image.Disc(c.x(), c.y(), radius, rgb);
  }
  return WriteFileAtomically(
      path,
      [&](std::FILE* file) {
        return WritePng(file, image.data(), image.width(), image.height(), true);
      },
      error);
}

std::optional<RosMap> ReadRosMap(const std::string& yaml_path, std::string* error) {
  std::ifstream yaml(yaml_path);
  if (!yaml) {
    *error = "cannot read " + yaml_path;
    return std::nullopt;
  }
  RosMap map;
  bool have_image = false, have_resolution = false, have_origin = false;
  std::string line;
  while (std::getline(yaml, line)) {
    const std::size_t colon = line.find(':');
    if (colon == std::string::npos) continue;
    const std::string key = line.substr(0, colon);
    std::string value = line.substr(colon + 1);
    value.erase(0, value.find_first_not_of(" \t"));
    value.erase(value.find_last_not_of(" \t\r") + 1);
    if (key == "image") {
      map.image = value;
      have_image = !value.empty();
    } else if (key == "mode") {
      map.mode = value;
    } else if (key == "resolution") {
      map.resolution = std::strtod(value.c_str(), nullptr);
      have_resolution = true;
    } else if (key == "negate") {
      map.negate = std::atoi(value.c_str());
    } else if (key == "occupied_thresh") {
      map.occupied_thresh = std::strtod(value.c_str(), nullptr);
    } else if (key == "free_thresh") {
      map.free_thresh = std::strtod(value.c_str(), nullptr);
    } else if (key == "origin") {
      std::replace_if(
          value.begin(), value.end(), [](char c) { return c == '[' || c == ']' || c == ','; }, ' ');
      std::istringstream numbers(value);
      have_origin = static_cast<bool>(numbers >> map.origin[0] >> map.origin[1] >> map.origin[2]);
    }
  }
  if (!have_image || !have_resolution || !have_origin) {
    *error = yaml_path + " lacks image, resolution or origin";
    return std::nullopt;
  }
  const fs::path image_path = fs::path(yaml_path).parent_path() / map.image;
  std::ifstream pgm(image_path, std::ios::binary);
  std::string magic;
  int maxval = 0;
  const auto skip_comments = [&pgm] {
    pgm >> std::ws;
    while (pgm.peek() == '#') {
      pgm.ignore(1 << 20, '\n');
      pgm >> std::ws;
    }
  };
  pgm >> magic;
  skip_comments();
  pgm >> map.width;
  skip_comments();
  pgm >> map.height;
  skip_comments();
  pgm >> maxval;
  if (!pgm || magic != "P5" || maxval != 255 || map.width < 1 || map.height < 1 ||
      static_cast<int64_t>(map.width) * map.height > kMaxImagePixels) {
    *error = image_path.string() + " is not a binary 8-bit PGM";
    return std::nullopt;
  }
  pgm.get();  // the single whitespace after maxval
  map.pixels.resize(static_cast<std::size_t>(map.width) * map.height);
  pgm.read(reinterpret_cast<char*>(map.pixels.data()),
           static_cast<std::streamsize>(map.pixels.size()));
  if (pgm.gcount() != static_cast<std::streamsize>(map.pixels.size())) {
    *error = image_path.string() + " is shorter than " + std::to_string(map.width) + " x " +
             std::to_string(map.height) + " pixels";
    return std::nullopt;
  }
  return map;
}

}  // namespace app
