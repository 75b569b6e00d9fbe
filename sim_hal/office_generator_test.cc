#include "sim_hal/office_generator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <string>

#include "sim_hal/world_file.h"

namespace sim {
namespace {

// Every generated floor parses, lies within its stated size, has its features, and its path
// stays in the corridors: every waypoint is at least 0.6 m from every wall and cabinet (the
// corridors' centre lines), and so is the straight leg to the next one at its middle.
TEST(OfficeGeneratorTest, FloorsParseAndThePathStaysInTheCorridors) {
  int cross = 0;
  int glass = 0;
  for (uint64_t seed = 1; seed <= 40; ++seed) {
    SCOPED_TRACE(seed);
    const GeneratedOffice office = GenerateOfficeWorld(seed);
    EXPECT_GE(office.length, 30.0);
    EXPECT_LE(office.length, 80.0);
    EXPECT_GE(office.width, 14.0);
    EXPECT_LE(office.width, 30.0);
    EXPECT_GE(office.corridor, 2.4);
    EXPECT_LE(office.corridor, 3.5);
    EXPECT_GT(office.recesses + office.rooms, 4);
    cross += office.cross_corridor ? 1 : 0;
    glass += office.glass_panes;
    std::string error;
    const std::optional<WorldFile> world = ParseWorldText(office.text, "generated", &error);
    ASSERT_TRUE(world.has_value()) << error << "\n" << office.text;
    ASSERT_GE(world->waypoints.size(), 5u);
    Vec2 from{world->start.x, world->start.y};
    for (const Vec2& to : world->waypoints) {
      for (const Vec2& p : {to, Vec2{0.5 * (from.x + to.x), 0.5 * (from.y + to.y)}}) {
        EXPECT_GT(p.x, 0.0);
        EXPECT_LT(p.x, office.length);
        EXPECT_GT(p.y, 0.0);
        EXPECT_LT(p.y, office.width);
        // Nothing within 0.6 m: eight rays all longer than that.
        for (int k = 0; k < 8; ++k) {
          const std::optional<RayHit2D> hit = world->world.CastRay(p, k * M_PI / 4.0, 0.6);
          EXPECT_FALSE(hit.has_value())
              << "a wall " << hit->range << " m from (" << p.x << ", " << p.y << ")";
        }
      }
      from = to;
    }
  }
  EXPECT_GT(cross, 10);  // floors of both kinds
  EXPECT_LT(cross, 40);
  EXPECT_GT(glass, 20);
}

TEST(OfficeGeneratorTest, TheSameSeedGivesTheSameFloorAndAnotherSeedAnother) {
  EXPECT_EQ(GenerateOfficeWorld(7).text, GenerateOfficeWorld(7).text);
  EXPECT_NE(GenerateOfficeWorld(7).text, GenerateOfficeWorld(8).text);
}

}  // namespace
}  // namespace sim
