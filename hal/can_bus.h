#ifndef LIMO_HAL_CAN_BUS_H_
#define LIMO_HAL_CAN_BUS_H_

// hal::CanBus: classic CAN 2.0 frames to and from one bus. Implementations:
// hal::SocketCanBus (Linux), limo::UartCanBridge (the LIMO's UART bridge, in
// drivers/limo_base_can/), sim::SimCanBus endpoints.
//
// Units: timeouts and timestamps in nanoseconds of the monotonic clock.
// Threads: Send() and Receive() may be called from two different threads.
// Allocates: never.

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace hal {

inline constexpr uint32_t kCanStandardIdMask = 0x7FF;
inline constexpr uint32_t kCanExtendedIdMask = 0x1FFFFFFF;

struct CanFrame {
  uint32_t id = 0;        // 11-bit (standard) or 29-bit (extended) identifier
  uint8_t dlc = 0;        // 0..8 data bytes
  bool extended = false;  // 29-bit identifier
  bool rtr = false;       // remote transmission request
  bool error = false;     // an error frame reported by the controller (id holds the class)
  std::array<uint8_t, 8> data{};
  int64_t timestamp_ns = 0;  // receive time, monotonic; 0 on frames to be sent
};

enum class CanBusState : uint8_t {
  kActive,        // error-active: normal operation
  kErrorPassive,  // error counters above 127
  kBusOff,        // the controller left the bus
  kDown,          // the interface is down or gone
};

[[nodiscard]] constexpr std::string_view ToString(CanBusState s) {
  switch (s) {
    case CanBusState::kActive:
      return "active";
    case CanBusState::kErrorPassive:
      return "error-passive";
    case CanBusState::kBusOff:
      return "bus-off";
    case CanBusState::kDown:
      return "down";
  }
  return "unknown";
}

enum class CanStatus : uint8_t {
  kOk,
  kTimeout,          // nothing arrived within the timeout
  kTxBufferFull,     // the transmit queue is full; the frame was not sent
  kBusOff,           // not sent: the controller is bus-off
  kDown,             // the interface is down or gone
  kInvalidFrame,     // DLC over 8, an id wider than its format
  kInvalidArgument,  // bad interface name, too many filters
  kNotOpen,
  kIoError,
};

[[nodiscard]] constexpr std::string_view ToString(CanStatus s) {
  switch (s) {
    case CanStatus::kOk:
      return "ok";
    case CanStatus::kTimeout:
      return "timeout";
    case CanStatus::kTxBufferFull:
      return "transmit buffer full";
    case CanStatus::kBusOff:
      return "bus-off";
    case CanStatus::kDown:
      return "interface down";
    case CanStatus::kInvalidFrame:
      return "invalid frame";
    case CanStatus::kInvalidArgument:
      return "invalid argument";
    case CanStatus::kNotOpen:
      return "not open";
    case CanStatus::kIoError:
      return "I/O error";
  }
  return "unknown";
}

// A frame passes a filter when (frame.id & mask) == (id & mask) and the formats match.
struct CanFilter {
  uint32_t id = 0;
  uint32_t mask = kCanStandardIdMask;
  bool extended = false;
};
inline constexpr std::size_t kMaxCanFilters = 32;

struct CanCounters {
  uint64_t tx_frames = 0;
  uint64_t rx_frames = 0;
  uint64_t tx_errors = 0;     // sends that failed
  uint64_t rx_errors = 0;     // receive failures of the operating system or transport
  uint64_t error_frames = 0;  // error frames received from the controller
  uint64_t rx_dropped = 0;    // frames lost before we read them (kernel or queue overflow)
  uint64_t bus_off_events = 0;
};

class CanBus {
 public:
  virtual ~CanBus() = default;

  [[nodiscard]] virtual CanStatus Send(const CanFrame& frame) = 0;
  // Waits up to `timeout_ns` for one frame. Error frames are returned too (with
  // frame.error set) after they have updated state(); drivers skip them.
  [[nodiscard]] virtual CanStatus Receive(CanFrame* frame, int64_t timeout_ns) = 0;
  // Replaces the receive filters; an empty span receives every frame.
  [[nodiscard]] virtual CanStatus SetFilters(std::span<const CanFilter> filters) = 0;

  [[nodiscard]] virtual CanBusState state() const = 0;
  [[nodiscard]] virtual CanCounters counters() const = 0;
};

// True when `frame` passes `filter` (the rule every implementation applies).
[[nodiscard]] constexpr bool Matches(const CanFilter& filter, const CanFrame& frame) {
  return filter.extended == frame.extended && (frame.id & filter.mask) == (filter.id & filter.mask);
}

// True when the frame's id fits its format and its DLC is at most 8.
[[nodiscard]] constexpr bool IsValid(const CanFrame& frame) {
  const uint32_t limit = frame.extended ? kCanExtendedIdMask : kCanStandardIdMask;
  return frame.dlc <= 8 && (frame.id & ~limit) == 0;
}

}  // namespace hal

#endif  // LIMO_HAL_CAN_BUS_H_
