#include "hal/linux/gpiod_gpio.h"

#include <gtest/gtest.h>

#include <string>

namespace hal {
namespace {

// The paths reachable without a gpiochip (no gpio-sim on the build machine).

TEST(GpiodGpioTest, MissingChipByOffsetIsNoChipAndNamed) {
  GpiodGpio gpio;
  GpioStatus status = GpioStatus::kOk;
  auto line = gpio.RequestOutput(GpioLineSpec{.chip = "gpiochip_limo_missing", .offset = 3}, false,
                                 &status);
  EXPECT_EQ(line, nullptr);
  EXPECT_EQ(status, GpioStatus::kNoChip);
  EXPECT_NE(gpio.last_error().find("gpiochip_limo_missing"), std::string_view::npos)
      << gpio.last_error();
}

TEST(GpiodGpioTest, MissingChipByPathAndByNameIsNoChip) {
  GpiodGpio gpio;
  GpioStatus status = GpioStatus::kOk;
  EXPECT_EQ(gpio.RequestInput(GpioLineSpec{.chip = "/dev/gpiochip_limo_missing", .offset = 0},
                              GpioEdge::kBoth, &status),
            nullptr);
  EXPECT_EQ(status, GpioStatus::kNoChip);
  EXPECT_NE(gpio.last_error().find("/dev/gpiochip_limo_missing"), std::string_view::npos);
  status = GpioStatus::kOk;
  EXPECT_EQ(gpio.RequestInput(GpioLineSpec{.chip = "gpiochip_limo_missing", .name = "button"},
                              GpioEdge::kRising, &status),
            nullptr);
  EXPECT_EQ(status, GpioStatus::kNoChip);
}

TEST(GpiodGpioTest, BadSpecsAreInvalidArgument) {
  GpiodGpio gpio;
  GpioStatus status = GpioStatus::kOk;
  EXPECT_EQ(gpio.RequestOutput(GpioLineSpec{}, false, &status), nullptr);
  EXPECT_EQ(status, GpioStatus::kInvalidArgument);
  EXPECT_FALSE(gpio.last_error().empty());
  status = GpioStatus::kOk;
  EXPECT_EQ(gpio.RequestInput(GpioLineSpec{.offset = 4}, GpioEdge::kBoth, &status), nullptr);
  EXPECT_EQ(status, GpioStatus::kInvalidArgument);
  EXPECT_NE(gpio.last_error().find("4"), std::string_view::npos);
}

TEST(GpiodGpioTest, UnknownLineNameOnEveryChipIsNoLine) {
  GpiodGpio gpio;
  GpioStatus status = GpioStatus::kOk;
  EXPECT_EQ(gpio.RequestInput(GpioLineSpec{.name = "limo-no-such-line"}, GpioEdge::kBoth, &status),
            nullptr);
  EXPECT_EQ(status, GpioStatus::kNoLine);
  EXPECT_NE(gpio.last_error().find("limo-no-such-line"), std::string_view::npos);
}

TEST(GpiodGpioTest, NullStatusIsAllowed) {
  GpiodGpio gpio;
  EXPECT_EQ(gpio.RequestOutput(GpioLineSpec{}, false, nullptr), nullptr);
}

}  // namespace
}  // namespace hal
