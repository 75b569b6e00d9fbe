#ifndef LIMO_DRIVERS_LIMO_BASE_CAN_UART_CAN_BRIDGE_H_
#define LIMO_DRIVERS_LIMO_BASE_CAN_UART_CAN_BRIDGE_H_

// limo::UartCanBridge: a hal::CanBus carried by the LIMO's UART (460800 8N1, 14-byte frames
// of uart_frame.h). Send() wraps a standard data frame (DLC <= 8, padded to 8); Receive()
// reads bytes from the port, resynchronises after bad headers or checksums (counted), and
// hands out one frame at a time, stamped with the clock's time when its last byte was read.
//
// Ownership: borrows the port and the clock, which must outlive the bridge. The caller
// opens the port; after a disconnect Receive() and Send() report kDown and Receive() tries
// Reopen() (at most every options.reopen_period_ns).
// Threads: Send() and Receive() may run concurrently on two threads (one each); counters()
// and state() from any thread. Allocates: never.

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <span>

#include "drivers/limo_base_can/uart_frame.h"
#include "hal/can_bus.h"
#include "hal/clock.h"
#include "hal/serial_port.h"

namespace limo {

struct UartCanBridgeOptions {
  // The count byte of sent frames: 0 as the vendor driver does, or a rolling counter.
  bool rolling_count = false;
  int64_t reopen_period_ns = 500'000'000;
};

struct UartBridgeCounters {
  UartParserCounters parser;
  uint64_t filtered_frames = 0;  // valid frames that no receive filter passed
  uint64_t reopen_attempts = 0;
};

class UartCanBridge final : public hal::CanBus {
 public:
  UartCanBridge(hal::SerialPort& port, hal::Clock& clock, UartCanBridgeOptions options = {});

  [[nodiscard]] hal::CanStatus Send(const hal::CanFrame& frame) override;
  [[nodiscard]] hal::CanStatus Receive(hal::CanFrame* frame, int64_t timeout_ns) override;
  [[nodiscard]] hal::CanStatus SetFilters(std::span<const hal::CanFilter> filters) override;

  [[nodiscard]] hal::CanBusState state() const override;
  [[nodiscard]] hal::CanCounters counters() const override;
  [[nodiscard]] UartBridgeCounters bridge_counters() const;

 private:
  // Takes the next frame out of the bytes already read; true when one was found.
  bool TakeBuffered(hal::CanFrame* frame);
  bool Passes(const hal::CanFrame& frame) const;
  bool TryReopen();

  hal::SerialPort& port_;
  hal::Clock& clock_;
  const UartCanBridgeOptions options_;

  // Receive side: the reader thread only.
  UartFrameParser parser_;
  std::array<uint8_t, 256> rx_buffer_{};
  std::size_t rx_pos_ = 0;
  std::size_t rx_len_ = 0;
  int64_t rx_time_ns_ = 0;
  int64_t last_reopen_ns_ = 0;
  bool reopen_tried_ = false;

  // Filters and the counter snapshot, shared with other threads (never held across I/O).
  mutable std::mutex shared_mutex_;
  std::array<hal::CanFilter, hal::kMaxCanFilters> filters_{};
  std::size_t filter_count_ = 0;
  UartBridgeCounters stats_;

  // Send side.
  std::mutex tx_mutex_;
  uint8_t tx_count_ = 0;

  std::atomic<hal::CanBusState> state_{hal::CanBusState::kActive};
  std::atomic<uint64_t> tx_frames_{0};
  std::atomic<uint64_t> rx_frames_{0};
  std::atomic<uint64_t> tx_errors_{0};
  std::atomic<uint64_t> rx_errors_{0};
};

}  // namespace limo

#endif  // LIMO_DRIVERS_LIMO_BASE_CAN_UART_CAN_BRIDGE_H_
