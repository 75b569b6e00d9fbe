#ifndef LIMO_CORE_LASER_SCAN_H_
#define LIMO_CORE_LASER_SCAN_H_

// core::LaserScan: one lidar revolution (or one CARMEN laser line) as drivers hand it to
// the SLAM core. Angles in radians in the sensor frame (counter-clockwise, x forward),
// ranges in metres, times in monotonic nanoseconds, one per beam so that motion during a
// revolution can be undone.
//
// Owns its beams in a fixed-capacity buffer. Allocates: never.

#include <boost/container/static_vector.hpp>
#include <cstddef>
#include <cstdint>

namespace core {

// Capacity of one scan. The T-mini Pro sends 4000 samples/s at 6 to 12 Hz (at most 667
// beams a revolution); the CARMEN logs have at most 361.
inline constexpr std::size_t kMaxBeamsPerScan = 2048;

struct LaserBeam {
  float angle_rad = 0.0f;  // sensor frame, counter-clockwise from the sensor's x axis
  float range_m = 0.0f;    // 0 when the beam had no return
  uint8_t intensity = 0;   // device units (T-mini Pro: 0..255)
  uint8_t flag = 0;        // device flag bits (T-mini Pro: the 2-bit sample flag)
  int64_t time_ns = 0;     // when this beam was measured
};

struct LaserScan {
  int64_t start_time_ns = 0;  // time of the first beam
  int64_t end_time_ns = 0;    // time of the last beam
  uint32_t sequence = 0;      // revolution index from the driver, or the log line
  float frequency_hz = 0.0f;  // rotation frequency the device reported (0 if unknown)
  double label_time_s = 0.0;  // the source's own time stamp (CARMEN ipc_timestamp), 0 if none
  boost::container::static_vector<LaserBeam, kMaxBeamsPerScan> beams;
};

}  // namespace core

#endif  // LIMO_CORE_LASER_SCAN_H_
