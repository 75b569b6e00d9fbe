#include "drivers/limo_base_can/uart_can_bridge.h"

#include <algorithm>

namespace limo {
namespace {

hal::CanStatus FromSerial(hal::SerialStatus s) {
  switch (s) {
    case hal::SerialStatus::kOk:
      return hal::CanStatus::kOk;
    case hal::SerialStatus::kTimeout:
      return hal::CanStatus::kTimeout;
    case hal::SerialStatus::kDisconnected:
    case hal::SerialStatus::kNoDevice:
      return hal::CanStatus::kDown;
    case hal::SerialStatus::kNotOpen:
      return hal::CanStatus::kNotOpen;
    case hal::SerialStatus::kInvalidArgument:
      return hal::CanStatus::kInvalidArgument;
    case hal::SerialStatus::kBusy:
    case hal::SerialStatus::kIoError:
      return hal::CanStatus::kIoError;
  }
  return hal::CanStatus::kIoError;
}

}  // namespace

UartCanBridge::UartCanBridge(hal::SerialPort& port, hal::Clock& clock, UartCanBridgeOptions options)
    : port_(port), clock_(clock), options_(options) {}

hal::CanStatus UartCanBridge::Send(const hal::CanFrame& frame) {
  if (!hal::IsValid(frame) || frame.extended || frame.rtr || frame.error) {
    tx_errors_.fetch_add(1, std::memory_order_relaxed);
    return hal::CanStatus::kInvalidFrame;
  }
  UartFrame u;
  u.id = static_cast<uint16_t>(frame.id);
  std::copy(frame.data.begin(), frame.data.begin() + frame.dlc, u.data.begin());
  std::lock_guard<std::mutex> lock(tx_mutex_);
  if (options_.rolling_count) u.count = tx_count_++;
  const auto bytes = EncodeUartFrame(u);
  const hal::SerialResult r = port_.Write(bytes);
  if (r.status != hal::SerialStatus::kOk || r.bytes != bytes.size()) {
    tx_errors_.fetch_add(1, std::memory_order_relaxed);
    if (r.status == hal::SerialStatus::kDisconnected) state_ = hal::CanBusState::kDown;
    return r.status == hal::SerialStatus::kOk ? hal::CanStatus::kIoError : FromSerial(r.status);
  }
  tx_frames_.fetch_add(1, std::memory_order_relaxed);
  return hal::CanStatus::kOk;
}

bool UartCanBridge::Passes(const hal::CanFrame& frame) const {
  std::lock_guard<std::mutex> lock(shared_mutex_);
  if (filter_count_ == 0) return true;
  for (std::size_t i = 0; i < filter_count_; ++i) {
    if (hal::Matches(filters_[i], frame)) return true;
  }
  return false;
}

bool UartCanBridge::TakeBuffered(hal::CanFrame* frame) {
  while (rx_pos_ < rx_len_) {
    const auto f = parser_.Push(rx_buffer_[rx_pos_++]);
    if (!f) continue;
    hal::CanFrame out;
    out.id = f->id;
    out.dlc = 8;
    out.data = f->data;
    out.timestamp_ns = rx_time_ns_;
    if (!Passes(out)) {
      std::lock_guard<std::mutex> lock(shared_mutex_);
      ++stats_.filtered_frames;
      continue;
    }
    *frame = out;
    return true;
  }
  return false;
}

bool UartCanBridge::TryReopen() {
  const int64_t now = clock_.NowNs();
  if (reopen_tried_ && now - last_reopen_ns_ < options_.reopen_period_ns) return false;
  reopen_tried_ = true;
  last_reopen_ns_ = now;
  {
    std::lock_guard<std::mutex> lock(shared_mutex_);
    ++stats_.reopen_attempts;
  }
  if (port_.Reopen() != hal::SerialStatus::kOk) return false;
  port_.FlushInput();
  parser_.Reset();
  rx_pos_ = rx_len_ = 0;
  state_ = hal::CanBusState::kActive;
  return true;
}

hal::CanStatus UartCanBridge::Receive(hal::CanFrame* frame, int64_t timeout_ns) {
  if (frame == nullptr) return hal::CanStatus::kInvalidArgument;
  const auto finish = [&](bool got) {
    std::lock_guard<std::mutex> lock(shared_mutex_);
    stats_.parser = parser_.counters();
    if (got) rx_frames_.fetch_add(1, std::memory_order_relaxed);
    return got;
  };
  if (finish(TakeBuffered(frame))) return hal::CanStatus::kOk;

  // The port's timeouts run on the real monotonic clock, so the deadline does too; the
  // injected clock only stamps frames (it may be virtual time in tests).
  hal::MonotonicClock real;
  const int64_t deadline = real.NowNs() + std::max<int64_t>(timeout_ns, 0);
  while (true) {
    if (port_.Disconnected() || state_ == hal::CanBusState::kDown) {
      state_ = hal::CanBusState::kDown;
      if (!TryReopen()) return hal::CanStatus::kDown;
    }
    const int64_t remaining = std::max<int64_t>(deadline - real.NowNs(), 0);
    const hal::SerialResult r = port_.Read(rx_buffer_, remaining);
    if (r.bytes > 0) {
      rx_pos_ = 0;
      rx_len_ = r.bytes;
      rx_time_ns_ = clock_.NowNs();
      if (finish(TakeBuffered(frame))) return hal::CanStatus::kOk;
    }
    if (r.status == hal::SerialStatus::kTimeout ||
        (r.status == hal::SerialStatus::kOk && r.bytes == 0)) {
      return hal::CanStatus::kTimeout;
    }
    if (r.status != hal::SerialStatus::kOk) {
      rx_errors_.fetch_add(1, std::memory_order_relaxed);
      if (r.status == hal::SerialStatus::kDisconnected) state_ = hal::CanBusState::kDown;
      return FromSerial(r.status);
    }
    // Bytes came but no whole frame yet: keep reading (past the deadline only while bytes
    // are already waiting, since the remaining timeout is then 0).
  }
}

hal::CanStatus UartCanBridge::SetFilters(std::span<const hal::CanFilter> filters) {
  if (filters.size() > hal::kMaxCanFilters) return hal::CanStatus::kInvalidArgument;
  std::lock_guard<std::mutex> lock(shared_mutex_);
  std::copy(filters.begin(), filters.end(), filters_.begin());
  filter_count_ = filters.size();
  return hal::CanStatus::kOk;
}

hal::CanBusState UartCanBridge::state() const { return state_; }

hal::CanCounters UartCanBridge::counters() const {
  hal::CanCounters c;
  c.tx_frames = tx_frames_.load(std::memory_order_relaxed);
  c.rx_frames = rx_frames_.load(std::memory_order_relaxed);
  c.tx_errors = tx_errors_.load(std::memory_order_relaxed);
  std::lock_guard<std::mutex> lock(shared_mutex_);
  // Framing faults are the transport's receive errors.
  c.rx_errors = rx_errors_.load(std::memory_order_relaxed) + stats_.parser.header_errors +
                stats_.parser.checksum_errors;
  return c;
}

UartBridgeCounters UartCanBridge::bridge_counters() const {
  std::lock_guard<std::mutex> lock(shared_mutex_);
  return stats_;
}

}  // namespace limo
