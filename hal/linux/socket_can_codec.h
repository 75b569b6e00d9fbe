#ifndef LIMO_HAL_LINUX_SOCKET_CAN_CODEC_H_
#define LIMO_HAL_LINUX_SOCKET_CAN_CODEC_H_

// The pure parts of hal::SocketCanBus: conversions between hal's CAN types and the
// kernel's <linux/can.h> structs, the error-frame decoder and the timestamp conversion.
// They touch no socket, so they are tested on any machine.
//
// Units: nanoseconds. Threads: any (no state). Allocates: never.

#include <linux/can.h>
#include <time.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "hal/can_bus.h"

namespace hal {

// A valid (hal::IsValid) frame as the kernel's can_frame: CAN_EFF_FLAG for extended ids,
// CAN_RTR_FLAG for remote requests (data left zero), len = dlc.
[[nodiscard]] can_frame ToKernelFrame(const CanFrame& frame);

// The kernel's frame as hal's, stamped with `timestamp_ns`. An error frame (CAN_ERR_FLAG)
// comes back with error = true and the error class (can_id & CAN_ERR_MASK) in id. A length
// over 8 is clamped to 8.
[[nodiscard]] CanFrame FromKernelFrame(const can_frame& frame, int64_t timestamp_ns);

// One filter as the kernel's: the mask also covers CAN_EFF_FLAG (the format must match, as
// hal::Matches says) and leaves CAN_RTR_FLAG out (data and remote frames both pass).
[[nodiscard]] can_filter ToKernelFilter(const CanFilter& filter);

// The filters for CAN_RAW_FILTER; returns how many entries of `out` are used. An empty span
// becomes one pass-all filter, because the kernel receives nothing with zero filters.
// Precondition: filters.size() <= kMaxCanFilters.
[[nodiscard]] std::size_t ToKernelFilters(std::span<const CanFilter> filters,
                                          std::span<can_filter, kMaxCanFilters> out);

// The kernel's filter rule, for tests: (can_id & mask) == (filter.can_id & mask).
[[nodiscard]] bool KernelFilterPasses(const can_filter& filter, canid_t can_id);

struct CanStateUpdate {
  CanBusState state = CanBusState::kActive;
  bool bus_off_event = false;  // the controller just went bus-off
};

// The bus state after `frame` arrives in `current`:
//  - error frame with CAN_ERR_BUSOFF: kBusOff;
//  - CAN_ERR_RESTARTED: kActive;
//  - CAN_ERR_CRTL with CAN_ERR_CRTL_RX_PASSIVE or CAN_ERR_CRTL_TX_PASSIVE in data[1]:
//    kErrorPassive (not out of bus-off); with CAN_ERR_CRTL_ACTIVE: kActive;
//  - any other error frame: unchanged;
//  - a normal frame: kActive after kBusOff or kDown (the controller is receiving again),
//    otherwise unchanged (an error-passive controller still receives).
[[nodiscard]] CanStateUpdate NextCanState(CanBusState current, const can_frame& frame);

// A CLOCK_REALTIME kernel timestamp on the monotonic clock, given both clocks read at about
// the same moment: stamp - (realtime_now - monotonic_now).
[[nodiscard]] int64_t RealtimeToMonotonicNs(const timespec& realtime_stamp, int64_t realtime_now_ns,
                                            int64_t monotonic_now_ns);

}  // namespace hal

#endif  // LIMO_HAL_LINUX_SOCKET_CAN_CODEC_H_
