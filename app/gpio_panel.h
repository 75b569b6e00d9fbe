#ifndef LIMO_APP_GPIO_PANEL_H_
#define LIMO_APP_GPIO_PANEL_H_

// app::GpioPanel: the daemon's optional GPIO panel ([gpio] in the config): a status LED that
// blinks the daemon's state, a save-map button (short press: save the map; long press: start
// a new map) and a lidar power enable (switched on at Start(), power-cycled on request).
// Every line is optional (offset -1: not used); all lines sit on one chip.
//
// LED patterns (the phase starts when the panel first shows the state, so a state always
// begins with its "on" part, except kSaving which begins with its flicker):
//   kStarting   2 Hz blink       250 ms on, 250 ms off
//   kMapping    steady on
//   kDegraded   0.5 Hz blink     1 s on, 1 s off (chassis silent)
//   kLidarFault 5 Hz blink       100 ms on, 100 ms off
//   kSaving     on with a flicker: 100 ms off, then 400 ms on, repeating; shown for at least
//               kSavingMinShowNs (one flicker period) even if the daemon goes back to
//               kMapping sooner, so a fast save is still seen; any other state cuts it short
//   kStopped    off
//
// Button: the line is read through its edge events (with the HAL's timestamps) plus a level
// read on every Poll() that resynchronises after lost events. A level change counts once it
// has held for >= debounce_ns; a change undone sooner is a bounce (bounces_ignored). A
// debounced press gives its event when it is released: save_map when it was held for less
// than long_press_ns, new_map otherwise. A button already held at Start() gives nothing
// when it is released. Several presses finished within one Poll() report once.
//
// Lidar power: Start() requests the line driven on. SetLidarPower() switches it. Stop() and
// the destructor leave the power line as it is (on, unless SetLidarPower(false) was the last
// call), so stopping or restarting the daemon does not power-cycle the lidar; the line is
// released at destruction, where the kernel keeps its last level on common GPIO chips.
//
// Errors: a line that cannot be requested fails Start() with a message naming the role,
// chip and offset; later GPIO failures (Set, Get, WaitEdge) are counted in gpio_errors and
// retried on the next Poll(), never fatal.
//
// Units: nanoseconds, on the clock of the HAL's edge timestamps (CLOCK_MONOTONIC for
// hal::GpiodGpio; edge times later than now_ns are taken as now_ns).
// Ownership: holds a reference to `gpio`, which must outlive the panel; owns its lines.
// Threads: Start(), Poll() and Stop() from one thread at a time (the polling thread, or the
// owner before that thread starts and after it ends); SetState(), state(), SetLidarPower()
// and counters() from any thread.
// Allocates: Start() only (the line objects, the error message); never after.

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>

#include "hal/gpio.h"

namespace app {

enum class PanelState : uint8_t {
  kStarting,
  kMapping,
  kDegraded,  // chassis silent
  kLidarFault,
  kSaving,
  kStopped,
};

[[nodiscard]] std::string_view ToString(PanelState state);

struct GpioPanelOptions {
  std::string chip = "gpiochip0";  // "gpiochip0", "/dev/gpiochip0", a label or a number
  int status_led_line = -1;        // line offsets on `chip`; -1: not used
  bool status_led_active_low = false;
  int save_button_line = -1;
  bool save_button_active_low = true;  // pressed pulls the line low
  int lidar_power_line = -1;
  bool lidar_power_active_low = false;
  int64_t debounce_ns = 30'000'000;       // >= 0
  int64_t long_press_ns = 3'000'000'000;  // > debounce_ns
};

class GpioPanel {
 public:
  // LED pattern timing (see the header comment).
  static constexpr int64_t kStartingPeriodNs = 500'000'000;
  static constexpr int64_t kDegradedPeriodNs = 2'000'000'000;
  static constexpr int64_t kLidarFaultPeriodNs = 200'000'000;
  static constexpr int64_t kSavingPeriodNs = 500'000'000;
  static constexpr int64_t kSavingFlickerNs = 100'000'000;  // off, at the start of a period
  static constexpr int64_t kSavingMinShowNs = kSavingPeriodNs;

  struct Events {
    bool save_map = false;  // a short press was released
    bool new_map = false;   // a long press was released
  };

  struct Counters {
    uint64_t presses = 0;          // debounced presses released (short and long)
    uint64_t long_presses = 0;     // of those, held >= long_press_ns
    uint64_t bounces_ignored = 0;  // level changes undone within debounce_ns
    uint64_t gpio_errors = 0;      // failed Set/Get/WaitEdge calls after Start()
  };

  GpioPanel(hal::Gpio& gpio, const GpioPanelOptions& options);
  ~GpioPanel();
  GpioPanel(const GpioPanel&) = delete;
  GpioPanel& operator=(const GpioPanel&) = delete;

  // Checks the options, requests the configured lines (LED off, button with both edges,
  // lidar power on) and reads the button's level. On failure releases what it requested,
  // sets *error (naming the option, or the role, chip and line that failed, e.g. "cannot
  // request the save button line 5 on gpiochip0: GPIO line busy"; the caller adds its own
  // "gpio: " context) and returns false. Call once (again only after a failure).
  [[nodiscard]] bool Start(std::string* error);

  // The state the LED shows from the next Poll(). Any thread.
  void SetState(PanelState state);
  [[nodiscard]] PanelState state() const { return state_.load(std::memory_order_relaxed); }

  // Call every <= 20 ms from one thread with the current time: drives the LED pattern and
  // reads the button. Returns the button events finished since the last call. Does nothing
  // before Start() or after Stop().
  Events Poll(int64_t now_ns);

  // Switches the lidar power enable (true = powered). Without a power line: does nothing.
  // Any thread. A failure is counted in gpio_errors.
  void SetLidarPower(bool on);

  // Switches the LED off and releases the LED and button lines; leaves the lidar power line
  // as it is (see the header comment). Idempotent.
  void Stop();

  [[nodiscard]] Counters counters() const;

  // Whether the LED is lit in `state`, `since_ns` after the panel began showing it.
  [[nodiscard]] static bool LedOn(PanelState state, int64_t since_ns);

 private:
  void ReadButton(int64_t now_ns, Events* events);
  // The button's logical level became `active` at time_ns (an observed, not yet debounced
  // change).
  void Observe(bool active, int64_t time_ns, Events* events);
  // Commits the pending level if it has held for debounce_ns by time_ns.
  void Settle(int64_t time_ns, Events* events);
  void DriveLed(int64_t now_ns);
  void CountError() { gpio_errors_.fetch_add(1, std::memory_order_relaxed); }

  hal::Gpio& gpio_;
  const GpioPanelOptions options_;

  std::unique_ptr<hal::GpioOutputLine> led_;
  std::unique_ptr<hal::GpioInputLine> button_;
  std::mutex power_mutex_;  // guards power_
  std::unique_ptr<hal::GpioOutputLine> power_;
  bool started_ = false;
  bool stopped_ = false;

  std::atomic<PanelState> state_{PanelState::kStarting};
  std::atomic<bool> saving_requested_{false};  // SetState(kSaving) since the last Poll()

  // Poll() thread only.
  PanelState shown_ = PanelState::kStarting;
  int64_t shown_since_ns_ = 0;
  bool shown_valid_ = false;     // false until the first Poll()
  int64_t saving_until_ns_ = 0;  // with saving_hold_: show kSaving over kMapping until then
  bool saving_hold_ = false;
  bool led_level_ = false;  // what the LED line was last set to (logical)
  bool led_level_valid_ = false;

  bool observed_ = false;         // the last level seen (events or reads)
  bool stable_ = false;           // the debounced level
  bool pending_ = false;          // observed_ != stable_: a change waiting for debounce_ns
  int64_t pending_since_ns_ = 0;  // when observed_ took its value
  int64_t last_time_ns_ = 0;      // the latest time seen, so times never go backwards
  bool press_valid_ = false;      // the current press began after Start()
  int64_t press_start_ns_ = 0;

  std::atomic<uint64_t> presses_{0};
  std::atomic<uint64_t> long_presses_{0};
  std::atomic<uint64_t> bounces_ignored_{0};
  std::atomic<uint64_t> gpio_errors_{0};
};

}  // namespace app

#endif  // LIMO_APP_GPIO_PANEL_H_
