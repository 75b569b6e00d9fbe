#ifndef LIMO_DRIVERS_TMINI_LIDAR_REVOLUTION_ASSEMBLER_H_
#define LIMO_DRIVERS_TMINI_LIDAR_REVOLUTION_ASSEMBLER_H_

// tmini::RevolutionAssembler: turns the valid scan packets of a tmini::ScanParser into one
// core::LaserScan per revolution. A revolution runs from one zero packet up to just before
// the next; the packets before the first zero packet (a partial revolution) are dropped.
// When a zero packet is lost (its checksum failed), the revolution is cut where the angle
// passes its start again (Options::cut_without_zero_packet), or the two are merged.
//
// Mounting calibration (Options): the device measures clockwise seen from above; the scan
// is counter-clockwise (x forward). With reversed == false the beam angle is
// angle_offset_rad - device angle (the lidar mounted upright); with reversed == true it is
// angle_offset_rad + device angle (mounted upside down). Angles are wrapped to [-pi, pi).
// Beams outside [min_range_m, max_range_m] or inside a mask (the robot's own body, in the
// scan frame) keep their angle and time with range 0 (no return).
//
// Time: samples are 1 / sample_rate_hz apart (4000 Hz). A packet's bytes arrive at
// arrival_time_ns, at least latency_ns after its last sample was taken, and later when the
// USB adapter or the reading thread held them back (bursts). With clock_window_ns > 0 the
// sample clock is recovered: the k-th sample since the stream began is stamped
// k / sample_rate_hz + the smallest (arrival - latency - k_last / sample_rate_hz) over the
// packets of the last clock_window_ns (the least delayed packet gives the offset), so a
// burst of late packets keeps its true spacing. With 0, every packet's last sample is
// stamped at arrival_time_ns - latency_ns. The recovery restarts after Reset() and a gap.
//
// Units: radians, metres, nanoseconds. Threads: one. Allocates: never (two fixed scans).

#include <array>
#include <boost/container/static_vector.hpp>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "core/laser_scan.h"
#include "drivers/tmini_lidar/scan_parser.h"

namespace tmini {

inline constexpr std::size_t kMaxAngularMasks = 8;

// A sector of the scan frame, from begin_rad counter-clockwise to end_rad (it may wrap
// through pi).
struct AngularMask {
  double begin_rad = 0.0;
  double end_rad = 0.0;
};

struct RevolutionAssemblerOptions {
  double angle_offset_rad = 0.0;
  bool reversed = false;
  double min_range_m = 0.02;
  double max_range_m = 12.0;
  boost::container::static_vector<AngularMask, kMaxAngularMasks> masks;
  double sample_rate_hz = kSampleRateHz;
  int64_t latency_ns = 0;
  // A revolution with fewer beams is counted as short and not published. A full one has
  // 4000 / f beams: 333 at 12 Hz, 667 at 6 Hz.
  std::size_t min_beams = 100;
  bool cut_without_zero_packet = true;
  // A gap between packets longer than this drops the revolution in progress.
  int64_t max_packet_gap_ns = 2'000'000'000;
  // Sample-clock recovery window (see above); 0 stamps each packet by its arrival.
  int64_t clock_window_ns = 500'000'000;
};

// Empty when the options are usable, otherwise what is wrong with them.
[[nodiscard]] std::string_view Validate(const RevolutionAssemblerOptions& options);

struct RevolutionCounters {
  uint64_t revolutions = 0;          // published
  uint64_t short_revolutions = 0;    // closed with fewer than min_beams beams, not published
  uint64_t packets_before_sync = 0;  // dropped before the first zero packet
  uint64_t missed_zero_packets = 0;  // revolutions cut without a zero packet
  uint64_t overflows = 0;            // revolutions closed because kMaxBeamsPerScan was full
  uint64_t gaps = 0;                 // revolutions dropped after a gap in the packets
};

class RevolutionAssembler {
 public:
  // The options must pass Validate() (a programmer error otherwise).
  explicit RevolutionAssembler(const RevolutionAssemblerOptions& options);

  // Adds one valid packet. Returns true when it completed a revolution, copied to *scan.
  [[nodiscard]] bool Add(const ScanPacket& packet, core::LaserScan* scan);
  // Drops the revolution in progress; the next one starts at the next zero packet.
  void Reset();

  [[nodiscard]] const RevolutionCounters& counters() const { return counters_; }
  [[nodiscard]] const RevolutionAssemblerOptions& options() const { return options_; }
  // Beams collected in the revolution in progress.
  [[nodiscard]] std::size_t pending_beams() const { return current_.beams.size(); }

 private:
  void Begin(const ScanPacket& packet);
  [[nodiscard]] bool Close(core::LaserScan* scan);
  void Append(const ScanPacket& packet);
  [[nodiscard]] bool Masked(double angle_rad) const;

  const RevolutionAssemblerOptions options_;
  const int64_t sample_period_ns_;
  bool active_ = false;          // a revolution is in progress
  double last_angle_deg_ = 0.0;  // device angle of the last sample added
  double progress_deg_ = 0.0;    // device angle swept since the revolution's first sample
  int64_t last_arrival_ns_ = 0;
  uint32_t next_sequence_ = 0;
  // Sample-clock recovery: per packet (arrival, offset) in a ring, and the samples so far.
  static constexpr std::size_t kClockRing = 512;
  std::array<int64_t, kClockRing> clock_arrival_{};
  std::array<int64_t, kClockRing> clock_offset_{};
  std::size_t clock_head_ = 0;
  std::size_t clock_size_ = 0;
  int64_t clock_samples_ = 0;
  core::LaserScan current_;
  RevolutionCounters counters_{};
};

}  // namespace tmini

#endif  // LIMO_DRIVERS_TMINI_LIDAR_REVOLUTION_ASSEMBLER_H_
