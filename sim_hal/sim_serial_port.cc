#include "sim_hal/sim_serial_port.h"

#include <algorithm>
#include <chrono>
#include <cstring>

#include "core/check.h"

namespace sim {

using hal::SerialResult;
using hal::SerialStatus;

namespace {

[[nodiscard]] bool SupportedBaud(uint32_t baud) { return baud == 230400 || baud == 460800; }

}  // namespace

// ---------------------------------------------------------------------------------------
// SimSerialPort

SerialStatus SimSerialPort::Open(std::string_view device, uint32_t baud) {
  std::lock_guard lock(link_->mutex_);
  if (device.empty() || device.size() > kMaxPathLength || !SupportedBaud(baud)) {
    return SerialStatus::kInvalidArgument;
  }
  if (!link_->connected_) {
    return SerialStatus::kNoDevice;
  }
  std::memcpy(path_.data(), device.data(), device.size());
  path_[device.size()] = '\0';
  path_length_ = device.size();
  baud_ = baud;
  open_ = true;
  disconnected_ = false;
  ever_opened_ = true;
  return SerialStatus::kOk;
}

SerialStatus SimSerialPort::Reopen() {
  std::lock_guard lock(link_->mutex_);
  if (!ever_opened_) {
    return SerialStatus::kNotOpen;
  }
  if (!link_->connected_) {
    return SerialStatus::kNoDevice;
  }
  if (disconnected_) {
    ++counters_.reopens;
  }
  SimSerialLink::ClearPipe(link_->PipeTo(side_));
  open_ = true;
  disconnected_ = false;
  return SerialStatus::kOk;
}

void SimSerialPort::Close() {
  std::lock_guard lock(link_->mutex_);
  open_ = false;
  SimSerialLink::Pipe& in = link_->PipeTo(side_);
  SimSerialLink::ClearPipe(in);
  in.readable.notify_all();
}

bool SimSerialPort::IsOpen() const {
  std::lock_guard lock(link_->mutex_);
  return open_;
}

bool SimSerialPort::Disconnected() const {
  std::lock_guard lock(link_->mutex_);
  return disconnected_;
}

uint32_t SimSerialPort::baud() const {
  std::lock_guard lock(link_->mutex_);
  return baud_;
}

std::string_view SimSerialPort::path() const {
  std::lock_guard lock(link_->mutex_);
  return {path_.data(), path_length_};
}

hal::SerialCounters SimSerialPort::counters() const {
  std::lock_guard lock(link_->mutex_);
  return counters_;
}

void SimSerialPort::FlushInput() {
  std::lock_guard lock(link_->mutex_);
  SimSerialLink::ClearPipe(link_->PipeTo(side_));
}

SerialResult SimSerialPort::Read(std::span<uint8_t> buffer, int64_t timeout_ns) {
  std::unique_lock lock(link_->mutex_);
  SimSerialLink::Pipe& in = link_->PipeTo(side_);
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::nanoseconds(std::max<int64_t>(timeout_ns, 0));
  for (;;) {
    if (!open_) {
      return {SerialStatus::kNotOpen, 0};
    }
    if (disconnected_) {
      return {SerialStatus::kDisconnected, 0};
    }
    if (in.size > 0 || buffer.empty()) {
      break;
    }
    if (timeout_ns <= 0 || in.readable.wait_until(lock, deadline) == std::cv_status::timeout) {
      // One last look: the wait may have timed out just as bytes came.
      if (in.size > 0 && open_ && !disconnected_) {
        break;
      }
      if (!open_ || disconnected_) {
        continue;
      }
      ++counters_.read_timeouts;
      return {SerialStatus::kTimeout, 0};
    }
  }
  // Pop the boundaries already reached; the next one limits this read.
  while (in.boundary_count > 0 && in.boundaries[in.boundary_head] <= in.read_position) {
    in.boundary_head = (in.boundary_head + 1) % in.boundaries.size();
    --in.boundary_count;
  }
  std::size_t n = std::min(buffer.size(), in.size);
  if (in.boundary_count > 0) {
    n = std::min<std::size_t>(n, in.boundaries[in.boundary_head] - in.read_position);
  }
  for (std::size_t i = 0; i < n; ++i) {
    buffer[i] = in.bytes[in.head];
    in.head = (in.head + 1) % in.bytes.size();
  }
  in.size -= n;
  in.read_position += n;
  counters_.bytes_read += n;
  return {SerialStatus::kOk, n};
}

SerialResult SimSerialPort::Write(std::span<const uint8_t> data) {
  std::lock_guard lock(link_->mutex_);
  if (!open_) {
    return {SerialStatus::kNotOpen, 0};
  }
  if (disconnected_) {
    return {SerialStatus::kDisconnected, 0};
  }
  SimSerialLink::Pipe& out = link_->PipeFrom(side_);
  const SimSerialPort& receiver = link_->Endpoint(side_ == 0 ? 1 : 0);
  const bool receiver_ready = receiver.open_ && !receiver.disconnected_;
  const std::size_t split_at = out.split_next_at;
  out.split_next_at = 0;
  const std::size_t capacity = out.bytes.size();
  // Stream position of the next byte stored in the ring.
  uint64_t store_position = out.read_position + out.size;
  bool cut = false;
  for (std::size_t i = 0; i < data.size(); ++i) {
    const uint64_t position = out.written++;
    uint8_t byte = data[i];
    if ((out.split_every > 0 && i % out.split_every == 0) || (split_at > 0 && i == split_at) ||
        (out.split_probability > 0.0 && link_->Chance(out.split_probability))) {
      cut = true;
    }
    if (out.drop_next > 0) {
      --out.drop_next;
      ++out.faults.dropped_bytes;
      continue;
    }
    if (out.drop_probability > 0.0 && link_->Chance(out.drop_probability)) {
      ++out.faults.dropped_bytes;
      continue;
    }
    for (std::size_t c = 0; c < out.corruption_count; ++c) {
      if (out.corruptions[c].position == position) {
        byte ^= out.corruptions[c].mask;
        ++out.faults.corrupted_bytes;
        out.corruptions[c] = out.corruptions[out.corruption_count - 1];
        --out.corruption_count;
        break;
      }
    }
    if (out.corrupt_probability > 0.0 && link_->Chance(out.corrupt_probability)) {
      std::uniform_int_distribution<int> mask(1, 255);
      byte ^= static_cast<uint8_t>(mask(link_->rng_));
      ++out.faults.corrupted_bytes;
    }
    if (!receiver_ready) {
      ++out.faults.discarded_closed;
      continue;
    }
    if (out.size == capacity) {
      ++out.faults.overflow_bytes;
      continue;
    }
    if (cut) {
      // A boundary before the first unread byte splits nothing.
      if (out.size > 0) {
        link_->PushBoundary(out, store_position);
      }
      cut = false;
    }
    out.bytes[(out.head + out.size) % capacity] = byte;
    ++out.size;
    ++store_position;
  }
  // Corruptions whose byte was dropped or discarded stay pending at a position already
  // passed; forget them so they do not fill the table.
  for (std::size_t c = 0; c < out.corruption_count;) {
    if (out.corruptions[c].position < out.written) {
      out.corruptions[c] = out.corruptions[--out.corruption_count];
    } else {
      ++c;
    }
  }
  counters_.bytes_written += data.size();
  out.readable.notify_all();
  return {SerialStatus::kOk, data.size()};
}

// ---------------------------------------------------------------------------------------
// SimSerialLink

SimSerialLink::SimSerialLink(const Options& options) : rng_(options.seed) {
  LIMO_CHECK(options.capacity > 0);
  for (Pipe& pipe : pipes_) {
    pipe.bytes.resize(options.capacity);
    pipe.boundaries.resize(options.capacity + 1);
  }
  device_.open_ = true;
  device_.ever_opened_ = true;
  device_.baud_ = 230400;
  constexpr std::string_view kDevicePath = "sim-device";
  std::memcpy(device_.path_.data(), kDevicePath.data(), kDevicePath.size());
  device_.path_length_ = kDevicePath.size();
}

bool SimSerialLink::Chance(double probability) {
  return std::uniform_real_distribution<double>(0.0, 1.0)(rng_) < probability;
}

void SimSerialLink::ClearPipe(Pipe& pipe) {
  pipe.read_position += pipe.size;
  pipe.head = 0;
  pipe.size = 0;
  pipe.boundary_head = 0;
  pipe.boundary_count = 0;
}

void SimSerialLink::PushBoundary(Pipe& pipe, uint64_t position) {
  LIMO_CHECK(pipe.boundary_count < pipe.boundaries.size());
  pipe.boundaries[(pipe.boundary_head + pipe.boundary_count) % pipe.boundaries.size()] = position;
  ++pipe.boundary_count;
  ++pipe.faults.split_boundaries;
}

void SimSerialLink::SplitEvery(Direction direction, std::size_t chunk_bytes) {
  std::lock_guard lock(mutex_);
  PipeOf(direction).split_every = chunk_bytes;
}

void SimSerialLink::SplitNextWriteAt(Direction direction, std::size_t offset) {
  std::lock_guard lock(mutex_);
  PipeOf(direction).split_next_at = offset;
}

void SimSerialLink::SplitRandomly(Direction direction, double probability) {
  std::lock_guard lock(mutex_);
  PipeOf(direction).split_probability = probability;
}

void SimSerialLink::DropNext(Direction direction, uint64_t count) {
  std::lock_guard lock(mutex_);
  PipeOf(direction).drop_next = count;
}

void SimSerialLink::SetDropProbability(Direction direction, double probability) {
  std::lock_guard lock(mutex_);
  PipeOf(direction).drop_probability = probability;
}

bool SimSerialLink::CorruptAt(Direction direction, uint64_t offset, uint8_t mask) {
  LIMO_CHECK(mask != 0);
  std::lock_guard lock(mutex_);
  Pipe& pipe = PipeOf(direction);
  if (pipe.corruption_count == kMaxPendingCorruptions) {
    return false;
  }
  pipe.corruptions[pipe.corruption_count++] = {pipe.written + offset, mask};
  return true;
}

void SimSerialLink::SetCorruptProbability(Direction direction, double probability) {
  std::lock_guard lock(mutex_);
  PipeOf(direction).corrupt_probability = probability;
}

void SimSerialLink::ClearFaults(Direction direction) {
  std::lock_guard lock(mutex_);
  Pipe& pipe = PipeOf(direction);
  pipe.split_every = 0;
  pipe.split_next_at = 0;
  pipe.split_probability = 0.0;
  pipe.drop_next = 0;
  pipe.drop_probability = 0.0;
  pipe.corruption_count = 0;
  pipe.corrupt_probability = 0.0;
}

void SimSerialLink::Disconnect() {
  std::lock_guard lock(mutex_);
  if (!connected_) {
    return;
  }
  connected_ = false;
  for (SimSerialPort* port : {&host_, &device_}) {
    if (port->open_ && !port->disconnected_) {
      port->disconnected_ = true;
      ++port->counters_.disconnects;
    }
  }
  for (Pipe& pipe : pipes_) {
    ClearPipe(pipe);
    pipe.readable.notify_all();
  }
}

void SimSerialLink::Reconnect() {
  std::lock_guard lock(mutex_);
  connected_ = true;
  // The device is powered again at once; the host needs a Reopen().
  if (device_.disconnected_) {
    device_.disconnected_ = false;
    ++device_.counters_.reopens;
  }
}

bool SimSerialLink::connected() const {
  std::lock_guard lock(mutex_);
  return connected_;
}

std::size_t SimSerialLink::queued(Direction direction) const {
  std::lock_guard lock(mutex_);
  return pipes_[direction == Direction::kHostToDevice ? 0 : 1].size;
}

SimSerialFaultCounters SimSerialLink::fault_counters(Direction direction) const {
  std::lock_guard lock(mutex_);
  return pipes_[direction == Direction::kHostToDevice ? 0 : 1].faults;
}

}  // namespace sim
