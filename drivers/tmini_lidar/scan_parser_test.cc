#include "drivers/tmini_lidar/scan_parser.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <set>
#include <span>
#include <vector>

#include "drivers/tmini_lidar/packet_encoder.h"
#include "drivers/tmini_lidar/test_vectors.h"

namespace tmini {
namespace {

namespace tv = test_vectors;

// Collects every packet the parser emits.
class Collector : public PacketSink {
 public:
  void OnPacket(const ScanPacket& packet) override { packets.push_back(packet); }
  std::vector<ScanPacket> packets;
};

std::vector<ScanPacket> ParseAll(std::span<const uint8_t> bytes, ScanParser* parser = nullptr) {
  ScanParser local;
  ScanParser& p = parser != nullptr ? *parser : local;
  Collector c;
  p.Feed(bytes, 0, c);
  return c.packets;
}

template <typename... Arrays>
std::vector<uint8_t> Concat(const Arrays&... arrays) {
  std::vector<uint8_t> out;
  (out.insert(out.end(), arrays.begin(), arrays.end()), ...);
  return out;
}

struct Expected {
  double angle;
  int mm;
  int flag;
  int intensity;
};

// Section 6.1, R1: every sample, as the reference lists it.
const Expected kR1Decode[] = {
    {81.765625, 365, 2, 121},  {82.663651, 403, 2, 111},  {83.561678, 385, 2, 97},
    {84.459704, 166, 2, 122},  {85.357730, 151, 2, 158},  {86.255757, 130, 2, 166},
    {87.153783, 121, 2, 167},  {88.051809, 117, 2, 174},  {88.949836, 117, 2, 186},
    {89.847862, 116, 2, 184},  {90.745888, 117, 2, 178},  {91.643914, 116, 2, 189},
    {92.541941, 118, 2, 223},  {93.439967, 118, 2, 225},  {94.337993, 118, 2, 223},
    {95.236020, 119, 2, 220},  {96.134046, 119, 2, 222},  {97.032072, 120, 2, 216},
    {97.930099, 119, 2, 212},  {98.828125, 119, 2, 186},  {99.726151, 119, 3, 132},
    {100.624178, 106, 3, 47},  {101.522204, 123, 2, 23},  {102.420230, 136, 2, 15},
    {103.318257, 159, 2, 12},  {104.216283, 0, 2, 10},    {105.114309, 167, 2, 12},
    {106.012336, 169, 2, 22},  {106.910362, 168, 2, 33},  {107.808388, 204, 2, 58},
    {108.706414, 659, 2, 85},  {109.604441, 657, 2, 135}, {110.502467, 662, 2, 133},
    {111.400493, 667, 2, 138}, {112.298520, 678, 2, 132}, {113.196546, 691, 2, 126},
    {114.094572, 287, 2, 78},  {114.992599, 219, 2, 81},  {115.890625, 169, 2, 102},
};

void ExpectSample(const ScanSample& s, const Expected& e, int index) {
  EXPECT_NEAR(s.angle_deg, e.angle, 1e-4) << "sample " << index;
  EXPECT_EQ(s.distance_mm, e.mm) << "sample " << index;
  EXPECT_EQ(s.flag, e.flag) << "sample " << index;
  EXPECT_EQ(s.intensity, e.intensity) << "sample " << index;
}

TEST(ScanParserTest, RealPacketR1DecodesExactly) {
  EXPECT_EQ(ComputePacketChecksum(tv::kR1), 0x610E);
  const auto packets = ParseAll(tv::kR1);
  ASSERT_EQ(packets.size(), 1u);
  const ScanPacket& p = packets[0];
  EXPECT_FALSE(p.zero_packet);
  EXPECT_EQ(p.ct, 0xB0);
  EXPECT_EQ(p.frequency_hz, 0.0);  // normal packets carry no frequency
  ASSERT_EQ(p.sample_count, 39);
  for (int i = 0; i < 39; ++i) {
    ExpectSample(p.samples[i], kR1Decode[i], i);
  }
}

TEST(ScanParserTest, RealPacketR2DecodesExactly) {
  EXPECT_EQ(ComputePacketChecksum(tv::kR2), 0x709D);
  const auto packets = ParseAll(tv::kR2);
  ASSERT_EQ(packets.size(), 1u);
  const ScanPacket& p = packets[0];
  ASSERT_EQ(p.sample_count, 40);
  ExpectSample(p.samples[0], {153.906250, 504, 2, 206}, 0);
  ExpectSample(p.samples[1], {154.806891, 510, 2, 188}, 1);
  ExpectSample(p.samples[2], {155.707532, 493, 2, 204}, 2);
  ExpectSample(p.samples[3], {156.608173, 493, 2, 200}, 3);
  ExpectSample(p.samples[6], {159.310096, 619, 2, 200}, 6);
  ExpectSample(p.samples[38], {188.130609, 650, 2, 158}, 38);
  ExpectSample(p.samples[39], {189.031250, 1374, 2, 203}, 39);
  for (const ScanSample& s : p.Samples()) {
    EXPECT_EQ(s.flag, 2);
  }
}

TEST(ScanParserTest, HandMadeZeroAndNormalPackets) {
  const auto packets = ParseAll(Concat(tv::kZ1, tv::kN1, tv::kZ2));
  ASSERT_EQ(packets.size(), 3u);
  const ScanPacket& z1 = packets[0];
  EXPECT_TRUE(z1.zero_packet);
  EXPECT_NEAR(z1.frequency_hz, 9.9, 1e-12);
  ASSERT_EQ(z1.sample_count, 1);
  ExpectSample(z1.samples[0], {42.0, 152, 2, 20}, 0);

  const ScanPacket& n1 = packets[1];
  EXPECT_FALSE(n1.zero_packet);
  ASSERT_EQ(n1.sample_count, 16);
  const int mm[] = {221, 221, 220, 222, 226, 283, 328, 346, 350, 352, 368, 361, 325, 152, 133, 121};
  const int intensity[] = {0xDD, 0xD4, 0xC3, 0xB3, 0x8E, 0x97, 0x9C, 0xA7,
                           0xAB, 0x93, 0x6D, 0x55, 0x57, 0x67, 0x80, 0x9B};
  for (int i = 0; i < 16; ++i) {
    ExpectSample(n1.samples[i], {45.0 + 3.0 * i, mm[i], i == 3 ? 3 : 2, intensity[i]}, i);
  }
  EXPECT_TRUE(packets[2].zero_packet);
  EXPECT_NEAR(packets[2].samples[0].angle_deg, 93.0, 1e-9);
  EXPECT_EQ(ComputePacketChecksum(tv::kZ2), 0x561B);
}

TEST(ScanParserTest, WrapPacketW1GoesThroughZero) {
  const auto packets = ParseAll(tv::kW1);
  ASSERT_EQ(packets.size(), 1u);
  ASSERT_EQ(packets[0].sample_count, 16);
  for (int i = 0; i < 16; ++i) {
    double expected = 300.0 + 6.0 * i;
    if (expected >= 360.0) expected -= 360.0;
    EXPECT_NEAR(packets[0].samples[i].angle_deg, expected, 1e-9) << i;
  }
  // The same bytes with CS D6 DA must fail.
  auto bad = Concat(tv::kW1);
  bad[8] = 0xD6;
  bad[9] = 0xDA;
  ScanParser parser;
  EXPECT_TRUE(ParseAll(bad, &parser).empty());
  EXPECT_EQ(parser.counters().checksum_errors, 1u);
}

TEST(ScanParserTest, WorkedExamplesE1E2E3) {
  const auto packets = ParseAll(Concat(tv::kE1, tv::kE2, tv::kE3));
  ASSERT_EQ(packets.size(), 3u);
  EXPECT_EQ(packets[0].checksum, 0x7E5E);
  ASSERT_EQ(packets[0].sample_count, 3);
  ExpectSample(packets[0].samples[0], {90.0, 1000, 0, 100}, 0);
  ExpectSample(packets[0].samples[1], {90.90625, 2500, 0, 200}, 1);
  ExpectSample(packets[0].samples[2], {91.8125, 0, 0, 0}, 2);

  EXPECT_TRUE(packets[1].zero_packet);
  EXPECT_NEAR(packets[1].frequency_hz, 10.0, 1e-12);
  ExpectSample(packets[1].samples[0], {0.0, 1500, 0, 80}, 0);
  EXPECT_EQ(packets[1].checksum, 0x4343);

  EXPECT_EQ(packets[2].checksum, 0xE9FD);
  ExpectSample(packets[2].samples[0], {359.0, 800, 0, 0x30}, 0);
  ExpectSample(packets[2].samples[1], {359.90625, 801, 0, 0x31}, 1);
  ExpectSample(packets[2].samples[2], {0.8125, 802, 0, 0x32}, 2);
}

TEST(ScanParserTest, EncoderReproducesWorkedExampleE1) {
  const RawSample samples[] = {
      {100, EncodeSampleWord(1000, 0)}, {200, EncodeSampleWord(2500, 0)}, {0, 0}};
  std::array<uint8_t, 64> out{};
  const std::size_t n =
      EncodeScanPacket(0x00, EncodeAngleField(90.0), EncodeAngleField(91.8125), samples, out);
  ASSERT_EQ(n, tv::kE1.size());
  EXPECT_TRUE(std::equal(tv::kE1.begin(), tv::kE1.end(), out.begin()));
  EXPECT_EQ(EncodeAngleField(359.0), 0xB381);
  EXPECT_EQ(EncodeAngleField(0.8125), 0x0069);
}

TEST(ScanParserTest, FlippedSampleByteFailsChecksum) {
  for (std::size_t i = 10; i < tv::kE1.size(); ++i) {
    auto bad = Concat(tv::kE1);
    bad[i] ^= 0x01;
    ScanParser parser;
    EXPECT_TRUE(ParseAll(bad, &parser).empty()) << "byte " << i;
    EXPECT_EQ(parser.counters().checksum_errors, 1u) << "byte " << i;
  }
}

TEST(ScanParserTest, ClearedCheckBitRejectsHeader) {
  auto bad = Concat(tv::kE1);
  bad[4] = 0x00;  // FSA low byte bit 0 cleared
  ScanParser parser;
  EXPECT_TRUE(ParseAll(bad, &parser).empty());
  EXPECT_EQ(parser.counters().bad_check_bits, 1u);
  auto bad_lsa = Concat(tv::kE1);
  bad_lsa[6] &= 0xFE;
  ScanParser parser2;
  EXPECT_TRUE(ParseAll(bad_lsa, &parser2).empty());
  EXPECT_EQ(parser2.counters().bad_check_bits, 1u);
}

TEST(ScanParserTest, SampleCountOverLimitRejected) {
  auto bad = Concat(tv::kE1);
  bad[3] = 0x51;
  ScanParser parser;
  EXPECT_TRUE(ParseAll(bad, &parser).empty());
  EXPECT_EQ(parser.counters().bad_sample_counts, 1u);
  EXPECT_EQ(parser.counters().checksum_errors, 0u);
}

TEST(ScanParserTest, ExtraAaBeforeHeaderStillParses) {
  const std::array<uint8_t, 2> prefix = {0xAA, 0xAA};
  ScanParser parser;
  const auto packets = ParseAll(Concat(prefix, tv::kZ1, tv::kE1), &parser);
  ASSERT_EQ(packets.size(), 2u);
  EXPECT_TRUE(packets[0].zero_packet);
  EXPECT_EQ(packets[1].checksum, 0x7E5E);
  EXPECT_EQ(parser.counters().bytes_discarded, 2u);
}

TEST(ScanParserTest, GarbageAndReplyHeaderBeforeStream) {
  const std::array<uint8_t, 9> garbage = {0x13, 0x00, 0xFF, 0xAA, 0x12, 0x55, 0xA5, 0x5A, 0xAA};
  ScanParser parser;
  const auto packets = ParseAll(Concat(garbage, tv::kScanReply, tv::kR1, tv::kR2), &parser);
  ASSERT_EQ(packets.size(), 2u);
  EXPECT_EQ(packets[0].sample_count, 39);
  EXPECT_EQ(packets[1].sample_count, 40);
  EXPECT_EQ(parser.counters().bytes_discarded, garbage.size() + tv::kScanReply.size());
  EXPECT_EQ(parser.counters().resyncs, 0u);  // never in sync before the first packet
}

TEST(ScanParserTest, TwoByteSampleLayoutFailsChecksum) {
  // E1's samples read as 2-byte samples (the "wrong intensity setting" failure): drop each
  // intensity byte and keep the claimed layout.
  std::vector<uint8_t> two_byte(tv::kE1.begin(), tv::kE1.begin() + 10);
  for (int i = 0; i < 3; ++i) {
    two_byte.push_back(tv::kE1[10 + 3 * i + 1]);
    two_byte.push_back(tv::kE1[10 + 3 * i + 2]);
  }
  two_byte.insert(two_byte.end(), 3, 0x00);  // pad to the 3-byte length
  ScanParser parser;
  EXPECT_TRUE(ParseAll(two_byte, &parser).empty());
  EXPECT_EQ(parser.counters().checksum_errors, 1u);
}

TEST(ScanParserTest, FalseHeaderInsideDataDoesNotSwallowRealPacket) {
  // A false header claiming 80 samples, whose claimed length covers a real packet: the
  // search resumes one byte after it and finds the real packet.
  std::vector<uint8_t> stream = {0xAA, 0x55, 0x00, 0x50, 0x01, 0x00, 0x01, 0x00, 0x00, 0x00};
  stream.insert(stream.end(), tv::kR1.begin(), tv::kR1.end());
  stream.insert(stream.end(), tv::kR2.begin(), tv::kR2.end());
  ScanParser parser;
  const auto packets = ParseAll(stream, &parser);
  ASSERT_EQ(packets.size(), 2u);
  EXPECT_EQ(parser.counters().checksum_errors, 1u);
  EXPECT_EQ(parser.counters().bytes_discarded, 10u);
}

TEST(ScanParserTest, ZeroSampleZeroPacketEmitsNoPoints) {
  std::array<uint8_t, 16> out{};
  const std::size_t n =
      EncodeScanPacket(0xC9, EncodeAngleField(10.0), EncodeAngleField(10.0), {}, out);
  ASSERT_EQ(n, 10u);
  const auto packets = ParseAll(std::span(out).first(n));
  ASSERT_EQ(packets.size(), 1u);
  EXPECT_TRUE(packets[0].zero_packet);
  EXPECT_EQ(packets[0].sample_count, 0);
}

TEST(ScanParserTest, ImplausibleAngleSpanDropped) {
  std::array<RawSample, 4> samples{};
  std::array<uint8_t, 32> out{};
  const std::size_t n =
      EncodeScanPacket(0, EncodeAngleField(10.0), EncodeAngleField(200.0), samples, out);
  ScanParser parser;
  EXPECT_TRUE(ParseAll(std::span(out).first(n), &parser).empty());
  EXPECT_EQ(parser.counters().bad_angle_spans, 1u);
}

// A deterministic long stream of valid packets (several revolutions, 12 Hz, 40 samples).
std::vector<uint8_t> MakeStream(int packet_count, uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<uint8_t> stream;
  double angle = 0.0;
  const double step = 360.0 * 12.0 / 4000.0;
  std::array<uint8_t, kMaxPacketSize> out{};
  for (int k = 0; k < packet_count; ++k) {
    const bool zero = k % 9 == 0;
    const int n = zero ? 1 : 40;
    std::array<RawSample, 40> samples{};
    for (int i = 0; i < n; ++i) {
      samples[i].intensity = static_cast<uint8_t>(rng());
      samples[i].word = EncodeSampleWord(static_cast<uint16_t>(rng() % 12000), rng() % 4);
    }
    const double first = angle;
    const double last = std::fmod(angle + step * (n - 1), 360.0);
    const uint8_t ct =
        zero ? static_cast<uint8_t>((120 << 1) | 1) : static_cast<uint8_t>(rng() & 0xFE);
    const std::size_t size = EncodeScanPacket(ct, EncodeAngleField(first), EncodeAngleField(last),
                                              std::span(samples).first(n), out);
    stream.insert(stream.end(), out.begin(), out.begin() + size);
    angle = std::fmod(angle + step * n, 360.0);
  }
  return stream;
}

bool SamePackets(const std::vector<ScanPacket>& a, const std::vector<ScanPacket>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t k = 0; k < a.size(); ++k) {
    if (a[k].checksum != b[k].checksum || a[k].sample_count != b[k].sample_count ||
        a[k].fsa != b[k].fsa || a[k].ct != b[k].ct) {
      return false;
    }
    for (int i = 0; i < a[k].sample_count; ++i) {
      if (a[k].samples[i].distance_mm != b[k].samples[i].distance_mm ||
          a[k].samples[i].intensity != b[k].samples[i].intensity ||
          a[k].samples[i].flag != b[k].samples[i].flag ||
          a[k].samples[i].angle_deg != b[k].samples[i].angle_deg) {
        return false;
      }
    }
  }
  return true;
}

TEST(ScanParserTest, EverySplitGivesTheSameResult) {
  std::vector<uint8_t> stream = {0x01, 0xAA};  // garbage and a lone AA first
  const std::array<uint8_t, 1> aa = {0xAA};
  for (const auto& part : {Concat(tv::kZ1), Concat(tv::kR1), Concat(aa, tv::kZ2), Concat(tv::kE3),
                           Concat(tv::kScanReply), Concat(tv::kR2), Concat(tv::kW1)}) {
    stream.insert(stream.end(), part.begin(), part.end());
  }
  ScanParser whole_parser;
  const auto whole = ParseAll(stream, &whole_parser);
  ASSERT_EQ(whole.size(), 6u);
  // Two cuts at every pair of byte boundaries covers every split into three pieces.
  for (std::size_t a = 0; a <= stream.size(); ++a) {
    for (std::size_t b = a; b <= stream.size(); ++b) {
      ScanParser parser;
      Collector c;
      parser.Feed(std::span(stream).first(a), 0, c);
      parser.Feed(std::span(stream).subspan(a, b - a), 0, c);
      parser.Feed(std::span(stream).subspan(b), 0, c);
      ASSERT_TRUE(SamePackets(whole, c.packets)) << "cuts at " << a << ", " << b;
      ASSERT_EQ(parser.counters().bytes_discarded, whole_parser.counters().bytes_discarded);
    }
  }
  // And byte by byte.
  ScanParser parser;
  Collector c;
  for (uint8_t byte : stream) {
    parser.Feed(std::span(&byte, 1), 0, c);
  }
  EXPECT_TRUE(SamePackets(whole, c.packets));
  EXPECT_EQ(parser.counters().resyncs, whole_parser.counters().resyncs);
}

TEST(ScanParserTest, RandomChunksOfLongStreamGiveTheSameResult) {
  const auto stream = MakeStream(500, 7);
  const auto whole = ParseAll(stream);
  ASSERT_EQ(whole.size(), 500u);
  std::mt19937 rng(3);
  ScanParser parser;
  Collector c;
  std::size_t pos = 0;
  while (pos < stream.size()) {
    const std::size_t n = std::min<std::size_t>(rng() % 600, stream.size() - pos);
    parser.Feed(std::span(stream).subspan(pos, n), 0, c);
    pos += n;
  }
  EXPECT_TRUE(SamePackets(whole, c.packets));
  EXPECT_EQ(parser.counters().bytes_discarded, 0u);
}

// 1 % of the bytes corrupted at random: no point from a packet that fails its checksum,
// and every packet that was not corrupted is found, apart from at most one per corruption
// that damaged a header. The XOR checksum of the protocol cannot see two corruptions that
// cancel (the same change in the same byte lane of one packet); such packets pass on the
// wire as on the device's own checks, so they are counted and bounded, not forbidden.
TEST(ScanParserTest, OnePercentCorruptionLosesOnlyCorruptedPackets) {
  int undetectable_total = 0;
  int hit_total = 0;
  for (uint32_t seed = 1; seed <= 5; ++seed) {
    const int kPackets = 2000;
    const auto clean = MakeStream(kPackets, seed);
    std::vector<std::size_t> starts;
    for (std::size_t pos = 0; pos < clean.size();) {
      starts.push_back(pos);
      pos += kPacketHeaderSize + kSampleSize * clean[pos + 3];
    }
    ASSERT_EQ(starts.size(), static_cast<std::size_t>(kPackets));
    std::mt19937 rng(seed * 101);
    auto corrupted = clean;
    std::vector<bool> packet_hit(kPackets, false);
    int header_hits = 0;
    for (std::size_t i = 0; i < corrupted.size(); ++i) {
      if (rng() % 100 != 0) continue;
      uint8_t value = static_cast<uint8_t>(rng());
      if (value == corrupted[i]) value ^= 0x5A;
      corrupted[i] = value;
      const std::size_t k = static_cast<std::size_t>(
          std::upper_bound(starts.begin(), starts.end(), i) - starts.begin() - 1);
      packet_hit[k] = true;
      if (i - starts[k] < kPacketHeaderSize) ++header_hits;
    }
    const auto clean_packets = ParseAll(clean);
    ASSERT_EQ(clean_packets.size(), static_cast<std::size_t>(kPackets));
    // A corrupted packet whose bytes still pass every check, parsed on its own.
    auto corrupted_but_valid = [&](std::size_t k) -> std::vector<ScanPacket> {
      const std::size_t len = kPacketHeaderSize + kSampleSize * clean[starts[k] + 3];
      const std::size_t start = starts[k];
      if (corrupted[start] != kPacketSync1 || corrupted[start + 1] != kPacketSync2 ||
          corrupted[start + 3] != clean[start + 3]) {
        return {};
      }
      return ParseAll(std::span(corrupted).subspan(start, len));
    };
    ScanParser parser;
    const auto out = ParseAll(corrupted, &parser);
    std::size_t k = 0;
    int lost_clean = 0;
    int undetectable = 0;
    for (const ScanPacket& p : out) {
      bool matched = false;
      for (; k < clean_packets.size() && !matched; ++k) {
        if (!packet_hit[k] && SamePackets({clean_packets[k]}, {p})) {
          matched = true;
        } else if (packet_hit[k] && SamePackets(corrupted_but_valid(k), {p})) {
          matched = true;
          ++undetectable;
          EXPECT_EQ(ComputePacketChecksum(std::span(corrupted).subspan(
                        starts[k], kPacketHeaderSize + kSampleSize * p.sample_count)),
                    p.checksum);
        } else if (!packet_hit[k]) {
          ++lost_clean;
        }
      }
      ASSERT_TRUE(matched) << "seed " << seed << ": a packet that is in neither stream";
    }
    for (; k < clean_packets.size(); ++k) {
      if (!packet_hit[k]) ++lost_clean;
    }
    EXPECT_LE(lost_clean, header_hits) << "seed " << seed;
    const auto& cnt = parser.counters();
    EXPECT_GT(cnt.checksum_errors + cnt.bad_check_bits + cnt.bad_sample_counts, 0u);
    EXPECT_GT(cnt.resyncs, 0u);
    // Every byte is accounted for: in a packet emitted, discarded, or pending.
    std::size_t emitted_bytes = 0;
    for (const ScanPacket& p : out) {
      emitted_bytes += kPacketHeaderSize + kSampleSize * p.sample_count;
    }
    EXPECT_EQ(emitted_bytes + cnt.bytes_discarded + parser.pending_bytes(), corrupted.size());
    undetectable_total += undetectable;
    hit_total += static_cast<int>(std::count(packet_hit.begin(), packet_hit.end(), true));
  }
  // The checksum misses well under 1 % of the corrupted packets.
  EXPECT_LT(undetectable_total * 100, hit_total);
  RecordProperty("corrupted_packets", hit_total);
  RecordProperty("undetectable_corruptions", undetectable_total);
}

TEST(ScanParserTest, ResetDiscardsPendingBytes) {
  ScanParser parser;
  Collector c;
  parser.Feed(std::span(tv::kR1).first(50), 0, c);
  EXPECT_EQ(parser.pending_bytes(), 50u);
  parser.Reset();
  EXPECT_EQ(parser.pending_bytes(), 0u);
  EXPECT_EQ(parser.counters().bytes_discarded, 50u);
  parser.Feed(std::span(tv::kR1).subspan(50), 0, c);
  EXPECT_TRUE(c.packets.empty());
}

TEST(ScanParserTest, ArrivalTimeIsThatOfTheCompletingChunk) {
  ScanParser parser;
  Collector c;
  parser.Feed(std::span(tv::kR1).first(100), 1000, c);
  parser.Feed(std::span(tv::kR1).subspan(100), 2000, c);
  ASSERT_EQ(c.packets.size(), 1u);
  EXPECT_EQ(c.packets[0].arrival_time_ns, 2000);
}

}  // namespace
}  // namespace tmini
