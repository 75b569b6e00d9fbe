#include "hal/linux/gpiod_gpio.h"

#include <gpiod.h>

#include <cerrno>
#include <cstdarg>
#include <cstdio>
#include <cstring>

namespace hal {

namespace {

// kGpioConsumer as a C string for libgpiod.
constexpr char kConsumer[] = "limo-mapper";
static_assert(std::string_view(kConsumer) == kGpioConsumer);

void SetStatus(GpioStatus* status, GpioStatus value) {
  if (status != nullptr) {
    *status = value;
  }
}

[[nodiscard]] GpioStatus RequestErrorStatus(int error) {
  return error == EBUSY ? GpioStatus::kBusy : GpioStatus::kIoError;
}

// Owns a requested line and the chip it belongs to.
class LineHandle {
 public:
  LineHandle(gpiod_chip* chip, gpiod_line* line) : chip_(chip), line_(line) {}
  ~LineHandle() {
    gpiod_line_release(line_);
    gpiod_chip_close(chip_);
  }
  LineHandle(const LineHandle&) = delete;
  LineHandle& operator=(const LineHandle&) = delete;
  [[nodiscard]] gpiod_line* line() const { return line_; }

 private:
  gpiod_chip* const chip_;
  gpiod_line* const line_;
};

class GpiodOutputLine final : public GpioOutputLine {
 public:
  GpiodOutputLine(gpiod_chip* chip, gpiod_line* line) : handle_(chip, line) {}
  GpioStatus Set(bool active) override {
    return gpiod_line_set_value(handle_.line(), active ? 1 : 0) == 0 ? GpioStatus::kOk
                                                                     : GpioStatus::kIoError;
  }

 private:
  LineHandle handle_;
};

class GpiodInputLine final : public GpioInputLine {
 public:
  GpiodInputLine(gpiod_chip* chip, gpiod_line* line) : handle_(chip, line) {}

  GpioStatus Get(bool* active) override {
    if (active == nullptr) {
      return GpioStatus::kInvalidArgument;
    }
    const int value = gpiod_line_get_value(handle_.line());
    if (value < 0) {
      return GpioStatus::kIoError;
    }
    *active = value == 1;
    return GpioStatus::kOk;
  }

  GpioStatus WaitEdge(int64_t timeout_ns, GpioEvent* event) override {
    if (event == nullptr) {
      return GpioStatus::kInvalidArgument;
    }
    const int64_t t = timeout_ns > 0 ? timeout_ns : 0;
    const timespec ts{static_cast<time_t>(t / 1'000'000'000), static_cast<long>(t % 1'000'000'000)};
    const int ready = gpiod_line_event_wait(handle_.line(), &ts);
    if (ready == 0) {
      return GpioStatus::kTimeout;
    }
    if (ready < 0) {
      return GpioStatus::kIoError;
    }
    gpiod_line_event e{};
    if (gpiod_line_event_read(handle_.line(), &e) != 0) {
      return GpioStatus::kIoError;
    }
    event->rising = e.event_type == GPIOD_LINE_EVENT_RISING_EDGE;
    event->timestamp_ns = static_cast<int64_t>(e.ts.tv_sec) * 1'000'000'000 + e.ts.tv_nsec;
    return GpioStatus::kOk;
  }

 private:
  LineHandle handle_;
};

}  // namespace

struct GpiodGpio::Found {
  gpiod_chip* chip = nullptr;
  gpiod_line* line = nullptr;
};

void GpiodGpio::SetMessage(const char* format, ...) {
  va_list args;
  va_start(args, format);
  std::vsnprintf(message_.data(), message_.size(), format, args);
  va_end(args);
}

GpioStatus GpiodGpio::Find(const GpioLineSpec& spec, Found* found) {
  message_[0] = '\0';
  if (spec.offset >= 0) {
    if (spec.chip.empty()) {
      SetMessage("GPIO line offset %d given without a chip", spec.offset);
      return GpioStatus::kInvalidArgument;
    }
    gpiod_chip* chip = gpiod_chip_open_lookup(spec.chip.c_str());
    if (chip == nullptr) {
      SetMessage("GPIO chip '%s' not found: %s", spec.chip.c_str(), std::strerror(errno));
      return GpioStatus::kNoChip;
    }
    gpiod_line* line = gpiod_chip_get_line(chip, static_cast<unsigned>(spec.offset));
    if (line == nullptr) {
      SetMessage("GPIO chip '%s' has no line %d", spec.chip.c_str(), spec.offset);
      gpiod_chip_close(chip);
      return GpioStatus::kNoLine;
    }
    *found = {chip, line};
    return GpioStatus::kOk;
  }
  if (spec.name.empty()) {
    SetMessage("GPIO line spec names neither an offset nor a line name");
    return GpioStatus::kInvalidArgument;
  }
  if (!spec.chip.empty()) {
    gpiod_chip* chip = gpiod_chip_open_lookup(spec.chip.c_str());
    if (chip == nullptr) {
      SetMessage("GPIO chip '%s' not found: %s", spec.chip.c_str(), std::strerror(errno));
      return GpioStatus::kNoChip;
    }
    errno = 0;
    gpiod_line* line = gpiod_chip_find_line(chip, spec.name.c_str());
    if (line == nullptr) {
      const int error = errno;
      gpiod_chip_close(chip);
      if (error == ENOENT || error == 0) {
        SetMessage("GPIO chip '%s' has no line named '%s'", spec.chip.c_str(), spec.name.c_str());
        return GpioStatus::kNoLine;
      }
      SetMessage("GPIO chip '%s': looking for '%s': %s", spec.chip.c_str(), spec.name.c_str(),
                 std::strerror(error));
      return GpioStatus::kIoError;
    }
    *found = {chip, line};
    return GpioStatus::kOk;
  }
  errno = 0;
  gpiod_line* line = gpiod_line_find(spec.name.c_str());
  if (line == nullptr) {
    const int error = errno;
    if (error == ENOENT || error == 0) {
      SetMessage("no GPIO chip has a line named '%s'", spec.name.c_str());
      return GpioStatus::kNoLine;
    }
    SetMessage("looking for GPIO line '%s': %s", spec.name.c_str(), std::strerror(error));
    return GpioStatus::kIoError;
  }
  *found = {gpiod_line_get_chip(line), line};
  return GpioStatus::kOk;
}

std::unique_ptr<GpioOutputLine> GpiodGpio::RequestOutput(const GpioLineSpec& spec, bool initial,
                                                         GpioStatus* status) {
  Found found;
  const GpioStatus s = Find(spec, &found);
  if (s != GpioStatus::kOk) {
    SetStatus(status, s);
    return nullptr;
  }
  const int flags = spec.active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0;
  if (gpiod_line_request_output_flags(found.line, kConsumer, flags, initial ? 1 : 0) != 0) {
    const int error = errno;
    SetMessage("GPIO line '%s' (offset %u): request as output: %s",
               gpiod_line_name(found.line) != nullptr ? gpiod_line_name(found.line) : "",
               gpiod_line_offset(found.line), std::strerror(error));
    gpiod_chip_close(found.chip);
    SetStatus(status, RequestErrorStatus(error));
    return nullptr;
  }
  SetStatus(status, GpioStatus::kOk);
  return std::make_unique<GpiodOutputLine>(found.chip, found.line);
}

std::unique_ptr<GpioInputLine> GpiodGpio::RequestInput(const GpioLineSpec& spec, GpioEdge edge,
                                                       GpioStatus* status) {
  Found found;
  const GpioStatus s = Find(spec, &found);
  if (s != GpioStatus::kOk) {
    SetStatus(status, s);
    return nullptr;
  }
  const int flags = spec.active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0;
  int r = -1;
  switch (edge) {
    case GpioEdge::kRising:
      r = gpiod_line_request_rising_edge_events_flags(found.line, kConsumer, flags);
      break;
    case GpioEdge::kFalling:
      r = gpiod_line_request_falling_edge_events_flags(found.line, kConsumer, flags);
      break;
    case GpioEdge::kBoth:
      r = gpiod_line_request_both_edges_events_flags(found.line, kConsumer, flags);
      break;
  }
  if (r != 0) {
    const int error = errno;
    const char* name = gpiod_line_name(found.line);
    SetMessage("GPIO line '%s' (offset %u): request for edge events: %s",
               name != nullptr ? name : "", gpiod_line_offset(found.line), std::strerror(error));
    gpiod_chip_close(found.chip);
    SetStatus(status, RequestErrorStatus(error));
    return nullptr;
  }
  SetStatus(status, GpioStatus::kOk);
  return std::make_unique<GpiodInputLine>(found.chip, found.line);
}

}  // namespace hal
