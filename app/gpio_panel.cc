#include "app/gpio_panel.h"

#include <algorithm>
#include <array>
#include <cstddef>
#include <string>
#include <utility>

#include "core/check.h"

namespace app {

using hal::GpioStatus;

namespace {

// Bounds the edge events one Poll() reads, so a chattering line cannot hold the caller up;
// the level read after them catches up on the rest.
constexpr int kMaxEdgesPerPoll = 64;

struct LineRole {
  const char* what;  // for messages
  const char* option;
  int offset;
};

}  // namespace

std::string_view ToString(PanelState state) {
  switch (state) {
    case PanelState::kStarting:
      return "starting";
    case PanelState::kMapping:
      return "mapping";
    case PanelState::kDegraded:
      return "degraded";
    case PanelState::kLidarFault:
      return "lidar fault";
    case PanelState::kSaving:
      return "saving";
    case PanelState::kStopped:
      return "stopped";
  }
  return "unknown";
}

GpioPanel::GpioPanel(hal::Gpio& gpio, const GpioPanelOptions& options)
    : gpio_(gpio), options_(options) {}

GpioPanel::~GpioPanel() { Stop(); }

bool GpioPanel::Start(std::string* error) {
  LIMO_CHECK(!started_);
  LIMO_CHECK(error != nullptr);
  const std::array<LineRole, 3> roles = {{
      {"status LED", "status_led_line", options_.status_led_line},
      {"save button", "save_button_line", options_.save_button_line},
      {"lidar power", "lidar_power_line", options_.lidar_power_line},
  }};
  bool any_line = false;
  for (std::size_t i = 0; i < roles.size(); ++i) {
    if (roles[i].offset < -1) {
      *error = std::string(roles[i].option) + " = " + std::to_string(roles[i].offset) +
               " is not a line offset (expected -1 for none, or >= 0)";
      return false;
    }
    if (roles[i].offset < 0) {
      continue;
    }
    any_line = true;
    for (std::size_t j = 0; j < i; ++j) {
      if (roles[j].offset == roles[i].offset) {
        *error = std::string(roles[i].option) + " and " + roles[j].option + " are both line " +
                 std::to_string(roles[i].offset) + " (expected distinct lines)";
        return false;
      }
    }
  }
  if (any_line && options_.chip.empty()) {
    *error = "chip is empty (expected a chip such as \"gpiochip0\")";
    return false;
  }
  if (options_.debounce_ns < 0) {
    *error =
        "debounce time " + std::to_string(options_.debounce_ns) + " ns is negative (expected >= 0)";
    return false;
  }
  if (options_.long_press_ns <= options_.debounce_ns) {
    *error = "long press time " + std::to_string(options_.long_press_ns) +
             " ns is not longer than the debounce time " + std::to_string(options_.debounce_ns) +
             " ns";
    return false;
  }

  const auto fail = [&](const LineRole& role, const char* doing, GpioStatus status) {
    *error = std::string("cannot ") + doing + " the " + role.what + " line " +
             std::to_string(role.offset) + " on " + options_.chip + ": " +
             std::string(hal::ToString(status));
    led_.reset();
    button_.reset();
    const std::lock_guard lock(power_mutex_);
    power_.reset();
    return false;
  };
  const auto spec = [&](int offset, bool active_low) {
    return hal::GpioLineSpec{.chip = options_.chip, .offset = offset, .active_low = active_low};
  };

  GpioStatus status = GpioStatus::kOk;
  if (options_.status_led_line >= 0) {
    led_ = gpio_.RequestOutput(spec(options_.status_led_line, options_.status_led_active_low),
                               /*initial=*/false, &status);
    if (led_ == nullptr) {
      return fail(roles[0], "request", status);
    }
    led_level_ = false;
    led_level_valid_ = true;
  }
  if (options_.save_button_line >= 0) {
    button_ = gpio_.RequestInput(spec(options_.save_button_line, options_.save_button_active_low),
                                 hal::GpioEdge::kBoth, &status);
    if (button_ == nullptr) {
      return fail(roles[1], "request", status);
    }
    bool active = false;
    status = button_->Get(&active);
    if (status != GpioStatus::kOk) {
      return fail(roles[1], "read", status);
    }
    observed_ = active;
    stable_ = active;
    pending_ = false;
    press_valid_ = false;  // a press already held at start gives nothing
  }
  if (options_.lidar_power_line >= 0) {
    auto power =
        gpio_.RequestOutput(spec(options_.lidar_power_line, options_.lidar_power_active_low),
                            /*initial=*/true, &status);
    if (power == nullptr) {
      return fail(roles[2], "request", status);
    }
    const std::lock_guard lock(power_mutex_);
    power_ = std::move(power);
  }
  error->clear();
  started_ = true;
  return true;
}

void GpioPanel::SetState(PanelState state) {
  if (state == PanelState::kSaving) {
    saving_requested_.store(true, std::memory_order_relaxed);
  }
  state_.store(state, std::memory_order_relaxed);
}

GpioPanel::Events GpioPanel::Poll(int64_t now_ns) {
  Events events;
  if (!started_ || stopped_) {
    return events;
  }
  now_ns = std::max(now_ns, last_time_ns_);
  if (button_ != nullptr) {
    ReadButton(now_ns, &events);
  }
  last_time_ns_ = now_ns;
  if (led_ != nullptr) {
    DriveLed(now_ns);
  }
  return events;
}

void GpioPanel::ReadButton(int64_t now_ns, Events* events) {
  for (int i = 0; i < kMaxEdgesPerPoll; ++i) {
    hal::GpioEvent edge;
    const GpioStatus status = button_->WaitEdge(0, &edge);
    if (status == GpioStatus::kTimeout) {
      break;
    }
    if (status != GpioStatus::kOk) {
      CountError();
      break;
    }
    const int64_t time_ns = std::clamp(edge.timestamp_ns, last_time_ns_, now_ns);
    last_time_ns_ = time_ns;
    Observe(edge.rising, time_ns, events);
  }
  // The level now: catches changes whose events were lost (a full queue) or not read yet.
  bool active = false;
  if (button_->Get(&active) == GpioStatus::kOk) {
    Observe(active, now_ns, events);
  } else {
    CountError();
  }
  Settle(now_ns, events);
}

void GpioPanel::Observe(bool active, int64_t time_ns, Events* events) {
  Settle(time_ns, events);
  if (active == observed_) {
    return;
  }
  observed_ = active;
  if (pending_) {
    // Back to the debounced level before debounce_ns: a bounce.
    pending_ = false;
    bounces_ignored_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  pending_ = true;
  pending_since_ns_ = time_ns;
}

void GpioPanel::Settle(int64_t time_ns, Events* events) {
  if (!pending_ || time_ns - pending_since_ns_ < options_.debounce_ns) {
    return;
  }
  pending_ = false;
  stable_ = observed_;
  if (stable_) {
    press_valid_ = true;
    press_start_ns_ = pending_since_ns_;
    return;
  }
  if (!press_valid_) {
    return;  // released a press that began before Start()
  }
  press_valid_ = false;
  presses_.fetch_add(1, std::memory_order_relaxed);
  if (pending_since_ns_ - press_start_ns_ >= options_.long_press_ns) {
    long_presses_.fetch_add(1, std::memory_order_relaxed);
    events->new_map = true;
  } else {
    events->save_map = true;
  }
}

void GpioPanel::DriveLed(int64_t now_ns) {
  const PanelState state = state_.load(std::memory_order_relaxed);
  if (saving_requested_.exchange(false, std::memory_order_relaxed)) {
    saving_until_ns_ = now_ns + kSavingMinShowNs;
    saving_hold_ = true;
  }
  PanelState shown = state;
  if (state == PanelState::kMapping && saving_hold_ && now_ns < saving_until_ns_) {
    shown = PanelState::kSaving;
  } else if (state != PanelState::kSaving) {
    saving_hold_ = false;
  }
  if (!shown_valid_ || shown != shown_) {
    shown_ = shown;
    shown_since_ns_ = now_ns;
    shown_valid_ = true;
  }
  const bool on = LedOn(shown_, now_ns - shown_since_ns_);
  if (led_level_valid_ && on == led_level_) {
    return;
  }
  if (led_->Set(on) == GpioStatus::kOk) {
    led_level_ = on;
    led_level_valid_ = true;
  } else {
    CountError();  // led_level_ keeps the last level set: the next Poll() tries again
  }
}

bool GpioPanel::LedOn(PanelState state, int64_t since_ns) {
  since_ns = std::max<int64_t>(since_ns, 0);
  switch (state) {
    case PanelState::kStarting:
      return since_ns % kStartingPeriodNs < kStartingPeriodNs / 2;
    case PanelState::kMapping:
      return true;
    case PanelState::kDegraded:
      return since_ns % kDegradedPeriodNs < kDegradedPeriodNs / 2;
    case PanelState::kLidarFault:
      return since_ns % kLidarFaultPeriodNs < kLidarFaultPeriodNs / 2;
    case PanelState::kSaving:
      return since_ns % kSavingPeriodNs >= kSavingFlickerNs;
    case PanelState::kStopped:
      return false;
  }
  return false;
}

void GpioPanel::SetLidarPower(bool on) {
  const std::lock_guard lock(power_mutex_);
  if (power_ == nullptr) {
    return;
  }
  if (power_->Set(on) != GpioStatus::kOk) {
    CountError();
  }
}

void GpioPanel::Stop() {
  if (!started_ || stopped_) {
    return;
  }
  stopped_ = true;
  state_.store(PanelState::kStopped, std::memory_order_relaxed);
  if (led_ != nullptr) {
    if (led_->Set(false) != GpioStatus::kOk) {
      CountError();
    }
    led_.reset();
  }
  button_.reset();
}

GpioPanel::Counters GpioPanel::counters() const {
  return Counters{
      .presses = presses_.load(std::memory_order_relaxed),
      .long_presses = long_presses_.load(std::memory_order_relaxed),
      .bounces_ignored = bounces_ignored_.load(std::memory_order_relaxed),
      .gpio_errors = gpio_errors_.load(std::memory_order_relaxed),
  };
}

}  // namespace app
