#ifndef LIMO_SIM_HAL_SIM_GPIO_H_
#define LIMO_SIM_HAL_SIM_GPIO_H_

// sim::SimGpio: GPIO chips and lines in memory. A test declares lines with AddLine()
// (chip name, offset, line name), then the code under test requests them through
// hal::Gpio by chip and offset or by name, exactly as with hal::GpiodGpio. The test reads
// output lines with Level() and drives input lines with Drive(); a level change on a
// requested input line queues an edge event (stamped with the given clock) for WaitEdge().
// A line can be marked busy (held by another consumer): requests give kBusy.
//
// Values: Level() and Drive() speak of the physical level; Set(), Get() and edge events of
// the logical (active) value, which spec.active_low inverts. A rising event means the line
// became active.
// Edge queue per line: kEventCapacity events; overflow drops the newest and counts it in
// dropped_events().
//
// Units: timestamps and timeouts in nanoseconds; WaitEdge() timeouts are real time
// (timeout 0 polls). Threads: every member is thread-safe (one mutex).
// Ownership: SimGpio must outlive the line objects it hands out; destroying a line object
// releases the line. The clock must outlive SimGpio.
// Allocates: AddLine() and Request*() only.

#include <array>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "hal/clock.h"
#include "hal/gpio.h"

namespace sim {

class SimGpio final : public hal::Gpio {
 public:
  static constexpr std::size_t kEventCapacity = 16;

  explicit SimGpio(const hal::Clock& clock) : clock_(clock) {}
  SimGpio(const SimGpio&) = delete;
  SimGpio& operator=(const SimGpio&) = delete;

  // Declares a line (chip like "gpiochip0"; name may be empty); returns its handle for the
  // test-side calls below. A duplicate chip and offset is a programmer error.
  int AddLine(std::string_view chip, int offset, std::string_view name = {},
              bool initial_level = false);
  void SetBusy(int line, bool busy);

  // Physical level of a line (what an output drives, or what a test drives on an input).
  [[nodiscard]] bool Level(int line) const;
  // Drives an input line's physical level; queues an edge when the line is requested for
  // that edge kind and the level changes.
  void Drive(int line, bool level);
  // Whether the line is requested now, and the edge events lost to a full queue.
  [[nodiscard]] bool Requested(int line) const;
  [[nodiscard]] uint64_t dropped_events(int line) const;

  [[nodiscard]] std::unique_ptr<hal::GpioOutputLine> RequestOutput(
      const hal::GpioLineSpec& spec, bool initial, hal::GpioStatus* status) override;
  [[nodiscard]] std::unique_ptr<hal::GpioInputLine> RequestInput(const hal::GpioLineSpec& spec,
                                                                 hal::GpioEdge edge,
                                                                 hal::GpioStatus* status) override;

 private:
  class OutputLine;
  class InputLine;

  struct Line {
    std::string chip;
    int offset = 0;
    std::string name;
    bool level = false;
    bool busy = false;
    bool requested = false;
    bool output = false;
    bool active_low = false;
    hal::GpioEdge edge = hal::GpioEdge::kBoth;
    std::array<hal::GpioEvent, kEventCapacity> events{};
    std::size_t event_head = 0;
    std::size_t event_count = 0;
    uint64_t dropped = 0;
    std::unique_ptr<std::condition_variable> edge_ready;  // stable address
  };

  // Finds the line of `spec` and claims it; returns its index or -1 with *status set.
  int ClaimLocked(const hal::GpioLineSpec& spec, hal::GpioStatus* status);
  void Release(int line);

  const hal::Clock& clock_;
  mutable std::mutex mutex_;
  std::vector<Line> lines_;
};

}  // namespace sim

#endif  // LIMO_SIM_HAL_SIM_GPIO_H_
