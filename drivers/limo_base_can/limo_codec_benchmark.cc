// Throughput of the chassis wire path: UART framing, payload decode and encode, and the
// chassis' frame handling (decode, state, odometry, queue). The LIMO sends about 600
// frames/s (0x211 at 10 Hz, 0x221 and 0x311 at 50 Hz, three IMU frames at 100 Hz).

#include <benchmark/benchmark.h>

#include <array>
#include <cstdint>
#include <vector>

#include "drivers/limo_base_can/chassis.h"
#include "drivers/limo_base_can/limo_codec.h"
#include "drivers/limo_base_can/uart_frame.h"

namespace {

// A stream of the base's feedback frames in their usual mix.
std::vector<uint8_t> FeedbackStream(int frames) {
  std::vector<uint8_t> out;
  for (int i = 0; i < frames; ++i) {
    limo::Message m;
    switch (i % 6) {
      case 0:
        m = limo::MotionState{0.2 + 0.001 * (i % 100), 0.5, 0.0, 0.0};
        break;
      case 1:
        m = limo::WheelOdometry{0.004 * i, 0.0041 * i};
        break;
      case 2:
        m = limo::ImuAccel{0.1, 0.0, 9.81, static_cast<uint8_t>(i)};
        break;
      case 3:
        m = limo::ImuGyro{0.0, 0.0, 0.5, static_cast<uint8_t>(i)};
        break;
      case 4:
        m = limo::ImuEuler{0.01 * (i % 300), 0.0, 0.0, static_cast<uint8_t>(i)};
        break;
      default:
        m = limo::SystemState{0, 1, 12.3, 0, 0, static_cast<uint8_t>(i)};
        break;
    }
    const auto f = limo::Encode(m);
    limo::UartFrame u;
    u.id = static_cast<uint16_t>(f->id);
    u.data = f->data;
    const auto bytes = limo::EncodeUartFrame(u);
    out.insert(out.end(), bytes.begin(), bytes.end());
  }
  return out;
}

void BM_UartParse(benchmark::State& state) {
  const std::vector<uint8_t> stream = FeedbackStream(6000);
  uint64_t frames = 0;
  for (auto _ : state) {
    limo::UartFrameParser parser;
    parser.Feed(stream, [&](const limo::UartFrame& f) { benchmark::DoNotOptimize(f.id); });
    frames += parser.counters().frames;
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * stream.size()));
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_UartParse);

std::vector<hal::CanFrame> FeedbackFrames(int n) {
  const std::vector<uint8_t> stream = FeedbackStream(n);
  std::vector<hal::CanFrame> frames;
  limo::UartFrameParser parser;
  int64_t t = 0;
  parser.Feed(stream, [&](const limo::UartFrame& u) {
    hal::CanFrame f;
    f.id = u.id;
    f.dlc = 8;
    f.data = u.data;
    f.timestamp_ns = (t += 1'666'667);  // 600 frames/s
    frames.push_back(f);
  });
  return frames;
}

void BM_Decode(benchmark::State& state) {
  const auto frames = FeedbackFrames(6000);
  for (auto _ : state) {
    for (const auto& f : frames) benchmark::DoNotOptimize(limo::Decode(f));
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * frames.size()));
}
BENCHMARK(BM_Decode);

void BM_EncodeMotionCommand(benchmark::State& state) {
  double v = 0.0;
  for (auto _ : state) {
    v += 1e-4;
    benchmark::DoNotOptimize(limo::Encode(limo::MotionCommand{v, -v, 0.0, 0.0}));
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()));
}
BENCHMARK(BM_EncodeMotionCommand);

// A bus that only counts what is sent.
class NullBus final : public hal::CanBus {
 public:
  hal::CanStatus Send(const hal::CanFrame&) override { return hal::CanStatus::kOk; }
  hal::CanStatus Receive(hal::CanFrame*, int64_t) override { return hal::CanStatus::kTimeout; }
  hal::CanStatus SetFilters(std::span<const hal::CanFilter>) override {
    return hal::CanStatus::kOk;
  }
  hal::CanBusState state() const override { return hal::CanBusState::kActive; }
  hal::CanCounters counters() const override { return {}; }
};

void BM_ChassisHandleFrame(benchmark::State& state) {
  const auto frames = FeedbackFrames(6000);
  NullBus bus;
  for (auto _ : state) {
    state.PauseTiming();
    limo::Chassis chassis(bus, {});
    state.ResumeTiming();
    core::OdometrySample s;
    for (const auto& f : frames) {
      chassis.HandleFrame(f);
      while (chassis.PopOdometry(&s)) benchmark::DoNotOptimize(s.x_m);
    }
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * frames.size()));
}
BENCHMARK(BM_ChassisHandleFrame);

}  // namespace

BENCHMARK_MAIN();
