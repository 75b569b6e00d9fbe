#ifndef LIMO_HAL_GPIO_H_
#define LIMO_HAL_GPIO_H_

// hal::Gpio: output lines (a status LED, a lidar power enable) and input lines with edge
// events (a save-map button). Implementations: hal::GpiodGpio (libgpiod v1.6),
// sim::SimGpio.
//
// Units: timeouts and event times in nanoseconds. Threads: one thread per line.
// Allocates: Request*() only (configure and start phases); Set/Get/WaitEdge never.

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

namespace hal {

enum class GpioStatus : uint8_t {
  kOk,
  kTimeout,  // no edge within the timeout
  kNoChip,   // the chip does not exist
  kNoLine,   // no line of that offset or name
  kBusy,     // the line is held by another consumer
  kInvalidArgument,
  kIoError,
};

[[nodiscard]] constexpr std::string_view ToString(GpioStatus s) {
  switch (s) {
    case GpioStatus::kOk:
      return "ok";
    case GpioStatus::kTimeout:
      return "timeout";
    case GpioStatus::kNoChip:
      return "no such GPIO chip";
    case GpioStatus::kNoLine:
      return "no such GPIO line";
    case GpioStatus::kBusy:
      return "GPIO line busy";
    case GpioStatus::kInvalidArgument:
      return "invalid argument";
    case GpioStatus::kIoError:
      return "I/O error";
  }
  return "unknown";
}

// A line by chip and offset, or by name (offset < 0) on any chip (chip empty) or one chip.
struct GpioLineSpec {
  std::string chip;  // "gpiochip0", "/dev/gpiochip0", or empty with a name
  int offset = -1;
  std::string name;
  bool active_low = false;
};

enum class GpioEdge : uint8_t { kRising, kFalling, kBoth };

struct GpioEvent {
  bool rising = false;
  int64_t timestamp_ns = 0;
};

class GpioOutputLine {
 public:
  virtual ~GpioOutputLine() = default;
  [[nodiscard]] virtual GpioStatus Set(bool active) = 0;
};

class GpioInputLine {
 public:
  virtual ~GpioInputLine() = default;
  [[nodiscard]] virtual GpioStatus Get(bool* active) = 0;
  // Waits up to `timeout_ns` for an edge of the kind requested.
  [[nodiscard]] virtual GpioStatus WaitEdge(int64_t timeout_ns, GpioEvent* event) = 0;
};

class Gpio {
 public:
  virtual ~Gpio() = default;
  // Returns nullptr and sets *status on failure.
  [[nodiscard]] virtual std::unique_ptr<GpioOutputLine> RequestOutput(const GpioLineSpec& spec,
                                                                      bool initial,
                                                                      GpioStatus* status) = 0;
  [[nodiscard]] virtual std::unique_ptr<GpioInputLine> RequestInput(const GpioLineSpec& spec,
                                                                    GpioEdge edge,
                                                                    GpioStatus* status) = 0;
};

// The consumer name every line is requested with.
inline constexpr std::string_view kGpioConsumer = "limo-mapper";

}  // namespace hal

#endif  // LIMO_HAL_GPIO_H_
