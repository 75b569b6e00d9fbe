#include "hal/linux/socket_can_bus.h"

#include <linux/can.h>
#include <linux/can/raw.h>
#include <poll.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "hal/linux/socket_can_codec.h"

namespace hal {

namespace {

[[nodiscard]] int64_t NowNs(clockid_t clock) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

[[nodiscard]] bool IsDownErrno(int error) {
  return error == ENETDOWN || error == ENXIO || error == ENODEV;
}

}  // namespace

SocketCanBus::~SocketCanBus() { Close(); }

void SocketCanBus::Close() {
  const int fd = fd_.exchange(-1);
  if (fd >= 0) {
    ::close(fd);
  }
}

CanStatus SocketCanBus::Open(std::string_view interface) {
  if (interface.empty() || interface.size() > kMaxInterfaceName ||
      interface.find_first_of(std::string_view("/\0 ", 3)) != std::string_view::npos) {
    return CanStatus::kInvalidArgument;
  }
  Close();
  std::fill(interface_.begin(), interface_.end(), '\0');
  std::memcpy(interface_.data(), interface.data(), interface.size());

  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    last_errno_ = errno;  // EAFNOSUPPORT on a kernel without CAN
    return CanStatus::kIoError;
  }
  auto fail = [&](CanStatus status) {
    last_errno_ = errno;
    ::close(fd);
    return status;
  };
  const unsigned index = if_nametoindex(interface_.data());
  if (index == 0) {
    return fail(CanStatus::kDown);  // ENODEV: no such interface (yet)
  }
  const can_err_mask_t error_mask = CAN_ERR_MASK;
  const int on = 1;
  if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &error_mask, sizeof(error_mask)) != 0 ||
      setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof(on)) != 0 ||
      setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof(on)) != 0) {
    return fail(CanStatus::kIoError);
  }
  sockaddr_can address{};
  address.can_family = AF_CAN;
  address.can_ifindex = static_cast<int>(index);
  if (bind(fd, reinterpret_cast<const sockaddr*>(&address), sizeof(address)) != 0) {
    return fail(IsDownErrno(errno) ? CanStatus::kDown : CanStatus::kIoError);
  }
  fd_ = fd;
  last_errno_ = 0;
  state_ = CanBusState::kActive;
  return CanStatus::kOk;
}

CanStatus SocketCanBus::FailWith(int error, bool transmit) {
  last_errno_ = error;
  if (transmit) {
    ++tx_errors_;
  } else {
    ++rx_errors_;
  }
  if (IsDownErrno(error)) {
    state_ = CanBusState::kDown;
    return CanStatus::kDown;
  }
  if (transmit && (error == ENOBUFS || error == EAGAIN)) {
    return state_.load() == CanBusState::kBusOff ? CanStatus::kBusOff : CanStatus::kTxBufferFull;
  }
  return CanStatus::kIoError;
}

CanStatus SocketCanBus::Send(const CanFrame& frame) {
  if (!IsValid(frame) || frame.error) {
    ++tx_errors_;
    return CanStatus::kInvalidFrame;
  }
  const int fd = fd_.load();
  if (fd < 0) {
    return CanStatus::kNotOpen;
  }
  const can_frame out = ToKernelFrame(frame);
  for (;;) {
    const ssize_t n = ::write(fd, &out, sizeof(out));
    if (n == static_cast<ssize_t>(sizeof(out))) {
      ++tx_frames_;
      CanBusState expected = CanBusState::kDown;
      state_.compare_exchange_strong(expected, CanBusState::kActive);
      return CanStatus::kOk;
    }
    if (n < 0 && errno == EINTR) {
      continue;
    }
    return FailWith(n < 0 ? errno : EIO, true);
  }
}

CanStatus SocketCanBus::Receive(CanFrame* frame, int64_t timeout_ns) {
  if (frame == nullptr) {
    return CanStatus::kInvalidArgument;
  }
  const int fd = fd_.load();
  if (fd < 0) {
    return CanStatus::kNotOpen;
  }
  const int64_t deadline = NowNs(CLOCK_MONOTONIC) + std::max<int64_t>(timeout_ns, 0);
  for (;;) {
    const int64_t left = std::max<int64_t>(deadline - NowNs(CLOCK_MONOTONIC), 0);
    timespec wait{static_cast<time_t>(left / 1'000'000'000),
                  static_cast<long>(left % 1'000'000'000)};
    pollfd p{fd, POLLIN, 0};
    const int ready = ppoll(&p, 1, &wait, nullptr);
    if (ready < 0) {
      if (errno == EINTR) {
        continue;
      }
      return FailWith(errno, false);
    }
    if (ready == 0) {
      return CanStatus::kTimeout;
    }
    can_frame in{};
    iovec iov{&in, sizeof(in)};
    alignas(cmsghdr) std::array<char, CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(uint32_t))>
        control{};
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control.data();
    msg.msg_controllen = control.size();
    // POLLERR (an interface going down) is reported by recvmsg as the socket error.
    const ssize_t n = recvmsg(fd, &msg, 0);
    if (n < 0) {
      if (errno == EINTR || errno == EAGAIN) {
        continue;
      }
      return FailWith(errno, false);
    }
    if (n != static_cast<ssize_t>(sizeof(in))) {
      ++rx_errors_;
      continue;  // not a classic CAN frame (CAN FD is not enabled on this socket)
    }
    const int64_t realtime_now = NowNs(CLOCK_REALTIME);
    const int64_t monotonic_now = NowNs(CLOCK_MONOTONIC);
    int64_t stamp = monotonic_now;
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
      if (c->cmsg_level != SOL_SOCKET) {
        continue;
      }
      if (c->cmsg_type == SCM_TIMESTAMPNS) {
        timespec ts{};
        std::memcpy(&ts, CMSG_DATA(c), sizeof(ts));
        stamp = RealtimeToMonotonicNs(ts, realtime_now, monotonic_now);
      } else if (c->cmsg_type == SO_RXQ_OVFL) {
        uint32_t dropped = 0;
        std::memcpy(&dropped, CMSG_DATA(c), sizeof(dropped));
        rx_dropped_ = dropped;  // the kernel's running count for this socket
      }
    }
    const CanStateUpdate update = NextCanState(state_.load(), in);
    state_ = update.state;
    if (update.bus_off_event) {
      ++bus_off_events_;
    }
    *frame = FromKernelFrame(in, stamp);
    if (frame->error) {
      ++error_frames_;
    } else {
      ++rx_frames_;
    }
    return CanStatus::kOk;
  }
}

CanStatus SocketCanBus::SetFilters(std::span<const CanFilter> filters) {
  if (filters.size() > kMaxCanFilters) {
    return CanStatus::kInvalidArgument;
  }
  for (const CanFilter& f : filters) {
    const uint32_t limit = f.extended ? kCanExtendedIdMask : kCanStandardIdMask;
    if ((f.id & ~limit) != 0) {
      return CanStatus::kInvalidArgument;
    }
  }
  const int fd = fd_.load();
  if (fd < 0) {
    return CanStatus::kNotOpen;
  }
  std::array<can_filter, kMaxCanFilters> kernel{};
  const std::size_t n = ToKernelFilters(filters, kernel);
  if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, kernel.data(),
                 static_cast<socklen_t>(n * sizeof(can_filter))) != 0) {
    last_errno_ = errno;
    return CanStatus::kIoError;
  }
  return CanStatus::kOk;
}

CanCounters SocketCanBus::counters() const {
  CanCounters c;
  c.tx_frames = tx_frames_.load();
  c.rx_frames = rx_frames_.load();
  c.tx_errors = tx_errors_.load();
  c.rx_errors = rx_errors_.load();
  c.error_frames = error_frames_.load();
  c.rx_dropped = rx_dropped_.load();
  c.bus_off_events = bus_off_events_.load();
  return c;
}

}  // namespace hal
