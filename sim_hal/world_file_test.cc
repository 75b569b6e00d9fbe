#include "sim_hal/world_file.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numbers>
#include <string>

namespace sim {
namespace {

constexpr double kPi = std::numbers::pi;

std::string ParseError(std::string_view text) {
  std::string error;
  const auto w = ParseWorldText(text, "t.world", &error);
  EXPECT_FALSE(w.has_value()) << text;
  return error;
}

double PointSegmentDistance(Vec2 p, const Segment2D& s) {
  const double ex = s.b.x - s.a.x;
  const double ey = s.b.y - s.a.y;
  const double len2 = ex * ex + ey * ey;
  const double t = std::clamp(((p.x - s.a.x) * ex + (p.y - s.a.y) * ey) / len2, 0.0, 1.0);
  return std::hypot(p.x - (s.a.x + t * ex), p.y - (s.a.y + t * ey));
}

TEST(WorldFileTest, StatementsFillTheWorld) {
  std::string error;
  const auto w = ParseWorldText(
      "# a room\n"
      "\n"
      "wall 0 0 4 0   # south\n"
      "reflectivity 0.25\n"
      "wall 4 0 4 3\r\n"
      "box 2 1 2 1 90\n"
      "circle 1 2 0.5\n"
      "start 1 1 90\n"
      "waypoint 3 2\n"
      "waypoint +1.5 -0.5e0",
      "t.world", &error);
  ASSERT_TRUE(w.has_value()) << error;
  EXPECT_EQ(w->walls, 2);
  EXPECT_EQ(w->boxes, 1);
  EXPECT_EQ(w->circles, 1);
  ASSERT_EQ(w->world.segments().size(), 2u + 4u + kWorldCircleSides);
  const auto seg = w->world.segments();
  EXPECT_DOUBLE_EQ(seg[0].reflectivity, 0.8);  // the default
  EXPECT_DOUBLE_EQ(seg[1].reflectivity, 0.25);
  EXPECT_DOUBLE_EQ(seg[1].b.y, 3.0);
  // The box is 2 wide along its own x, turned by 90 degrees: 1 wide and 2 tall in the world.
  double min_x = 1e9, max_x = -1e9, min_y = 1e9, max_y = -1e9;
  for (int k = 2; k < 6; ++k) {
    min_x = std::min(min_x, seg[k].a.x);
    max_x = std::max(max_x, seg[k].a.x);
    min_y = std::min(min_y, seg[k].a.y);
    max_y = std::max(max_y, seg[k].a.y);
  }
  EXPECT_NEAR(min_x, 1.5, 1e-12);
  EXPECT_NEAR(max_x, 2.5, 1e-12);
  EXPECT_NEAR(min_y, 0.0, 1e-12);
  EXPECT_NEAR(max_y, 2.0, 1e-12);
  // The circle's vertices lie on the circle and the polygon is closed.
  for (int k = 6; k < 6 + kWorldCircleSides; ++k) {
    EXPECT_NEAR(std::hypot(seg[k].a.x - 1.0, seg[k].a.y - 2.0), 0.5, 1e-12);
  }
  EXPECT_DOUBLE_EQ(seg[5 + kWorldCircleSides].b.x, seg[6].a.x);
  EXPECT_TRUE(w->has_start);
  EXPECT_NEAR(w->start.theta, kPi / 2, 1e-12);
  ASSERT_EQ(w->waypoints.size(), 2u);
  EXPECT_DOUBLE_EQ(w->waypoints[1].x, 1.5);
  EXPECT_DOUBLE_EQ(w->waypoints[1].y, -0.5);
  // The ray caster sees what was parsed: from (1, 1) east, the box's west side at x = 1.5.
  const auto hit = w->world.CastRay({1.0, 1.0}, 0.0, 10.0);
  ASSERT_TRUE(hit.has_value());
  EXPECT_NEAR(hit->range, 0.5, 1e-9);
}

TEST(WorldFileTest, EmptyTextIsAnEmptyWorld) {
  std::string error;
  const auto w = ParseWorldText("# nothing\n\n", "t.world", &error);
  ASSERT_TRUE(w.has_value()) << error;
  EXPECT_TRUE(w->world.segments().empty());
  EXPECT_FALSE(w->has_start);
}

TEST(WorldFileTest, ErrorsNameTheFileTheLineAndTheProblem) {
  EXPECT_EQ(ParseError("wall 0 0 1 0\nwal 0 0 1 1\n"),
            "t.world:2: unknown keyword 'wal' (expected wall, box, circle, start, waypoint or "
            "reflectivity)");
  EXPECT_EQ(ParseError("\n\nbox 1 2 3 4\n"), "t.world:3: 'box' takes 5 numbers, found 4");
  EXPECT_EQ(ParseError("circle 1 2 3 4 5 6 7 8 9 10\n"),
            "t.world:1: 'circle' takes 3 numbers, found more than 8");
  EXPECT_EQ(ParseError("waypoint 1.2x 3\n"), "t.world:1: '1.2x' is not a number");
  EXPECT_EQ(ParseError("waypoint 1 nan\n"), "t.world:1: 'nan' is not finite");
  EXPECT_EQ(ParseError("waypoint 1 1e999\n"), "t.world:1: '1e999' is out of range");
  EXPECT_EQ(ParseError("circle 1 1 -0.2\n"), "t.world:1: circle radius must be positive, got -0.2");
  EXPECT_EQ(ParseError("box 1 1 0 1 0\n"),
            "t.world:1: box width and height must be positive, got 0 x 1");
  EXPECT_EQ(ParseError("wall 1 1 1 1\n"), "t.world:1: wall has zero length");
  EXPECT_EQ(ParseError("start 0 0 0\nstart 1 1 0\n"), "t.world:2: a second 'start' line");
  EXPECT_EQ(ParseError("reflectivity 1.5\n"), "t.world:1: reflectivity must be in [0, 1], got 1.5");
}

TEST(WorldFileTest, MissingFileIsNamed) {
  std::string error;
  EXPECT_FALSE(LoadWorldFile("/nonexistent/x.world", &error).has_value());
  EXPECT_EQ(error, "/nonexistent/x.world: No such file or directory");
  EXPECT_FALSE(LoadWorldFile("/", &error).has_value());
  EXPECT_NE(error.find("/: "), std::string::npos) << error;
}

// A device or a FIFO is refused without reading (or waiting on) it: /dev/zero never ends.
TEST(WorldFileTest, OnlyARegularFileIsRead) {
  std::string error;
  EXPECT_FALSE(LoadWorldFile("/dev/zero", &error).has_value());
  EXPECT_EQ(error, "/dev/zero is not a regular file");
  const std::string fifo = std::string(LIMO_TEST_TMP_DIR) + "/world_file_test.fifo";
  std::filesystem::create_directories(LIMO_TEST_TMP_DIR);
  std::filesystem::remove(fifo);
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_FALSE(LoadWorldFile(fifo, &error).has_value());
  EXPECT_EQ(error, fifo + " is not a regular file");
  std::filesystem::remove(fifo);
  EXPECT_EQ(kMaxWorldFileBytes, std::size_t{64} << 20);
}

// The world that ships with the demo: a closed flat of 12 x 9 m, furnished, with a path that
// keeps clear of every wall and piece of furniture.
TEST(WorldFileTest, ShippedApartmentIsClosedAndItsPathIsClear) {
  std::string error;
  const auto w =
      LoadWorldFile(std::string(LIMO_SOURCE_DIR) + "/config/worlds/apartment.world", &error);
  ASSERT_TRUE(w.has_value()) << error;
  EXPECT_GE(w->walls, 10);
  EXPECT_GE(w->boxes, 10);
  EXPECT_GE(w->circles, 2);
  ASSERT_TRUE(w->has_start);
  ASSERT_GE(w->waypoints.size(), 10u);
  for (const Segment2D& s : w->world.segments()) {
    for (const Vec2 p : {s.a, s.b}) {
      EXPECT_GE(p.x, -1e-9);
      EXPECT_LE(p.x, 12.0 + 1e-9);
      EXPECT_GE(p.y, -1e-9);
      EXPECT_LE(p.y, 9.0 + 1e-9);
    }
  }
  // Closed: from every waypoint every ray hits something within the flat's diagonal.
  for (const Vec2 p : w->waypoints) {
    for (int k = 0; k < 360; ++k) {
      ASSERT_TRUE(w->world.CastRay(p, k * kPi / 180.0, 15.0).has_value())
          << "open towards " << k << " deg from " << p.x << " " << p.y;
    }
  }
  // Clear: every point of the path (sampled every 2 cm) is at least 0.45 m from every
  // segment (the LIMO is 0.32 m wide and turns in place).
  Vec2 from{w->start.x, w->start.y};
  double min_clearance = std::numeric_limits<double>::infinity();
  for (const Vec2 to : w->waypoints) {
    const double len = std::hypot(to.x - from.x, to.y - from.y);
    const int n = std::max(1, static_cast<int>(len / 0.02));
    for (int i = 0; i <= n; ++i) {
      const Vec2 p{from.x + (to.x - from.x) * i / n, from.y + (to.y - from.y) * i / n};
      for (const Segment2D& s : w->world.segments()) {
        min_clearance = std::min(min_clearance, PointSegmentDistance(p, s));
      }
    }
    from = to;
  }
  EXPECT_GE(min_clearance, 0.45);
}

}  // namespace
}  // namespace sim
