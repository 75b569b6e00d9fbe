#include "sim_hal/sim_serial_port.h"

#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cstdint>
#include <numeric>
#include <thread>
#include <vector>

namespace sim {
namespace {

using hal::SerialResult;
using hal::SerialStatus;

constexpr auto kH2D = Direction::kHostToDevice;
constexpr auto kD2H = Direction::kDeviceToHost;

std::vector<uint8_t> Iota(std::size_t n, uint8_t first = 0) {
  std::vector<uint8_t> v(n);
  std::iota(v.begin(), v.end(), first);
  return v;
}

void WriteAll(hal::SerialPort& port, const std::vector<uint8_t>& bytes) {
  const SerialResult r = port.Write(bytes);
  ASSERT_EQ(r.status, SerialStatus::kOk);
  ASSERT_EQ(r.bytes, bytes.size());
}

// Reads with timeout 0 until kTimeout; returns the size of every chunk and appends the bytes.
std::vector<std::size_t> Drain(hal::SerialPort& port, std::vector<uint8_t>* out) {
  std::vector<std::size_t> chunks;
  std::array<uint8_t, 1024> buffer{};
  for (;;) {
    const SerialResult r = port.Read(buffer, 0);
    if (r.status != SerialStatus::kOk) {
      EXPECT_EQ(r.status, SerialStatus::kTimeout);
      break;
    }
    chunks.push_back(r.bytes);
    out->insert(out->end(), buffer.begin(), buffer.begin() + r.bytes);
  }
  return chunks;
}

class SimSerialTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_EQ(link_.host().Open("/dev/ttyUSB0", 230400), SerialStatus::kOk); }
  SimSerialLink link_{SimSerialLink::Options{.capacity = 256, .seed = 7}};
};

TEST(SimSerialOpenTest, OnlyTheTwoBaudRatesAndSanePaths) {
  SimSerialLink link;
  EXPECT_FALSE(link.host().IsOpen());
  EXPECT_TRUE(link.device().IsOpen());
  EXPECT_EQ(link.host().Open("/dev/x", 115200), SerialStatus::kInvalidArgument);
  EXPECT_EQ(link.host().Open("/dev/x", 0), SerialStatus::kInvalidArgument);
  EXPECT_EQ(link.host().Open("", 230400), SerialStatus::kInvalidArgument);
  EXPECT_EQ(link.host().Open(std::string(200, 'a'), 230400), SerialStatus::kInvalidArgument);
  EXPECT_FALSE(link.host().IsOpen());
  EXPECT_EQ(link.host().Open("anything at all", 460800), SerialStatus::kOk);
  EXPECT_EQ(link.host().baud(), 460800u);
  EXPECT_EQ(link.host().path(), "anything at all");
  EXPECT_EQ(link.host().Open("/dev/ttyUSB0", 230400), SerialStatus::kOk);
  EXPECT_EQ(link.host().baud(), 230400u);
}

TEST(SimSerialOpenTest, ClosedEndpointRefusesIoAndDiscardsIncoming) {
  SimSerialLink link;
  std::array<uint8_t, 4> buffer{};
  EXPECT_EQ(link.host().Read(buffer, 0).status, SerialStatus::kNotOpen);
  EXPECT_EQ(link.host().Write(buffer).status, SerialStatus::kNotOpen);
  WriteAll(link.device(), {1, 2, 3});
  EXPECT_EQ(link.fault_counters(kD2H).discarded_closed, 3u);
  ASSERT_EQ(link.host().Open("p", 230400), SerialStatus::kOk);
  EXPECT_EQ(link.host().Read(buffer, 0).status, SerialStatus::kTimeout);
  EXPECT_EQ(link.host().Reopen(), SerialStatus::kOk);
}

TEST(SimSerialOpenTest, ReopenBeforeOpenIsNotOpen) {
  SimSerialLink link;
  EXPECT_EQ(link.host().Reopen(), SerialStatus::kNotOpen);
}

TEST_F(SimSerialTest, BytesFlowBothWaysUnchanged) {
  const auto all = Iota(256);
  std::vector<uint8_t> got;
  // The ring holds 256 bytes: all of them fit.
  WriteAll(link_.device(), all);
  EXPECT_EQ(link_.queued(kD2H), 256u);
  Drain(link_.host(), &got);
  EXPECT_EQ(got, all);
  got.clear();
  WriteAll(link_.host(), all);
  Drain(link_.device(), &got);
  EXPECT_EQ(got, all);
  EXPECT_EQ(link_.host().counters().bytes_read, 256u);
  EXPECT_EQ(link_.host().counters().bytes_written, 256u);
  EXPECT_EQ(link_.device().counters().bytes_read, 256u);
}

TEST_F(SimSerialTest, ReadReturnsAtMostTheBufferAndMergesWrites) {
  WriteAll(link_.device(), {1, 2, 3});
  WriteAll(link_.device(), {4, 5});
  std::array<uint8_t, 4> small{};
  SerialResult r = link_.host().Read(small, 0);
  EXPECT_EQ(r.status, SerialStatus::kOk);
  EXPECT_EQ(r.bytes, 4u);  // no fault: writes merge, like a real UART
  EXPECT_EQ(small, (std::array<uint8_t, 4>{1, 2, 3, 4}));
  r = link_.host().Read(small, 0);
  EXPECT_EQ(r.bytes, 1u);
  EXPECT_EQ(small[0], 5);
}

TEST_F(SimSerialTest, ZeroTimeoutPollsAndCountsTimeouts) {
  std::array<uint8_t, 8> buffer{};
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(link_.host().Read(buffer, 0).status, SerialStatus::kTimeout);
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::milliseconds(200));
  EXPECT_EQ(link_.host().counters().read_timeouts, 1u);
}

TEST_F(SimSerialTest, TimedReadWaitsRealTime) {
  std::array<uint8_t, 8> buffer{};
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(link_.host().Read(buffer, 30'000'000).status, SerialStatus::kTimeout);
  const auto elapsed = std::chrono::steady_clock::now() - start;
  EXPECT_GE(elapsed, std::chrono::milliseconds(30));
  EXPECT_LT(elapsed, std::chrono::seconds(1));
}

TEST_F(SimSerialTest, BlockedReaderWakesOnWrite) {
  std::thread writer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const std::array<uint8_t, 2> data{0xA5, 0x5A};
    (void)link_.device().Write(data);
  });
  std::array<uint8_t, 8> buffer{};
  const SerialResult r = link_.host().Read(buffer, 5'000'000'000);
  writer.join();
  ASSERT_EQ(r.status, SerialStatus::kOk);
  ASSERT_EQ(r.bytes, 2u);
  EXPECT_EQ(buffer[0], 0xA5);
}

TEST_F(SimSerialTest, SplitEveryGivesChunksOfThatSizeFromEachWrite) {
  link_.SplitEvery(kD2H, 4);
  WriteAll(link_.device(), Iota(10));
  WriteAll(link_.device(), Iota(3, 10));
  std::vector<uint8_t> got;
  const auto chunks = Drain(link_.host(), &got);
  EXPECT_EQ(chunks, (std::vector<std::size_t>{4, 4, 2, 3}));
  EXPECT_EQ(got, Iota(13));
  EXPECT_EQ(link_.fault_counters(kD2H).split_boundaries, 3u);
  // The other direction is untouched.
  WriteAll(link_.host(), Iota(10));
  got.clear();
  EXPECT_EQ(Drain(link_.device(), &got), (std::vector<std::size_t>{10}));
}

TEST_F(SimSerialTest, SplitNextWriteAtOneBoundaryOnce) {
  link_.SplitNextWriteAt(kD2H, 7);
  WriteAll(link_.device(), Iota(20));
  WriteAll(link_.device(), Iota(20, 20));
  std::vector<uint8_t> got;
  EXPECT_EQ(Drain(link_.host(), &got), (std::vector<std::size_t>{7, 33}));
  EXPECT_EQ(got, Iota(40));
}

TEST_F(SimSerialTest, RandomSplitsAreSeededAndKeepEveryByte) {
  auto chunks_with_seed = [](uint64_t seed) {
    SimSerialLink link(SimSerialLink::Options{.capacity = 512, .seed = seed});
    EXPECT_EQ(link.host().Open("p", 460800), SerialStatus::kOk);
    link.SplitRandomly(kD2H, 0.2);
    WriteAll(link.device(), Iota(200));
    std::vector<uint8_t> got;
    auto chunks = Drain(link.host(), &got);
    EXPECT_EQ(got, Iota(200));
    EXPECT_EQ(link.fault_counters(kD2H).split_boundaries, chunks.size() - 1);
    return chunks;
  };
  const auto a = chunks_with_seed(3);
  EXPECT_EQ(a, chunks_with_seed(3));
  EXPECT_NE(a, chunks_with_seed(4));
  EXPECT_GT(a.size(), 20u);  // about 40 expected
  EXPECT_LT(a.size(), 80u);
}

TEST_F(SimSerialTest, DropNextRemovesExactlyThoseBytes) {
  WriteAll(link_.device(), {1, 2});
  link_.DropNext(kD2H, 3);
  WriteAll(link_.device(), {3, 4});
  WriteAll(link_.device(), {5, 6, 7});
  std::vector<uint8_t> got;
  Drain(link_.host(), &got);
  EXPECT_EQ(got, (std::vector<uint8_t>{1, 2, 6, 7}));
  EXPECT_EQ(link_.fault_counters(kD2H).dropped_bytes, 3u);
  EXPECT_EQ(link_.fault_counters(kH2D).dropped_bytes, 0u);
}

TEST_F(SimSerialTest, DropProbabilityDropsAboutThatShare) {
  SimSerialLink link(SimSerialLink::Options{.capacity = 10000, .seed = 11});
  ASSERT_EQ(link.device().Open("d", 230400), SerialStatus::kOk);
  ASSERT_EQ(link.host().Open("h", 230400), SerialStatus::kOk);
  link.SetDropProbability(kH2D, 0.1);
  WriteAll(link.host(), std::vector<uint8_t>(5000, 0x42));
  const uint64_t dropped = link.fault_counters(kH2D).dropped_bytes;
  EXPECT_GT(dropped, 400u);
  EXPECT_LT(dropped, 600u);
  EXPECT_EQ(link.queued(kH2D) + dropped, 5000u);
}

TEST_F(SimSerialTest, CorruptAtXorsTheRightByteAcrossWrites) {
  WriteAll(link_.device(), Iota(5));  // before the injection: untouched
  ASSERT_TRUE(link_.CorruptAt(kD2H, 6, 0xFF));
  ASSERT_TRUE(link_.CorruptAt(kD2H, 0, 0x01));
  WriteAll(link_.device(), Iota(4, 5));   // positions 0..3 of the fault window
  WriteAll(link_.device(), Iota(10, 9));  // positions 4..13
  std::vector<uint8_t> got;
  Drain(link_.host(), &got);
  std::vector<uint8_t> want = Iota(19);
  want[5] ^= 0x01;
  want[5 + 6] ^= 0xFF;
  EXPECT_EQ(got, want);
  EXPECT_EQ(link_.fault_counters(kD2H).corrupted_bytes, 2u);
}

TEST_F(SimSerialTest, CorruptionTableIsBounded) {
  for (std::size_t i = 0; i < SimSerialLink::kMaxPendingCorruptions; ++i) {
    ASSERT_TRUE(link_.CorruptAt(kH2D, 100 + i, 1));
  }
  EXPECT_FALSE(link_.CorruptAt(kH2D, 1, 1));
  link_.ClearFaults(kH2D);
  EXPECT_TRUE(link_.CorruptAt(kH2D, 1, 1));
}

TEST_F(SimSerialTest, CorruptProbabilityChangesAboutThatShare) {
  link_.SetCorruptProbability(kD2H, 0.25);
  const std::vector<uint8_t> sent(200, 0x00);
  WriteAll(link_.device(), sent);
  std::vector<uint8_t> got;
  Drain(link_.host(), &got);
  ASSERT_EQ(got.size(), sent.size());
  const auto changed = static_cast<uint64_t>(
      std::count_if(got.begin(), got.end(), [](uint8_t b) { return b != 0; }));
  EXPECT_EQ(changed, link_.fault_counters(kD2H).corrupted_bytes);
  EXPECT_GT(changed, 25u);
  EXPECT_LT(changed, 80u);
}

TEST_F(SimSerialTest, OverflowRefusesAndCountsWhatDoesNotFit) {
  WriteAll(link_.device(), Iota(200));
  WriteAll(link_.device(), Iota(100, 200));  // only 56 fit in 256
  EXPECT_EQ(link_.queued(kD2H), 256u);
  EXPECT_EQ(link_.fault_counters(kD2H).overflow_bytes, 44u);
  std::vector<uint8_t> got;
  Drain(link_.host(), &got);
  EXPECT_EQ(got, Iota(256));
  // Room again after the read.
  WriteAll(link_.device(), {9});
  EXPECT_EQ(link_.queued(kD2H), 1u);
}

TEST_F(SimSerialTest, FlushInputDiscardsQueuedBytes) {
  link_.SplitEvery(kD2H, 2);
  WriteAll(link_.device(), Iota(9));
  link_.host().FlushInput();
  EXPECT_EQ(link_.queued(kD2H), 0u);
  WriteAll(link_.device(), {50, 51, 52});
  std::vector<uint8_t> got;
  EXPECT_EQ(Drain(link_.host(), &got), (std::vector<std::size_t>{2, 1}));
  EXPECT_EQ(got, (std::vector<uint8_t>{50, 51, 52}));
}

TEST_F(SimSerialTest, DisconnectAndReconnectWithReopen) {
  WriteAll(link_.device(), {1, 2, 3});
  link_.Disconnect();
  std::array<uint8_t, 8> buffer{};
  EXPECT_FALSE(link_.connected());
  EXPECT_TRUE(link_.host().Disconnected());
  EXPECT_TRUE(link_.device().Disconnected());
  EXPECT_EQ(link_.host().Read(buffer, 0).status, SerialStatus::kDisconnected);
  EXPECT_EQ(link_.host().Write(buffer).status, SerialStatus::kDisconnected);
  EXPECT_EQ(link_.device().Write(buffer).status, SerialStatus::kDisconnected);
  EXPECT_EQ(link_.device().Read(buffer, 0).status, SerialStatus::kDisconnected);
  EXPECT_EQ(link_.host().Reopen(), SerialStatus::kNoDevice);
  EXPECT_EQ(link_.host().Reopen(), SerialStatus::kNoDevice);
  EXPECT_TRUE(link_.host().Disconnected());
  EXPECT_EQ(link_.host().counters().disconnects, 1u);

  link_.Reconnect();
  EXPECT_FALSE(link_.device().Disconnected());
  // The host still holds the stale port until it reopens it.
  EXPECT_TRUE(link_.host().Disconnected());
  EXPECT_EQ(link_.host().Read(buffer, 0).status, SerialStatus::kDisconnected);
  WriteAll(link_.device(), {7});  // lost: nobody has the port open
  EXPECT_EQ(link_.host().Reopen(), SerialStatus::kOk);
  EXPECT_FALSE(link_.host().Disconnected());
  EXPECT_EQ(link_.host().counters().reopens, 1u);
  EXPECT_EQ(link_.host().baud(), 230400u);
  WriteAll(link_.device(), {4, 5});
  std::vector<uint8_t> got;
  Drain(link_.host(), &got);
  EXPECT_EQ(got, (std::vector<uint8_t>{4, 5}));  // bytes from before the unplug are gone
}

TEST_F(SimSerialTest, DisconnectWakesABlockedReader) {
  std::thread unplug([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    link_.Disconnect();
  });
  std::array<uint8_t, 8> buffer{};
  const auto start = std::chrono::steady_clock::now();
  const SerialResult r = link_.host().Read(buffer, 5'000'000'000);
  unplug.join();
  EXPECT_EQ(r.status, SerialStatus::kDisconnected);
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(2));
}

TEST(SimSerialThreadTest, ConcurrentWriterAndReaderLoseNothing) {
  SimSerialLink link(SimSerialLink::Options{.capacity = 64, .seed = 21});
  ASSERT_EQ(link.host().Open("p", 230400), SerialStatus::kOk);
  link.SplitRandomly(kD2H, 0.3);
  constexpr std::size_t kTotal = 20000;
  std::thread writer([&] {
    std::size_t sent = 0;
    while (sent < kTotal) {
      if (link.queued(kD2H) > 48) {
        std::this_thread::yield();
        continue;
      }
      std::array<uint8_t, 16> chunk{};
      for (std::size_t i = 0; i < chunk.size(); ++i) {
        chunk[i] = static_cast<uint8_t>((sent + i) * 7);
      }
      (void)link.device().Write(chunk);
      sent += chunk.size();
    }
  });
  std::vector<uint8_t> got;
  std::array<uint8_t, 32> buffer{};
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (got.size() < kTotal && std::chrono::steady_clock::now() < deadline) {
    const SerialResult r = link.host().Read(buffer, 100'000'000);
    if (r.status == SerialStatus::kOk) {
      got.insert(got.end(), buffer.begin(), buffer.begin() + r.bytes);
    }
  }
  writer.join();
  ASSERT_EQ(got.size(), kTotal);
  for (std::size_t i = 0; i < kTotal; ++i) {
    ASSERT_EQ(got[i], static_cast<uint8_t>(i * 7)) << i;
  }
  EXPECT_EQ(link.fault_counters(kD2H).overflow_bytes, 0u);
  EXPECT_GT(link.fault_counters(kD2H).split_boundaries, 1000u);
}

TEST_F(SimSerialTest, OpenWhileUnpluggedIsNoDevice) {
  link_.Disconnect();
  EXPECT_EQ(link_.host().Open("/dev/ttyUSB0", 230400), SerialStatus::kNoDevice);
}

}  // namespace
}  // namespace sim
