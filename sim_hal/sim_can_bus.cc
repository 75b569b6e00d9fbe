#include "sim_hal/sim_can_bus.h"

#include <algorithm>
#include <chrono>

#include "core/check.h"

namespace sim {

using hal::CanBusState;
using hal::CanFrame;
using hal::CanStatus;

SimCanEndpoint::SimCanEndpoint(SimCanBus* bus, std::size_t capacity)
    : bus_(bus), queue_(capacity) {}

bool SimCanEndpoint::AcceptsLocked(const CanFrame& frame) const {
  if (state_ == CanBusState::kDown || state_ == CanBusState::kBusOff) {
    return false;
  }
  if (filter_count_ == 0) {
    return true;
  }
  for (std::size_t i = 0; i < filter_count_; ++i) {
    if (hal::Matches(filters_[i], frame)) {
      return true;
    }
  }
  return false;
}

void SimCanEndpoint::EnqueueLocked(const CanFrame& frame) {
  if (size_ == queue_.size()) {
    ++counters_.rx_dropped;
    return;
  }
  queue_[(head_ + size_) % queue_.size()] = frame;
  ++size_;
  readable_.notify_all();
}

CanStatus SimCanEndpoint::Send(const CanFrame& frame) {
  std::lock_guard lock(bus_->mutex_);
  CanStatus status = CanStatus::kOk;
  if (!hal::IsValid(frame) || frame.error) {
    status = CanStatus::kInvalidFrame;
  } else if (state_ == CanBusState::kDown) {
    status = CanStatus::kDown;
  } else if (state_ == CanBusState::kBusOff) {
    status = CanStatus::kBusOff;
  } else if (tx_full_) {
    status = CanStatus::kTxBufferFull;
  }
  if (status != CanStatus::kOk) {
    ++counters_.tx_errors;
    return status;
  }
  CanFrame stamped = frame;
  stamped.timestamp_ns = bus_->clock_.NowNs();
  for (const auto& other : bus_->endpoints_) {
    if (other.get() != this && other->AcceptsLocked(stamped)) {
      other->EnqueueLocked(stamped);
    }
  }
  ++counters_.tx_frames;
  ++bus_->frames_on_bus_;
  return CanStatus::kOk;
}

CanStatus SimCanEndpoint::Receive(CanFrame* frame, int64_t timeout_ns) {
  LIMO_CHECK(frame != nullptr);
  std::unique_lock lock(bus_->mutex_);
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::nanoseconds(std::max<int64_t>(timeout_ns, 0));
  for (;;) {
    if (state_ == CanBusState::kDown) {
      return CanStatus::kDown;
    }
    if (size_ > 0) {
      break;
    }
    if (timeout_ns <= 0 || readable_.wait_until(lock, deadline) == std::cv_status::timeout) {
      if (size_ > 0 && state_ != CanBusState::kDown) {
        break;
      }
      if (state_ == CanBusState::kDown) {
        return CanStatus::kDown;
      }
      return CanStatus::kTimeout;
    }
  }
  *frame = queue_[head_];
  head_ = (head_ + 1) % queue_.size();
  --size_;
  if (frame->error) {
    ++counters_.error_frames;
  } else {
    ++counters_.rx_frames;
  }
  return CanStatus::kOk;
}

CanStatus SimCanEndpoint::SetFilters(std::span<const hal::CanFilter> filters) {
  if (filters.size() > hal::kMaxCanFilters) {
    return CanStatus::kInvalidArgument;
  }
  for (const hal::CanFilter& f : filters) {
    const uint32_t limit = f.extended ? hal::kCanExtendedIdMask : hal::kCanStandardIdMask;
    if ((f.id & ~limit) != 0) {
      return CanStatus::kInvalidArgument;
    }
  }
  std::lock_guard lock(bus_->mutex_);
  std::copy(filters.begin(), filters.end(), filters_.begin());
  filter_count_ = filters.size();
  return CanStatus::kOk;
}

CanBusState SimCanEndpoint::state() const {
  std::lock_guard lock(bus_->mutex_);
  return state_;
}

hal::CanCounters SimCanEndpoint::counters() const {
  std::lock_guard lock(bus_->mutex_);
  return counters_;
}

std::size_t SimCanEndpoint::queued() const {
  std::lock_guard lock(bus_->mutex_);
  return size_;
}

void SimCanEndpoint::InjectErrorFrame(uint32_t error_class, std::span<const uint8_t> data) {
  LIMO_CHECK(data.size() <= 8);
  std::lock_guard lock(bus_->mutex_);
  if (state_ == CanBusState::kDown) {
    return;
  }
  CanFrame frame;
  frame.id = error_class;
  frame.error = true;
  frame.dlc = 8;
  std::copy(data.begin(), data.end(), frame.data.begin());
  frame.timestamp_ns = bus_->clock_.NowNs();
  EnqueueLocked(frame);
}

void SimCanEndpoint::EnterErrorPassive() {
  const std::array<uint8_t, 8> data{0, kCanControllerRxPassive | kCanControllerTxPassive};
  {
    std::lock_guard lock(bus_->mutex_);
    if (state_ != CanBusState::kActive) {
      return;
    }
    state_ = CanBusState::kErrorPassive;
  }
  InjectErrorFrame(kCanErrorController, data);
}

void SimCanEndpoint::EnterBusOff() {
  {
    std::lock_guard lock(bus_->mutex_);
    if (state_ == CanBusState::kDown || state_ == CanBusState::kBusOff) {
      return;
    }
    // The error frame is reported before the controller stops receiving.
    CanFrame frame;
    frame.id = kCanErrorBusOff;
    frame.error = true;
    frame.dlc = 8;
    frame.timestamp_ns = bus_->clock_.NowNs();
    EnqueueLocked(frame);
    state_ = CanBusState::kBusOff;
    ++counters_.bus_off_events;
  }
}

void SimCanEndpoint::Recover() {
  {
    std::lock_guard lock(bus_->mutex_);
    if (state_ != CanBusState::kBusOff && state_ != CanBusState::kErrorPassive) {
      return;
    }
    state_ = CanBusState::kActive;
  }
  InjectErrorFrame(kCanErrorRestarted);
}

void SimCanEndpoint::SetDown() {
  std::lock_guard lock(bus_->mutex_);
  state_ = CanBusState::kDown;
  head_ = 0;
  size_ = 0;
  readable_.notify_all();
}

void SimCanEndpoint::SetUp() {
  std::lock_guard lock(bus_->mutex_);
  if (state_ == CanBusState::kDown) {
    state_ = CanBusState::kActive;
  }
}

void SimCanEndpoint::SetTxBufferFull(bool full) {
  std::lock_guard lock(bus_->mutex_);
  tx_full_ = full;
}

SimCanBus::SimCanBus(const hal::Clock& clock, const Options& options)
    : clock_(clock), options_(options) {
  LIMO_CHECK(options.rx_queue_capacity > 0);
  endpoints_.reserve(options.max_endpoints);
}

SimCanEndpoint& SimCanBus::AddEndpoint() {
  std::lock_guard lock(mutex_);
  LIMO_CHECK(endpoints_.size() < options_.max_endpoints);
  endpoints_.push_back(
      std::unique_ptr<SimCanEndpoint>(new SimCanEndpoint(this, options_.rx_queue_capacity)));
  return *endpoints_.back();
}

std::size_t SimCanBus::endpoint_count() const {
  std::lock_guard lock(mutex_);
  return endpoints_.size();
}

uint64_t SimCanBus::frames_on_bus() const {
  std::lock_guard lock(mutex_);
  return frames_on_bus_;
}

}  // namespace sim
