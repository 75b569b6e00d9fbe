#include "hal/linux/socket_can_codec.h"

#include <linux/can/error.h>

#include <algorithm>

namespace hal {

can_frame ToKernelFrame(const CanFrame& frame) {
  can_frame out{};
  out.can_id =
      frame.extended ? ((frame.id & CAN_EFF_MASK) | CAN_EFF_FLAG) : (frame.id & CAN_SFF_MASK);
  if (frame.rtr) {
    out.can_id |= CAN_RTR_FLAG;
  }
  out.len = std::min<uint8_t>(frame.dlc, CAN_MAX_DLEN);
  if (!frame.rtr) {
    std::copy_n(frame.data.begin(), out.len, out.data);
  }
  return out;
}

CanFrame FromKernelFrame(const can_frame& frame, int64_t timestamp_ns) {
  CanFrame out;
  out.timestamp_ns = timestamp_ns;
  out.dlc = std::min<uint8_t>(frame.len, CAN_MAX_DLEN);
  if ((frame.can_id & CAN_ERR_FLAG) != 0) {
    out.error = true;
    out.id = frame.can_id & CAN_ERR_MASK;
    out.dlc = CAN_MAX_DLEN;  // error frames always carry their 8 status bytes
  } else if ((frame.can_id & CAN_EFF_FLAG) != 0) {
    out.extended = true;
    out.id = frame.can_id & CAN_EFF_MASK;
  } else {
    out.id = frame.can_id & CAN_SFF_MASK;
  }
  out.rtr = !out.error && (frame.can_id & CAN_RTR_FLAG) != 0;
  if (!out.rtr) {
    std::copy_n(frame.data, out.dlc, out.data.begin());
  }
  return out;
}

can_filter ToKernelFilter(const CanFilter& filter) {
  can_filter out{};
  if (filter.extended) {
    out.can_id = (filter.id & CAN_EFF_MASK) | CAN_EFF_FLAG;
    out.can_mask = (filter.mask & CAN_EFF_MASK) | CAN_EFF_FLAG;
  } else {
    out.can_id = filter.id & CAN_SFF_MASK;
    out.can_mask = (filter.mask & CAN_SFF_MASK) | CAN_EFF_FLAG;
  }
  return out;
}

std::size_t ToKernelFilters(std::span<const CanFilter> filters,
                            std::span<can_filter, kMaxCanFilters> out) {
  if (filters.empty()) {
    out[0] = can_filter{0, 0};
    return 1;
  }
  const std::size_t n = std::min(filters.size(), out.size());
  for (std::size_t i = 0; i < n; ++i) {
    out[i] = ToKernelFilter(filters[i]);
  }
  return n;
}

bool KernelFilterPasses(const can_filter& filter, canid_t can_id) {
  return (can_id & filter.can_mask) == (filter.can_id & filter.can_mask);
}

CanStateUpdate NextCanState(CanBusState current, const can_frame& frame) {
  CanStateUpdate update{current, false};
  if ((frame.can_id & CAN_ERR_FLAG) == 0) {
    if (current == CanBusState::kBusOff || current == CanBusState::kDown) {
      update.state = CanBusState::kActive;
    }
    return update;
  }
  const canid_t error_class = frame.can_id & CAN_ERR_MASK;
  if ((error_class & CAN_ERR_BUSOFF) != 0) {
    update.state = CanBusState::kBusOff;
    update.bus_off_event = current != CanBusState::kBusOff;
    return update;
  }
  if ((error_class & CAN_ERR_RESTARTED) != 0) {
    update.state = CanBusState::kActive;
    return update;
  }
  if ((error_class & CAN_ERR_CRTL) != 0 && current != CanBusState::kBusOff) {
    const uint8_t status = frame.len >= 2 ? frame.data[1] : 0;
    if ((status & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) != 0) {
      update.state = CanBusState::kErrorPassive;
    } else if ((status & CAN_ERR_CRTL_ACTIVE) != 0) {
      update.state = CanBusState::kActive;
    }
  }
  return update;
}

int64_t RealtimeToMonotonicNs(const timespec& realtime_stamp, int64_t realtime_now_ns,
                              int64_t monotonic_now_ns) {
  const int64_t stamp =
      static_cast<int64_t>(realtime_stamp.tv_sec) * 1'000'000'000 + realtime_stamp.tv_nsec;
  return stamp - (realtime_now_ns - monotonic_now_ns);
}

}  // namespace hal
