#ifndef LIMO_HAL_CLOCK_H_
#define LIMO_HAL_CLOCK_H_

// hal::Clock: the monotonic time every sample carries. Implementations:
// hal::MonotonicClock (CLOCK_MONOTONIC), sim::SimClock (virtual time).
//
// Units: nanoseconds. Threads: any. Allocates: never.

#include <cstdint>

namespace hal {

class Clock {
 public:
  virtual ~Clock() = default;
  [[nodiscard]] virtual int64_t NowNs() const = 0;
  // Returns once NowNs() >= time_ns (at once if it already is).
  virtual void SleepUntilNs(int64_t time_ns) = 0;
};

// CLOCK_MONOTONIC.
class MonotonicClock final : public Clock {
 public:
  [[nodiscard]] int64_t NowNs() const override;
  void SleepUntilNs(int64_t time_ns) override;
};

}  // namespace hal

#endif  // LIMO_HAL_CLOCK_H_
