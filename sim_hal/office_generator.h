#ifndef LIMO_SIM_HAL_OFFICE_GENERATOR_H_
#define LIMO_SIM_HAL_OFFICE_GENERATOR_H_

// sim::GenerateOfficeWorld: office floors made from a seed, as world-file text
// (sim_hal/world_file.h), for `limo-mapper bench slam` and the demo. A floor is a rectangle
// 30-80 m long and 14-30 m wide with a corridor 2.4-3.5 m wide along its outer walls round a
// block of offices; on floors longer than 40 m a cross corridor splits the block in two, so
// there are loops of two sizes. Along the block's walls: door recesses (1-1.4 m wide, 0.3 m
// deep) and open doors into small rooms (2-3.5 m wide, 2-3 m deep) at uneven spacing; along
// the outer walls: cabinets; pillars at the ring's inner corners; here and there a pane of glass
// in front of an outer wall (reflectivity 0: the lidar models return nothing from it).
//
// The scripted path goes round the outer ring once and on to its first corner again (the
// loop is closed by driving over the start), then, where there is a cross corridor, out
// along it and back round the smaller loop to the start: out along one corridor and back by
// another.
//
// Units: metres, degrees in the text. Threads: any. Allocates: freely (set-up only).

#include <cstdint>
#include <string>

namespace sim {

struct GeneratedOffice {
  std::string text;       // the world file
  double length = 0.0;    // x extent, metres
  double width = 0.0;     // y extent
  double corridor = 0.0;  // corridor width
  bool cross_corridor = false;
  int recesses = 0;
  int rooms = 0;
  int glass_panes = 0;
};

// The same seed gives the same floor, byte for byte, on every machine (its own generator,
// no <random> distributions).
GeneratedOffice GenerateOfficeWorld(uint64_t seed);

}  // namespace sim

#endif  // LIMO_SIM_HAL_OFFICE_GENERATOR_H_
