// Google Benchmark of tmini::ScanParser: bytes per second on a long valid stream and on the
// same stream with 1 % of its bytes corrupted. Run:
//   build/<dir>/drivers/tmini_lidar/tmini_scan_parser_benchmark

#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <span>
#include <vector>

#include "drivers/tmini_lidar/packet_encoder.h"
#include "drivers/tmini_lidar/scan_parser.h"

namespace {

// About 1 MB of packets as the device sends them: a zero packet, then 40-sample packets.
std::vector<uint8_t> MakeStream(double corrupt_fraction) {
  std::mt19937 rng(42);
  std::vector<uint8_t> stream;
  std::array<uint8_t, tmini::kMaxPacketSize> out{};
  const double step = 360.0 * 10.0 / 4000.0;
  double angle = 0.0;
  while (stream.size() < (1u << 20)) {
    const bool zero = angle < step * 40 && stream.size() % 2 == 0;
    const int n = zero ? 1 : 40;
    std::array<tmini::RawSample, 40> samples{};
    for (int i = 0; i < n; ++i) {
      samples[i] = {static_cast<uint8_t>(rng()),
                    tmini::EncodeSampleWord(static_cast<uint16_t>(rng() % 12000), 2)};
    }
    const double last = std::fmod(angle + step * (n - 1), 360.0);
    const std::size_t size =
        tmini::EncodeScanPacket(zero ? 0xC9 : 0xB0, tmini::EncodeAngleField(angle),
                                tmini::EncodeAngleField(last), std::span(samples).first(n), out);
    stream.insert(stream.end(), out.begin(), out.begin() + size);
    angle = std::fmod(angle + step * n, 360.0);
  }
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (uint8_t& b : stream) {
    if (u(rng) < corrupt_fraction) b ^= static_cast<uint8_t>(1 + rng() % 255);
  }
  return stream;
}

class CountingSink : public tmini::PacketSink {
 public:
  void OnPacket(const tmini::ScanPacket& p) override { samples += p.sample_count; }
  uint64_t samples = 0;
};

void Run(benchmark::State& state, double corrupt_fraction) {
  const std::vector<uint8_t> stream = MakeStream(corrupt_fraction);
  const std::size_t chunk = static_cast<std::size_t>(state.range(0));
  tmini::ScanParser parser;
  CountingSink sink;
  for (auto _ : state) {
    for (std::size_t pos = 0; pos < stream.size(); pos += chunk) {
      const std::size_t n = std::min(chunk, stream.size() - pos);
      parser.Feed(std::span(stream).subspan(pos, n), 0, sink);
    }
    benchmark::DoNotOptimize(sink.samples);
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * stream.size()));
  state.counters["checksum_errors_per_pass"] = benchmark::Counter(
      static_cast<double>(parser.counters().checksum_errors), benchmark::Counter::kAvgIterations);
}

void BM_ValidStream(benchmark::State& state) { Run(state, 0.0); }
void BM_CorruptedStream(benchmark::State& state) { Run(state, 0.01); }

BENCHMARK(BM_ValidStream)->Arg(64)->Arg(4096);
BENCHMARK(BM_CorruptedStream)->Arg(64)->Arg(4096);

}  // namespace

BENCHMARK_MAIN();
