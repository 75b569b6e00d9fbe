#include "sim_hal/sim_gpio.h"

#include <algorithm>
#include <chrono>

#include "core/check.h"

namespace sim {

using hal::GpioStatus;

namespace {

// "gpiochip0" and "/dev/gpiochip0" name the same chip.
[[nodiscard]] std::string_view ChipName(std::string_view chip) {
  constexpr std::string_view kDev = "/dev/";
  if (chip.substr(0, kDev.size()) == kDev) {
    chip.remove_prefix(kDev.size());
  }
  return chip;
}

void SetStatus(GpioStatus* status, GpioStatus value) {
  if (status != nullptr) {
    *status = value;
  }
}

}  // namespace

class SimGpio::OutputLine final : public hal::GpioOutputLine {
 public:
  OutputLine(SimGpio* gpio, int line) : gpio_(gpio), line_(line) {}
  ~OutputLine() override { gpio_->Release(line_); }
  OutputLine(const OutputLine&) = delete;
  OutputLine& operator=(const OutputLine&) = delete;

  GpioStatus Set(bool active) override {
    std::lock_guard lock(gpio_->mutex_);
    Line& line = gpio_->lines_[line_];
    line.level = active != line.active_low;
    return GpioStatus::kOk;
  }

 private:
  SimGpio* const gpio_;
  const int line_;
};

class SimGpio::InputLine final : public hal::GpioInputLine {
 public:
  InputLine(SimGpio* gpio, int line) : gpio_(gpio), line_(line) {}
  ~InputLine() override { gpio_->Release(line_); }
  InputLine(const InputLine&) = delete;
  InputLine& operator=(const InputLine&) = delete;

  GpioStatus Get(bool* active) override {
    if (active == nullptr) {
      return GpioStatus::kInvalidArgument;
    }
    std::lock_guard lock(gpio_->mutex_);
    const Line& line = gpio_->lines_[line_];
    *active = line.level != line.active_low;
    return GpioStatus::kOk;
  }

  GpioStatus WaitEdge(int64_t timeout_ns, hal::GpioEvent* event) override {
    if (event == nullptr) {
      return GpioStatus::kInvalidArgument;
    }
    std::unique_lock lock(gpio_->mutex_);
    Line& line = gpio_->lines_[line_];
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::nanoseconds(std::max<int64_t>(timeout_ns, 0));
    while (line.event_count == 0) {
      if (timeout_ns <= 0 ||
          line.edge_ready->wait_until(lock, deadline) == std::cv_status::timeout) {
        if (line.event_count > 0) {
          break;
        }
        return GpioStatus::kTimeout;
      }
    }
    *event = line.events[line.event_head];
    line.event_head = (line.event_head + 1) % kEventCapacity;
    --line.event_count;
    return GpioStatus::kOk;
  }

 private:
  SimGpio* const gpio_;
  const int line_;
};

int SimGpio::AddLine(std::string_view chip, int offset, std::string_view name, bool initial_level) {
  LIMO_CHECK(!chip.empty() && offset >= 0);
  std::lock_guard lock(mutex_);
  const std::string_view chip_name = ChipName(chip);
  for (const Line& line : lines_) {
    LIMO_CHECK(!(line.chip == chip_name && line.offset == offset));
  }
  Line line;
  line.chip = std::string(chip_name);
  line.offset = offset;
  line.name = std::string(name);
  line.level = initial_level;
  line.edge_ready = std::make_unique<std::condition_variable>();
  lines_.push_back(std::move(line));
  return static_cast<int>(lines_.size() - 1);
}

void SimGpio::SetBusy(int line, bool busy) {
  std::lock_guard lock(mutex_);
  LIMO_CHECK(line >= 0 && static_cast<std::size_t>(line) < lines_.size());
  lines_[line].busy = busy;
}

bool SimGpio::Level(int line) const {
  std::lock_guard lock(mutex_);
  LIMO_CHECK(line >= 0 && static_cast<std::size_t>(line) < lines_.size());
  return lines_[line].level;
}

bool SimGpio::Requested(int line) const {
  std::lock_guard lock(mutex_);
  LIMO_CHECK(line >= 0 && static_cast<std::size_t>(line) < lines_.size());
  return lines_[line].requested;
}

uint64_t SimGpio::dropped_events(int line) const {
  std::lock_guard lock(mutex_);
  LIMO_CHECK(line >= 0 && static_cast<std::size_t>(line) < lines_.size());
  return lines_[line].dropped;
}

void SimGpio::Drive(int index, bool level) {
  const int64_t now = clock_.NowNs();
  std::lock_guard lock(mutex_);
  LIMO_CHECK(index >= 0 && static_cast<std::size_t>(index) < lines_.size());
  Line& line = lines_[index];
  if (line.requested && line.output) {
    return;  // an output drives the line itself
  }
  if (line.level == level) {
    return;
  }
  line.level = level;
  if (!line.requested) {
    return;
  }
  const bool rising = level != line.active_low;  // became active
  const bool wanted = line.edge == hal::GpioEdge::kBoth ||
                      (line.edge == hal::GpioEdge::kRising && rising) ||
                      (line.edge == hal::GpioEdge::kFalling && !rising);
  if (!wanted) {
    return;
  }
  if (line.event_count == kEventCapacity) {
    ++line.dropped;
    return;
  }
  line.events[(line.event_head + line.event_count) % kEventCapacity] = {rising, now};
  ++line.event_count;
  line.edge_ready->notify_all();
}

int SimGpio::ClaimLocked(const hal::GpioLineSpec& spec, GpioStatus* status) {
  const std::string_view chip = ChipName(spec.chip);
  int found = -1;
  if (spec.offset >= 0) {
    if (chip.empty()) {
      SetStatus(status, GpioStatus::kInvalidArgument);
      return -1;
    }
    bool chip_exists = false;
    for (std::size_t i = 0; i < lines_.size(); ++i) {
      if (lines_[i].chip == chip) {
        chip_exists = true;
        if (lines_[i].offset == spec.offset) {
          found = static_cast<int>(i);
        }
      }
    }
    if (!chip_exists) {
      SetStatus(status, GpioStatus::kNoChip);
      return -1;
    }
  } else {
    if (spec.name.empty()) {
      SetStatus(status, GpioStatus::kInvalidArgument);
      return -1;
    }
    bool chip_exists = chip.empty();
    for (std::size_t i = 0; i < lines_.size(); ++i) {
      if (!chip.empty() && lines_[i].chip != chip) {
        continue;
      }
      chip_exists = true;
      if (lines_[i].name == spec.name) {
        found = static_cast<int>(i);
        break;
      }
    }
    if (!chip_exists) {
      SetStatus(status, GpioStatus::kNoChip);
      return -1;
    }
  }
  if (found < 0) {
    SetStatus(status, GpioStatus::kNoLine);
    return -1;
  }
  Line& line = lines_[found];
  if (line.busy || line.requested) {
    SetStatus(status, GpioStatus::kBusy);
    return -1;
  }
  line.requested = true;
  line.active_low = spec.active_low;
  line.event_head = 0;
  line.event_count = 0;
  SetStatus(status, GpioStatus::kOk);
  return found;
}

void SimGpio::Release(int line) {
  std::lock_guard lock(mutex_);
  lines_[line].requested = false;
  lines_[line].output = false;
}

std::unique_ptr<hal::GpioOutputLine> SimGpio::RequestOutput(const hal::GpioLineSpec& spec,
                                                            bool initial, GpioStatus* status) {
  std::lock_guard lock(mutex_);
  const int index = ClaimLocked(spec, status);
  if (index < 0) {
    return nullptr;
  }
  Line& line = lines_[index];
  line.output = true;
  line.level = initial != line.active_low;
  return std::make_unique<OutputLine>(this, index);
}

std::unique_ptr<hal::GpioInputLine> SimGpio::RequestInput(const hal::GpioLineSpec& spec,
                                                          hal::GpioEdge edge, GpioStatus* status) {
  std::lock_guard lock(mutex_);
  const int index = ClaimLocked(spec, status);
  if (index < 0) {
    return nullptr;
  }
  Line& line = lines_[index];
  line.output = false;
  line.edge = edge;
  return std::make_unique<InputLine>(this, index);
}

}  // namespace sim
