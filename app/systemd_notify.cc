#include "app/systemd_notify.h"

#include <systemd/sd-daemon.h>

#include <array>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>

#include "core/check.h"

namespace app {

SystemdNotifier::SystemdNotifier() {
  const char* socket = std::getenv("NOTIFY_SOCKET");
  enabled_ = socket != nullptr && socket[0] != '\0';
  uint64_t usec = 0;
  const int watchdog = sd_watchdog_enabled(/*unset_environment=*/0, &usec);
  if (watchdog > 0) {
    watchdog_interval_ns_ = static_cast<int64_t>(usec) * 1000;
  } else if (watchdog < 0) {
    errors_.fetch_add(1, std::memory_order_relaxed);  // $WATCHDOG_USEC or $WATCHDOG_PID unreadable
  }
}

void SystemdNotifier::Send(const char* message) {
  if (!enabled_) return;
  // sd_notify() returns > 0 when sent, 0 when $NOTIFY_SOCKET is unset (it was set when we
  // started, so someone removed it: nothing reaches systemd), < 0 on a socket error.
  if (sd_notify(/*unset_environment=*/0, message) <= 0) {
    errors_.fetch_add(1, std::memory_order_relaxed);
  }
}

void SystemdNotifier::Ready() { Send("READY=1"); }

void SystemdNotifier::Stopping() { Send("STOPPING=1"); }

void SystemdNotifier::Watchdog() { Send("WATCHDOG=1"); }

void SystemdNotifier::Status(std::string_view text) {
  if (!enabled_) return;
  static constexpr std::string_view kPrefix = "STATUS=";
  std::array<char, kPrefix.size() + kMaxStatusBytes + 1> buffer;
  std::size_t n = 0;
  for (char c : kPrefix) buffer[n++] = c;
  for (std::size_t i = 0; i < text.size() && i < kMaxStatusBytes; ++i) {
    const char c = text[i];
    if (c == '\0') break;  // sd_notify() takes a C string
    buffer[n++] = (c == '\n' || c == '\r') ? ' ' : c;
  }
  buffer[n] = '\0';
  Send(buffer.data());
}

void SystemdNotifier::ExtendTimeout(int64_t ns) {
  if (!enabled_ || ns <= 0) return;
  const int64_t usec = ns / 1000 + (ns % 1000 != 0 ? 1 : 0);
  std::array<char, 48> buffer;
  std::snprintf(buffer.data(), buffer.size(), "EXTEND_TIMEOUT_USEC=%" PRId64, usec);
  Send(buffer.data());
}

Heartbeat::Heartbeat(int64_t stall_ns) : stall_ns_(stall_ns) { LIMO_CHECK(stall_ns > 0); }

bool Heartbeat::Alive(int64_t now_ns) const {
  const int64_t last = last_beat_ns_.load(std::memory_order_acquire);
  if (last == kNever) return false;
  if (last >= now_ns) return true;
  // now_ns - last > 0 here; compare without overflow for any pair of times.
  return static_cast<uint64_t>(now_ns) - static_cast<uint64_t>(last) <=
         static_cast<uint64_t>(stall_ns_);
}

}  // namespace app
