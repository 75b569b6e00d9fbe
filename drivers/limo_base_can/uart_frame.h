#ifndef LIMO_DRIVERS_LIMO_BASE_CAN_UART_FRAME_H_
#define LIMO_DRIVERS_LIMO_BASE_CAN_UART_FRAME_H_

// The LIMO UART bridge framing (docs/reference/limo_can_protocol.md §1.3): every frame is
// 14 bytes, `55 0E IDhi IDlo D0..D7 CNT CKS`, CKS = (D0 + ... + D7) mod 256.
//
// EncodeUartFrame() wraps one CAN payload. UartFrameParser is a pure parser fed bytes (one
// at a time or a span at a time): it hunts for the 0x55 0x0E header, checks that the id
// fits 11 bits and the checksum, and after any rejection rescans from the byte after the
// false header, so a header pattern inside a payload cannot make it lose the next genuine
// frame. The count byte is reported but never affects acceptance.
//
// Threads: one thread per parser. Allocates: never (a 14-byte window).

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>

namespace limo {

inline constexpr std::size_t kUartFrameSize = 14;
inline constexpr uint8_t kUartHeader = 0x55;
inline constexpr uint8_t kUartLength = 0x0E;

struct UartFrame {
  uint16_t id = 0;  // 11-bit CAN id
  std::array<uint8_t, 8> data{};
  uint8_t count = 0;  // the UART-level counter byte (ignored by the base and by us)
};

// Sum of the 8 data bytes mod 256.
[[nodiscard]] uint8_t UartChecksum(std::span<const uint8_t, 8> data);
[[nodiscard]] std::array<uint8_t, kUartFrameSize> EncodeUartFrame(const UartFrame& frame);

struct UartParserCounters {
  uint64_t frames = 0;           // accepted frames
  uint64_t discarded_bytes = 0;  // bytes dropped while hunting for a header
  uint64_t header_errors = 0;    // 0x55 followed by a wrong length byte, or an id over 0x7FF
  uint64_t checksum_errors = 0;  // complete candidates whose checksum did not match
  uint64_t resyncs = 0;          // frames accepted right after discarded bytes or an error
};

class UartFrameParser {
 public:
  // Feeds one byte; returns a frame when this byte completes a valid one.
  [[nodiscard]] std::optional<UartFrame> Push(uint8_t byte);

  // Feeds a span; calls on_frame(const UartFrame&) for each frame completed, in order.
  template <typename F>
  void Feed(std::span<const uint8_t> bytes, F&& on_frame) {
    for (uint8_t b : bytes) {
      if (auto f = Push(b)) on_frame(*f);
    }
  }

  // Forgets a partial frame (after a reconnect, for instance).
  void Reset() { size_ = 0; }
  [[nodiscard]] std::size_t pending_bytes() const { return size_; }
  [[nodiscard]] const UartParserCounters& counters() const { return counters_; }

 private:
  void DropFirst();

  std::array<uint8_t, kUartFrameSize> window_{};
  std::size_t size_ = 0;
  bool lost_sync_ = false;
  UartParserCounters counters_;
};

}  // namespace limo

#endif  // LIMO_DRIVERS_LIMO_BASE_CAN_UART_FRAME_H_
