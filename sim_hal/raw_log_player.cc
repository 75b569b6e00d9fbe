#include "sim_hal/raw_log_player.h"

#include <algorithm>

namespace sim {

RawLogPlayer::RawLogPlayer(RawLogReader& reader, SimClock& lidar_clock, SimClock* can_clock)
    : reader_(reader), lidar_clock_(lidar_clock), can_clock_(can_clock) {}

RawLogPlayer::Event RawLogPlayer::Advance() {
  lidar_begin_ = lidar_size_ = 0;
  can_staged_ = false;
  if (status_ != RawLogStatus::kOk) return Event::kEnd;
  status_ = reader_.Next(&record_);
  if (status_ != RawLogStatus::kOk) return Event::kEnd;
  switch (static_cast<RawRecordType>(record_.type)) {
    case RawRecordType::kLidarBytes:
      lidar_size_ = std::min(record_.bytes.size(), lidar_bytes_.size());
      std::copy_n(record_.bytes.begin(), lidar_size_, lidar_bytes_.begin());
      lidar_time_ns_ = record_.time_ns;
      ++counters_.lidar_chunks;
      counters_.lidar_bytes += lidar_size_;
      return Event::kLidarBytes;
    case RawRecordType::kCanReceived:
      can_frame_ = record_.frame;
      can_staged_ = true;
      ++counters_.can_received;
      return Event::kCanReceived;
    case RawRecordType::kCanSent:
      ++counters_.can_sent;
      return Event::kCanSent;
    default:
      // A reset decodes nothing, so it leaves the clock to the bytes that follow it.
      ++counters_.lidar_resets;
      return Event::kLidarReset;
  }
}

int64_t RawLogPlayer::MoveClock(SimClock* clock, int64_t time_ns) {
  if (clock == nullptr) return time_ns;
  const int64_t now = clock->NowNs();
  if (time_ns < now) {
    ++counters_.time_backsteps;
    return now;
  }
  clock->SetNs(time_ns);
  return time_ns;
}

hal::SerialStatus RawLogPlayer::LidarPort::Open(std::string_view, uint32_t) {
  return hal::SerialStatus::kOk;
}

hal::SerialResult RawLogPlayer::LidarPort::Read(std::span<uint8_t> buffer, int64_t) {
  RawLogPlayer& p = player_;
  if (p.lidar_begin_ >= p.lidar_size_ || buffer.empty()) {
    ++counters_.read_timeouts;
    return {hal::SerialStatus::kTimeout, 0};
  }
  (void)p.MoveClock(&p.lidar_clock_, p.lidar_time_ns_);
  const std::size_t n = std::min(buffer.size(), p.lidar_size_ - p.lidar_begin_);
  std::copy_n(p.lidar_bytes_.begin() + static_cast<std::ptrdiff_t>(p.lidar_begin_), n,
              buffer.begin());
  p.lidar_begin_ += n;
  counters_.bytes_read += n;
  return {hal::SerialStatus::kOk, n};
}

hal::SerialResult RawLogPlayer::LidarPort::Write(std::span<const uint8_t> data) {
  player_.counters_.writes += data.size();
  counters_.bytes_written += data.size();
  return {hal::SerialStatus::kOk, data.size()};
}

hal::CanStatus RawLogPlayer::PlayerCanBus::Send(const hal::CanFrame&) {
  ++player_.counters_.writes;
  ++counters_.tx_frames;
  return hal::CanStatus::kOk;
}

hal::CanStatus RawLogPlayer::PlayerCanBus::Receive(hal::CanFrame* frame, int64_t) {
  RawLogPlayer& p = player_;
  if (!p.can_staged_) return hal::CanStatus::kTimeout;
  p.can_staged_ = false;
  *frame = p.can_frame_;
  frame->timestamp_ns = p.MoveClock(p.can_clock_, p.can_frame_.timestamp_ns);
  ++counters_.rx_frames;
  if (frame->error) ++counters_.error_frames;
  return hal::CanStatus::kOk;
}

}  // namespace sim
