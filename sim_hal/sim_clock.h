#ifndef LIMO_SIM_HAL_SIM_CLOCK_H_
#define LIMO_SIM_HAL_SIM_CLOCK_H_

// sim::SimClock: virtual monotonic time for simulations and tests.
//
// Two modes:
// - kManual: time stands still until a test calls AdvanceNs() or SetNs(). SleepUntilNs()
//   blocks the calling thread (on a condition variable) until another thread moves time to
//   or past the target, or until Stop() is called.
// - kScaled: virtual = start_ns + scale * (real monotonic time since construction).
//   SleepUntilNs() waits the matching real time (also interrupted by Stop()).
//   AdvanceNs()/SetNs() jump the virtual time forward in this mode too.
//
// Units: nanoseconds. Threads: every member may be called from any thread.
// Ownership: the clock must outlive every thread that sleeps on it; call Stop() before
// destroying it while other threads may still sleep (the destructor calls Stop() too).
// Allocates: never.

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>

#include "hal/clock.h"

namespace sim {

class SimClock final : public hal::Clock {
 public:
  enum class Mode : uint8_t { kManual, kScaled };

  struct Options {
    Mode mode = Mode::kManual;
    int64_t start_ns = 0;  // virtual time at construction; must be >= 0
    double scale = 1.0;    // kScaled: virtual seconds per real second; must be > 0
  };

  SimClock() : SimClock(Options{}) {}
  explicit SimClock(const Options& options);
  ~SimClock() override;
  SimClock(const SimClock&) = delete;
  SimClock& operator=(const SimClock&) = delete;

  [[nodiscard]] int64_t NowNs() const override;
  // Returns once NowNs() >= time_ns, or at once after Stop().
  void SleepUntilNs(int64_t time_ns) override;

  // Moves virtual time forward by delta_ns (>= 0) and wakes the sleepers that are due.
  void AdvanceNs(int64_t delta_ns);
  // Moves virtual time to time_ns; time never goes backwards (time_ns < NowNs() is a
  // programmer error).
  void SetNs(int64_t time_ns);

  // Wakes every sleeper; from now on SleepUntilNs() returns at once. Idempotent.
  void Stop();
  [[nodiscard]] bool stopped() const;

  // Threads blocked in SleepUntilNs() right now (lets a test wait until a simulated
  // device has gone to sleep before it advances time).
  [[nodiscard]] int sleepers() const;
  // Blocks (real time) until at least `count` threads sleep, or `real_timeout` passes.
  // Returns true when they do.
  [[nodiscard]] bool WaitForSleepers(int count, std::chrono::nanoseconds real_timeout) const;

  [[nodiscard]] Mode mode() const { return options_.mode; }

 private:
  [[nodiscard]] int64_t NowLocked() const;

  const Options options_;
  const std::chrono::steady_clock::time_point real_start_;
  mutable std::mutex mutex_;
  mutable std::condition_variable changed_;  // time moved, a sleeper came or went, stop
  int64_t offset_ns_ = 0;                    // manual: the time; scaled: added jumps
  int sleepers_ = 0;
  bool stopped_ = false;
};

}  // namespace sim

#endif  // LIMO_SIM_HAL_SIM_CLOCK_H_
