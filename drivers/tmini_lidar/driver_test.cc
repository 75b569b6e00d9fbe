// tmini::Driver's decode-only mode, ResetDecoder() and the time of bytes left pending after
// a revolution, on a port that serves given chunks (the bring-up and the read loop against
// the device model are in tests/lidar/tmini_driver_sim_test.cc).

#include "drivers/tmini_lidar/driver.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <deque>
#include <vector>

#include "drivers/tmini_lidar/packet_encoder.h"

namespace tmini {
namespace {

constexpr int64_t kMs = 1'000'000;

class FakeClock final : public hal::Clock {
 public:
  [[nodiscard]] int64_t NowNs() const override { return now_ns; }
  void SleepUntilNs(int64_t time_ns) override { now_ns = std::max(now_ns, time_ns); }
  int64_t now_ns = 0;
};

// Serves queued chunks, one per Read(), each at its own time (the clock is set to it).
class ChunkPort final : public hal::SerialPort {
 public:
  explicit ChunkPort(FakeClock& clock) : clock_(clock) {}
  struct Chunk {
    std::vector<uint8_t> bytes;
    int64_t time_ns = 0;
  };
  hal::SerialStatus Open(std::string_view, uint32_t) override { return hal::SerialStatus::kOk; }
  hal::SerialStatus Reopen() override {
    ++reopens;
    return hal::SerialStatus::kOk;
  }
  void Close() override {}
  [[nodiscard]] bool IsOpen() const override { return true; }
  [[nodiscard]] bool Disconnected() const override { return false; }
  hal::SerialResult Read(std::span<uint8_t> buffer, int64_t timeout_ns) override {
    ++reads;
    if (fail) return {hal::SerialStatus::kDisconnected, 0};
    if (chunks.empty()) {
      clock_.now_ns += std::max<int64_t>(timeout_ns, 0);
      return {hal::SerialStatus::kTimeout, 0};
    }
    Chunk& c = chunks.front();
    const std::size_t n = std::min(buffer.size(), c.bytes.size());
    std::copy_n(c.bytes.begin(), n, buffer.begin());
    clock_.now_ns = std::max(clock_.now_ns, c.time_ns);
    c.bytes.erase(c.bytes.begin(), c.bytes.begin() + static_cast<std::ptrdiff_t>(n));
    if (c.bytes.empty()) chunks.pop_front();
    return {hal::SerialStatus::kOk, n};
  }
  hal::SerialResult Write(std::span<const uint8_t> data) override {
    ++writes;
    return {hal::SerialStatus::kOk, data.size()};
  }
  void FlushInput() override { ++flushes; }
  [[nodiscard]] hal::SerialCounters counters() const override { return {}; }

  std::deque<Chunk> chunks;
  bool fail = false;
  int reads = 0;
  int writes = 0;
  int flushes = 0;
  int reopens = 0;

 private:
  FakeClock& clock_;
};

class CountingObserver final : public ByteObserver {
 public:
  void OnBytes(std::span<const uint8_t> bytes, int64_t) override { bytes_seen += bytes.size(); }
  void OnDecoderReset(int64_t time_ns) override { resets.push_back(time_ns); }
  std::size_t bytes_seen = 0;
  std::vector<int64_t> resets;
};

// `revolutions` revolutions of a 10 Hz T-mini Pro (a zero packet, then 10 packets of 40
// samples over 360 degrees), then the zero packet of the next. *packet_ends gets the stream
// offset one past each revolution's last packet.
std::vector<uint8_t> Stream(int revolutions, std::vector<std::size_t>* packet_ends) {
  std::vector<uint8_t> out;
  std::array<uint8_t, 10 + 3 * 80> packet{};
  std::array<RawSample, 40> samples{};
  auto zero = [&] {
    const std::array<RawSample, 1> z{RawSample{50, EncodeSampleWord(1000, 0)}};
    const std::size_t n =
        EncodeScanPacket(0xC9, EncodeAngleField(0.0), EncodeAngleField(0.0), z, packet);
    out.insert(out.end(), packet.begin(), packet.begin() + static_cast<std::ptrdiff_t>(n));
  };
  for (int r = 0; r < revolutions; ++r) {
    zero();
    for (int p = 0; p < 10; ++p) {
      for (int i = 0; i < 40; ++i) {
        samples[i] = {60, EncodeSampleWord(static_cast<uint16_t>(800 + 10 * r + i + p), 0)};
      }
      const double first = 36.0 * p + 0.9;
      const std::size_t n = EncodeScanPacket(0x00, EncodeAngleField(first),
                                             EncodeAngleField(first + 0.9 * 39), samples, packet);
      out.insert(out.end(), packet.begin(), packet.begin() + static_cast<std::ptrdiff_t>(n));
    }
    if (packet_ends != nullptr) packet_ends->push_back(out.size());
  }
  zero();
  return out;
}

void QueueChunks(const std::vector<uint8_t>& stream, std::size_t chunk, int64_t t0, int64_t dt,
                 ChunkPort* port) {
  for (std::size_t k = 0; k * chunk < stream.size(); ++k) {
    const std::size_t end = std::min(stream.size(), (k + 1) * chunk);
    port->chunks.push_back(
        {std::vector<uint8_t>(stream.begin() + static_cast<std::ptrdiff_t>(k * chunk),
                              stream.begin() + static_cast<std::ptrdiff_t>(end)),
         t0 + static_cast<int64_t>(k) * dt});
  }
}

// Polls until the port has served every chunk and a poll gives no scan; `advance_ns` is
// added to the clock after every poll (the time the caller spends elsewhere).
std::vector<core::LaserScan> PollAll(Driver* driver, ChunkPort* port, FakeClock* clock,
                                     int64_t advance_ns) {
  std::vector<core::LaserScan> scans;
  core::LaserScan scan;
  for (;;) {
    const bool had_chunks = !port->chunks.empty();
    const PollStatus s = driver->Poll(&scan, 0);
    clock->now_ns += advance_ns;
    if (s == PollStatus::kScan) {
      scans.push_back(scan);
    } else if (!had_chunks) {
      return scans;
    }
  }
}

TEST(TminiDriverTest, PendingBytesKeepTheTimeOfTheirRead) {
  std::vector<std::size_t> ends;
  const std::vector<uint8_t> stream = Stream(4, &ends);
  constexpr std::size_t kChunk = 500;
  constexpr int64_t kT0 = 1'000 * kMs;
  constexpr int64_t kDt = 40 * kMs;
  // A: the caller spends 7 ms between polls (after a scan the rest of the chunk is decoded
  // one poll later); B: no time passes between polls.
  std::vector<core::LaserScan> results[2];
  for (int run = 0; run < 2; ++run) {
    FakeClock clock;
    ChunkPort port(clock);
    QueueChunks(stream, kChunk, kT0, kDt, &port);
    DriverOptions options;
    options.assembler.clock_window_ns = 0;  // stamps by arrival, so the read time shows
    Driver driver(port, clock, options);
    driver.BeginDecoding();
    results[run] = PollAll(&driver, &port, &clock, run == 0 ? 7 * kMs : 0);
  }
  ASSERT_EQ(results[0].size(), 4u);
  ASSERT_EQ(results[1].size(), 4u);
  for (std::size_t k = 0; k < 4; ++k) {
    const core::LaserScan& a = results[0][k];
    const core::LaserScan& b = results[1][k];
    ASSERT_EQ(a.beams.size(), b.beams.size());
    EXPECT_EQ(a.start_time_ns, b.start_time_ns) << k;
    EXPECT_EQ(a.end_time_ns, b.end_time_ns) << k;
    for (std::size_t i = 0; i < a.beams.size(); ++i) {
      ASSERT_EQ(a.beams[i].time_ns, b.beams[i].time_ns) << k << " " << i;
      ASSERT_EQ(a.beams[i].range_m, b.beams[i].range_m) << k << " " << i;
    }
    // The last beam was measured when the chunk holding the last packet's end was read.
    const int64_t chunk_time = kT0 + static_cast<int64_t>((ends[k] - 1) / kChunk) * kDt;
    EXPECT_EQ(a.end_time_ns, chunk_time) << k;
  }
  // Each revolution is completed by the next one's zero packet; where that ends inside a
  // chunk, the rest of the chunk is decoded at a later poll (the case under test).
  int completed_mid_chunk = 0;
  for (const std::size_t end : ends) completed_mid_chunk += (end + 13) % kChunk != 0 ? 1 : 0;
  EXPECT_GE(completed_mid_chunk, 3);
}

TEST(TminiDriverTest, DecodeOnlyNeverSendsRestartsOrReconnects) {
  FakeClock clock;
  ChunkPort port(clock);
  Driver driver(port, clock, DriverOptions{});
  core::LaserScan scan;
  EXPECT_EQ(driver.Poll(&scan, 0), PollStatus::kNotStarted);
  driver.BeginDecoding();
  EXPECT_TRUE(driver.decoding());
  EXPECT_FALSE(driver.scanning());
  // Ten seconds of silence: far past the watchdog.
  for (int i = 0; i < 10; ++i) {
    EXPECT_EQ(driver.Poll(&scan, 1'000 * kMs), PollStatus::kNoScan);
  }
  // The port fails: no reopen, still decoding.
  port.fail = true;
  EXPECT_EQ(driver.Poll(&scan, 0), PollStatus::kNoScan);
  clock.now_ns += 5'000 * kMs;
  EXPECT_EQ(driver.Poll(&scan, 0), PollStatus::kNoScan);
  EXPECT_TRUE(driver.decoding());
  port.fail = false;
  QueueChunks(Stream(2, nullptr), 300, clock.now_ns + kMs, 20 * kMs, &port);
  EXPECT_EQ(PollAll(&driver, &port, &clock, 0).size(), 2u);
  EXPECT_EQ(port.writes, 0);
  EXPECT_EQ(port.flushes, 0);
  EXPECT_EQ(port.reopens, 0);
  EXPECT_EQ(driver.counters().watchdog_restarts, 0u);
  EXPECT_EQ(driver.counters().disconnects, 0u);
  driver.Stop();  // sends nothing either
  EXPECT_EQ(port.writes, 0);
  EXPECT_EQ(driver.Poll(&scan, 0), PollStatus::kNotStarted);
}

TEST(TminiDriverTest, ResetDecoderForgetsThePartialRevolutionAndTellsTheObserver) {
  std::vector<std::size_t> ends;
  const std::vector<uint8_t> stream = Stream(2, &ends);
  const std::size_t cut = ends[0] / 2;  // in the middle of the first revolution
  std::size_t scans_seen[2] = {0, 0};
  for (int reset = 0; reset < 2; ++reset) {
    FakeClock clock;
    ChunkPort port(clock);
    CountingObserver observer;
    Driver driver(port, clock, DriverOptions{});
    driver.set_observer(&observer);
    driver.BeginDecoding();
    ASSERT_EQ(observer.resets.size(), 1u);
    const std::vector<uint8_t> head(stream.begin(),
                                    stream.begin() + static_cast<std::ptrdiff_t>(cut));
    const std::vector<uint8_t> tail(stream.begin() + static_cast<std::ptrdiff_t>(cut),
                                    stream.end());
    QueueChunks(head, 256, 100 * kMs, 10 * kMs, &port);
    std::vector<core::LaserScan> scans = PollAll(&driver, &port, &clock, 0);
    EXPECT_TRUE(scans.empty());
    if (reset == 1) {
      clock.now_ns = 777 * kMs;
      driver.ResetDecoder();
      ASSERT_EQ(observer.resets.size(), 2u);
      EXPECT_EQ(observer.resets[1], 777 * kMs);
    }
    QueueChunks(tail, 256, 800 * kMs, 10 * kMs, &port);
    scans = PollAll(&driver, &port, &clock, 0);
    scans_seen[reset] = scans.size();
    EXPECT_EQ(observer.bytes_seen, stream.size());
    if (!scans.empty()) {
      // The last scan is always the second revolution (ranges 810 + ...).
      EXPECT_NEAR(scans.back().beams.back().range_m, 0.810f + 0.039f + 0.009f, 1e-4);
    }
  }
  EXPECT_EQ(scans_seen[0], 2u);  // without the reset both revolutions complete
  EXPECT_EQ(scans_seen[1], 1u);  // after it the first is lost
}

}  // namespace
}  // namespace tmini
