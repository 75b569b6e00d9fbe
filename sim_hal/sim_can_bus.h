#ifndef LIMO_SIM_HAL_SIM_CAN_BUS_H_
#define LIMO_SIM_HAL_SIM_CAN_BUS_H_

// sim::SimCanBus: an in-memory CAN bus connecting several endpoints (nodes). A frame sent
// by one endpoint is delivered to every other endpoint that is up, not bus-off and whose
// filters pass it, stamped with the bus clock's NowNs(). Each endpoint is a hal::CanBus.
//
// Per-endpoint receive queues have a fixed capacity. Overflow policy: the newest frame is
// dropped and counted in that endpoint's CanCounters::rx_dropped.
// Injection per endpoint (as its controller would report): error frames (delivered to that
// endpoint with frame.error = true and the error class in the id, past the filters, like
// SocketCAN's error filter), error-passive, bus-off (Send gives kBusOff, nothing is
// received) and recovery, interface down and up (Send and Receive give kDown), and a full
// transmit queue (Send gives kTxBufferFull).
//
// The error classes are those of Linux <linux/can/error.h>, so a driver sees the same ids
// from SocketCAN and from the simulation.
//
// Units: timestamps and timeouts in nanoseconds; timestamps come from the bus clock,
// Receive() timeouts are real time (timeout 0 polls).
// Threads: every member is thread-safe (one mutex per bus, a condition variable per
// endpoint). AddEndpoint() belongs to the set-up phase.
// Ownership: the bus owns its endpoints and must outlive their users; the clock must outlive
// the bus.
// Allocates: constructor and AddEndpoint() only.

#include <array>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <span>
#include <vector>

#include "hal/can_bus.h"
#include "hal/clock.h"

namespace sim {

// Error classes in the id of an error frame (values of Linux's CAN_ERR_*).
inline constexpr uint32_t kCanErrorTxTimeout = 0x001;
inline constexpr uint32_t kCanErrorLostArbitration = 0x002;
inline constexpr uint32_t kCanErrorController = 0x004;  // data[1]: the controller status
inline constexpr uint32_t kCanErrorProtocol = 0x008;
inline constexpr uint32_t kCanErrorTransceiver = 0x010;
inline constexpr uint32_t kCanErrorNoAck = 0x020;
inline constexpr uint32_t kCanErrorBusOff = 0x040;
inline constexpr uint32_t kCanErrorBusError = 0x080;
inline constexpr uint32_t kCanErrorRestarted = 0x100;
// Controller status bits in data[1] of a kCanErrorController frame.
inline constexpr uint8_t kCanControllerRxPassive = 0x10;
inline constexpr uint8_t kCanControllerTxPassive = 0x20;
inline constexpr uint8_t kCanControllerActive = 0x40;

class SimCanBus;

// One node on a SimCanBus.
class SimCanEndpoint final : public hal::CanBus {
 public:
  SimCanEndpoint(const SimCanEndpoint&) = delete;
  SimCanEndpoint& operator=(const SimCanEndpoint&) = delete;

  [[nodiscard]] hal::CanStatus Send(const hal::CanFrame& frame) override;
  [[nodiscard]] hal::CanStatus Receive(hal::CanFrame* frame, int64_t timeout_ns) override;
  // kInvalidArgument (filters unchanged) for more than hal::kMaxCanFilters filters or an id
  // wider than its format.
  [[nodiscard]] hal::CanStatus SetFilters(std::span<const hal::CanFilter> filters) override;
  [[nodiscard]] hal::CanBusState state() const override;
  [[nodiscard]] hal::CanCounters counters() const override;

  // Fault injection, as this endpoint's controller would report it.
  // Queues an error frame of `error_class` (a kCanError* bit set) with `data` (8 bytes).
  void InjectErrorFrame(uint32_t error_class, std::span<const uint8_t> data = {});
  // Error-passive (an error frame kCanErrorController with both passive bits arrives).
  void EnterErrorPassive();
  // Bus-off (a kCanErrorBusOff error frame arrives; bus_off_events counts it).
  void EnterBusOff();
  // Back to error-active after error-passive or bus-off (a kCanErrorRestarted frame).
  void Recover();
  // Interface down: queued frames are lost, Send and Receive give kDown. Up: kActive.
  void SetDown();
  void SetUp();
  // While set, Send gives kTxBufferFull.
  void SetTxBufferFull(bool full);

  // Frames waiting in the receive queue.
  [[nodiscard]] std::size_t queued() const;

 private:
  friend class SimCanBus;
  SimCanEndpoint(SimCanBus* bus, std::size_t capacity);

  // With bus_->mutex_ held: queue a frame (drop the newest when full).
  void EnqueueLocked(const hal::CanFrame& frame);
  [[nodiscard]] bool AcceptsLocked(const hal::CanFrame& frame) const;

  SimCanBus* const bus_;
  // Guarded by bus_->mutex_.
  std::vector<hal::CanFrame> queue_;  // ring, sized in the constructor
  std::size_t head_ = 0;
  std::size_t size_ = 0;
  std::array<hal::CanFilter, hal::kMaxCanFilters> filters_{};
  std::size_t filter_count_ = 0;
  hal::CanBusState state_ = hal::CanBusState::kActive;
  bool tx_full_ = false;
  hal::CanCounters counters_;
  std::condition_variable readable_;
};

class SimCanBus {
 public:
  struct Options {
    std::size_t max_endpoints = 8;       // AddEndpoint() beyond this is a programmer error
    std::size_t rx_queue_capacity = 64;  // frames per endpoint; must be > 0
  };

  explicit SimCanBus(const hal::Clock& clock) : SimCanBus(clock, Options{}) {}
  SimCanBus(const hal::Clock& clock, const Options& options);
  SimCanBus(const SimCanBus&) = delete;
  SimCanBus& operator=(const SimCanBus&) = delete;

  // A new node on the bus; the reference stays valid as long as the bus.
  [[nodiscard]] SimCanEndpoint& AddEndpoint();
  [[nodiscard]] std::size_t endpoint_count() const;
  // Frames carried by the bus (sent successfully by any endpoint).
  [[nodiscard]] uint64_t frames_on_bus() const;

 private:
  friend class SimCanEndpoint;

  const hal::Clock& clock_;
  const Options options_;
  mutable std::mutex mutex_;
  std::vector<std::unique_ptr<SimCanEndpoint>> endpoints_;  // reserved in the constructor
  uint64_t frames_on_bus_ = 0;
};

}  // namespace sim

#endif  // LIMO_SIM_HAL_SIM_CAN_BUS_H_
