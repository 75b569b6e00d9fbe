#include "drivers/limo_base_can/limo_codec.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "drivers/limo_base_can/uart_frame.h"

namespace limo {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

std::vector<uint8_t> Hex(const std::string& text) {
  std::vector<uint8_t> out;
  std::istringstream in(text);
  std::string tok;
  while (in >> tok) out.push_back(static_cast<uint8_t>(std::stoul(tok, nullptr, 16)));
  return out;
}

// Parses one serial worked frame of §7 into a CAN frame (and checks it is exactly one).
hal::CanFrame FromSerial(const std::string& text, uint8_t* count = nullptr) {
  UartFrameParser parser;
  std::vector<UartFrame> frames;
  parser.Feed(Hex(text), [&](const UartFrame& f) { frames.push_back(f); });
  EXPECT_EQ(frames.size(), 1u) << text;
  hal::CanFrame f;
  if (frames.empty()) return f;
  f.id = frames[0].id;
  f.dlc = 8;
  f.data = frames[0].data;
  if (count) *count = frames[0].count;
  return f;
}

// Encodes a message and wraps it with `count`, as the serial bytes of the reference.
std::vector<uint8_t> ToSerial(const Message& m, uint8_t count) {
  const auto f = Encode(m);
  EXPECT_TRUE(f.has_value());
  if (!f) return {};
  UartFrame u;
  u.id = static_cast<uint16_t>(f->id);
  u.data = f->data;
  u.count = count;
  const auto bytes = EncodeUartFrame(u);
  return {bytes.begin(), bytes.end()};
}

template <typename T>
T DecodeAs(const hal::CanFrame& f) {
  const DecodeResult r = Decode(f);
  EXPECT_EQ(r.status, DecodeStatus::kOk);
  EXPECT_TRUE(std::holds_alternative<T>(r.message));
  if (!std::holds_alternative<T>(r.message)) return T{};
  return std::get<T>(r.message);
}

// §7.1
TEST(LimoCodec, MotionCommandWorkedFrames) {
  EXPECT_EQ(ToSerial(MotionCommand{0.2, 0.5, 0.0, 0.0}, 0),
            Hex("55 0E 01 11 00 C8 01 F4 00 00 00 00 00 BD"));
  EXPECT_EQ(ToSerial(MotionCommand{-0.2, -0.5, 0.0, 0.0}, 0),
            Hex("55 0E 01 11 FF 38 FE 0C 00 00 00 00 00 41"));
  EXPECT_EQ(ToSerial(MotionCommand{}, 0), Hex("55 0E 01 11 00 00 00 00 00 00 00 00 00 00"));
  // Ackermann, ROS 2 convention: the raw steering quantity 0.08722 goes out as 87.
  EXPECT_EQ(ToSerial(MotionCommand{0.2, 0.0, 0.0, 0.21542 / 2.47}, 0),
            Hex("55 0E 01 11 00 C8 00 00 00 00 00 57 00 1F"));

  const auto m = DecodeAs<MotionCommand>(FromSerial("55 0E 01 11 FF 38 FE 0C 00 00 00 00 00 41"));
  EXPECT_DOUBLE_EQ(m.linear_mps, -0.2);
  EXPECT_DOUBLE_EQ(m.angular_radps, -0.5);
  EXPECT_DOUBLE_EQ(m.lateral_mps, 0.0);
  const auto a = DecodeAs<MotionCommand>(FromSerial("55 0E 01 11 00 C8 00 00 00 00 00 57 00 1F"));
  EXPECT_DOUBLE_EQ(a.steering, 0.087);
}

TEST(LimoCodec, EncodeRoundsToNearestAndSaturates) {
  // The vendor truncates 1.005 m/s to 1004; round to nearest gives 1005.
  auto f = Encode(MotionCommand{1.005, -0.0004, 0.0006, 0.0});
  ASSERT_TRUE(f);
  EXPECT_EQ(f->data[0], 0x03);
  EXPECT_EQ(f->data[1], 0xED);  // 1005
  EXPECT_EQ(f->data[2], 0x00);  // -0.4 -> 0 (not -1)
  EXPECT_EQ(f->data[3], 0x00);
  EXPECT_EQ(f->data[5], 0x01);  // 0.6 -> 1
  // Beyond int16: saturate instead of wrapping.
  f = Encode(MotionCommand{40.0, -40.0, 1e300, -1e300});
  ASSERT_TRUE(f);
  EXPECT_EQ((std::array<uint8_t, 8>{0x7F, 0xFF, 0x80, 0x00, 0x7F, 0xFF, 0x80, 0x00}), f->data);
  // Infinity saturates as well? No: non-finite values are refused.
  EXPECT_FALSE(Encode(MotionCommand{std::numeric_limits<double>::quiet_NaN(), 0, 0, 0}));
  EXPECT_FALSE(Encode(MotionCommand{std::numeric_limits<double>::infinity(), 0, 0, 0}));
  EXPECT_FALSE(Encode(WheelOdometry{0.0, -std::numeric_limits<double>::infinity()}));
  // Odometry saturates to int32.
  f = Encode(WheelOdometry{1e12, -1e12});
  ASSERT_TRUE(f);
  EXPECT_EQ((std::array<uint8_t, 8>{0x7F, 0xFF, 0xFF, 0xFF, 0x80, 0x00, 0x00, 0x00}), f->data);
}

// §7.2
TEST(LimoCodec, ControlModeWorkedFrames) {
  EXPECT_EQ(ToSerial(ControlModeConfig{0x01, 0x00}, 0),
            Hex("55 0E 04 21 01 00 00 00 00 00 00 00 00 01"));
  EXPECT_EQ(ToSerial(ControlModeConfig{0x01, 0x01}, 0),
            Hex("55 0E 04 21 01 00 01 00 00 00 00 00 00 02"));
  EXPECT_EQ(ToSerial(VersionRequest{}, 0), Hex("55 0E 04 11 01 00 00 00 00 00 00 00 00 01"));
  const auto c =
      DecodeAs<ControlModeConfig>(FromSerial("55 0E 04 21 01 00 01 00 00 00 00 00 00 02"));
  EXPECT_EQ(c.control_mode, 0x01);
  EXPECT_EQ(c.mecanum_request, 0x01);
}

// §7.3
TEST(LimoCodec, SystemStateWorkedFrames) {
  uint8_t count = 0;
  auto s = DecodeAs<SystemState>(FromSerial("55 0E 02 11 00 01 00 7B 00 00 00 00 2A 7C", &count));
  EXPECT_EQ(count, 0x2A);
  EXPECT_EQ(s.vehicle_state, 0);
  EXPECT_EQ(s.control_mode, static_cast<uint8_t>(ControlMode::kCommand));
  EXPECT_NEAR(s.battery_v, 12.3, 1e-12);
  EXPECT_EQ(s.error_code, 0);
  EXPECT_EQ(s.motion_mode, static_cast<uint8_t>(MotionMode::kFourWheelDiff));
  EXPECT_EQ(ToSerial(s, 0x2A), Hex("55 0E 02 11 00 01 00 7B 00 00 00 00 2A 7C"));

  s = DecodeAs<SystemState>(FromSerial("55 0E 02 11 00 01 00 6F 00 02 01 00 2B 73"));
  EXPECT_NEAR(s.battery_v, 11.1, 1e-12);
  EXPECT_EQ(s.error_code, kErrorBatteryUnderVoltageWarning);
  EXPECT_EQ(s.motion_mode, static_cast<uint8_t>(MotionMode::kAckermann));
  EXPECT_EQ(ToSerial(s, 0x2B), Hex("55 0E 02 11 00 01 00 6F 00 02 01 00 2B 73"));
  std::vector<std::string> names;
  ForEachErrorName(s.error_code, [&](std::string_view n) { names.emplace_back(n); });
  EXPECT_EQ(names, std::vector<std::string>{"battery_under_voltage_warning"});
}

TEST(LimoCodec, ErrorBitsDecodeIntoNames) {
  std::vector<std::string> names;
  ForEachErrorName(
      kErrorBatteryUnderVoltageFault | kErrorMotorDriver3 | kErrorHostCommunication | 0x8000,
      [&](std::string_view n) { names.emplace_back(n); });
  EXPECT_EQ(names, (std::vector<std::string>{"battery_under_voltage_fault", "motor_driver_3_error",
                                             "host_communication_fault", "reserved_bit_15"}));
  EXPECT_EQ(ErrorBitName(2), "remote_link_lost");
  EXPECT_EQ(ErrorBitName(8), "drive_status_error");
}

// §7.4
TEST(LimoCodec, MotionStateWorkedFrames) {
  auto m = DecodeAs<MotionState>(FromSerial("55 0E 02 21 00 C8 01 F4 00 00 00 00 10 BD"));
  EXPECT_DOUBLE_EQ(m.linear_mps, 0.2);
  EXPECT_DOUBLE_EQ(m.angular_radps, 0.5);
  EXPECT_EQ(ToSerial(m, 0x10), Hex("55 0E 02 21 00 C8 01 F4 00 00 00 00 10 BD"));
  m = DecodeAs<MotionState>(FromSerial("55 0E 02 21 FF 6A FE D4 00 00 00 00 11 3B"));
  EXPECT_DOUBLE_EQ(m.linear_mps, -0.15);
  EXPECT_DOUBLE_EQ(m.angular_radps, -0.3);
  EXPECT_EQ(ToSerial(m, 0x11), Hex("55 0E 02 21 FF 6A FE D4 00 00 00 00 11 3B"));
  m = DecodeAs<MotionState>(FromSerial("55 0E 02 21 01 2C 00 00 00 00 00 78 12 A5"));
  EXPECT_DOUBLE_EQ(m.linear_mps, 0.3);
  EXPECT_DOUBLE_EQ(m.steering, 0.12);
  EXPECT_EQ(ToSerial(m, 0x12), Hex("55 0E 02 21 01 2C 00 00 00 00 00 78 12 A5"));
}

// §7.5
TEST(LimoCodec, WheelOdometryWorkedFrames) {
  auto o = DecodeAs<WheelOdometry>(FromSerial("55 0E 03 11 00 00 05 DC 00 00 05 F0 33 D6"));
  EXPECT_DOUBLE_EQ(o.left_m, 1.5);
  EXPECT_DOUBLE_EQ(o.right_m, 1.52);
  EXPECT_EQ(ToSerial(o, 0x33), Hex("55 0E 03 11 00 00 05 DC 00 00 05 F0 33 D6"));
  o = DecodeAs<WheelOdometry>(FromSerial("55 0E 03 11 FF FF FC 18 7F FF FF FF 34 8E"));
  EXPECT_DOUBLE_EQ(o.left_m, -1.0);
  EXPECT_DOUBLE_EQ(o.right_m, 2147483.647);
  EXPECT_EQ(ToSerial(o, 0x34), Hex("55 0E 03 11 FF FF FC 18 7F FF FF FF 34 8E"));
}

// §7.6
TEST(LimoCodec, ImuWorkedFrames) {
  EXPECT_EQ(ToSerial(ImuAccel{0.12, -0.05, 9.81, 0}, 0x01),
            Hex("55 0E 03 21 00 0C FF FB 03 D5 00 00 01 DE"));
  const auto a = DecodeAs<ImuAccel>(FromSerial("55 0E 03 21 00 0C FF FB 03 D5 00 00 01 DE"));
  EXPECT_NEAR(a.x_mps2, 0.12, 1e-12);
  EXPECT_NEAR(a.y_mps2, -0.05, 1e-12);
  EXPECT_NEAR(a.z_mps2, 9.81, 1e-12);

  EXPECT_EQ(ToSerial(ImuGyro{0.0, 0.0, 0.17453, 0}, 0x02),
            Hex("55 0E 03 22 00 00 00 00 03 E8 00 00 02 EB"));
  const auto g = DecodeAs<ImuGyro>(FromSerial("55 0E 03 22 00 00 00 00 03 E8 00 00 02 EB"));
  EXPECT_NEAR(g.z_radps, 10.0 * kDeg, 1e-12);  // deg/s on the wire, rad/s decoded

  EXPECT_EQ(ToSerial(ImuEuler{-45.0 * kDeg, 1.5 * kDeg, -0.25 * kDeg, 0}, 0x03),
            Hex("55 0E 03 23 EE 6C 00 96 FF E7 00 00 03 D6"));
  const auto e = DecodeAs<ImuEuler>(FromSerial("55 0E 03 23 EE 6C 00 96 FF E7 00 00 03 D6"));
  EXPECT_NEAR(e.yaw_rad, -45.0 * kDeg, 1e-12);
  EXPECT_NEAR(e.pitch_rad, 1.5 * kDeg, 1e-12);
  EXPECT_NEAR(e.roll_rad, -0.25 * kDeg, 1e-12);
}

// §7.7
TEST(LimoCodec, ActuatorWorkedFrames) {
  const auto h =
      DecodeAs<ActuatorHighSpeed>(FromSerial("55 0E 02 51 00 78 00 0F 00 01 86 A0 00 AE"));
  EXPECT_EQ(h.motor, 0);
  EXPECT_NEAR(h.speed_radps, 120.0 * 2.0 * std::numbers::pi / 60.0, 1e-12);
  EXPECT_NEAR(h.current_a, 1.5, 1e-12);
  EXPECT_EQ(h.position_pulses, 100000);
  EXPECT_EQ(ToSerial(h, 0), Hex("55 0E 02 51 00 78 00 0F 00 01 86 A0 00 AE"));

  const auto l =
      DecodeAs<ActuatorLowSpeed>(FromSerial("55 0E 02 61 00 79 00 23 1E 00 00 00 00 BA"));
  EXPECT_EQ(l.motor, 0);
  EXPECT_NEAR(l.driver_voltage_v, 12.1, 1e-12);
  EXPECT_DOUBLE_EQ(l.driver_temperature_c, 35.0);
  EXPECT_DOUBLE_EQ(l.motor_temperature_c, 30.0);
  EXPECT_EQ(l.driver_state, 0);
  EXPECT_EQ(ToSerial(l, 0), Hex("55 0E 02 61 00 79 00 23 1E 00 00 00 00 BA"));

  // Motor 4 of each kind, and a negative motor temperature.
  auto f = Encode(ActuatorLowSpeed{3, 12.0, -5.0, -12.0, 0x41});
  ASSERT_TRUE(f);
  EXPECT_EQ(f->id, 0x264u);
  const auto l4 = DecodeAs<ActuatorLowSpeed>(*f);
  EXPECT_EQ(l4.motor, 3);
  EXPECT_DOUBLE_EQ(l4.driver_temperature_c, -5.0);
  EXPECT_DOUBLE_EQ(l4.motor_temperature_c, -12.0);
  EXPECT_EQ(l4.driver_state, 0x41);
  EXPECT_FALSE(Encode(ActuatorHighSpeed{4, 0, 0, 0}));
  EXPECT_EQ(IdOf(ActuatorHighSpeed{3, 0, 0, 0}), 0x254u);
}

TEST(LimoCodec, OtherMessagesRoundTrip) {
  const std::vector<Message> messages = {
      LightCommand{true, 3, 80, 2, 0, 7},
      LightState{true, 1, 0, 3, 55, 9},
      SetMotionMode{2},
      MotionModeState{4, true},
      BmsBasic{87, 99, 11.8, -2.5, 31.4},
      BmsExtended{1, 2, 3, 0x80},
      VersionResponse{0x0102, 0x0304, 0x0205, 0x0001},
      StateReset{0x03},
      VersionText{{'V', '2', '.', '2', '-', '3', '\0', '\0'}},
      SteeringNeutral{0xEE},
      SteeringNeutralReply{0xFF},
  };
  for (const Message& m : messages) {
    const auto f = Encode(m);
    ASSERT_TRUE(f);
    const DecodeResult r = Decode(*f);
    ASSERT_EQ(r.status, DecodeStatus::kOk) << MessageName(f->id);
    ASSERT_EQ(r.message.index(), m.index());
    const auto again = Encode(r.message);
    ASSERT_TRUE(again);
    EXPECT_EQ(again->data, f->data) << MessageName(f->id);
  }
  const auto b = std::get<BmsBasic>(Decode(*Encode(messages[4])).message);
  EXPECT_NEAR(b.voltage_v, 11.8, 1e-9);
  EXPECT_NEAR(b.current_a, -2.5, 1e-9);
  EXPECT_NEAR(b.temperature_c, 31.4, 1e-9);
}

TEST(LimoCodec, UnknownIdsAndWrongLengthsAreRefused) {
  hal::CanFrame f;
  f.dlc = 8;
  f.id = 0x241;  // RC state: listed but without a layout in the reference
  EXPECT_EQ(Decode(f).status, DecodeStatus::kUnknownId);
  f.id = 0x7FF;
  EXPECT_EQ(Decode(f).status, DecodeStatus::kUnknownId);
  f.id = 0x255;  // one past the fourth actuator
  EXPECT_EQ(Decode(f).status, DecodeStatus::kUnknownId);
  f.id = kIdMotionState;
  f.dlc = 7;
  EXPECT_EQ(Decode(f).status, DecodeStatus::kWrongLength);
  f.dlc = 0;
  EXPECT_EQ(Decode(f).status, DecodeStatus::kWrongLength);
  f.dlc = 8;
  f.extended = true;
  EXPECT_EQ(Decode(f).status, DecodeStatus::kNotStandard);
  f.extended = false;
  f.error = true;
  EXPECT_EQ(Decode(f).status, DecodeStatus::kNotStandard);
  f.error = false;
  EXPECT_EQ(Decode(f).status, DecodeStatus::kOk);
  EXPECT_EQ(MessageName(0x221), "motion_state");
  EXPECT_EQ(MessageName(0x263), "actuator_low_speed_state");
  EXPECT_EQ(MessageName(0x500), "unknown");
  EXPECT_EQ(MessageName(0x4A1), "version_text");
  f.id = 0x131;  // Hunter's brake command: no layout in the reference
  EXPECT_EQ(Decode(f).status, DecodeStatus::kUnknownId);
}

}  // namespace
}  // namespace limo
