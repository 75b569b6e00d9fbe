#ifndef LIMO_HAL_LINUX_SOCKET_CAN_BUS_H_
#define LIMO_HAL_LINUX_SOCKET_CAN_BUS_H_

// hal::SocketCanBus: a hal::CanBus on a Linux SocketCAN interface (can0, vcan0, a USB-CAN
// adapter), through a non-blocking PF_CAN/SOCK_RAW/CAN_RAW socket bound to the interface.
//
// Receive() waits with ppoll() and reads with recvmsg(): the kernel's SO_TIMESTAMPNS
// receive time (CLOCK_REALTIME) is moved to the monotonic clock with the offset of both
// clocks read at that receive; SO_RXQ_OVFL's count of frames the kernel dropped for this
// socket becomes counters().rx_dropped. CAN_RAW_ERR_FILTER = CAN_ERR_MASK lets every error
// frame in; they update state() (see NextCanState in socket_can_codec.h) and are returned
// with frame.error set. ENETDOWN/ENXIO/ENODEV give kDown (state() kDown) until frames flow
// or a send succeeds again.
// Open() never crashes on a kernel without AF_CAN: it returns kIoError and last_errno()
// says why (EAFNOSUPPORT). A missing interface gives kDown with ENODEV.
//
// Units: timeouts and timestamps in nanoseconds of the monotonic clock.
// Threads: Send() and Receive() may run on two threads at once; Open/Close/SetFilters from
// the owning thread. Ownership: owns the socket. Allocates: never.

#include <net/if.h>

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "hal/can_bus.h"

namespace hal {

class SocketCanBus final : public CanBus {
 public:
  static constexpr std::size_t kMaxInterfaceName = IFNAMSIZ - 1;

  SocketCanBus() = default;
  ~SocketCanBus() override;
  SocketCanBus(const SocketCanBus&) = delete;
  SocketCanBus& operator=(const SocketCanBus&) = delete;

  // Opens and binds a raw socket on `interface` (for instance "can0").
  // kInvalidArgument: empty, too long or bad name; kDown: no such interface or it is down;
  // kIoError: the socket or an option failed (see last_errno()).
  [[nodiscard]] CanStatus Open(std::string_view interface);
  void Close();
  [[nodiscard]] bool IsOpen() const { return fd_.load() >= 0; }
  // The errno of the last failure, 0 if none.
  [[nodiscard]] int last_errno() const { return last_errno_.load(); }

  [[nodiscard]] CanStatus Send(const CanFrame& frame) override;
  [[nodiscard]] CanStatus Receive(CanFrame* frame, int64_t timeout_ns) override;
  [[nodiscard]] CanStatus SetFilters(std::span<const CanFilter> filters) override;
  [[nodiscard]] CanBusState state() const override { return state_.load(); }
  [[nodiscard]] CanCounters counters() const override;

 private:
  [[nodiscard]] CanStatus FailWith(int error, bool transmit);

  std::atomic<int> fd_{-1};
  std::atomic<int> last_errno_{0};
  std::atomic<CanBusState> state_{CanBusState::kActive};
  std::array<char, IFNAMSIZ> interface_{};
  std::atomic<uint64_t> tx_frames_{0};
  std::atomic<uint64_t> rx_frames_{0};
  std::atomic<uint64_t> tx_errors_{0};
  std::atomic<uint64_t> rx_errors_{0};
  std::atomic<uint64_t> error_frames_{0};
  std::atomic<uint64_t> rx_dropped_{0};
  std::atomic<uint64_t> bus_off_events_{0};
};

}  // namespace hal

#endif  // LIMO_HAL_LINUX_SOCKET_CAN_BUS_H_
