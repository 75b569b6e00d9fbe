#include "drivers/tmini_lidar/revolution_assembler.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/check.h"

namespace tmini {
namespace {

constexpr double kPi = std::numbers::pi;

// Wraps to [-pi, pi).
double WrapAngle(double a) {
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a < 0.0) {
    a += 2.0 * kPi;
  }
  return a - kPi;
}

// How far the device turned from `from` to `to`, in [0, 360). A small step backwards (angle
// jitter between packets) counts as no progress, not as almost a whole turn.
double ForwardDegrees(double from, double to) {
  double d = std::fmod(to - from, 360.0);
  if (d < 0.0) {
    d += 360.0;
  }
  return d > 350.0 ? 0.0 : d;
}

}  // namespace

std::string_view Validate(const RevolutionAssemblerOptions& o) {
  if (!std::isfinite(o.angle_offset_rad)) {
    return "angle offset is not finite";
  }
  if (!(o.min_range_m >= 0.0) || !(o.max_range_m > o.min_range_m) ||
      !std::isfinite(o.max_range_m)) {
    return "ranges must satisfy 0 <= min_range_m < max_range_m";
  }
  if (!(o.sample_rate_hz > 0.0) || !std::isfinite(o.sample_rate_hz)) {
    return "sample rate must be positive";
  }
  if (o.latency_ns < 0 || o.max_packet_gap_ns <= 0) {
    return "latency must be >= 0 and the packet gap > 0";
  }
  if (o.min_beams > core::kMaxBeamsPerScan) {
    return "min_beams exceeds the scan capacity";
  }
  for (const AngularMask& m : o.masks) {
    if (!std::isfinite(m.begin_rad) || !std::isfinite(m.end_rad)) {
      return "mask angles are not finite";
    }
  }
  return {};
}

RevolutionAssembler::RevolutionAssembler(const RevolutionAssemblerOptions& options)
    : options_(options),
      sample_period_ns_(static_cast<int64_t>(std::llround(1e9 / options.sample_rate_hz))) {
  LIMO_CHECK(Validate(options_).empty());
}

void RevolutionAssembler::Reset() {
  active_ = false;
  current_.beams.clear();
  clock_size_ = 0;
  clock_samples_ = 0;
}

bool RevolutionAssembler::Add(const ScanPacket& packet, core::LaserScan* scan) {
  bool published = false;
  if (active_ && packet.arrival_time_ns - last_arrival_ns_ > options_.max_packet_gap_ns) {
    ++counters_.gaps;
    Reset();
  }
  last_arrival_ns_ = packet.arrival_time_ns;
  if (packet.zero_packet) {
    if (active_) {
      published = Close(scan);
    }
    Begin(packet);
  } else if (!active_) {
    ++counters_.packets_before_sync;
    return false;
  } else if (packet.sample_count > 0 && !current_.beams.empty()) {
    const double first = packet.samples[0].angle_deg;
    const double progress = progress_deg_ + ForwardDegrees(last_angle_deg_, first);
    if (options_.cut_without_zero_packet && progress >= 360.0) {
      ++counters_.missed_zero_packets;
      published = Close(scan);
      Begin(packet);
    } else if (current_.beams.size() + packet.sample_count > core::kMaxBeamsPerScan) {
      ++counters_.overflows;
      published = Close(scan);
      Begin(packet);
    }
  }
  Append(packet);
  return published;
}

void RevolutionAssembler::Begin(const ScanPacket& packet) {
  active_ = true;
  current_.beams.clear();
  current_.frequency_hz = static_cast<float>(packet.frequency_hz);
  current_.start_time_ns = 0;
  current_.end_time_ns = 0;
  progress_deg_ = 0.0;
}

bool RevolutionAssembler::Close(core::LaserScan* scan) {
  if (current_.beams.size() < options_.min_beams || current_.beams.empty()) {
    ++counters_.short_revolutions;
    return false;
  }
  current_.start_time_ns = current_.beams.front().time_ns;
  current_.end_time_ns = current_.beams.back().time_ns;
  current_.sequence = next_sequence_++;
  *scan = current_;
  ++counters_.revolutions;
  return true;
}

bool RevolutionAssembler::Masked(double a) const {
  for (const AngularMask& m : options_.masks) {
    const double width = std::fmod(m.end_rad - m.begin_rad + 4.0 * kPi, 2.0 * kPi);
    const double offset = std::fmod(a - m.begin_rad + 4.0 * kPi, 2.0 * kPi);
    if (offset <= width) {
      return true;
    }
  }
  return false;
}

void RevolutionAssembler::Append(const ScanPacket& packet) {
  const std::size_t n = packet.sample_count;
  int64_t last_time = packet.arrival_time_ns - options_.latency_ns;
  if (options_.clock_window_ns > 0 && n > 0) {
    // The packet's last sample on the recovered sample clock (see the header).
    clock_samples_ += static_cast<int64_t>(n);
    const int64_t device_ns = (clock_samples_ - 1) * sample_period_ns_;
    while (clock_size_ > 0 &&
           (clock_size_ == kClockRing ||
            packet.arrival_time_ns - clock_arrival_[clock_head_] > options_.clock_window_ns)) {
      clock_head_ = (clock_head_ + 1) % kClockRing;
      --clock_size_;
    }
    const std::size_t slot = (clock_head_ + clock_size_) % kClockRing;
    clock_arrival_[slot] = packet.arrival_time_ns;
    clock_offset_[slot] = last_time - device_ns;
    ++clock_size_;
    int64_t offset = clock_offset_[slot];
    for (std::size_t k = 0; k < clock_size_; ++k) {
      offset = std::min(offset, clock_offset_[(clock_head_ + k) % kClockRing]);
    }
    last_time = device_ns + offset;
  }
  for (std::size_t i = 0; i < n; ++i) {
    const ScanSample& s = packet.samples[i];
    if (current_.beams.empty()) {
      progress_deg_ = 0.0;
    } else {
      progress_deg_ += ForwardDegrees(last_angle_deg_, s.angle_deg);
    }
    last_angle_deg_ = s.angle_deg;
    const double device_rad = s.angle_deg * (kPi / 180.0);
    const double angle =
        WrapAngle(options_.angle_offset_rad + (options_.reversed ? device_rad : -device_rad));
    double range = s.distance_mm / 1000.0;
    if (range < options_.min_range_m || range > options_.max_range_m || Masked(angle)) {
      range = 0.0;
    }
    core::LaserBeam beam;
    beam.angle_rad = static_cast<float>(angle);
    beam.range_m = static_cast<float>(range);
    beam.intensity = s.intensity;
    beam.flag = s.flag;
    beam.time_ns = last_time - static_cast<int64_t>(n - 1 - i) * sample_period_ns_;
    current_.beams.push_back(beam);
  }
}

}  // namespace tmini
