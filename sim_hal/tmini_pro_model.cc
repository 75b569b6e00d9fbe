#include "sim_hal/tmini_pro_model.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/check.h"

namespace sim {
namespace {

constexpr int64_t kSamplePeriodNs = 250'000;  // 1 / 4000 Hz
constexpr double kDegToRad = std::numbers::pi / 180.0;

uint16_t AngleField(double deg) {
  long q6 = std::lround(deg * 64.0) % (360 * 64);
  if (q6 < 0) {
    q6 += 360 * 64;
  }
  return static_cast<uint16_t>((q6 << 1) | 1);
}

double FieldDegrees(uint16_t field) { return (field >> 1) / 64.0; }

uint16_t Word(const uint8_t* p) { return static_cast<uint16_t>(p[0] | (p[1] << 8)); }

}  // namespace

TminiProModel::TminiProModel(hal::SerialPort& device_port, const World2D& world,
                             const Trajectory2D& trajectory, const TminiProModelOptions& options)
    : port_(device_port),
      world_(world),
      trajectory_(trajectory),
      options_(options),
      rng_(options.seed),
      health_status_(options.health_status),
      health_error_code_(options.health_error_code),
      centi_hz_(static_cast<uint32_t>(std::lround(options.frequency_hz * 100.0))) {
  LIMO_CHECK(options.frequency_hz >= kMinFrequencyHz && options.frequency_hz <= kMaxFrequencyHz);
  LIMO_CHECK(options.samples_per_packet >= 1 && options.samples_per_packet <= 80);
  LIMO_CHECK(options.max_range_m > options.min_range_m && options.min_range_m >= 0.0);
  LIMO_CHECK(options.range_noise_m >= 0.0);
}

void TminiProModel::SetHealth(uint8_t status, uint16_t error_code) {
  health_status_ = status;
  health_error_code_ = error_code;
}

void TminiProModel::StallScan() { stalled_ = true; }

int64_t TminiProModel::NextEventNs() const {
  if (!options_.answers_commands && !scanning_) {
    return 0;  // a one-way device starts streaming at once
  }
  return scanning_ && !stalled_ ? next_packet_ns_ : std::numeric_limits<int64_t>::max();
}

void TminiProModel::AdvanceTo(int64_t now_ns) {
  if (!options_.answers_commands && !scanning_ && !port_.Disconnected()) {
    StartScan(now_ns);
  }
  while (scanning_ && !stalled_ && next_packet_ns_ <= now_ns) {
    EmitPacket();
  }
  std::array<uint8_t, 64> buffer{};
  for (;;) {
    const hal::SerialResult r = port_.Read(buffer, 0);
    if (r.status == hal::SerialStatus::kDisconnected) {
      if (scanning_ || have_sync_byte_) {
        ++counters_.disconnects;
      }
      scanning_ = false;  // unplugging the cable powers the lidar off
      have_sync_byte_ = false;
      return;
    }
    if (r.status != hal::SerialStatus::kOk || r.bytes == 0) {
      return;
    }
    for (std::size_t i = 0; i < r.bytes; ++i) {
      const uint8_t b = buffer[i];
      if (have_sync_byte_) {
        have_sync_byte_ = false;
        HandleCommand(b, now_ns);
      } else if (b == 0xA5) {
        have_sync_byte_ = true;
      }
    }
  }
}

void TminiProModel::HandleCommand(uint8_t command, int64_t now_ns) {
  ++counters_.commands;
  if (!options_.answers_commands) {
    ++counters_.ignored_commands;
    return;
  }
  if (command == 0x65 || command == 0x00) {  // stop, force stop: no reply
    if (scanning_) {
      ++counters_.stops;
    }
    scanning_ = false;
    return;
  }
  if (command == 0x80) {  // reset
    scanning_ = false;
    return;
  }
  if (command == 0x60 || command == 0x61) {
    const uint8_t header[] = {0xA5, 0x5A, 0x05, 0x00, 0x00, 0x40, 0x81};
    (void)port_.Write(header);
    StartScan(now_ns);
    return;
  }
  if (scanning_) {
    // While scanning the device takes no command but stop (G4 manual, "use caution").
    ++counters_.ignored_commands;
    return;
  }
  switch (command) {
    case 0x90: {
      std::array<uint8_t, 20> info{};
      info[0] = options_.model_code;
      info[1] = options_.firmware_minor;
      info[2] = options_.firmware_major;
      info[3] = options_.hardware;
      std::copy(options_.serial_digits.begin(), options_.serial_digits.end(), info.begin() + 4);
      Reply(0x04, info.data(), info.size());
      return;
    }
    case 0x92: {
      const uint8_t health[] = {health_status_, static_cast<uint8_t>(health_error_code_ & 0xFF),
                                static_cast<uint8_t>(health_error_code_ >> 8)};
      Reply(0x06, health, sizeof(health));
      return;
    }
    case 0x09:
    case 0x0A:
    case 0x0B:
    case 0x0C:
    case 0x0D: {
      int delta = 0;
      if (command == 0x09) delta = 10;
      if (command == 0x0A) delta = -10;
      if (command == 0x0B) delta = 100;
      if (command == 0x0C) delta = -100;
      const int v =
          std::clamp(static_cast<int>(centi_hz_) + delta, static_cast<int>(kMinFrequencyHz * 100),
                     static_cast<int>(kMaxFrequencyHz * 100));
      centi_hz_ = static_cast<uint32_t>(v);
      const uint8_t value[] = {static_cast<uint8_t>(centi_hz_ & 0xFF),
                               static_cast<uint8_t>((centi_hz_ >> 8) & 0xFF), 0, 0};
      Reply(0x04, value, sizeof(value));
      return;
    }
    default:
      ++counters_.ignored_commands;
      return;
  }
}

void TminiProModel::Reply(uint8_t type, const uint8_t* payload, std::size_t length) {
  std::array<uint8_t, 7 + 32> reply{};
  reply[0] = 0xA5;
  reply[1] = 0x5A;
  reply[2] = static_cast<uint8_t>(length & 0xFF);
  reply[3] = static_cast<uint8_t>((length >> 8) & 0xFF);
  reply[4] = 0;
  reply[5] = 0;  // single reply
  reply[6] = type;
  std::copy(payload, payload + length, reply.begin() + 7);
  (void)port_.Write(std::span<const uint8_t>(reply).first(7 + length));
}

void TminiProModel::ResumeScan(int64_t now_ns) {
  if (scanning_ && stalled_) {
    BeginRevolutions(now_ns);
  }
}

void TminiProModel::StartScan(int64_t now_ns) {
  ++counters_.starts;
  BeginRevolutions(now_ns + options_.spin_up_ns);
}

void TminiProModel::BeginRevolutions(int64_t first_sample_ns) {
  scanning_ = true;
  stalled_ = false;
  scan_start_ns_ = first_sample_ns;
  next_sample_ = 0;
  revolution_start_ = 0;
  revolution_samples_ = static_cast<uint32_t>(std::lround(kSampleRateHz * 100.0 / centi_hz_));
  packet_in_revolution_ = 0;
  ScheduleNextPacket();
}

void TminiProModel::ScheduleNextPacket() {
  uint64_t j = next_sample_ - revolution_start_;
  if (j >= revolution_samples_) {
    revolution_start_ = next_sample_;
    revolution_samples_ = static_cast<uint32_t>(std::lround(kSampleRateHz * 100.0 / centi_hz_));
    packet_in_revolution_ = 0;
    j = 0;
  }
  next_packet_samples_ =
      j == 0 ? 1
             : std::min<std::size_t>(options_.samples_per_packet,
                                     static_cast<std::size_t>(revolution_samples_ - j));
  const uint64_t last = next_sample_ + next_packet_samples_ - 1;
  next_packet_ns_ =
      scan_start_ns_ + static_cast<int64_t>(last) * kSamplePeriodNs + options_.latency_ns;
}

uint16_t TminiProModel::SampleDistanceMm(double device_angle_deg, int64_t time_ns,
                                         uint8_t* intensity) {
  const Pose2D body = trajectory_.PoseAt(time_ns);
  const Pose2D& m = options_.mounting;
  const double c = std::cos(body.theta);
  const double s = std::sin(body.theta);
  const Vec2 origin{body.x + c * m.x - s * m.y, body.y + s * m.x + c * m.y};
  const double angle = body.theta + m.theta - device_angle_deg * kDegToRad;
  const std::optional<RayHit2D> hit = world_.CastRay(origin, angle, options_.max_range_m);
  *intensity = 0;
  if (!hit || !(hit->reflectivity > 0.0)) {
    return 0;  // nothing in range, or glass (reflectivity 0): no return
  }
  const double range = hit->range + options_.range_noise_m * noise_(rng_);
  if (range < options_.min_range_m || range > options_.max_range_m) {
    return 0;
  }
  const double level =
      255.0 * hit->reflectivity * (0.3 + 0.7 * hit->incidence_cos) * std::exp(-hit->range / 8.0);
  *intensity = static_cast<uint8_t>(std::clamp(std::lround(level), 1L, 255L));
  return static_cast<uint16_t>(std::clamp(std::lround(range * 1000.0), 1L, 16383L));
}

void TminiProModel::EmitPacket() {
  const std::size_t n = next_packet_samples_;
  const uint64_t j0 = next_sample_ - revolution_start_;
  const double step_true = 360.0 / revolution_samples_;
  const bool zero = j0 == 0;
  const double first_true = options_.zero_angle_deg + static_cast<double>(j0) * step_true;
  const double last_true = first_true + static_cast<double>(n - 1) * step_true;
  const uint16_t fsa = AngleField(first_true);
  const uint16_t lsa = AngleField(last_true);
  // The angles the host will decode from FSA/LSA, so the ray is cast where it will look.
  const double first = FieldDegrees(fsa);
  double diff = FieldDegrees(lsa) - first;
  if (diff < 0.0) {
    diff += 360.0;
  }
  const double step = n > 1 ? diff / static_cast<double>(n - 1) : 0.0;

  uint8_t* p = packet_.data();
  p[0] = 0xAA;
  p[1] = 0x55;
  p[2] = zero ? static_cast<uint8_t>((((centi_hz_ + 5) / 10) << 1) | 1)
              : static_cast<uint8_t>((packet_in_revolution_ & 0x7F) << 1);
  p[3] = static_cast<uint8_t>(n);
  p[4] = static_cast<uint8_t>(fsa & 0xFF);
  p[5] = static_cast<uint8_t>(fsa >> 8);
  p[6] = static_cast<uint8_t>(lsa & 0xFF);
  p[7] = static_cast<uint8_t>(lsa >> 8);
  uint16_t cs = static_cast<uint16_t>(0x55AA ^ Word(p + 2) ^ fsa ^ lsa);
  for (std::size_t i = 0; i < n; ++i) {
    double angle = first + static_cast<double>(i) * step;
    if (angle >= 360.0) {
      angle -= 360.0;
    }
    const int64_t t = scan_start_ns_ + static_cast<int64_t>(next_sample_ + i) * kSamplePeriodNs;
    uint8_t intensity = 0;
    const uint16_t mm = SampleDistanceMm(angle, t, &intensity);
    const uint16_t word = static_cast<uint16_t>((mm << 2) | (mm > 0 ? 2 : 0));
    uint8_t* s = p + 10 + 3 * i;
    s[0] = intensity;
    s[1] = static_cast<uint8_t>(word & 0xFF);
    s[2] = static_cast<uint8_t>(word >> 8);
    cs ^= static_cast<uint16_t>(intensity ^ word);
  }
  p[8] = static_cast<uint8_t>(cs & 0xFF);
  p[9] = static_cast<uint8_t>(cs >> 8);
  (void)port_.Write(std::span<const uint8_t>(packet_).first(10 + 3 * n));
  ++counters_.packets;
  counters_.samples += n;
  if (zero) {
    ++counters_.zero_packets;
  }
  next_sample_ += n;
  ++packet_in_revolution_;
  ScheduleNextPacket();
}

void SteppedClock::SleepUntilNs(int64_t time_ns) {
  if (time_ns > clock_.NowNs()) {
    clock_.SetNs(time_ns);
  }
}

hal::SerialStatus SteppedSerialPort::Open(std::string_view device, uint32_t baud) {
  return link_.host().Open(device, baud);
}

hal::SerialStatus SteppedSerialPort::Reopen() {
  const hal::SerialStatus s = link_.host().Reopen();
  device_.AdvanceTo(clock_.NowNs());
  return s;
}

hal::SerialResult SteppedSerialPort::Read(std::span<uint8_t> buffer, int64_t timeout_ns) {
  const int64_t deadline = clock_.NowNs() + std::max<int64_t>(timeout_ns, 0);
  for (;;) {
    device_.AdvanceTo(clock_.NowNs());
    const hal::SerialResult r = link_.host().Read(buffer, 0);
    if (r.status != hal::SerialStatus::kTimeout) {
      return r;
    }
    const int64_t now = clock_.NowNs();
    if (now >= deadline) {
      return r;
    }
    clock_.SetNs(std::clamp(device_.NextEventNs(), now, deadline));
  }
}

hal::SerialResult SteppedSerialPort::Write(std::span<const uint8_t> data) {
  device_.AdvanceTo(clock_.NowNs());
  const hal::SerialResult r = link_.host().Write(data);
  device_.AdvanceTo(clock_.NowNs());
  return r;
}

void SteppedSerialPort::FlushInput() {
  device_.AdvanceTo(clock_.NowNs());
  link_.host().FlushInput();
}

}  // namespace sim
