#include "app/gpio_panel.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>

#include "sim_hal/sim_clock.h"
#include "sim_hal/sim_gpio.h"

namespace app {
namespace {

using hal::GpioStatus;

constexpr int64_t kMs = 1'000'000;
constexpr int kLedOffset = 3;
constexpr int kButtonOffset = 5;
constexpr int kPowerOffset = 7;

// hal::Gpio over a SimGpio whose lines fail every call while `fail` is set.
class FaultyGpio final : public hal::Gpio {
 public:
  explicit FaultyGpio(hal::Gpio& inner) : inner_(inner) {}
  std::atomic<bool> fail{false};

  std::unique_ptr<hal::GpioOutputLine> RequestOutput(const hal::GpioLineSpec& spec, bool initial,
                                                     GpioStatus* status) override {
    auto line = inner_.RequestOutput(spec, initial, status);
    return line == nullptr ? nullptr : std::make_unique<Output>(std::move(line), &fail);
  }
  std::unique_ptr<hal::GpioInputLine> RequestInput(const hal::GpioLineSpec& spec,
                                                   hal::GpioEdge edge,
                                                   GpioStatus* status) override {
    auto line = inner_.RequestInput(spec, edge, status);
    return line == nullptr ? nullptr : std::make_unique<Input>(std::move(line), &fail);
  }

 private:
  struct Output final : hal::GpioOutputLine {
    Output(std::unique_ptr<hal::GpioOutputLine> l, std::atomic<bool>* f)
        : line(std::move(l)), fail(f) {}
    GpioStatus Set(bool active) override {
      return *fail ? GpioStatus::kIoError : line->Set(active);
    }
    std::unique_ptr<hal::GpioOutputLine> line;
    std::atomic<bool>* fail;
  };
  struct Input final : hal::GpioInputLine {
    Input(std::unique_ptr<hal::GpioInputLine> l, std::atomic<bool>* f)
        : line(std::move(l)), fail(f) {}
    GpioStatus Get(bool* active) override {
      return *fail ? GpioStatus::kIoError : line->Get(active);
    }
    GpioStatus WaitEdge(int64_t timeout_ns, hal::GpioEvent* event) override {
      return *fail ? GpioStatus::kIoError : line->WaitEdge(timeout_ns, event);
    }
    std::unique_ptr<hal::GpioInputLine> line;
    std::atomic<bool>* fail;
  };
  hal::Gpio& inner_;
};

class GpioPanelTest : public ::testing::Test {
 protected:
  void SetUp() override {
    led_ = gpio_.AddLine("gpiochip0", kLedOffset, "status-led");
    // Pulled up: an active-low button idles high.
    button_ = gpio_.AddLine("gpiochip0", kButtonOffset, "save-button", /*initial_level=*/true);
    power_ = gpio_.AddLine("gpiochip0", kPowerOffset, "lidar-power");
    options_.status_led_line = kLedOffset;
    options_.save_button_line = kButtonOffset;
    options_.lidar_power_line = kPowerOffset;
  }

  std::unique_ptr<GpioPanel> Started(hal::Gpio& gpio) {
    auto panel = std::make_unique<GpioPanel>(gpio, options_);
    std::string error;
    EXPECT_TRUE(panel->Start(&error)) << error;
    return panel;
  }
  std::unique_ptr<GpioPanel> Started() { return Started(gpio_); }

  // The button's physical level at time t (the edge is stamped with t).
  void DriveButton(int64_t t, bool level) {
    clock_.SetNs(t);
    gpio_.Drive(button_, level);
  }

  // Polls every 10 ms over [from, to) and returns the events seen, or-ed together.
  GpioPanel::Events PollSpan(GpioPanel& panel, int64_t from, int64_t to, int* save_count = nullptr,
                             int* new_count = nullptr) {
    GpioPanel::Events all;
    for (int64_t t = from; t < to; t += 10 * kMs) {
      const GpioPanel::Events e = panel.Poll(t);
      all.save_map |= e.save_map;
      all.new_map |= e.new_map;
      if (save_count != nullptr && e.save_map) ++*save_count;
      if (new_count != nullptr && e.new_map) ++*new_count;
    }
    return all;
  }

  sim::SimClock clock_;
  sim::SimGpio gpio_{clock_};
  int led_ = -1;
  int button_ = -1;
  int power_ = -1;
  GpioPanelOptions options_;
};

// Enters `state` at t0 and checks the LED at every 10 ms against `expected(ms since t0)`.
template <typename Expected>
void CheckPattern(GpioPanel& panel, sim::SimGpio& gpio, int led, PanelState state, int64_t t0,
                  int64_t span_ms, Expected expected) {
  panel.SetState(state);
  for (int64_t ms = 0; ms < span_ms; ms += 10) {
    panel.Poll(t0 + ms * kMs);
    ASSERT_EQ(gpio.Level(led), expected(ms)) << ToString(state) << " at " << ms << " ms";
  }
}

TEST_F(GpioPanelTest, StartingBlinksAt2Hz) {
  auto panel = Started();
  EXPECT_FALSE(gpio_.Level(led_));  // requested off
  CheckPattern(*panel, gpio_, led_, PanelState::kStarting, 1000 * kMs, 1500,
               [](int64_t ms) { return ms % 500 < 250; });
}

TEST_F(GpioPanelTest, MappingIsSteadyOn) {
  auto panel = Started();
  CheckPattern(*panel, gpio_, led_, PanelState::kMapping, 0, 3000, [](int64_t) { return true; });
}

TEST_F(GpioPanelTest, DegradedBlinksAtHalfHz) {
  auto panel = Started();
  panel->SetState(PanelState::kMapping);
  panel->Poll(0);
  CheckPattern(*panel, gpio_, led_, PanelState::kDegraded, 70 * kMs, 4500,
               [](int64_t ms) { return ms % 2000 < 1000; });
}

TEST_F(GpioPanelTest, LidarFaultBlinksAt5Hz) {
  auto panel = Started();
  CheckPattern(*panel, gpio_, led_, PanelState::kLidarFault, 5 * kMs, 1000,
               [](int64_t ms) { return ms % 200 < 100; });
}

TEST_F(GpioPanelTest, SavingIsOnWithAShortOffFlicker) {
  auto panel = Started();
  panel->SetState(PanelState::kMapping);
  panel->Poll(0);
  ASSERT_TRUE(gpio_.Level(led_));
  CheckPattern(*panel, gpio_, led_, PanelState::kSaving, 20 * kMs, 1500,
               [](int64_t ms) { return ms % 500 >= 100; });
}

TEST_F(GpioPanelTest, StoppedIsOff) {
  auto panel = Started();
  panel->SetState(PanelState::kMapping);
  panel->Poll(0);
  ASSERT_TRUE(gpio_.Level(led_));
  CheckPattern(*panel, gpio_, led_, PanelState::kStopped, 10 * kMs, 1000,
               [](int64_t) { return false; });
}

TEST_F(GpioPanelTest, PatternPhaseRestartsOnEachStateChange) {
  auto panel = Started();
  panel->SetState(PanelState::kLidarFault);
  panel->Poll(0);
  panel->Poll(150 * kMs);  // off part of the 5 Hz blink
  ASSERT_FALSE(gpio_.Level(led_));
  panel->SetState(PanelState::kStarting);
  panel->Poll(160 * kMs);  // a new state starts with its on part
  EXPECT_TRUE(gpio_.Level(led_));
  panel->Poll(400 * kMs);
  EXPECT_TRUE(gpio_.Level(led_));  // 240 ms into the 250 ms on part
  panel->Poll(420 * kMs);
  EXPECT_FALSE(gpio_.Level(led_));
}

TEST_F(GpioPanelTest, AFastSaveIsStillShownForOneFlicker) {
  auto panel = Started();
  panel->SetState(PanelState::kMapping);
  panel->Poll(0);
  // The save begins and ends between two polls.
  panel->SetState(PanelState::kSaving);
  panel->SetState(PanelState::kMapping);
  panel->Poll(10 * kMs);
  EXPECT_FALSE(gpio_.Level(led_));  // the flicker
  panel->Poll(100 * kMs);
  EXPECT_FALSE(gpio_.Level(led_));
  panel->Poll(110 * kMs);
  EXPECT_TRUE(gpio_.Level(led_));
  panel->Poll(500 * kMs);
  EXPECT_TRUE(gpio_.Level(led_));
  panel->Poll(510 * kMs);  // the hold is over: steady on, no second flicker
  EXPECT_TRUE(gpio_.Level(led_));
  PollSpan(*panel, 520 * kMs, 1500 * kMs);
  EXPECT_TRUE(gpio_.Level(led_));

  // A fault cuts the hold short.
  panel->SetState(PanelState::kSaving);
  panel->SetState(PanelState::kMapping);
  panel->Poll(2000 * kMs);
  EXPECT_FALSE(gpio_.Level(led_));
  panel->SetState(PanelState::kLidarFault);
  panel->Poll(2150 * kMs);
  EXPECT_TRUE(gpio_.Level(led_));  // the fault pattern starts on
  panel->Poll(2260 * kMs);
  EXPECT_FALSE(gpio_.Level(led_));
  panel->SetState(PanelState::kMapping);
  panel->Poll(2270 * kMs);  // back to mapping: the cancelled hold does not come back
  EXPECT_TRUE(gpio_.Level(led_));
  panel->Poll(2290 * kMs);
  EXPECT_TRUE(gpio_.Level(led_));
}

TEST_F(GpioPanelTest, ShortPressSavesOnRelease) {
  auto panel = Started();
  panel->Poll(0);
  DriveButton(100 * kMs, false);                                  // pressed
  EXPECT_FALSE(PollSpan(*panel, 100 * kMs, 600 * kMs).save_map);  // nothing while held
  DriveButton(600 * kMs, true);                                   // released
  int saves = 0;
  int news = 0;
  PollSpan(*panel, 600 * kMs, 1000 * kMs, &saves, &news);
  EXPECT_EQ(saves, 1);
  EXPECT_EQ(news, 0);
  EXPECT_EQ(panel->counters().presses, 1u);
  EXPECT_EQ(panel->counters().long_presses, 0u);
  EXPECT_EQ(panel->counters().bounces_ignored, 0u);
}

TEST_F(GpioPanelTest, LongPressStartsANewMapOnRelease) {
  auto panel = Started();
  panel->Poll(0);
  DriveButton(100 * kMs, false);
  // Held past long_press_ns: still nothing until the release.
  EXPECT_FALSE(PollSpan(*panel, 100 * kMs, 3500 * kMs).new_map);
  DriveButton(3500 * kMs, true);
  int saves = 0;
  int news = 0;
  PollSpan(*panel, 3500 * kMs, 3800 * kMs, &saves, &news);
  EXPECT_EQ(saves, 0);
  EXPECT_EQ(news, 1);
  EXPECT_EQ(panel->counters().presses, 1u);
  EXPECT_EQ(panel->counters().long_presses, 1u);
}

TEST_F(GpioPanelTest, LongPressThresholdIsInclusive) {
  options_.long_press_ns = 1000 * kMs;
  auto panel = Started();
  panel->Poll(0);
  DriveButton(100 * kMs, false);
  DriveButton(1099 * kMs, true);  // held 999 ms
  GpioPanel::Events e = PollSpan(*panel, 1100 * kMs, 1300 * kMs);
  EXPECT_TRUE(e.save_map);
  EXPECT_FALSE(e.new_map);
  DriveButton(2000 * kMs, false);
  DriveButton(3000 * kMs, true);  // held exactly 1000 ms
  e = PollSpan(*panel, 3000 * kMs, 3300 * kMs);
  EXPECT_FALSE(e.save_map);
  EXPECT_TRUE(e.new_map);
}

TEST_F(GpioPanelTest, BouncesAreIgnoredAndCounted) {
  auto panel = Started();
  panel->Poll(0);
  // A bouncy press: contacts chatter for 7 ms, then hold.
  DriveButton(100 * kMs, false);
  DriveButton(102 * kMs, true);
  DriveButton(104 * kMs, false);
  DriveButton(105 * kMs, true);
  DriveButton(107 * kMs, false);
  int saves = 0;
  PollSpan(*panel, 110 * kMs, 400 * kMs, &saves);
  // A bouncy release.
  DriveButton(400 * kMs, true);
  DriveButton(401 * kMs, false);
  DriveButton(403 * kMs, true);
  PollSpan(*panel, 410 * kMs, 700 * kMs, &saves);
  EXPECT_EQ(saves, 1);
  EXPECT_EQ(panel->counters().presses, 1u);
  EXPECT_EQ(panel->counters().bounces_ignored, 3u);  // 102, 105 (press); 401 (release)

  // A 20 ms glitch (below the 30 ms debounce) is not a press, even seen by two polls.
  DriveButton(1000 * kMs, false);
  panel->Poll(1005 * kMs);
  panel->Poll(1015 * kMs);
  DriveButton(1020 * kMs, true);
  PollSpan(*panel, 1020 * kMs, 1500 * kMs, &saves);
  EXPECT_EQ(saves, 1);
  EXPECT_EQ(panel->counters().presses, 1u);
  EXPECT_EQ(panel->counters().bounces_ignored, 4u);
}

TEST_F(GpioPanelTest, PressAndReleaseBetweenTwoPollsUseTheEdgeTimes) {
  // Both edges wait in the queue; their own timestamps decide press length, not poll times.
  options_.long_press_ns = 300 * kMs;
  auto panel = Started();
  panel->Poll(0);
  DriveButton(10 * kMs, false);
  DriveButton(110 * kMs, true);  // held 100 ms
  GpioPanel::Events e = panel->Poll(2000 * kMs);
  EXPECT_TRUE(e.save_map);
  EXPECT_FALSE(e.new_map);
  DriveButton(2010 * kMs, false);
  DriveButton(2410 * kMs, true);  // held 400 ms
  e = panel->Poll(2500 * kMs);
  EXPECT_FALSE(e.save_map);
  EXPECT_TRUE(e.new_map);
}

TEST_F(GpioPanelTest, LostEdgesAreCaughtByTheLevelRead) {
  auto panel = Started();
  panel->Poll(0);
  // 17 changes overflow the 16-event queue; the newest (the final press) is dropped.
  for (int i = 0; i < 16; ++i) {
    DriveButton((10 + i) * kMs, i % 2 != 0);
  }
  DriveButton(40 * kMs, false);
  ASSERT_EQ(gpio_.dropped_events(button_), 1u);
  panel->Poll(50 * kMs);                             // the level read sees the press the queue lost
  EXPECT_EQ(panel->counters().bounces_ignored, 8u);  // the 8 queued 1 ms pulses
  EXPECT_FALSE(PollSpan(*panel, 60 * kMs, 200 * kMs).save_map);
  DriveButton(200 * kMs, true);
  EXPECT_TRUE(PollSpan(*panel, 200 * kMs, 400 * kMs).save_map);
  EXPECT_EQ(panel->counters().presses, 1u);
}

TEST_F(GpioPanelTest, ButtonHeldAtStartGivesNothingOnRelease) {
  gpio_.Drive(button_, false);  // held before start
  auto panel = Started();
  PollSpan(*panel, 0, 500 * kMs);
  DriveButton(500 * kMs, true);
  EXPECT_FALSE(PollSpan(*panel, 500 * kMs, 1000 * kMs).save_map);
  EXPECT_EQ(panel->counters().presses, 0u);
  // The next press counts.
  DriveButton(1000 * kMs, false);
  DriveButton(1200 * kMs, true);
  EXPECT_TRUE(PollSpan(*panel, 1200 * kMs, 1500 * kMs).save_map);
}

TEST_F(GpioPanelTest, ActiveHighButtonAndActiveLowOutputs) {
  options_.save_button_active_low = false;
  options_.status_led_active_low = true;
  options_.lidar_power_active_low = true;
  gpio_.Drive(button_, false);  // an active-high button idles low
  auto panel = Started();
  EXPECT_TRUE(gpio_.Level(led_));     // LED off = high
  EXPECT_FALSE(gpio_.Level(power_));  // power on = low
  panel->SetState(PanelState::kMapping);
  panel->Poll(0);
  EXPECT_FALSE(gpio_.Level(led_));  // LED on = low
  DriveButton(100 * kMs, true);     // pressed = high
  DriveButton(300 * kMs, false);
  EXPECT_TRUE(PollSpan(*panel, 300 * kMs, 600 * kMs).save_map);
  panel->SetLidarPower(false);
  EXPECT_TRUE(gpio_.Level(power_));
}

TEST_F(GpioPanelTest, ButtonPolarityFollowsActiveLow) {
  // The same physical pulse (idle high, 200 ms low) on an active-low button is a press; on
  // an active-high one it is a release of a press held at start, then a press still held.
  auto panel = Started();
  panel->Poll(0);
  DriveButton(100 * kMs, false);
  DriveButton(300 * kMs, true);
  EXPECT_TRUE(PollSpan(*panel, 300 * kMs, 600 * kMs).save_map);
  options_.save_button_active_low = false;
  sim::SimGpio other(clock_);
  const int line = other.AddLine("gpiochip0", kButtonOffset, {}, /*initial_level=*/true);
  options_.status_led_line = -1;
  options_.lidar_power_line = -1;
  auto high_idle = Started(other);  // active-high: the idle-high line reads as held
  clock_.SetNs(600 * kMs);
  other.Drive(line, false);
  clock_.SetNs(800 * kMs);
  other.Drive(line, true);
  EXPECT_FALSE(PollSpan(*high_idle, 800 * kMs, 1100 * kMs).save_map);
  EXPECT_EQ(high_idle->counters().presses, 0u);
}

TEST_F(GpioPanelTest, PowerIsOnAtStartAndLeftOnByStop) {
  auto panel = std::make_unique<GpioPanel>(gpio_, options_);
  EXPECT_FALSE(gpio_.Requested(power_));
  panel->SetLidarPower(true);  // before Start: no line, nothing happens
  EXPECT_FALSE(gpio_.Level(power_));
  std::string error;
  ASSERT_TRUE(panel->Start(&error)) << error;
  EXPECT_TRUE(gpio_.Level(power_));
  panel->SetLidarPower(false);
  EXPECT_FALSE(gpio_.Level(power_));
  panel->SetLidarPower(true);
  EXPECT_TRUE(gpio_.Level(power_));

  panel->SetState(PanelState::kMapping);
  panel->Poll(0);
  ASSERT_TRUE(gpio_.Level(led_));
  panel->Stop();
  EXPECT_FALSE(gpio_.Level(led_));
  EXPECT_FALSE(gpio_.Requested(led_));
  EXPECT_FALSE(gpio_.Requested(button_));
  EXPECT_TRUE(gpio_.Requested(power_));
  EXPECT_TRUE(gpio_.Level(power_));
  EXPECT_EQ(panel->state(), PanelState::kStopped);
  // Poll after Stop does nothing.
  DriveButton(100 * kMs, false);
  DriveButton(300 * kMs, true);
  EXPECT_FALSE(panel->Poll(400 * kMs).save_map);
  panel->Stop();  // idempotent
  panel.reset();
  EXPECT_FALSE(gpio_.Requested(power_));
  EXPECT_TRUE(gpio_.Level(power_));  // released at its last level
}

TEST_F(GpioPanelTest, FailingLineRequestNamesChipAndLineAndReleasesTheRest) {
  gpio_.SetBusy(button_, true);
  GpioPanel panel(gpio_, options_);
  std::string error;
  EXPECT_FALSE(panel.Start(&error));
  EXPECT_NE(error.find("save button"), std::string::npos) << error;
  EXPECT_NE(error.find("line 5"), std::string::npos) << error;
  EXPECT_NE(error.find("gpiochip0"), std::string::npos) << error;
  EXPECT_NE(error.find("busy"), std::string::npos) << error;
  EXPECT_FALSE(gpio_.Requested(led_));    // requested before the failure, then released
  EXPECT_FALSE(gpio_.Requested(power_));  // never touched
  EXPECT_FALSE(gpio_.Level(power_));
  EXPECT_FALSE(panel.Poll(0).save_map);

  // Start again once the line is free.
  gpio_.SetBusy(button_, false);
  ASSERT_TRUE(panel.Start(&error)) << error;
  EXPECT_TRUE(gpio_.Level(power_));
}

TEST_F(GpioPanelTest, MissingChipOrLineIsAnError) {
  options_.chip = "gpiochip4";
  GpioPanel no_chip(gpio_, options_);
  std::string error;
  EXPECT_FALSE(no_chip.Start(&error));
  EXPECT_NE(error.find("status LED line 3 on gpiochip4: no such GPIO chip"), std::string::npos)
      << error;

  options_.chip = "gpiochip0";
  options_.lidar_power_line = 9;
  GpioPanel no_line(gpio_, options_);
  EXPECT_FALSE(no_line.Start(&error));
  EXPECT_NE(error.find("lidar power line 9 on gpiochip0: no such GPIO line"), std::string::npos)
      << error;
  EXPECT_FALSE(gpio_.Requested(led_));
  EXPECT_FALSE(gpio_.Requested(button_));
}

TEST_F(GpioPanelTest, BadOptionsAreErrors) {
  struct Case {
    void (*edit)(GpioPanelOptions*);
    const char* message;
  };
  const Case cases[] = {
      {[](GpioPanelOptions* o) { o->save_button_line = kLedOffset; },
       "save_button_line and status_led_line are both line 3"},
      {[](GpioPanelOptions* o) { o->lidar_power_line = -2; }, "lidar_power_line = -2"},
      {[](GpioPanelOptions* o) { o->chip.clear(); }, "chip is empty"},
      {[](GpioPanelOptions* o) { o->debounce_ns = -1; }, "debounce time -1 ns"},
      {[](GpioPanelOptions* o) { o->long_press_ns = o->debounce_ns; },
       "long press time 30000000 ns is not longer"},
  };
  for (const Case& c : cases) {
    GpioPanelOptions options = options_;
    c.edit(&options);
    GpioPanel panel(gpio_, options);
    std::string error;
    EXPECT_FALSE(panel.Start(&error)) << c.message;
    EXPECT_NE(error.find(c.message), std::string::npos) << error;
    EXPECT_FALSE(gpio_.Requested(led_));
  }
}

TEST_F(GpioPanelTest, NoLinesIsANoOp) {
  GpioPanel panel(gpio_, GpioPanelOptions{.chip = ""});
  std::string error;
  ASSERT_TRUE(panel.Start(&error)) << error;
  panel.SetState(PanelState::kMapping);
  EXPECT_FALSE(panel.Poll(0).save_map);
  panel.SetLidarPower(false);
  EXPECT_EQ(panel.counters().gpio_errors, 0u);
  EXPECT_FALSE(gpio_.Requested(led_));
}

TEST_F(GpioPanelTest, GpioErrorsAreCountedAndRetried) {
  FaultyGpio faulty(gpio_);
  auto panel = Started(faulty);
  panel->SetState(PanelState::kMapping);
  faulty.fail = true;
  panel->Poll(0);  // LED Set, WaitEdge and Get fail
  EXPECT_EQ(panel->counters().gpio_errors, 3u);
  EXPECT_FALSE(gpio_.Level(led_));
  panel->SetLidarPower(false);
  EXPECT_EQ(panel->counters().gpio_errors, 4u);
  EXPECT_TRUE(gpio_.Level(power_));
  faulty.fail = false;
  panel->Poll(10 * kMs);  // the LED is set again once the line works
  EXPECT_TRUE(gpio_.Level(led_));
  EXPECT_EQ(panel->counters().gpio_errors, 4u);
  // The button still works after the errors.
  DriveButton(100 * kMs, false);
  DriveButton(300 * kMs, true);
  EXPECT_TRUE(PollSpan(*panel, 300 * kMs, 600 * kMs).save_map);
  faulty.fail = true;
  panel->Stop();  // the LED-off Set fails: counted
  EXPECT_EQ(panel->counters().gpio_errors, 5u);
}

TEST(GpioPanelStateTest, Names) {
  EXPECT_EQ(ToString(PanelState::kDegraded), "degraded");
  EXPECT_EQ(ToString(PanelState::kLidarFault), "lidar fault");
}

}  // namespace
}  // namespace app
