#include "hal/clock.h"

#include <time.h>

#include <cerrno>

namespace hal {

int64_t MonotonicClock::NowNs() const {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void MonotonicClock::SleepUntilNs(int64_t time_ns) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(time_ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(time_ns % 1'000'000'000);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

}  // namespace hal
