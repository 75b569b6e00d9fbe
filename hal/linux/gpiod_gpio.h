#ifndef LIMO_HAL_LINUX_GPIOD_GPIO_H_
#define LIMO_HAL_LINUX_GPIOD_GPIO_H_

// hal::GpiodGpio: hal::Gpio on the Linux GPIO character devices through libgpiod v1.6
// (the gpiod.h C API). Lines are found by chip and offset (gpiod_chip_open_lookup: a chip
// name "gpiochip0", a path "/dev/gpiochip0", a label or a number) or by name on one chip
// (gpiod_chip_find_line) or on every chip (gpiod_line_find), and requested with the
// consumer "limo-mapper" (hal::kGpioConsumer), active-low when the spec says so.
// Edge events are in logical terms (rising = became active) with the kernel's timestamp,
// CLOCK_MONOTONIC on the kernels we support (5.7 and later).
// A failed request leaves a message naming the chip or line in last_error().
//
// Units: nanoseconds. Threads: Request*() from one thread at a time; each line object from
// one thread. Ownership: each line object owns its chip handle and releases the line when
// destroyed; GpiodGpio itself holds nothing and may be destroyed before the lines.
// Allocates: Request*() only (the line objects); Set/Get/WaitEdge never.

#include <array>
#include <cstddef>
#include <memory>
#include <string_view>

#include "hal/gpio.h"

namespace hal {

class GpiodGpio final : public Gpio {
 public:
  static constexpr std::size_t kMaxMessage = 256;

  GpiodGpio() = default;
  GpiodGpio(const GpiodGpio&) = delete;
  GpiodGpio& operator=(const GpiodGpio&) = delete;

  [[nodiscard]] std::unique_ptr<GpioOutputLine> RequestOutput(const GpioLineSpec& spec,
                                                              bool initial,
                                                              GpioStatus* status) override;
  [[nodiscard]] std::unique_ptr<GpioInputLine> RequestInput(const GpioLineSpec& spec, GpioEdge edge,
                                                            GpioStatus* status) override;

  // Why the last request failed ("" after a success).
  [[nodiscard]] std::string_view last_error() const { return message_.data(); }

 private:
  struct Found;
  // Finds the line of `spec`; on failure returns kNoChip/kNoLine/kInvalidArgument/kIoError
  // and writes the message.
  [[nodiscard]] GpioStatus Find(const GpioLineSpec& spec, Found* found);
  void SetMessage(const char* format, ...) __attribute__((format(printf, 2, 3)));

  std::array<char, kMaxMessage> message_{};
};

}  // namespace hal

#endif  // LIMO_HAL_LINUX_GPIOD_GPIO_H_
