#include "sim_hal/limo_base_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "sim_hal/sim_can_bus.h"
#include "sim_hal/sim_clock.h"
#include "sim_hal/sim_serial_port.h"

namespace sim {
namespace {

constexpr int64_t kMs = 1'000'000;

// The host side, written out by hand from the reference (no driver code in sim_hal tests).
hal::CanFrame Frame(uint32_t id, std::array<uint8_t, 8> data) {
  hal::CanFrame f;
  f.id = id;
  f.dlc = 8;
  f.data = data;
  return f;
}
hal::CanFrame Enable() { return Frame(0x421, {0x01, 0, 0, 0, 0, 0, 0, 0}); }
hal::CanFrame Motion(int16_t mm_per_s, int16_t mrad_per_s) {
  const auto v = static_cast<uint16_t>(mm_per_s);
  const auto w = static_cast<uint16_t>(mrad_per_s);
  return Frame(0x111, {static_cast<uint8_t>(v >> 8), static_cast<uint8_t>(v & 0xFF),
                       static_cast<uint8_t>(w >> 8), static_cast<uint8_t>(w & 0xFF), 0, 0, 0, 0});
}
int16_t I16(const hal::CanFrame& f, int at) {
  return static_cast<int16_t>(static_cast<uint16_t>((f.data[at] << 8) | f.data[at + 1]));
}
int32_t I32(const hal::CanFrame& f, int at) {
  return static_cast<int32_t>((static_cast<uint32_t>(f.data[at]) << 24) |
                              (static_cast<uint32_t>(f.data[at + 1]) << 16) |
                              (static_cast<uint32_t>(f.data[at + 2]) << 8) | f.data[at + 3]);
}

struct Rig {
  explicit Rig(const LimoBaseModelOptions& o = {})
      : bus(clock, SimCanBus::Options{8, 1024}),
        base_end(bus.AddEndpoint()),
        host(bus.AddEndpoint()),
        model(base_end, o) {}
  // Runs the model in 1 ms steps up to `until_ns`, collecting what the host receives.
  void RunUntil(int64_t until_ns) {
    while (clock.NowNs() < until_ns) {
      clock.AdvanceNs(kMs);
      model.Step(clock.NowNs());
      hal::CanFrame f;
      while (host.Receive(&f, 0) == hal::CanStatus::kOk) received.push_back(f);
    }
  }
  std::vector<hal::CanFrame> Of(uint32_t id) const {
    std::vector<hal::CanFrame> out;
    for (const auto& f : received) {
      if (f.id == id) out.push_back(f);
    }
    return out;
  }
  SimClock clock;
  SimCanBus bus;
  SimCanEndpoint& base_end;
  SimCanEndpoint& host;
  LimoBaseModel model;
  std::vector<hal::CanFrame> received;
};

TEST(LimoBaseModel, OptionsAreValidated) {
  EXPECT_TRUE(Validate(LimoBaseModelOptions{}).empty());
  LimoBaseModelOptions o;
  o.linear_slip = 1.0;
  EXPECT_NE(Validate(o).find("linear_slip"), std::string_view::npos);
  o = {};
  o.imu_period_ns = -1;
  EXPECT_FALSE(Validate(o).empty());
}

TEST(LimoBaseModel, EmitsAtRealisticRates) {
  Rig rig;
  rig.RunUntil(1000 * kMs);
  EXPECT_EQ(rig.Of(0x211).size(), 10u);
  EXPECT_EQ(rig.Of(0x221).size(), 50u);
  EXPECT_EQ(rig.Of(0x311).size(), 50u);
  EXPECT_EQ(rig.Of(0x321).size(), 100u);
  EXPECT_EQ(rig.Of(0x322).size(), 100u);
  EXPECT_EQ(rig.Of(0x323).size(), 100u);
  const auto sys = rig.Of(0x211).front();
  EXPECT_EQ(sys.data[1], 0x00);                   // standby at power-up
  EXPECT_EQ(I16(sys, 2), 123);                    // 12.3 V
  EXPECT_EQ(I16(rig.Of(0x321).front(), 4), 981);  // gravity on z
  // Frames carry the bus clock's time.
  EXPECT_EQ(rig.Of(0x221)[1].timestamp_ns - rig.Of(0x221)[0].timestamp_ns, 20 * kMs);
}

TEST(LimoBaseModel, IgnoresMotionUntilCommandModeThenObeysWithAccelerationLimits) {
  Rig rig;
  ASSERT_EQ(rig.host.Send(Motion(500, 0)), hal::CanStatus::kOk);
  rig.RunUntil(100 * kMs);
  EXPECT_EQ(rig.model.counters().ignored_commands, 1u);
  EXPECT_DOUBLE_EQ(rig.model.truth().x_m, 0.0);
  ASSERT_EQ(rig.host.Send(Enable()), hal::CanStatus::kOk);
  rig.RunUntil(200 * kMs);
  EXPECT_EQ(rig.model.control_mode(), 0x01);
  EXPECT_EQ(rig.Of(0x211).back().data[1], 0x01);
  // 0.5 m/s at 1 m/s^2: 0.5 s of ramp; keep commanding for 1 s.
  for (int i = 0; i < 50; ++i) {
    ASSERT_EQ(rig.host.Send(Motion(500, 0)), hal::CanStatus::kOk);
    rig.RunUntil(rig.clock.NowNs() + 20 * kMs);
    if (i == 10) {
      EXPECT_NEAR(rig.model.truth().wheel_linear_mps, 0.2, 0.021);
    }
  }
  const auto t = rig.model.truth();
  EXPECT_NEAR(t.wheel_linear_mps, 0.5, 1e-9);
  // Ramp 0.125 m plus 0.5 s at 0.5 m/s = 0.375 m (give or take the first step).
  EXPECT_NEAR(t.x_m, 0.375, 0.002);
  EXPECT_NEAR(t.left_m, t.x_m, 1e-9);
  EXPECT_EQ(I16(rig.Of(0x221).back(), 0), 500);
  EXPECT_NEAR(I32(rig.Of(0x311).back(), 0) * 0.001, t.left_m, 0.021);
}

TEST(LimoBaseModel, StopsByItselfWhenCommandsStopFor500ms) {
  Rig rig;
  ASSERT_EQ(rig.host.Send(Enable()), hal::CanStatus::kOk);
  ASSERT_EQ(rig.host.Send(Motion(300, 200)), hal::CanStatus::kOk);
  rig.RunUntil(400 * kMs);
  EXPECT_NEAR(rig.model.truth().wheel_linear_mps, 0.3, 1e-9);
  EXPECT_EQ(rig.model.counters().command_timeouts, 0u);
  rig.RunUntil(502 * kMs);
  EXPECT_EQ(rig.model.counters().command_timeouts, 1u);
  rig.RunUntil(1500 * kMs);
  EXPECT_DOUBLE_EQ(rig.model.truth().wheel_linear_mps, 0.0);
  EXPECT_DOUBLE_EQ(rig.model.truth().wheel_angular_radps, 0.0);
  EXPECT_EQ(I16(rig.Of(0x221).back(), 0), 0);
}

TEST(LimoBaseModel, ASilentBaseSendsNothingIgnoresCommandsAndResumes) {
  Rig rig;
  ASSERT_EQ(rig.host.Send(Enable()), hal::CanStatus::kOk);
  ASSERT_EQ(rig.host.Send(Motion(300, 0)), hal::CanStatus::kOk);
  rig.RunUntil(400 * kMs);
  EXPECT_NEAR(rig.model.truth().wheel_linear_mps, 0.3, 1e-9);
  rig.model.SetSilent(true);
  rig.received.clear();
  // Commands keep coming but are ignored: the 500 ms timeout stops the base.
  for (int i = 0; i < 50; ++i) {
    ASSERT_EQ(rig.host.Send(Motion(300, 0)), hal::CanStatus::kOk);
    rig.RunUntil(rig.clock.NowNs() + 20 * kMs);
  }
  EXPECT_TRUE(rig.received.empty());
  EXPECT_EQ(rig.model.counters().silent_ignored_frames, 50u);
  EXPECT_EQ(rig.model.counters().command_timeouts, 1u);
  EXPECT_DOUBLE_EQ(rig.model.truth().wheel_linear_mps, 0.0);
  const double x = rig.model.truth().x_m;
  EXPECT_GT(x, 0.1);  // it moved on until the timeout
  rig.model.SetSilent(false);
  ASSERT_EQ(rig.host.Send(Motion(300, 0)), hal::CanStatus::kOk);
  rig.RunUntil(rig.clock.NowNs() + 100 * kMs);
  EXPECT_GE(rig.Of(0x211).size(), 1u);
  EXPECT_GE(rig.Of(0x221).size(), 5u);
  EXPECT_GT(rig.model.truth().wheel_linear_mps, 0.05);
}

TEST(LimoBaseModel, TheRemoteTakesControl) {
  Rig rig;
  ASSERT_EQ(rig.host.Send(Enable()), hal::CanStatus::kOk);
  rig.RunUntil(10 * kMs);
  rig.model.SetRemoteControl(true);
  rig.model.SetRemoteVelocity(0.2, 0.0);
  ASSERT_EQ(rig.host.Send(Motion(-500, 0)), hal::CanStatus::kOk);
  ASSERT_EQ(rig.host.Send(Enable()), hal::CanStatus::kOk);
  rig.RunUntil(1000 * kMs);
  EXPECT_EQ(rig.model.control_mode(), 0x03);
  EXPECT_EQ(rig.Of(0x211).back().data[1], 0x03);
  EXPECT_NEAR(rig.model.truth().wheel_linear_mps, 0.2, 1e-9);  // the remote's, not ours
  EXPECT_EQ(rig.model.counters().ignored_commands, 1u);
  rig.model.SetRemoteControl(false);
  rig.RunUntil(1200 * kMs);
  EXPECT_EQ(rig.Of(0x211).back().data[1], 0x00);
}

TEST(LimoBaseModel, SlipBiasAndErrorsShowInTheFrames) {
  LimoBaseModelOptions o;
  o.angular_slip = 0.2;
  o.gyro_bias_radps = 0.01;
  Rig rig(o);
  rig.model.SetErrorCode(0x0102);
  ASSERT_EQ(rig.host.Send(Enable()), hal::CanStatus::kOk);
  for (int i = 0; i < 100; ++i) {
    ASSERT_EQ(rig.host.Send(Motion(0, 1000)), hal::CanStatus::kOk);
    rig.RunUntil(rig.clock.NowNs() + 20 * kMs);
  }
  const auto t = rig.model.truth();
  EXPECT_NEAR(t.wheel_angular_radps, 1.0, 1e-9);
  EXPECT_NEAR(t.angular_radps, 0.8, 1e-9);
  // Wheels: right - left = track * wheel rotation; the body turned 20 % less.
  EXPECT_NEAR((t.right_m - t.left_m) / 0.172 * 0.8, t.heading_rad, 1e-6);
  // Gyro z in 0.01 deg/s: (0.8 + 0.01) rad/s = 46.41 deg/s.
  EXPECT_EQ(I16(rig.Of(0x322).back(), 4), 4641);
  EXPECT_EQ(rig.Of(0x211).back().data[4], 0x01);
  EXPECT_EQ(rig.Of(0x211).back().data[5], 0x02);
}

TEST(LimoBaseModel, SpeaksTheUartBridgeFraming) {
  SimClock clock;
  SimSerialLink link;
  ASSERT_EQ(link.host().Open("/dev/ttyTHS1", 460800), hal::SerialStatus::kOk);
  LimoBaseModel model(link.device(), {});
  // 0x421 command mode, then 0x111 0.2 m/s 0.5 rad/s, with garbage and a bad frame before.
  const std::vector<uint8_t> host_bytes = {0x00, 0x55, 0x0E, 0x01, 0x11, 0x00, 0xC8, 0x01,
                                           0xF4, 0,    0,    0,    0,    0x00, 0xBE,  // bad sum
                                           0x55, 0x0E, 0x04, 0x21, 0x01, 0,    0,    0,
                                           0,    0,    0,    0,    0x00, 0x01, 0x55, 0x0E,
                                           0x01, 0x11, 0x00, 0xC8, 0x01, 0xF4, 0,    0,
                                           0,    0,    0x00, 0xBD};
  ASSERT_EQ(link.host().Write(host_bytes).status, hal::SerialStatus::kOk);
  std::vector<uint8_t> rx;
  for (int i = 0; i < 300; ++i) {
    clock.AdvanceNs(kMs);
    model.Step(clock.NowNs());
    std::array<uint8_t, 256> buf{};
    const auto r = link.host().Read(buf, 0);
    rx.insert(rx.end(), buf.begin(), buf.begin() + static_cast<long>(r.bytes));
  }
  EXPECT_EQ(model.counters().motion_commands, 1u);
  EXPECT_EQ(model.counters().uart_checksum_errors, 1u);
  EXPECT_EQ(model.control_mode(), 0x01);
  EXPECT_NEAR(model.truth().wheel_linear_mps, 0.2, 1e-9);
  // Everything it sent is 14-byte frames with good checksums.
  ASSERT_EQ(rx.size() % 14, 0u);
  ASSERT_GT(rx.size(), 14u * 100);
  int motion_frames = 0;
  for (std::size_t at = 0; at < rx.size(); at += 14) {
    ASSERT_EQ(rx[at], 0x55);
    ASSERT_EQ(rx[at + 1], 0x0E);
    unsigned sum = 0;
    for (int k = 4; k < 12; ++k) sum += rx[at + k];
    EXPECT_EQ(rx[at + 13], sum & 0xFF);
    motion_frames += rx[at + 2] == 0x02 && rx[at + 3] == 0x21;
  }
  EXPECT_EQ(motion_frames, 15);
}

}  // namespace
}  // namespace sim
