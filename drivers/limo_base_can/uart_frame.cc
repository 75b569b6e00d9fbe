#include "drivers/limo_base_can/uart_frame.h"

#include <algorithm>

namespace limo {

uint8_t UartChecksum(std::span<const uint8_t, 8> data) {
  unsigned sum = 0;
  for (uint8_t b : data) sum += b;
  return static_cast<uint8_t>(sum & 0xFF);
}

std::array<uint8_t, kUartFrameSize> EncodeUartFrame(const UartFrame& frame) {
  std::array<uint8_t, kUartFrameSize> out{};
  out[0] = kUartHeader;
  out[1] = kUartLength;
  out[2] = static_cast<uint8_t>((frame.id >> 8) & 0xFF);
  out[3] = static_cast<uint8_t>(frame.id & 0xFF);
  std::copy(frame.data.begin(), frame.data.end(), out.begin() + 4);
  out[12] = frame.count;
  out[13] = UartChecksum(std::span<const uint8_t, 8>(frame.data));
  return out;
}

void UartFrameParser::DropFirst() {
  std::copy(window_.begin() + 1, window_.begin() + static_cast<std::ptrdiff_t>(size_),
            window_.begin());
  --size_;
  lost_sync_ = true;
}

std::optional<UartFrame> UartFrameParser::Push(uint8_t byte) {
  window_[size_++] = byte;
  // Re-examines the window from its start until it is a valid prefix of a frame (or empty).
  // After a rejection the remaining bytes are rescanned, so no byte is lost.
  while (size_ > 0) {
    if (window_[0] != kUartHeader) {
      ++counters_.discarded_bytes;
      DropFirst();
      continue;
    }
    if (size_ >= 2 && window_[1] != kUartLength) {
      ++counters_.header_errors;
      DropFirst();
      continue;
    }
    if (size_ >= 3 && window_[2] > 0x07) {  // ids are 11 bits
      ++counters_.header_errors;
      DropFirst();
      continue;
    }
    if (size_ < kUartFrameSize) return std::nullopt;
    const std::span<const uint8_t, 8> data(window_.data() + 4, 8);
    if (UartChecksum(data) != window_[13]) {
      ++counters_.checksum_errors;
      DropFirst();
      continue;
    }
    UartFrame f;
    f.id = static_cast<uint16_t>((window_[2] << 8) | window_[3]);
    std::copy(data.begin(), data.end(), f.data.begin());
    f.count = window_[12];
    size_ = 0;
    ++counters_.frames;
    if (lost_sync_) {
      ++counters_.resyncs;
      lost_sync_ = false;
    }
    return f;
  }
  return std::nullopt;
}

}  // namespace limo
