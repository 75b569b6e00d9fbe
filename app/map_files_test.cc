#include "app/map_files.h"

#include <gtest/gtest.h>
#include <png.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

namespace app {
namespace {

namespace fs = std::filesystem;

std::string TestDir() {
  const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
  const fs::path dir = fs::path(LIMO_TEST_TMP_DIR) / "map_files_test" / name;
  fs::remove_all(dir);
  return dir.string();
}

std::set<std::string> Listing(const std::string& dir) {
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) names.insert(entry.path().filename());
  return names;
}

// A 8 (world x) by 6 (world y) cell map at 5 cm whose lower-left corner is (0.6, 1.7).
constexpr int kWidth = 8;
constexpr int kHeight = 6;
constexpr double kRes = 0.05;

core::OccupancyGrid2D TestGrid() {
  core::OccupancyGrid2D grid;
  grid.limits = core::MapLimits2D(kRes, Eigen::Vector2d(0.6 + kWidth * kRes, 1.7 + kHeight * kRes),
                                  core::CellLimits2D{kHeight, kWidth});
  grid.probability.assign(kWidth * kHeight, core::kUnknownOccupancy);
  return grid;
}

void SetAt(core::OccupancyGrid2D* grid, const Eigen::Vector2d& xy, float p) {
  const Eigen::Array2i index = grid->limits.GetCellIndex(xy.cast<float>());
  ASSERT_TRUE(grid->limits.Contains(index)) << xy.transpose();
  grid->probability[grid->limits.ToFlatIndex(index)] = p;
}

// Image pixel holding world `xy`, by the map_server convention (origin = lower-left corner).
std::pair<int, int> PixelOf(const Eigen::Vector2d& xy, const Eigen::Vector2d& origin, int height,
                            double res) {
  const int col = static_cast<int>(std::floor((xy.x() - origin.x()) / res));
  const int row = height - 1 - static_cast<int>(std::floor((xy.y() - origin.y()) / res));
  return {col, row};
}

struct Png {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> pixels;
  int channels = 0;
  const uint8_t* At(int x, int y) const {
    return &pixels[(static_cast<std::size_t>(y) * width + x) * channels];
  }
};

// Decodes with libpng's simplified API into `format` (PNG_FORMAT_GRAY or PNG_FORMAT_RGB).
bool ReadPng(const std::string& path, png_uint_32 format, Png* out, bool* was_rgb) {
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&image, path.c_str())) return false;
  *was_rgb = (image.format & PNG_FORMAT_FLAG_COLOR) != 0;
  image.format = format;
  out->width = static_cast<int>(image.width);
  out->height = static_cast<int>(image.height);
  out->channels = PNG_IMAGE_PIXEL_CHANNELS(format);
  out->pixels.resize(PNG_IMAGE_SIZE(image));
  const bool ok = png_image_finish_read(&image, nullptr, out->pixels.data(), 0, nullptr) != 0;
  png_image_free(&image);
  return ok;
}

TEST(MapFilesTest, RosMapRoundTripPutsEveryValueAtItsWorldPosition) {
  core::OccupancyGrid2D grid = TestGrid();
  const Eigen::Vector2d occupied(0.62, 1.72);   // lower-left cell
  const Eigen::Vector2d free_cell(0.98, 1.98);  // upper-right cell
  const Eigen::Vector2d between(0.77, 1.93);
  const Eigen::Vector2d barely_free(0.83, 1.78);
  const Eigen::Vector2d barely_occupied(0.67, 1.88);
  SetAt(&grid, occupied, 0.9f);
  SetAt(&grid, free_cell, 0.1f);
  SetAt(&grid, between, 0.5f);
  SetAt(&grid, barely_free, 0.19f);
  SetAt(&grid, barely_occupied, 0.66f);

  const std::string dir = TestDir() + "/nested/maps";  // created on the way
  std::string error;
  ASSERT_TRUE(WriteRosMap(grid, dir, "intel", &error)) << error;
  EXPECT_EQ(Listing(dir), (std::set<std::string>{"intel.pgm", "intel.yaml"}));

  const std::optional<RosMap> map = ReadRosMap(dir + "/intel.yaml", &error);
  ASSERT_TRUE(map.has_value()) << error;
  EXPECT_EQ(map->image, "intel.pgm");
  EXPECT_EQ(map->mode, "trinary");
  EXPECT_DOUBLE_EQ(map->resolution, kRes);
  EXPECT_EQ(map->negate, 0);
  EXPECT_DOUBLE_EQ(map->occupied_thresh, 0.65);
  EXPECT_DOUBLE_EQ(map->free_thresh, 0.196);
  EXPECT_NEAR(map->origin[0], 0.6, 1e-9);
  EXPECT_NEAR(map->origin[1], 1.7, 1e-9);
  EXPECT_EQ(map->origin[2], 0.0);
  ASSERT_EQ(map->width, kWidth);
  ASSERT_EQ(map->height, kHeight);

  const Eigen::Vector2d origin(map->origin[0], map->origin[1]);
  const auto value_at = [&](const Eigen::Vector2d& xy) {
    const auto [col, row] = PixelOf(xy, origin, map->height, map->resolution);
    return static_cast<int>(map->At(col, row));
  };
  EXPECT_EQ(value_at(occupied), 0);
  EXPECT_EQ(value_at(free_cell), 254);
  EXPECT_EQ(value_at(between), 205);
  EXPECT_EQ(value_at(barely_free), 254);
  EXPECT_EQ(value_at(barely_occupied), 0);
  // The lower-left cell is the last row's first pixel; the upper-right the first row's last.
  EXPECT_EQ(map->At(0, kHeight - 1), 0);
  EXPECT_EQ(map->At(kWidth - 1, 0), 254);
  // Every pixel: the value of the grid cell that holds the pixel centre.
  int unknown = 0;
  for (int row = 0; row < map->height; ++row) {
    for (int col = 0; col < map->width; ++col) {
      const Eigen::Vector2d centre =
          origin + kRes * Eigen::Vector2d(col + 0.5, map->height - 1 - row + 0.5);
      const Eigen::Array2i index = grid.limits.GetCellIndex(centre.cast<float>());
      ASSERT_TRUE(grid.limits.Contains(index));
      const float p = grid.probability[grid.limits.ToFlatIndex(index)];
      const int expected = p < 0.f ? 205 : p > 0.65f ? 0 : p < 0.196f ? 254 : 205;
      EXPECT_EQ(map->At(col, row), expected) << col << " " << row;
      unknown += p < 0.f ? 1 : 0;
    }
  }
  EXPECT_EQ(unknown, kWidth * kHeight - 5);
}

TEST(MapFilesTest, RewritingAlternatesTheImageTheYamlNamesAndLeavesNoTemporaryFile) {
  const std::string dir = TestDir();
  core::OccupancyGrid2D grid = TestGrid();
  std::string error;
  ASSERT_TRUE(WriteRosMap(grid, dir, "map", &error)) << error;
  EXPECT_EQ(Listing(dir), (std::set<std::string>{"map.pgm", "map.yaml"}));
  const std::string first_image = [&] {
    std::ifstream in(dir + "/map.pgm", std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  }();
  // The second save goes to the other image: the old YAML's image is never touched.
  SetAt(&grid, Eigen::Vector2d(0.62, 1.72), 0.9f);
  ASSERT_TRUE(WriteRosMap(grid, dir, "map", &error)) << error;
  ASSERT_TRUE(WriteMapPng(grid, dir + "/map.png", &error)) << error;
  EXPECT_EQ(Listing(dir), (std::set<std::string>{"map.pgm", "map-b.pgm", "map.yaml", "map.png"}));
  std::optional<RosMap> map = ReadRosMap(dir + "/map.yaml", &error);
  ASSERT_TRUE(map.has_value()) << error;
  EXPECT_EQ(map->image, "map-b.pgm");
  EXPECT_EQ(map->At(0, kHeight - 1), 0);
  {
    std::ifstream in(dir + "/map.pgm", std::ios::binary);
    EXPECT_EQ(std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>()),
              first_image);
  }
  // The PGM has exactly its header and one byte per pixel.
  EXPECT_EQ(fs::file_size(dir + "/map-b.pgm"), std::string("P5\n8 6\n255\n").size() + 48);
  // The third goes back to map.pgm.
  SetAt(&grid, Eigen::Vector2d(0.62, 1.72), 0.1f);
  ASSERT_TRUE(WriteRosMap(grid, dir, "map", &error)) << error;
  map = ReadRosMap(dir + "/map.yaml", &error);
  ASSERT_TRUE(map.has_value()) << error;
  EXPECT_EQ(map->image, "map.pgm");
  EXPECT_EQ(map->At(0, kHeight - 1), kRosFreeValue);
  EXPECT_EQ(Listing(dir), (std::set<std::string>{"map.pgm", "map-b.pgm", "map.yaml", "map.png"}));
}

TEST(MapFilesTest, ReportsAnUnwritableDirectoryByName) {
  const std::string dir = TestDir();
  fs::create_directories(dir);
  std::ofstream(dir + "/plain_file") << "x";
  const core::OccupancyGrid2D grid = TestGrid();
  std::string error;
  EXPECT_FALSE(WriteRosMap(grid, dir + "/plain_file/maps", "map", &error));
  EXPECT_NE(error.find(dir + "/plain_file"), std::string::npos) << error;
  error.clear();
  EXPECT_FALSE(WriteMapPng(grid, dir + "/plain_file/map.png", &error));
  EXPECT_NE(error.find("plain_file"), std::string::npos) << error;
  error.clear();
  EXPECT_FALSE(WriteTrajectoryPng(grid, {}, dir + "/plain_file/t.png", &error));
  EXPECT_NE(error.find("plain_file"), std::string::npos) << error;

  if (geteuid() != 0) {  // root writes into read-only folders anyway
    const std::string read_only = dir + "/read_only";
    fs::create_directories(read_only);
    fs::permissions(read_only, fs::perms::owner_read | fs::perms::owner_exec);
    error.clear();
    EXPECT_FALSE(WriteRosMap(grid, read_only, "map", &error));
    EXPECT_NE(error.find(read_only + "/map.pgm"), std::string::npos) << error;
    fs::permissions(read_only, fs::perms::owner_all);
    EXPECT_TRUE(Listing(read_only).empty());
  }
  EXPECT_EQ(Listing(dir), (std::set<std::string>{"plain_file"}));

  // A folder in the YAML's place: the error names it and no temporary file stays.
  fs::create_directories(dir + "/blocked/map.yaml");
  error.clear();
  EXPECT_FALSE(WriteRosMap(grid, dir + "/blocked", "map", &error));
  EXPECT_NE(error.find(dir + "/blocked/map.yaml"), std::string::npos) << error;
  for (const std::string& name : Listing(dir + "/blocked")) {
    EXPECT_EQ(name.find(".tmp"), std::string::npos) << name;
  }
}

TEST(MapFilesTest, RefusesBadNamesAndEmptyGrids) {
  const std::string dir = TestDir();
  std::string error;
  const core::OccupancyGrid2D grid = TestGrid();
  for (const std::string stem : {"", "a/b", "..", "two\nlines"}) {
    error.clear();
    EXPECT_FALSE(WriteRosMap(grid, dir, stem, &error)) << stem;
    EXPECT_NE(error.find("bad map name"), std::string::npos) << error;
  }
  core::OccupancyGrid2D empty;
  error.clear();
  EXPECT_FALSE(WriteRosMap(empty, dir, "map", &error));
  EXPECT_NE(error.find("no cells"), std::string::npos) << error;
  core::OccupancyGrid2D short_grid = TestGrid();
  short_grid.probability.pop_back();
  error.clear();
  EXPECT_FALSE(WriteMapPng(short_grid, dir + "/m.png", &error));
  EXPECT_NE(error.find("47 probabilities for 48 cells"), std::string::npos) << error;
  EXPECT_FALSE(fs::exists(dir));
}

// Reads an RGB PNG written as RGB, of the given size.
void ReadRgbPng(const std::string& path, int width, int height, Png* png) {
  bool rgb = false;
  ASSERT_TRUE(ReadPng(path, PNG_FORMAT_RGB, png, &rgb)) << path;
  EXPECT_TRUE(rgb) << path;
  ASSERT_EQ(png->width, width) << path;
  ASSERT_EQ(png->height, height) << path;
}

TEST(MapFilesTest, MapPngIsShadedGreyscaleInThePgmOrientation) {
  const std::string dir = TestDir();
  core::OccupancyGrid2D grid = TestGrid();
  SetAt(&grid, Eigen::Vector2d(0.62, 1.72), 0.9f);
  SetAt(&grid, Eigen::Vector2d(0.98, 1.98), 0.1f);
  SetAt(&grid, Eigen::Vector2d(0.77, 1.93), 0.3f);
  std::string error;
  ASSERT_TRUE(WriteMapPng(grid, dir + "/map.png", &error)) << error;
  Png png;
  bool rgb = true;
  ASSERT_TRUE(ReadPng(dir + "/map.png", PNG_FORMAT_GRAY, &png, &rgb));
  EXPECT_FALSE(rgb);
  ASSERT_EQ(png.width, kWidth);
  ASSERT_EQ(png.height, kHeight);
  const Eigen::Vector2d origin(0.6, 1.7);
  const auto value_at = [&](const Eigen::Vector2d& xy) {
    const auto [col, row] = PixelOf(xy, origin, kHeight, kRes);
    return static_cast<int>(*png.At(col, row));
  };
  EXPECT_EQ(value_at({0.62, 1.72}), 0);    // occupied: black
  EXPECT_EQ(value_at({0.98, 1.98}), 255);  // free: white
  EXPECT_EQ(value_at({0.77, 1.93}), 191);  // shaded: 255 (0.9 - 0.3) / 0.8
  EXPECT_EQ(value_at({0.87, 1.83}), 128);  // unknown: grey
}

// With the verdict's places the map is RGB: the same shades, red on the rings only.
TEST(MapFilesTest, MapPngRingsTheVerdictsPlacesInRed) {
  const std::string dir = TestDir();
  core::OccupancyGrid2D grid;  // 60 x 60 cells of 5 cm over [0, 3] x [0, 3] m, all free
  grid.limits = core::MapLimits2D(kRes, Eigen::Vector2d(3.0, 3.0), core::CellLimits2D{60, 60});
  grid.probability.assign(60 * 60, 0.1f);
  std::string error;
  // A ring of 0.5 m round the middle, and one that is not finite (skipped).
  const std::vector<Eigen::Vector3d> rings = {Eigen::Vector3d(1.5, 1.5, 0.5),
                                              Eigen::Vector3d(std::nan(""), 0.0, 1.0)};
  ASSERT_TRUE(WriteMapPng(grid, dir + "/map.png", &error, rings)) << error;
  Png png;
  ASSERT_NO_FATAL_FAILURE(ReadRgbPng(dir + "/map.png", 60, 60, &png));
  const auto rgb_at = [&](int x, int y) {
    const uint8_t* p = png.At(x, y);
    return std::array<uint8_t, 3>{p[0], p[1], p[2]};
  };
  const std::array<uint8_t, 3> red{255, 0, 0};
  const std::array<uint8_t, 3> white{255, 255, 255};
  EXPECT_EQ(rgb_at(30, 30), white);  // the centre
  EXPECT_EQ(rgb_at(40, 30), red);    // 10 px (0.5 m) off it, on the ring
  EXPECT_EQ(rgb_at(30, 20), red);
  EXPECT_EQ(rgb_at(50, 30), white);  // outside
  EXPECT_EQ(rgb_at(2, 2), white);
  int red_pixels = 0;
  for (int y = 0; y < 60; ++y) {
    for (int x = 0; x < 60; ++x) red_pixels += rgb_at(x, y) == red ? 1 : 0;
  }
  EXPECT_GT(red_pixels, 60);    // a circle of 63 px round, a few px wide
  EXPECT_LT(red_pixels, 1000);  // and nothing else
  // Without rings the same map is the greyscale image.
  ASSERT_TRUE(WriteMapPng(grid, dir + "/plain.png", &error)) << error;
  bool rgb = true;
  ASSERT_TRUE(ReadPng(dir + "/plain.png", PNG_FORMAT_GRAY, &png, &rgb));
  EXPECT_FALSE(rgb);
}

TEST(MapFilesTest, TrajectoryPngIsUpscaledWithTheTrajectoryDrawnInColour) {
  const std::string dir = TestDir();
  core::OccupancyGrid2D grid = TestGrid();
  for (float& p : grid.probability) p = 0.1f;       // all free: white
  SetAt(&grid, Eigen::Vector2d(0.62, 1.72), 0.9f);  // but the lower-left cell: black
  const std::vector<Eigen::Vector2d> trajectory = {{0.65, 1.75}, {0.95, 1.75}, {std::nan(""), 0.0},
                                                   {0.95, 1.95}, {1e12, 1e12}, {1e307, -1e307},
                                                   {0.70, 1.95}};
  const std::vector<Eigen::Vector2d> truth = {{0.65, 1.85}, {0.95, 1.85}};
  std::string error;
  ASSERT_TRUE(WriteTrajectoryPng(grid, trajectory, dir + "/traj.png", &error, truth)) << error;
  Png png;
  bool rgb = false;
  // 8 x 6 cells, 100 px each to reach 800 px on the long side.
  ASSERT_NO_FATAL_FAILURE(ReadRgbPng(dir + "/traj.png", 800, 600, &png));
  const TrajectoryPngOptions colours;
  const auto rgb_at = [&](const Eigen::Vector2d& xy) {
    const int x = static_cast<int>((xy.x() - 0.6) / kRes * 100);
    const int y = static_cast<int>((2.0 - xy.y()) / kRes * 100);
    const uint8_t* p = png.At(x, y);
    return std::array<uint8_t, 3>{p[0], p[1], p[2]};
  };
  const std::array<uint8_t, 3> white{255, 255, 255};
  EXPECT_EQ(rgb_at({0.62, 1.72}), (std::array<uint8_t, 3>{0, 0, 0}));
  EXPECT_EQ(rgb_at({0.62, 1.77}), white);
  EXPECT_EQ(rgb_at({0.65, 1.75}), colours.start_rgb);
  EXPECT_EQ(rgb_at({0.70, 1.95}), colours.end_rgb);
  EXPECT_EQ(rgb_at({0.80, 1.75}), colours.trajectory_rgb);  // first segment
  EXPECT_EQ(rgb_at({0.80, 1.85}), colours.ground_truth_rgb);
  EXPECT_EQ(rgb_at({0.80, 1.80}), white);  // between the lines
  EXPECT_EQ(rgb_at({0.95, 1.85}), colours.ground_truth_rgb);
  // The NaN breaks the line: nothing between (0.95, 1.75) and (0.95, 1.95) but the truth.
  EXPECT_EQ(rgb_at({0.95, 1.80}), white);
  EXPECT_EQ(rgb_at({0.95, 1.90}), white);

  // Rings: the verdict's places in red, the other passes' in magenta (on their circles only).
  TrajectoryPngOptions with_rings;
  with_rings.rings = {Eigen::Vector3d(0.72, 1.80, 0.02)};
  with_rings.other_rings = {Eigen::Vector3d(0.88, 1.80, 0.02)};
  ASSERT_TRUE(WriteTrajectoryPng(grid, trajectory, dir + "/rings.png", &error, truth, with_rings))
      << error;
  ASSERT_TRUE(ReadPng(dir + "/rings.png", PNG_FORMAT_RGB, &png, &rgb));
  EXPECT_EQ(rgb_at({0.74, 1.80}), colours.ring_rgb);
  EXPECT_EQ(rgb_at({0.90, 1.80}), colours.other_ring_rgb);
  EXPECT_EQ(rgb_at({0.72, 1.80}), white);  // the centres
  EXPECT_EQ(rgb_at({0.88, 1.80}), white);

  // A large map is not upscaled.
  core::OccupancyGrid2D large;
  large.limits = core::MapLimits2D(kRes, Eigen::Vector2d(10.0, 10.0), core::CellLimits2D{500, 900});
  large.probability.assign(500 * 900, core::kUnknownOccupancy);
  ASSERT_TRUE(WriteTrajectoryPng(large, trajectory, dir + "/large.png", &error)) << error;
  ASSERT_TRUE(ReadPng(dir + "/large.png", PNG_FORMAT_RGB, &png, &rgb));
  EXPECT_EQ(png.width, 900);
  EXPECT_EQ(png.height, 500);
  EXPECT_EQ(Listing(dir), (std::set<std::string>{"traj.png", "rings.png", "large.png"}));
}

TEST(MapFilesTest, ReaderRejectsTruncatedImages) {
  const std::string dir = TestDir();
  core::OccupancyGrid2D grid = TestGrid();
  std::string error;
  ASSERT_TRUE(WriteRosMap(grid, dir, "map", &error)) << error;
  fs::resize_file(dir + "/map.pgm", fs::file_size(dir + "/map.pgm") - 1);
  EXPECT_FALSE(ReadRosMap(dir + "/map.yaml", &error).has_value());
  EXPECT_NE(error.find("shorter"), std::string::npos) << error;
  EXPECT_FALSE(ReadRosMap(dir + "/missing.yaml", &error).has_value());
  EXPECT_NE(error.find("missing.yaml"), std::string::npos) << error;
}

// Two submaps of 5 m x 5 m, the second placed 100 km off along both axes (a trajectory
// global SLAM threw away): the renderer refuses the map, and the error says how far the submaps
// reach.
TEST(MapFilesTest, TooLargeMapErrorSaysHowFarTheSubmapsReach) {
  const core::MapLimits2D limits(0.05, Eigen::Vector2d(2.5, 2.5), core::CellLimits2D{100, 100});
  core::ProbabilityGrid2D near(limits);
  core::ProbabilityGrid2D far(limits);
  ASSERT_EQ(near.SetProbability(Eigen::Array2i(50, 50), 0.9f), core::GridWriteStatus::kWritten);
  ASSERT_EQ(far.SetProbability(Eigen::Array2i(50, 50), 0.9f), core::GridWriteStatus::kWritten);
  const core::PlacedSubmap2D placed[] = {{&near, solvers::Pose2D{}},
                                         {&far, solvers::Pose2D{1.0e5, 1.0e5, 0.0}}};
  core::MapRenderer2D renderer;
  core::OccupancyGrid2D map;
  ASSERT_EQ(renderer.Render(std::span<const core::PlacedSubmap2D>(placed), &map),
            core::RenderStatus::kTooLarge);
  const std::string error = TooLargeMapError(placed);
  EXPECT_NE(error.find("too large to render"), std::string::npos) << error;
  EXPECT_NE(error.find("2 submaps reach over 1e+05 x 1e+05 m"), std::string::npos) << error;
  EXPECT_NE(error.find("from (-2.5, -2.5) to (1e+05, 1e+05)"), std::string::npos) << error;
  EXPECT_NE(error.find("67108864 cells of 0.05 m"), std::string::npos) << error;
}

}  // namespace
}  // namespace app
