#ifndef LIMO_DRIVERS_TMINI_LIDAR_PACKET_ENCODER_H_
#define LIMO_DRIVERS_TMINI_LIDAR_PACKET_ENCODER_H_

// The device side of a scan packet, for tests, fuzz seeds and benchmarks: builds the exact
// bytes of an `AA 55` packet (section 4 of the reference) with its checksum.
//
// Units: degrees, millimetres. Threads: any. Allocates: never.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>

namespace tmini {

struct RawSample {
  uint8_t intensity = 0;
  uint16_t word = 0;  // distance_mm << 2 | flag
};

// The FSA/LSA field of an angle: (round(angle * 64) << 1) | 1, angle in [0, 360).
[[nodiscard]] inline uint16_t EncodeAngleField(double angle_deg) {
  const long q6 = std::lround(angle_deg * 64.0) % (360 * 64);
  return static_cast<uint16_t>((q6 << 1) | 1);
}

// The sample word of a distance (at most 16383 mm) and a 2-bit flag.
[[nodiscard]] constexpr uint16_t EncodeSampleWord(uint16_t distance_mm, uint8_t flag) {
  return static_cast<uint16_t>((distance_mm << 2) | (flag & 3));
}

// Writes the packet into `out`; returns its size (10 + 3 * samples.size()), or 0 when more
// than 80 samples are given or `out` is too small.
[[nodiscard]] std::size_t EncodeScanPacket(uint8_t ct, uint16_t fsa_field, uint16_t lsa_field,
                                           std::span<const RawSample> samples,
                                           std::span<uint8_t> out);

}  // namespace tmini

#endif  // LIMO_DRIVERS_TMINI_LIDAR_PACKET_ENCODER_H_
