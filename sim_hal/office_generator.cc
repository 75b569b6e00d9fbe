#include "sim_hal/office_generator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "sim_hal/split_mix64.h"

namespace sim {
namespace {

// The floor's random choices, rounded to centimetres so that the world file says exactly
// what was drawn.
class Rng {
 public:
  explicit Rng(uint64_t seed) : generator_(seed) {}
  uint64_t Next() { return generator_.Next(); }
  // Uniform in [lo, hi), rounded to centimetres.
  double Uniform(double lo, double hi) {
    return std::round(generator_.Between(lo, hi) * 100.0) / 100.0;
  }
  bool Chance(double p) { return generator_.Chance(p); }

 private:
  SplitMix64 generator_;
};

struct Vec {
  double x = 0.0;
  double y = 0.0;
};

Vec Along(const Vec& start, const Vec& direction, double distance) {
  return {start.x + direction.x * distance, start.y + direction.y * distance};
}

class Writer {
 public:
  void Line(const std::string& text) {
    text_ += text;
    text_ += '\n';
  }
  void Wall(const Vec& a, const Vec& b) {
    char line[128];
    std::snprintf(line, sizeof(line), "wall %.2f %.2f %.2f %.2f", a.x, a.y, b.x, b.y);
    Line(line);
  }
  void Box(double cx, double cy, double w, double h, double yaw_deg) {
    char line[128];
    std::snprintf(line, sizeof(line), "box %.2f %.2f %.2f %.2f %.0f", cx, cy, w, h, yaw_deg);
    Line(line);
  }
  void Circle(double cx, double cy, double r) {
    char line[96];
    std::snprintf(line, sizeof(line), "circle %.2f %.2f %.2f", cx, cy, r);
    Line(line);
  }
  void Waypoint(double x, double y) {
    char line[96];
    std::snprintf(line, sizeof(line), "waypoint %.2f %.2f", x, y);
    Line(line);
  }
  std::string& text() { return text_; }

 private:
  std::string text_;
};

// One side of a block: from `start` along `direction` for `length`, `inward` pointing into
// the block. Writes the wall with its recesses and room doors.
void BlockSide(const Vec& start, const Vec& direction, double length, const Vec& inward, Rng& rng,
               Writer& w, GeneratedOffice& office) {
  constexpr double kRecessDepth = 0.3;
  constexpr double kRoomMargin = 3.5;  // rooms keep clear of the block's corners
  constexpr double kDoor = 1.0;
  double drawn = 0.0;  // the wall is drawn up to here
  double at = rng.Uniform(1.0, 4.0);
  while (true) {
    const bool room = rng.Chance(0.3);
    const double width = room ? rng.Uniform(2.0, 3.5) : rng.Uniform(1.0, 1.4);
    const bool room_fits = room && at >= kRoomMargin && at + width <= length - kRoomMargin;
    if (at + width > length - 1.0) break;
    if (room && !room_fits) {
      at += rng.Uniform(3.0, 9.0);
      continue;
    }
    const Vec a = Along(start, direction, at);
    const Vec b = Along(start, direction, at + width);
    if (room_fits) {
      // The front wall with a door, the room's sides and back inside the block.
      const double depth = rng.Uniform(2.0, 3.0);
      const double door_at = at + rng.Uniform(0.2, width - kDoor - 0.2);
      w.Wall(Along(start, direction, drawn), Along(start, direction, door_at));
      drawn = door_at + kDoor;
      const Vec a_in = Along(a, inward, depth);
      const Vec b_in = Along(b, inward, depth);
      w.Wall(a, a_in);
      w.Wall(a_in, b_in);
      w.Wall(b_in, b);
      ++office.rooms;
    } else {
      const Vec a_in = Along(a, inward, kRecessDepth);
      const Vec b_in = Along(b, inward, kRecessDepth);
      w.Wall(Along(start, direction, drawn), a);
      w.Wall(a, a_in);
      w.Wall(a_in, b_in);
      w.Wall(b_in, b);
      drawn = at + width;
      ++office.recesses;
    }
    at += width + rng.Uniform(3.0, 9.0);
  }
  w.Wall(Along(start, direction, drawn), Along(start, direction, length));
}

// A block of offices: its four sides, counter-clockwise, each with its features.
void Block(double x0, double y0, double x1, double y1, Rng& rng, Writer& w,
           GeneratedOffice& office) {
  BlockSide({x0, y0}, {1, 0}, x1 - x0, {0, 1}, rng, w, office);
  BlockSide({x1, y0}, {0, 1}, y1 - y0, {-1, 0}, rng, w, office);
  BlockSide({x1, y1}, {-1, 0}, x1 - x0, {0, -1}, rng, w, office);
  BlockSide({x0, y1}, {0, -1}, y1 - y0, {1, 0}, rng, w, office);
}

// An outer wall from `a` to `b` with at most one pane of glass in it (reflectivity 0).
void OuterWall(const Vec& a, const Vec& b, bool glass, Rng& rng, Writer& w,
               GeneratedOffice& office) {
  const double length = std::hypot(b.x - a.x, b.y - a.y);
  const Vec direction{(b.x - a.x) / length, (b.y - a.y) / length};
  if (!glass || length < 12.0) {
    w.Wall(a, b);
    return;
  }
  const double pane = rng.Uniform(2.0, 5.0);
  const double at = rng.Uniform(5.0, length - 5.0 - pane);
  w.Wall(a, Along(a, direction, at));
  w.Line("reflectivity 0");
  w.Wall(Along(a, direction, at), Along(a, direction, at + pane));
  w.Line("reflectivity 0.8");
  w.Wall(Along(a, direction, at + pane), b);
  ++office.glass_panes;
}

}  // namespace

GeneratedOffice GenerateOfficeWorld(uint64_t seed) {
  Rng rng(seed * 0x2545f4914f6cdd1dULL + 1);
  GeneratedOffice office;
  const double L = rng.Uniform(30.0, 80.0);
  const double W = rng.Uniform(14.0, 30.0);
  const double c = rng.Uniform(2.4, 3.5);
  office.length = L;
  office.width = W;
  office.corridor = c;
  office.cross_corridor = L > 40.0;
  Writer w;
  char line[256];
  std::snprintf(line, sizeof(line),
                "# A generated office floor (sim::GenerateOfficeWorld, seed %llu): %.2f x %.2f m, "
                "corridors %.2f m wide%s.",
                static_cast<unsigned long long>(seed), L, W, c,
                office.cross_corridor ? ", a cross corridor" : "");
  w.Line(line);
  w.Line("reflectivity 0.8");
  // The outer walls, two of them with a pane of glass.
  const int glass_a = static_cast<int>(rng.Next() % 4);
  const int glass_b = (glass_a + 1 + static_cast<int>(rng.Next() % 3)) % 4;
  const Vec corners[4] = {{0, 0}, {L, 0}, {L, W}, {0, W}};
  for (int k = 0; k < 4; ++k) {
    OuterWall(corners[k], corners[(k + 1) % 4], k == glass_a || k == glass_b, rng, w, office);
  }
  // The blocks.
  const double xs = office.cross_corridor ? rng.Uniform(0.35 * L, 0.65 * L) : 0.0;
  if (office.cross_corridor) {
    Block(c, c, xs - 0.5 * c, W - c, rng, w, office);
    Block(xs + 0.5 * c, c, L - c, W - c, rng, w, office);
  } else {
    Block(c, c, L - c, W - c, rng, w, office);
  }
  // Cabinets along the outer walls (0.45 m deep), clear of the corners.
  for (int k = 0; k < 4; ++k) {
    const Vec& a = corners[k];
    const Vec& b = corners[(k + 1) % 4];
    const double length = std::hypot(b.x - a.x, b.y - a.y);
    const Vec direction{(b.x - a.x) / length, (b.y - a.y) / length};
    const Vec inward{-direction.y, direction.x};  // the floor is to the left
    for (double at = rng.Uniform(4.0, 9.0); at < length - 4.0; at += rng.Uniform(6.0, 14.0)) {
      const double size = rng.Uniform(0.8, 2.0);
      const Vec centre = Along(Along(a, direction, at), inward, 0.25);
      const bool along_x = std::abs(direction.x) > 0.5;
      w.Box(centre.x, centre.y, along_x ? size : 0.45, along_x ? 0.45 : size, 0);
    }
  }
  // Pillars at the outer ring's inner corners, in the corridor.
  const Vec pillars[4] = {{c - 0.4, c - 0.4},
                          {L - c + 0.4, c - 0.4},
                          {L - c + 0.4, W - c + 0.4},
                          {c - 0.4, W - c + 0.4}};
  for (const Vec& p : pillars) w.Circle(p.x, p.y, 0.15);
  // The path: round the outer ring and over the start again, then out along the cross
  // corridor and back round the smaller loop.
  const double h = 0.5 * c;
  std::snprintf(line, sizeof(line), "start %.2f %.2f 0", h + 2.0, h);
  w.Line(line);
  w.Waypoint(L - h, h);
  w.Waypoint(L - h, W - h);
  w.Waypoint(h, W - h);
  w.Waypoint(h, h);
  w.Waypoint(h + 8.0, h);
  if (office.cross_corridor) {
    w.Waypoint(xs, h);
    w.Waypoint(xs, W - h);
    w.Waypoint(h, W - h);
    w.Waypoint(h, h);
    w.Waypoint(h + 2.0, h);
  }
  office.text = std::move(w.text());
  return office;
}

}  // namespace sim
