#ifndef LIMO_DRIVERS_LIMO_BASE_CAN_CHASSIS_H_
#define LIMO_DRIVERS_LIMO_BASE_CAN_CHASSIS_H_

// limo::Chassis: the LIMO base driver on a hal::CanBus (SocketCAN, or limo::UartCanBridge).
//
// - Bring-up: Start() sends 0x421 (command mode); while the base reports standby (or has
//   not reported yet) the request is repeated every options.enable_retry_period_ns. A mode
//   the user picked (the radio remote) is never fought.
// - State: 0x211 is tracked into core::ChassisState (battery, control and motion mode,
//   vehicle state, error bits; names via limo::ForEachErrorName).
// - Command loop: every options.command_period_ns (20 ms) one 0x111 carries the latest
//   requested velocity, clamped to the speed limits and ramped by the acceleration limits.
// - Deadman: a request older than options.deadman_timeout_ns (250 ms) is stale; the next
//   command frame then carries zero (at once, not ramped) and state().deadman_active is set.
// - Authority: while the radio remote has control (or the base is in standby, or in an
//   emergency stop, or has not reported yet) RequestVelocity() refuses with a status saying
//   why, and the pending request is dropped.
// - Odometry: limo::ChassisOdometry over 0x221, 0x311 and 0x322; each update is pushed into
//   a bounded queue (overflow: the newest sample is dropped and counted) and kept as the
//   latest sample.
//
// Two ways to run it: single-threaded, a caller (a test on sim::SimClock) calls
// Step(now_ns) as time advances; or StartThread(clock), whose loop waits on the bus and
// calls the same Step() on the command ticks.
//
// Units: SI; times in monotonic nanoseconds. Ownership: borrows the bus (and the clock of
// StartThread), which must outlive the chassis.
// Threads: RequestVelocity(), state(), odometry(), PopOdometry() (one consumer) and
// counters() from any thread; Start/Step/Poll/Shutdown from one driving thread (the
// chassis thread while it runs). Allocates: never (the thread object in StartThread only).

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string_view>
#include <thread>

#include <boost/lockfree/spsc_queue.hpp>

#include "core/chassis_state.h"
#include "core/odometry_sample.h"
#include "drivers/limo_base_can/chassis_odometry.h"
#include "drivers/limo_base_can/limo_codec.h"
#include "hal/can_bus.h"
#include "hal/clock.h"

namespace limo {

struct ChassisOptions {
  int64_t command_period_ns = 20'000'000;  // 50 Hz
  int64_t deadman_timeout_ns = 250'000'000;
  double max_linear_mps = 1.0;  // LIMO spec: 1 m/s
  double max_angular_radps = 2.47;
  double max_lateral_mps = 1.0;  // mecanum mode only
  double max_linear_accel_mps2 = 1.5;
  double max_angular_accel_radps2 = 6.0;
  double max_lateral_accel_mps2 = 1.5;
  int64_t enable_retry_period_ns = 1'000'000'000;
  // Link: no 0x211 or no 0x221 for this long and state().link_ok turns false.
  int64_t system_state_timeout_ns = 500'000'000;
  int64_t motion_state_timeout_ns = 200'000'000;
  int stop_frames_on_shutdown = 3;
  int max_frames_per_poll = 64;  // bounds one Poll()
  ChassisOdometryOptions odometry;
};

// Empty when the options are usable, else a message naming the bad option.
[[nodiscard]] std::string_view Validate(const ChassisOptions& options);

enum class RequestStatus : uint8_t {
  kAccepted,
  kAcceptedLimited,       // accepted, clamped to the speed limits
  kRefusedRemote,         // the radio remote has control
  kRefusedStandby,        // the base is in standby and has not taken command mode (yet)
  kRefusedNoState,        // no system state from the base yet
  kRefusedEmergencyStop,  // the base reports an emergency stop or exception
  kRefusedNotFinite,      // NaN or infinite value
  kRefusedStopped,        // Shutdown() was called
};
[[nodiscard]] std::string_view ToString(RequestStatus s);
[[nodiscard]] constexpr bool Accepted(RequestStatus s) {
  return s == RequestStatus::kAccepted || s == RequestStatus::kAcceptedLimited;
}

struct ChassisCounters {
  uint64_t rx_frames = 0;
  uint64_t decoded = 0;
  uint64_t unknown_ids = 0;
  uint64_t wrong_length = 0;
  uint64_t error_frames = 0;  // controller error frames (and other non-standard frames)
  uint64_t unexpected = 0;    // known ids the base should not send (host-to-base messages)
  uint64_t commands_sent = 0;
  uint64_t command_send_errors = 0;
  uint64_t enable_requests = 0;
  uint64_t deadman_trips = 0;  // fresh request -> stale transitions
  uint64_t refused_requests = 0;
  uint64_t odometry_overflows = 0;
  uint64_t implausible = 0;  // frames dropped as mistyped (battery out of range, ...)
  uint64_t late_ticks = 0;   // command ticks more than one period late (the loop was stalled)
};

inline constexpr std::size_t kOdometryQueueCapacity = 256;

class Chassis {
 public:
  Chassis(hal::CanBus& bus, const ChassisOptions& options);
  ~Chassis();
  Chassis(const Chassis&) = delete;
  Chassis& operator=(const Chassis&) = delete;

  // Bring-up: sends 0x421 and schedules the first command tick at now_ns.
  [[nodiscard]] hal::CanStatus Start(int64_t now_ns);
  // Receives what is waiting, then sends the command frame if its tick is due.
  void Step(int64_t now_ns);
  // Receives and handles up to options.max_frames_per_poll waiting frames without waiting;
  // returns how many were taken.
  int Poll();
  // Handles one received frame (Poll() and the thread call this).
  void HandleFrame(const hal::CanFrame& frame);
  // When the next command frame is due.
  [[nodiscard]] int64_t next_tick_ns() const;
  // Sends options.stop_frames_on_shutdown zero commands; later requests are refused.
  void Shutdown(int64_t now_ns);

  // Runs Start() and the loop on a thread (the clock's time); StopThread() ends it with
  // Shutdown(). False when it is already running. (A failed first enable request is
  // repeated by the loop, as in Step().)
  [[nodiscard]] bool StartThread(hal::Clock& clock);
  void StopThread();

  // The velocity the command loop should carry from now on (robot frame, + forward, + left,
  // + counter-clockwise).
  [[nodiscard]] RequestStatus RequestVelocity(double linear_mps, double angular_radps,
                                              double lateral_mps, int64_t now_ns);

  [[nodiscard]] core::ChassisState state(int64_t now_ns) const;
  [[nodiscard]] std::optional<core::OdometrySample> odometry() const;
  // Takes the oldest queued odometry sample (one consumer thread).
  [[nodiscard]] bool PopOdometry(core::OdometrySample* sample);
  [[nodiscard]] ChassisCounters counters() const;
  [[nodiscard]] ChassisOdometryCounters odometry_counters() const;
  [[nodiscard]] double gyro_bias_radps() const;
  [[nodiscard]] const ChassisOptions& options() const { return options_; }

 private:
  void TickLocked(int64_t now_ns);
  void SendEnableLocked(int64_t now_ns);
  void PublishOdometryLocked();
  // Counts and drops an implausible frame unless it is the third in a row.
  [[nodiscard]] bool PlausibleLocked(bool plausible, int* run);
  [[nodiscard]] bool CanCommandLocked(RequestStatus* why) const;
  void RunThread(hal::Clock* clock);

  hal::CanBus& bus_;
  const ChassisOptions options_;

  mutable std::mutex mutex_;
  ChassisCounters counters_;
  ChassisOdometry odometry_;
  std::optional<core::OdometrySample> latest_odometry_;
  boost::lockfree::spsc_queue<core::OdometrySample,
                              boost::lockfree::capacity<kOdometryQueueCapacity>>
      odometry_queue_;

  // Base state.
  bool have_system_state_ = false;
  SystemState system_state_;
  int64_t system_state_time_ns_ = 0;
  int64_t motion_state_time_ns_ = 0;
  int system_outliers_ = 0;
  int motion_outliers_ = 0;

  // Requests and commands.
  bool started_ = false;
  bool stopped_ = false;
  int64_t last_enable_ns_ = 0;
  int64_t next_tick_ns_ = 0;
  bool have_request_ = false;
  double request_linear_ = 0.0;
  double request_angular_ = 0.0;
  double request_lateral_ = 0.0;
  int64_t request_time_ns_ = 0;
  bool deadman_active_ = true;
  double cmd_linear_ = 0.0;
  double cmd_angular_ = 0.0;
  double cmd_lateral_ = 0.0;
  int64_t last_command_ns_ = 0;

  std::thread thread_;
  std::atomic<bool> running_{false};
};

}  // namespace limo

#endif  // LIMO_DRIVERS_LIMO_BASE_CAN_CHASSIS_H_
