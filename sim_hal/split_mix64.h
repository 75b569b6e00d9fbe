#ifndef LIMO_SIM_HAL_SPLIT_MIX64_H_
#define LIMO_SIM_HAL_SPLIT_MIX64_H_

// sim::SplitMix64: the generators' random numbers (Steele, Lea and Flood, "Fast splittable
// pseudorandom number generators", OOPSLA 2014), the same on every machine and compiler: no
// <random> distributions, whose output the standard leaves to the library.
//
// Threads: one per object. Allocates: never.

#include <cmath>
#include <cstdint>

namespace sim {

class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t seed) : state_(seed) {}

  uint64_t Next() {
    uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  // Uniform in [0, 1), 53 bits.
  double Unit() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }
  // Uniform in [lo, hi).
  double Between(double lo, double hi) { return lo + Unit() * (hi - lo); }
  bool Chance(double p) { return Unit() < p; }
  // Standard normal (Box-Muller; one of the pair is used, so a draw costs two numbers).
  double Gaussian() {
    const double u1 = 1.0 - Unit();  // (0, 1]
    const double u2 = Unit();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * 3.14159265358979323846 * u2);
  }

 private:
  uint64_t state_;
};

}  // namespace sim

#endif  // LIMO_SIM_HAL_SPLIT_MIX64_H_
