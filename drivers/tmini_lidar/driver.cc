#include "drivers/tmini_lidar/driver.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/check.h"

namespace tmini {
namespace {

constexpr int64_t kMs = 1'000'000;
constexpr std::size_t kFeedPiece = 64;  // bytes fed at a time, so one revolution ends a Poll()
// More bytes than this during the device-info attempts, with no reply: a streaming device.
constexpr uint64_t kStreamingBytes = 64;

}  // namespace

std::string_view Validate(const DriverOptions& o) {
  if (o.reply_timeout_ns <= 0 || o.device_info_attempts < 1) {
    return "reply timeout must be > 0 and device_info_attempts >= 1";
  }
  if (o.target_frequency_hz != 0.0 &&
      !(o.target_frequency_hz >= 6.0 && o.target_frequency_hz <= 12.0)) {
    return "target frequency must be 0 (leave) or 6..12 Hz";
  }
  if (o.watchdog_ns <= 0 || o.first_packet_grace_ns < 0) {
    return "watchdog must be > 0 and the first-packet grace >= 0";
  }
  if (o.reopen_backoff_min_ns <= 0 || o.reopen_backoff_max_ns < o.reopen_backoff_min_ns) {
    return "reopen backoff must satisfy 0 < min <= max";
  }
  if (!(o.parser.max_packet_span_deg > 0.0)) {
    return "max packet span must be > 0";
  }
  return Validate(o.assembler);
}

std::string_view ToString(BringUpStatus s) {
  switch (s) {
    case BringUpStatus::kOk:
      return "ok";
    case BringUpStatus::kSerialError:
      return "serial port error";
    case BringUpStatus::kNoReply:
      return "no reply to the device-info command";
    case BringUpStatus::kStreamsWithoutReply:
      return "the device streams without answering commands";
    case BringUpStatus::kWrongModel:
      return "not a T-mini Pro";
    case BringUpStatus::kUnknownModel:
      return "unknown model code";
    case BringUpStatus::kNoHealthReply:
      return "no reply to the health command";
    case BringUpStatus::kHealthError:
      return "the device reports an error state";
    case BringUpStatus::kFrequencyFailed:
      return "could not set the scan frequency";
    case BringUpStatus::kNoScanReply:
      return "no scan header after the start command";
  }
  return "unknown";
}

std::size_t Describe(const BringUpResult& r, std::span<char> out) {
  if (out.empty()) {
    return 0;
  }
  const auto model_name = ModelName(r.device_info.model);
  int n = 0;
  switch (r.status) {
    case BringUpStatus::kOk:
      n = std::snprintf(out.data(), out.size(),
                        "T-mini Pro (model %u), firmware %u.%u, hardware %u, serial %s, health "
                        "%u, scanning",
                        r.device_info.model, r.device_info.firmware_major,
                        r.device_info.firmware_minor, r.device_info.hardware,
                        r.device_info.SerialString().data(), r.health.status);
      break;
    case BringUpStatus::kSerialError: {
      const auto s = hal::ToString(r.serial);
      n = std::snprintf(out.data(), out.size(), "serial port error: %.*s",
                        static_cast<int>(s.size()), s.data());
      break;
    }
    case BringUpStatus::kStreamsWithoutReply:
      n = std::snprintf(out.data(), out.size(),
                        "bytes arrive but nothing answers the device-info command: a one-way "
                        "lidar (such as the X2L, 115200 baud, 2-byte samples) or a wrong baud "
                        "rate; the T-mini Pro answers at 230400 baud");
      break;
    case BringUpStatus::kWrongModel:
      n = std::snprintf(
          out.data(), out.size(), "model %u (%.*s) is not a T-mini Pro (150); its samples differ",
          r.device_info.model, static_cast<int>(model_name.size()), model_name.data());
      break;
    case BringUpStatus::kUnknownModel:
      n = std::snprintf(out.data(), out.size(), "unknown model code %u (expected 150, T-mini Pro)",
                        r.device_info.model);
      break;
    case BringUpStatus::kHealthError:
      n = std::snprintf(out.data(), out.size(),
                        "the lidar reports health status %u (error), error code %u (0x%04X); "
                        "power-cycle it",
                        r.health.status, r.health.error_code, r.health.error_code);
      break;
    default: {
      const auto s = ToString(r.status);
      n = std::snprintf(out.data(), out.size(), "%.*s", static_cast<int>(s.size()), s.data());
      break;
    }
  }
  if (n < 0) {
    out[0] = '\0';
    return 0;
  }
  return std::min(static_cast<std::size_t>(n), out.size() - 1);
}

namespace {
const DriverOptions& Checked(const DriverOptions& options) {
  LIMO_CHECK(Validate(options).empty());
  return options;
}
}  // namespace

Driver::Driver(hal::SerialPort& port, hal::Clock& clock, const DriverOptions& options)
    : port_(port),
      clock_(clock),
      options_(Checked(options)),
      parser_(options.parser),
      assembler_(options.assembler) {}

DriverCounters Driver::counters() const {
  DriverCounters c = counters_;
  const ScanParserCounters& p = parser_.counters();
  const RevolutionCounters& a = assembler_.counters();
  c.packets_ok = p.packets_ok;
  c.checksum_errors = p.checksum_errors;
  c.resyncs = p.resyncs;
  c.bytes_discarded = p.bytes_discarded;
  c.revolutions = a.revolutions;
  c.short_revolutions = a.short_revolutions;
  return c;
}

bool Driver::Send(std::span<const uint8_t> bytes, hal::SerialStatus* status) {
  const hal::SerialResult r = port_.Write(bytes);
  *status = r.status;
  return r.status == hal::SerialStatus::kOk && r.bytes == bytes.size();
}

void Driver::SendStop() {
  const auto force_stop = EncodeCommand(Command::kForceStop);
  const auto stop = EncodeCommand(Command::kStop);
  hal::SerialStatus ignored;
  (void)Send(force_stop, &ignored);
  clock_.SleepUntilNs(clock_.NowNs() + 5 * kMs);
  (void)Send(stop, &ignored);
  clock_.SleepUntilNs(clock_.NowNs() + 5 * kMs);
}

hal::SerialStatus Driver::AwaitReply(uint8_t type, bool feed_rest, uint64_t* bytes_seen) {
  reply_.Expect(type);
  const int64_t deadline = clock_.NowNs() + options_.reply_timeout_ns;
  for (;;) {
    const int64_t now = clock_.NowNs();
    if (now >= deadline) {
      return hal::SerialStatus::kTimeout;
    }
    const hal::SerialResult r = port_.Read(read_buffer_, deadline - now);
    if (r.status == hal::SerialStatus::kTimeout ||
        (r.status == hal::SerialStatus::kOk && r.bytes == 0)) {
      continue;
    }
    if (r.status != hal::SerialStatus::kOk) {
      return r.status;
    }
    counters_.bytes += r.bytes;
    *bytes_seen += r.bytes;
    const int64_t read_ns = clock_.NowNs();
    const std::span<const uint8_t> got(read_buffer_.data(), r.bytes);
    const ReplyParser::FeedResult fr = reply_.Feed(got);
    if (!(fr.complete && feed_rest)) {
      if (observer_ != nullptr) observer_->OnBytes(got, read_ns);
      if (fr.complete) return hal::SerialStatus::kOk;
      continue;
    }
    // The scan stream starts after the reply: the decoder (reset before the command and fed
    // nothing since) takes the rest of this read.
    if (observer_ != nullptr) observer_->OnBytes(got.first(fr.consumed), read_ns);
    // A no-op for the decoder; it marks the stream's start for the observer, at the time of
    // the read whose rest follows (a later time would move a replay's clock past that rest).
    ResetDecoder(read_ns);
    if (observer_ != nullptr && fr.consumed < r.bytes) {
      observer_->OnBytes(got.subspan(fr.consumed), read_ns);
    }
    pending_begin_ = fr.consumed;
    pending_end_ = r.bytes;
    pending_time_ns_ = read_ns;
    return hal::SerialStatus::kOk;
  }
}

bool Driver::SetFrequency(BringUpResult* result) {
  hal::SerialStatus st;
  uint64_t seen = 0;
  const auto query = EncodeCommand(Command::kGetFrequency);
  if (!Send(query, &st) ||
      AwaitReply(kReplyTypeFrequency, false, &seen) != hal::SerialStatus::kOk) {
    return false;
  }
  std::optional<double> f = DecodeFrequency(reply_.payload());
  for (int step = 0; step < 200 && f.has_value(); ++step) {
    result->frequency_hz = *f;
    const double diff = options_.target_frequency_hz - *f;
    if (std::abs(diff) <= 0.09) {
      return true;
    }
    Command c = diff > 0.0 ? Command::kFrequencyUpTenth : Command::kFrequencyDownTenth;
    if (diff > 0.95) {
      c = Command::kFrequencyUpOne;
    } else if (diff < -0.95) {
      c = Command::kFrequencyDownOne;
    }
    const auto bytes = EncodeCommand(c);
    if (!Send(bytes, &st) ||
        AwaitReply(kReplyTypeFrequency, false, &seen) != hal::SerialStatus::kOk) {
      return false;
    }
    const std::optional<double> next = DecodeFrequency(reply_.payload());
    if (next.has_value() && *next == *f) {
      result->frequency_hz = *next;
      return false;  // the device does not move any more (at its limit)
    }
    f = next;
  }
  return false;
}

bool Driver::StartScan(BringUpResult* result) {
  hal::SerialStatus st;
  uint64_t seen = 0;
  pending_begin_ = pending_end_ = 0;
  clock_.SleepUntilNs(clock_.NowNs() + 30 * kMs);  // as the SDK waits before starting
  const auto start = EncodeCommand(Command::kStartScan);
  if (!Send(start, &st)) {
    result->status = BringUpStatus::kSerialError;
    result->serial = st;
    return false;
  }
  st = AwaitReply(kReplyTypeScan, true, &seen);
  if (st != hal::SerialStatus::kOk || reply_.header().mode != ReplyMode::kContinuous) {
    result->status = st == hal::SerialStatus::kTimeout || st == hal::SerialStatus::kOk
                         ? BringUpStatus::kNoScanReply
                         : BringUpStatus::kSerialError;
    result->serial = st;
    return false;
  }
  state_ = State::kScanning;
  // The watchdog fires first_packet_grace_ns after the start if no packet arrives.
  last_packet_ns_ = clock_.NowNs() + options_.first_packet_grace_ns - options_.watchdog_ns;
  return true;
}

void Driver::ResetDecoder() { ResetDecoder(clock_.NowNs()); }

void Driver::ResetDecoder(int64_t time_ns) {
  parser_.Reset();
  assembler_.Reset();
  pending_begin_ = pending_end_ = 0;
  if (observer_ != nullptr) observer_->OnDecoderReset(time_ns);
}

void Driver::BeginDecoding() {
  ResetDecoder();
  state_ = State::kDecoding;
}

BringUpResult Driver::BringUp() {
  BringUpResult r;
  state_ = State::kIdle;
  ResetDecoder();
  auto fail = [&](BringUpStatus status, hal::SerialStatus serial) {
    r.status = status;
    r.serial = serial;
    ++counters_.bring_up_failures;
    last_bring_up_ = r;
    return r;
  };
  if (!port_.IsOpen()) {
    return fail(BringUpStatus::kSerialError, hal::SerialStatus::kNotOpen);
  }
  hal::SerialStatus st;
  const auto stop = EncodeCommand(Command::kForceStop);
  if (!Send(stop, &st)) {
    return fail(BringUpStatus::kSerialError, st);
  }
  SendStop();
  port_.FlushInput();

  uint64_t seen = 0;
  const auto info_cmd = EncodeCommand(Command::kDeviceInfo);
  for (int attempt = 0; attempt < options_.device_info_attempts && !r.have_device_info; ++attempt) {
    if (!Send(info_cmd, &st)) {
      return fail(BringUpStatus::kSerialError, st);
    }
    st = AwaitReply(kReplyTypeDeviceInfo, false, &seen);
    if (st == hal::SerialStatus::kOk) {
      const std::optional<DeviceInfo> info = DecodeDeviceInfo(reply_.payload());
      if (info.has_value()) {
        r.have_device_info = true;
        r.device_info = *info;
      }
    } else if (st != hal::SerialStatus::kTimeout) {
      return fail(BringUpStatus::kSerialError, st);
    }
  }
  if (!r.have_device_info) {
    return fail(
        seen > kStreamingBytes ? BringUpStatus::kStreamsWithoutReply : BringUpStatus::kNoReply,
        hal::SerialStatus::kTimeout);
  }
  if (r.device_info.model != kModelTminiPro && options_.require_tmini_pro) {
    return fail(ModelName(r.device_info.model) == "unknown" ? BringUpStatus::kUnknownModel
                                                            : BringUpStatus::kWrongModel,
                hal::SerialStatus::kOk);
  }

  const auto health_cmd = EncodeCommand(Command::kHealth);
  if (!Send(health_cmd, &st)) {
    return fail(BringUpStatus::kSerialError, st);
  }
  st = AwaitReply(kReplyTypeHealth, false, &seen);
  std::optional<Health> health;
  if (st == hal::SerialStatus::kOk) {
    health = DecodeHealth(reply_.payload());
  }
  if (!health.has_value()) {
    return fail(st == hal::SerialStatus::kOk || st == hal::SerialStatus::kTimeout
                    ? BringUpStatus::kNoHealthReply
                    : BringUpStatus::kSerialError,
                st);
  }
  r.have_health = true;
  r.health = *health;
  if (health->status == static_cast<uint8_t>(HealthStatus::kError)) {
    return fail(BringUpStatus::kHealthError, hal::SerialStatus::kOk);
  }

  if (options_.target_frequency_hz > 0.0 && !SetFrequency(&r)) {
    return fail(BringUpStatus::kFrequencyFailed, hal::SerialStatus::kOk);
  }
  if (!StartScan(&r)) {
    ++counters_.bring_up_failures;
    last_bring_up_ = r;
    return r;
  }
  r.status = BringUpStatus::kOk;
  last_bring_up_ = r;
  return r;
}

void Driver::Stop() {
  if (state_ == State::kDecoding) {
    state_ = State::kIdle;
    pending_begin_ = pending_end_ = 0;
    return;
  }
  SendStop();
  port_.FlushInput();
  state_ = State::kIdle;
  pending_begin_ = pending_end_ = 0;
}

void Driver::OnPacket(const ScanPacket& packet) {
  core::LaserScan* out = (scan_out_ != nullptr && !scan_ready_) ? scan_out_ : &discard_scan_;
  if (assembler_.Add(packet, out)) {
    if (out == &discard_scan_) {
      ++counters_.scans_overwritten;
    } else {
      scan_ready_ = true;
    }
  }
}

void Driver::FeedPending() {
  while (pending_begin_ < pending_end_ && !scan_ready_) {
    const std::size_t n = std::min(kFeedPiece, pending_end_ - pending_begin_);
    const uint64_t before = parser_.counters().packets_ok;
    parser_.Feed(std::span<const uint8_t>(read_buffer_.data() + pending_begin_, n),
                 pending_time_ns_, *this);
    pending_begin_ += n;
    if (parser_.counters().packets_ok != before) {
      last_packet_ns_ = pending_time_ns_;
    }
  }
}

void Driver::EnterReconnecting(int64_t now_ns) {
  state_ = State::kReconnecting;
  ResetDecoder();
  backoff_ns_ = backoff_ns_ == 0 ? options_.reopen_backoff_min_ns
                                 : std::min(2 * backoff_ns_, options_.reopen_backoff_max_ns);
  next_reopen_ns_ = now_ns + backoff_ns_;
}

PollStatus Driver::Poll(core::LaserScan* scan, int64_t timeout_ns) {
  switch (state_) {
    case State::kIdle:
      return PollStatus::kNotStarted;
    case State::kFailed:
      return PollStatus::kFailed;
    case State::kReconnecting: {
      const int64_t now = clock_.NowNs();
      if (now < next_reopen_ns_) {
        clock_.SleepUntilNs(std::min(next_reopen_ns_, now + std::max<int64_t>(timeout_ns, 0)));
        return PollStatus::kDisconnected;
      }
      if (port_.Reopen() != hal::SerialStatus::kOk) {
        EnterReconnecting(now);
        return PollStatus::kDisconnected;
      }
      ++counters_.reopens;
      const BringUpResult r = BringUp();
      if (r.status == BringUpStatus::kOk) {
        backoff_ns_ = 0;
        return PollStatus::kReconnected;
      }
      if (r.status == BringUpStatus::kWrongModel || r.status == BringUpStatus::kUnknownModel ||
          r.status == BringUpStatus::kHealthError) {
        state_ = State::kFailed;
        return PollStatus::kFailed;
      }
      port_.Close();
      EnterReconnecting(clock_.NowNs());
      return PollStatus::kDisconnected;
    }
    case State::kScanning:
    case State::kDecoding:
      break;
  }

  scan_out_ = scan;
  scan_ready_ = false;
  int64_t now = clock_.NowNs();
  if (pending_begin_ < pending_end_) {
    FeedPending();
  }
  if (!scan_ready_) {
    const hal::SerialResult r = port_.Read(read_buffer_, timeout_ns);
    now = clock_.NowNs();
    if (r.status != hal::SerialStatus::kOk && r.status != hal::SerialStatus::kTimeout) {
      scan_out_ = nullptr;
      if (state_ == State::kDecoding) return PollStatus::kNoScan;  // no reconnecting
      ++counters_.disconnects;
      EnterReconnecting(now);
      return PollStatus::kDisconnected;
    }
    if (r.bytes > 0) {
      counters_.bytes += r.bytes;
      if (observer_ != nullptr) {
        observer_->OnBytes(std::span<const uint8_t>(read_buffer_.data(), r.bytes), now);
      }
      pending_begin_ = 0;
      pending_end_ = r.bytes;
      pending_time_ns_ = now;
      FeedPending();
    }
  }
  scan_out_ = nullptr;
  if (scan_ready_) {
    return PollStatus::kScan;
  }
  if (state_ == State::kDecoding) {
    return PollStatus::kNoScan;  // no watchdog: the recording decides
  }
  if (now - last_packet_ns_ > options_.watchdog_ns) {
    ++counters_.watchdog_restarts;
    ResetDecoder();
    SendStop();
    port_.FlushInput();
    BringUpResult r = last_bring_up_;
    if (!StartScan(&r)) {
      // Try again one watchdog period later.
      last_packet_ns_ = clock_.NowNs();
      if (r.status == BringUpStatus::kSerialError) {
        ++counters_.disconnects;
        EnterReconnecting(clock_.NowNs());
        return PollStatus::kDisconnected;
      }
    }
    return PollStatus::kRestarted;
  }
  return PollStatus::kNoScan;
}

}  // namespace tmini
