#include "drivers/limo_base_can/uart_frame.h"

#include <gtest/gtest.h>

#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace limo {
namespace {

std::vector<uint8_t> Hex(const std::string& text) {
  std::vector<uint8_t> out;
  std::istringstream in(text);
  std::string tok;
  while (in >> tok) out.push_back(static_cast<uint8_t>(std::stoul(tok, nullptr, 16)));
  return out;
}

const char* const kMotion = "55 0E 01 11 00 C8 01 F4 00 00 00 00 00 BD";
const char* const kSystem = "55 0E 02 11 00 01 00 7B 00 00 00 00 2A 7C";
const char* const kOdom = "55 0E 03 11 00 00 05 DC 00 00 05 F0 33 D6";

std::vector<UartFrame> ParseAll(UartFrameParser& p, const std::vector<uint8_t>& bytes) {
  std::vector<UartFrame> out;
  p.Feed(bytes, [&](const UartFrame& f) { out.push_back(f); });
  return out;
}

std::vector<uint8_t> Concat(std::initializer_list<std::vector<uint8_t>> parts) {
  std::vector<uint8_t> out;
  for (const auto& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

TEST(UartFrame, EncodeMatchesTheReference) {
  UartFrame f;
  f.id = 0x111;
  f.data = {0x00, 0xC8, 0x01, 0xF4, 0, 0, 0, 0};
  const auto bytes = EncodeUartFrame(f);
  EXPECT_EQ(std::vector<uint8_t>(bytes.begin(), bytes.end()), Hex(kMotion));
}

TEST(UartFrame, BackToBackFramesAndGarbageBeforeSync) {
  UartFrameParser p;
  const auto stream = Concat({Hex("00 FF 55 13 0E 55"), Hex(kMotion), Hex(kSystem), Hex(kOdom)});
  const auto frames = ParseAll(p, stream);
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[0].id, 0x111);
  EXPECT_EQ(frames[1].id, 0x211);
  EXPECT_EQ(frames[1].count, 0x2A);
  EXPECT_EQ(frames[2].id, 0x311);
  EXPECT_EQ(p.counters().frames, 3u);
  EXPECT_EQ(p.counters().resyncs, 1u);
  EXPECT_GT(p.counters().discarded_bytes, 0u);
  EXPECT_EQ(p.counters().checksum_errors, 0u);
}

TEST(UartFrame, StreamSplitAtEveryByteBoundary) {
  const auto stream = Concat({Hex(kMotion), Hex(kSystem), Hex(kOdom)});
  for (std::size_t cut1 = 0; cut1 <= stream.size(); ++cut1) {
    for (std::size_t cut2 = cut1; cut2 <= stream.size(); ++cut2) {
      UartFrameParser p;
      std::vector<UartFrame> frames;
      auto feed = [&](std::size_t a, std::size_t b) {
        p.Feed(std::span<const uint8_t>(stream.data() + a, b - a),
               [&](const UartFrame& f) { frames.push_back(f); });
      };
      feed(0, cut1);
      feed(cut1, cut2);
      feed(cut2, stream.size());
      ASSERT_EQ(frames.size(), 3u) << cut1 << " " << cut2;
      EXPECT_EQ(frames[0].id, 0x111);
      EXPECT_EQ(frames[1].id, 0x211);
      EXPECT_EQ(frames[2].id, 0x311);
      EXPECT_EQ(frames[2].data[3], 0xDC);
    }
  }
}

// §7.8: wrong length byte.
TEST(UartFrame, WrongLengthIsRejectedAndResyncContinues) {
  UartFrameParser p;
  auto bad = Hex(kMotion);
  bad[1] = 0x0D;
  const auto frames = ParseAll(p, Concat({bad, Hex(kSystem)}));
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].id, 0x211);
  EXPECT_EQ(p.counters().header_errors, 1u);
  EXPECT_EQ(p.counters().resyncs, 1u);
}

// §7.8: checksum off by one.
TEST(UartFrame, ChecksumOffByOneIsRejected) {
  UartFrameParser p;
  auto bad = Hex(kMotion);
  bad[13] = 0xBE;
  EXPECT_TRUE(ParseAll(p, bad).empty());
  EXPECT_EQ(p.counters().checksum_errors, 1u);
  const auto frames = ParseAll(p, Hex(kMotion));
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].data[1], 0xC8);
}

// §7.8: a payload holding 55 0E behind a corrupted header still lets the parser lock on
// the next genuine frame.
TEST(UartFrame, HeaderPatternInsidePayloadAfterCorruptedHeader) {
  // A motion state whose payload is 55 0E 00 .. with a corrupted checksum byte, so that the
  // genuine header is accepted first, rejected, and the false header inside the payload is
  // tried next.
  auto trap = Hex("55 0E 02 21 55 0E 00 00 00 00 00 00 10 00");
  UartFrameParser p;
  const auto frames = ParseAll(p, Concat({trap, Hex(kOdom), Hex(kMotion)}));
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].id, 0x311);
  EXPECT_EQ(frames[1].id, 0x111);
  EXPECT_GE(p.counters().checksum_errors, 1u);

  // The same payload with a good checksum is a genuine frame and is accepted whole.
  UartFrameParser q;
  const auto good = ParseAll(q, Hex("55 0E 02 21 55 0E 00 00 00 00 00 00 10 63"));
  ASSERT_EQ(good.size(), 1u);
  EXPECT_EQ(good[0].data[0], 0x55);
  EXPECT_EQ(good[0].data[1], 0x0E);

  // A corrupted header byte (0x55 -> 0x54) before such a payload.
  auto lost = Hex("54 0E 02 21 55 0E 00 00 00 00 00 00 10 63");
  UartFrameParser r;
  const auto after = ParseAll(r, Concat({lost, Hex(kSystem)}));
  ASSERT_EQ(after.size(), 1u);
  EXPECT_EQ(after[0].id, 0x211);
}

// §7.8: the count byte does not affect acceptance.
TEST(UartFrame, CountByteNeverAffectsAcceptance) {
  UartFrameParser p;
  auto bytes = Hex(kMotion);
  for (int c = 0; c <= 0xFF; ++c) {
    bytes[12] = static_cast<uint8_t>(c);
    const auto frames = ParseAll(p, bytes);
    ASSERT_EQ(frames.size(), 1u) << c;
    EXPECT_EQ(frames[0].count, c);
  }
  EXPECT_EQ(p.counters().frames, 256u);
}

TEST(UartFrame, IdsWiderThanElevenBitsAreRejected) {
  UartFrameParser p;
  auto bad = Hex(kMotion);
  bad[2] = 0x08;
  EXPECT_TRUE(ParseAll(p, bad).empty());
  EXPECT_EQ(p.counters().header_errors, 1u);
}

// Every single-byte corruption of a frame in a stream loses at most that frame and the
// parser recovers on the next one; counters account for the loss.
TEST(UartFrame, EveryCorruptedByteLosesAtMostItsFrame) {
  const auto clean = Concat({Hex(kMotion), Hex(kSystem), Hex(kOdom)});
  std::mt19937 rng(7);
  for (std::size_t at = 0; at < kUartFrameSize; ++at) {
    for (uint8_t flip : {0x01, 0x80, 0xFF}) {
      auto stream = clean;
      stream[kUartFrameSize + at] ^= flip;  // inside the second frame
      UartFrameParser p;
      const auto frames = ParseAll(p, stream);
      ASSERT_GE(frames.size(), 2u) << at;
      EXPECT_EQ(frames.front().id, 0x111);
      EXPECT_EQ(frames.back().id, 0x311);
      // The checksum covers only the data, so a flipped id or count byte still passes; any
      // other flipped byte must cost exactly the frame it hit.
      const bool still_valid = at == 12 || at == 3 || (at == 2 && (0x02 ^ flip) <= 0x07);
      EXPECT_EQ(frames.size(), still_valid ? 3u : 2u) << at << " " << int{flip};
    }
  }
  // Random garbage between frames never hides the frames that follow it.
  std::vector<uint8_t> stream;
  std::size_t expected = 0;
  for (int i = 0; i < 200; ++i) {
    const int garbage = static_cast<int>(rng() % 20);
    for (int g = 0; g < garbage; ++g) {
      // Garbage rich in header bytes.
      const uint32_t r = rng() % 4;
      stream.push_back(r == 0 ? 0x55 : (r == 1 ? 0x0E : static_cast<uint8_t>(rng())));
    }
    const auto f = Hex(i % 2 ? kSystem : kOdom);
    stream.insert(stream.end(), f.begin(), f.end());
    ++expected;
  }
  UartFrameParser p;
  const auto frames = ParseAll(p, stream);
  // A genuine frame can only be lost when garbage just before it completes a false frame
  // with a valid checksum that swallows its header; that is rare but possible.
  EXPECT_GE(frames.size(), expected - 5);
  EXPECT_LE(frames.size(), expected + 5);
  std::size_t genuine = 0;
  for (const auto& f : frames) genuine += (f.id == 0x211 || f.id == 0x311);
  EXPECT_GE(genuine, expected - 5);
}

}  // namespace
}  // namespace limo
