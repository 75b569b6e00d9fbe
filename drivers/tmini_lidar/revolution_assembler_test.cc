#include "drivers/tmini_lidar/revolution_assembler.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "core/check.h"
#include "drivers/tmini_lidar/packet_encoder.h"
#include "drivers/tmini_lidar/test_vectors.h"

namespace tmini {
namespace {

namespace tv = test_vectors;
constexpr double kPi = std::numbers::pi;

class Collector : public PacketSink {
 public:
  void OnPacket(const ScanPacket& packet) override { packets.push_back(packet); }
  std::vector<ScanPacket> packets;
};

std::vector<ScanPacket> Parse(std::span<const uint8_t> bytes, int64_t t = 0) {
  ScanParser parser;
  Collector c;
  parser.Feed(bytes, t, c);
  return c.packets;
}

RevolutionAssemblerOptions Loose() {
  RevolutionAssemblerOptions o;
  o.min_beams = 1;
  o.min_range_m = 0.0;
  o.max_range_m = 20.0;
  return o;
}

TEST(RevolutionAssemblerTest, TierFourSequenceGivesOneRevolutionOf17) {
  RevolutionAssembler assembler(Loose());
  core::LaserScan scan;
  std::vector<ScanPacket> packets;
  for (auto bytes : {std::span<const uint8_t>(tv::kZ1), std::span<const uint8_t>(tv::kN1),
                     std::span<const uint8_t>(tv::kZ2)}) {
    auto p = Parse(bytes);
    ASSERT_EQ(p.size(), 1u);
    packets.push_back(p[0]);
  }
  packets[0].arrival_time_ns = 1'000'000;
  packets[1].arrival_time_ns = 5'000'000;
  packets[2].arrival_time_ns = 6'000'000;
  EXPECT_FALSE(assembler.Add(packets[0], &scan));  // nothing before Z1
  EXPECT_FALSE(assembler.Add(packets[1], &scan));
  ASSERT_TRUE(assembler.Add(packets[2], &scan));
  ASSERT_EQ(scan.beams.size(), 17u);
  EXPECT_EQ(scan.sequence, 0u);
  EXPECT_NEAR(scan.frequency_hz, 9.9, 1e-5);
  // Angles 42, 45, ..., 90 degrees clockwise -> -42, -45, ... counter-clockwise.
  EXPECT_NEAR(scan.beams[0].angle_rad, -42.0 * kPi / 180.0, 1e-6);
  for (int i = 1; i < 17; ++i) {
    EXPECT_NEAR(scan.beams[i].angle_rad, -(42.0 + 3.0 * i) * kPi / 180.0, 1e-6) << i;
  }
  EXPECT_FLOAT_EQ(scan.beams[0].range_m, 0.152f);
  EXPECT_FLOAT_EQ(scan.beams[1].range_m, 0.221f);
  EXPECT_EQ(scan.beams[4].flag, 3);
  EXPECT_EQ(scan.beams[1].intensity, 0xDD);
  // Per-beam time: the last sample of a packet at its arrival, 250 us apart before it.
  EXPECT_EQ(scan.beams[0].time_ns, 1'000'000);
  EXPECT_EQ(scan.beams[16].time_ns, 5'000'000);
  EXPECT_EQ(scan.beams[1].time_ns, 5'000'000 - 15 * 250'000);
  EXPECT_EQ(scan.start_time_ns, 1'000'000);
  EXPECT_EQ(scan.end_time_ns, 5'000'000);
  EXPECT_EQ(assembler.counters().revolutions, 1u);
}

TEST(RevolutionAssemblerTest, PacketsBeforeFirstZeroPacketDropped) {
  RevolutionAssembler assembler(Loose());
  core::LaserScan scan;
  const auto n1 = Parse(tv::kN1)[0];
  const auto z1 = Parse(tv::kZ1)[0];
  EXPECT_FALSE(assembler.Add(n1, &scan));
  EXPECT_FALSE(assembler.Add(n1, &scan));
  EXPECT_EQ(assembler.counters().packets_before_sync, 2u);
  EXPECT_FALSE(assembler.Add(z1, &scan));
  EXPECT_FALSE(assembler.Add(n1, &scan));
  ASSERT_TRUE(assembler.Add(z1, &scan));
  EXPECT_EQ(scan.beams.size(), 17u);
}

TEST(RevolutionAssemblerTest, CalibrationOffsetReversedRangesAndMasks) {
  RevolutionAssemblerOptions o = Loose();
  o.reversed = true;
  o.angle_offset_rad = kPi / 2.0;
  o.min_range_m = 0.15;
  o.max_range_m = 0.35;
  // Mask the scan-frame sector around 90 + 60 = 150 degrees (device angle 60).
  o.masks.push_back({(90.0 + 59.0) * kPi / 180.0, (90.0 + 61.0) * kPi / 180.0});
  ASSERT_TRUE(Validate(o).empty());
  RevolutionAssembler assembler(o);
  core::LaserScan scan;
  ASSERT_FALSE(assembler.Add(Parse(tv::kZ1)[0], &scan));
  ASSERT_FALSE(assembler.Add(Parse(tv::kN1)[0], &scan));
  ASSERT_TRUE(assembler.Add(Parse(tv::kZ2)[0], &scan));
  ASSERT_EQ(scan.beams.size(), 17u);
  // Reversed: angle = offset + device angle.
  EXPECT_NEAR(scan.beams[0].angle_rad, (90.0 + 42.0) * kPi / 180.0, 1e-6);
  // 45 + 3 * 15 = 90 degrees device -> 180 degrees, wrapped to -180.
  EXPECT_NEAR(scan.beams[16].angle_rad, -kPi, 1e-6);
  // Distances (mm): 152, then N1's 221 221 220 222 226 283 328 346 350 352 368 361 325 152 ...
  EXPECT_FLOAT_EQ(scan.beams[0].range_m, 0.152f);
  EXPECT_FLOAT_EQ(scan.beams[1].range_m, 0.221f);
  EXPECT_EQ(scan.beams[11].range_m, 0.0f);  // 368 mm > max
  EXPECT_EQ(scan.beams[16].range_m, 0.0f);  // 121 mm < min
  // Device angle 60 = N1 sample 5 (beam 6, 283 mm) is masked.
  EXPECT_EQ(scan.beams[6].range_m, 0.0f);
  EXPECT_FLOAT_EQ(scan.beams[5].range_m, 0.226f);
  EXPECT_FLOAT_EQ(scan.beams[7].range_m, 0.328f);
}

// Builds a packet at `first` degrees with n samples `step` apart.
ScanPacket MakePacket(bool zero, double first, int n, double step, int64_t t) {
  std::array<RawSample, kMaxSamplesPerPacket> samples{};
  for (int i = 0; i < n; ++i) samples[i] = {10, EncodeSampleWord(1000, 0)};
  std::array<uint8_t, kMaxPacketSize> bytes{};
  const double last = std::fmod(first + step * (n - 1), 360.0);
  const std::size_t size =
      EncodeScanPacket(zero ? 0xC9 : 0x00, EncodeAngleField(first), EncodeAngleField(last),
                       std::span(samples).first(n), bytes);
  auto p = Parse(std::span(bytes).first(size), t);
  LIMO_CHECK(p.size() == 1);
  return p[0];
}

TEST(RevolutionAssemblerTest, LostZeroPacketCutsWhereTheAngleComesRound) {
  for (bool cut : {true, false}) {
    RevolutionAssemblerOptions o = Loose();
    o.cut_without_zero_packet = cut;
    RevolutionAssembler assembler(o);
    core::LaserScan scan;
    std::vector<std::size_t> sizes;
    int64_t t = 0;
    // Three revolutions of a zero packet at 30 degrees and 10 packets of 36 samples 1 degree
    // apart; the second zero packet is lost.
    for (int rev = 0; rev < 3; ++rev) {
      if (rev != 1) {
        if (assembler.Add(MakePacket(true, 30.0, 1, 0.0, t += 1000), &scan)) {
          sizes.push_back(scan.beams.size());
        }
      }
      for (int k = 0; k < 10; ++k) {
        const double first = std::fmod(31.0 + 36.0 * k, 360.0);
        if (assembler.Add(MakePacket(false, first, 36, 1.0, t += 1000), &scan)) {
          sizes.push_back(scan.beams.size());
        }
      }
    }
    if (cut) {
      ASSERT_EQ(sizes.size(), 2u);
      EXPECT_EQ(sizes[0], 361u);
      EXPECT_EQ(sizes[1], 360u);  // the revolution without its zero packet
      EXPECT_EQ(assembler.counters().missed_zero_packets, 1u);
    } else {
      ASSERT_EQ(sizes.size(), 1u);
      EXPECT_EQ(sizes[0], 721u);  // merged
      EXPECT_EQ(assembler.counters().missed_zero_packets, 0u);
    }
  }
}

TEST(RevolutionAssemblerTest, SmallBackwardJitterIsNotARevolution) {
  RevolutionAssembler assembler(Loose());
  core::LaserScan scan;
  EXPECT_FALSE(assembler.Add(MakePacket(true, 0.0, 1, 0.0, 1000), &scan));
  EXPECT_FALSE(assembler.Add(MakePacket(false, 1.0, 10, 1.0, 2000), &scan));
  // Starts half a degree before the previous packet ended.
  EXPECT_FALSE(assembler.Add(MakePacket(false, 9.5, 10, 1.0, 3000), &scan));
  EXPECT_EQ(assembler.counters().missed_zero_packets, 0u);
  ASSERT_TRUE(assembler.Add(MakePacket(true, 0.0, 1, 0.0, 4000), &scan));
  EXPECT_EQ(scan.beams.size(), 21u);
}

TEST(RevolutionAssemblerTest, ShortRevolutionsCountedNotPublished) {
  RevolutionAssemblerOptions o = Loose();
  o.min_beams = 20;
  RevolutionAssembler assembler(o);
  core::LaserScan scan;
  EXPECT_FALSE(assembler.Add(Parse(tv::kZ1)[0], &scan));
  EXPECT_FALSE(assembler.Add(Parse(tv::kN1)[0], &scan));
  EXPECT_FALSE(assembler.Add(Parse(tv::kZ2)[0], &scan));  // 17 beams < 20
  EXPECT_EQ(assembler.counters().short_revolutions, 1u);
  EXPECT_EQ(assembler.counters().revolutions, 0u);
}

TEST(RevolutionAssemblerTest, GapDropsRevolutionInProgress) {
  RevolutionAssembler assembler(Loose());
  core::LaserScan scan;
  EXPECT_FALSE(assembler.Add(MakePacket(true, 0.0, 1, 0.0, 0), &scan));
  EXPECT_FALSE(assembler.Add(MakePacket(false, 1.0, 10, 1.0, 3'000'000'000), &scan));
  EXPECT_EQ(assembler.counters().gaps, 1u);
  EXPECT_EQ(assembler.counters().packets_before_sync, 1u);
}

TEST(RevolutionAssemblerTest, ValidateNamesBadOptions) {
  RevolutionAssemblerOptions o;
  o.min_range_m = 5.0;
  o.max_range_m = 1.0;
  EXPECT_FALSE(Validate(o).empty());
  o = {};
  o.sample_rate_hz = 0.0;
  EXPECT_FALSE(Validate(o).empty());
  o = {};
  EXPECT_TRUE(Validate(o).empty());
}

}  // namespace
}  // namespace tmini

namespace tmini {
namespace {

// Packets held back and delivered in a burst (a stalled reader, a USB adapter's latency
// timer) keep their samples' true spacing on the recovered sample clock; stamped by arrival
// they would bunch at the burst's time.
TEST(RevolutionAssemblerTest, SampleClockRecoveryKeepsTheSpacingOfABurst) {
  constexpr int kSamples = 40;  // 10 ms of samples at 4000 Hz
  constexpr int64_t kPacketNs = 10'000'000;
  for (const int64_t window : {int64_t{500'000'000}, int64_t{0}}) {
    RevolutionAssemblerOptions o = Loose();
    o.clock_window_ns = window;
    RevolutionAssembler assembler(o);
    core::LaserScan scan;
    // A zero packet, then 35 packets of 9 degrees each round (315 degrees); packets 20..27
    // arrive together, 80 ms late; then a zero packet closes the revolution.
    int64_t t = 1'000'000'000;
    ASSERT_FALSE(assembler.Add(MakePacket(true, 0.0, 1, 0.0, t), &scan));
    for (int k = 0; k < 35; ++k) {
      const int64_t due = t + (k + 1) * kPacketNs;
      const int64_t arrival = (k >= 20 && k < 28) ? t + 28 * kPacketNs : due;
      ASSERT_FALSE(assembler.Add(
          MakePacket(false, 0.5 + 9.0 * k, kSamples, 9.0 / kSamples, arrival), &scan));
    }
    ASSERT_TRUE(assembler.Add(MakePacket(true, 359.0, 1, 0.0, t + 36 * kPacketNs), &scan));
    ASSERT_EQ(scan.beams.size(), 1u + 35u * kSamples);
    int bunched = 0;
    for (std::size_t i = 1; i < scan.beams.size(); ++i) {
      const int64_t step = scan.beams[i].time_ns - scan.beams[i - 1].time_ns;
      if (window > 0) {
        EXPECT_EQ(step, 250'000) << i;  // every sample 1 / 4000 s after the one before
      } else {
        bunched += step <= 0 ? 1 : 0;
      }
    }
    if (window > 0) {
      EXPECT_EQ(scan.end_time_ns, t + 35 * kPacketNs);
    } else {
      EXPECT_GT(bunched, 0);  // arrival stamps go back in time inside the burst
    }
  }
}

}  // namespace
}  // namespace tmini
