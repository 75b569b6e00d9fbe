#include "sim_hal/sim_clock.h"

#include <cmath>

#include "core/check.h"

namespace sim {

SimClock::SimClock(const Options& options)
    : options_(options), real_start_(std::chrono::steady_clock::now()) {
  LIMO_CHECK(options.start_ns >= 0);
  LIMO_CHECK(options.mode == Mode::kManual ||
             (options.scale > 0.0 && std::isfinite(options.scale)));
  offset_ns_ = options_.mode == Mode::kManual ? options_.start_ns : 0;
}

SimClock::~SimClock() { Stop(); }

int64_t SimClock::NowLocked() const {
  if (options_.mode == Mode::kManual) {
    return offset_ns_;
  }
  const auto real_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                           std::chrono::steady_clock::now() - real_start_)
                           .count();
  return options_.start_ns + offset_ns_ +
         static_cast<int64_t>(std::llround(options_.scale * static_cast<double>(real_ns)));
}

int64_t SimClock::NowNs() const {
  std::lock_guard lock(mutex_);
  return NowLocked();
}

void SimClock::SleepUntilNs(int64_t time_ns) {
  std::unique_lock lock(mutex_);
  ++sleepers_;
  changed_.notify_all();
  while (!stopped_) {
    const int64_t now = NowLocked();
    if (now >= time_ns) {
      break;
    }
    if (options_.mode == Mode::kManual) {
      changed_.wait(lock);
    } else {
      // Real time left until the target, rounded up so one wait usually suffices.
      const double real_left = std::ceil(static_cast<double>(time_ns - now) / options_.scale);
      changed_.wait_for(lock, std::chrono::nanoseconds(static_cast<int64_t>(real_left)));
    }
  }
  --sleepers_;
  changed_.notify_all();
}

void SimClock::AdvanceNs(int64_t delta_ns) {
  LIMO_CHECK(delta_ns >= 0);
  std::lock_guard lock(mutex_);
  offset_ns_ += delta_ns;
  changed_.notify_all();
}

void SimClock::SetNs(int64_t time_ns) {
  std::lock_guard lock(mutex_);
  const int64_t now = NowLocked();
  LIMO_CHECK(time_ns >= now);
  offset_ns_ += time_ns - now;
  changed_.notify_all();
}

void SimClock::Stop() {
  std::lock_guard lock(mutex_);
  stopped_ = true;
  changed_.notify_all();
}

bool SimClock::stopped() const {
  std::lock_guard lock(mutex_);
  return stopped_;
}

int SimClock::sleepers() const {
  std::lock_guard lock(mutex_);
  return sleepers_;
}

bool SimClock::WaitForSleepers(int count, std::chrono::nanoseconds real_timeout) const {
  std::unique_lock lock(mutex_);
  return changed_.wait_for(lock, real_timeout, [&] { return sleepers_ >= count; });
}

}  // namespace sim
