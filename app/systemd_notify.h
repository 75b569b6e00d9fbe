#ifndef LIMO_APP_SYSTEMD_NOTIFY_H_
#define LIMO_APP_SYSTEMD_NOTIFY_H_

// app::SystemdNotifier: the daemon's side of systemd's service notification protocol
// (sd_notify(3)) for a `Type=notify` unit: READY=1 once the devices answer, STOPPING=1 on
// shutdown, STATUS= lines, WATCHDOG=1 keep-alives and EXTEND_TIMEOUT_USEC= for a long final
// map write. It talks to systemd through libsystemd's sd_notify(), which sends one datagram
// per call to the socket that $NOTIFY_SOCKET names.
//
// The environment is read once, in the constructor: without $NOTIFY_SOCKET (a run from a
// shell, a test) every call is a no-op that sends nothing and counts no error. The watchdog
// interval comes from sd_watchdog_enabled(), i.e. $WATCHDOG_USEC, honoured only when
// $WATCHDOG_PID is unset or names this process. A failed send is counted, never thrown or
// logged (the caller reports errors() with the other counters).
//
// app::Heartbeat: the watchdog is petted only while the SLAM loop makes progress. The loop
// calls Beat(now) on every iteration (it wakes at least every 100 ms, also when idle); the
// main thread calls Alive(now) every watchdog_interval_ns() / 2 and sends Watchdog() only when
// it returns true, so a stuck loop stops the keep-alives and systemd restarts the service.
//
// Units: nanoseconds of the monotonic clock (hal::Clock). Ownership: none (no pointers kept).
// Threads: every method of both classes may be called from any thread at the same time.
// Allocates: never (Status() formats into a fixed buffer on the stack; longer texts are cut).

#include <atomic>
#include <cstdint>
#include <limits>
#include <string_view>

namespace app {

class SystemdNotifier {
 public:
  // Status texts longer than this many bytes are cut (systemd shows one line anyway).
  static constexpr std::size_t kMaxStatusBytes = 400;

  SystemdNotifier();
  SystemdNotifier(const SystemdNotifier&) = delete;
  SystemdNotifier& operator=(const SystemdNotifier&) = delete;

  // True when $NOTIFY_SOCKET was set at construction (the process runs under systemd).
  bool enabled() const { return enabled_; }
  // The watchdog interval systemd asked for (WatchdogSec=), 0 when there is none.
  int64_t watchdog_interval_ns() const { return watchdog_interval_ns_; }

  void Ready();     // READY=1
  void Stopping();  // STOPPING=1
  // STATUS=<text>; line breaks in text become spaces (a newline would start a new
  // assignment in the datagram), and the text is cut at kMaxStatusBytes.
  void Status(std::string_view text);
  void Watchdog();  // WATCHDOG=1
  // EXTEND_TIMEOUT_USEC=<ns rounded up to microseconds>: asks for this much more time from
  // now for the current start or stop (the final map write). ns <= 0 sends nothing.
  void ExtendTimeout(int64_t ns);

  // Failed notifications: sd_notify() errors (or sd_notify() finding $NOTIFY_SOCKET gone),
  // plus one for an invalid $WATCHDOG_USEC at construction.
  uint64_t errors() const { return errors_.load(std::memory_order_relaxed); }

 private:
  void Send(const char* message);

  bool enabled_ = false;
  int64_t watchdog_interval_ns_ = 0;
  std::atomic<uint64_t> errors_{0};
};

class Heartbeat {
 public:
  // stall_ns > 0: the longest time without a Beat() that still counts as alive.
  explicit Heartbeat(int64_t stall_ns);

  // The loop made progress at now_ns.
  void Beat(int64_t now_ns) { last_beat_ns_.store(now_ns, std::memory_order_release); }
  // True when a Beat() happened no more than stall_ns before now_ns (a beat stamped after
  // now_ns, by a thread that read the clock later, counts too). False before the first beat.
  bool Alive(int64_t now_ns) const;

 private:
  static constexpr int64_t kNever = std::numeric_limits<int64_t>::min();
  const int64_t stall_ns_;
  std::atomic<int64_t> last_beat_ns_{kNever};
};

}  // namespace app

#endif  // LIMO_APP_SYSTEMD_NOTIFY_H_
