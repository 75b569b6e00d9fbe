#include "drivers/tmini_lidar/protocol.h"

#include <gtest/gtest.h>

#include <cstring>
#include <vector>

namespace tmini {
namespace {

TEST(ProtocolTest, CommandBytes) {
  EXPECT_EQ(EncodeCommand(Command::kStartScan), (std::array<uint8_t, 2>{0xA5, 0x60}));
  EXPECT_EQ(EncodeCommand(Command::kDeviceInfo), (std::array<uint8_t, 2>{0xA5, 0x90}));
  EXPECT_EQ(EncodeCommand(Command::kHealth), (std::array<uint8_t, 2>{0xA5, 0x92}));
  EXPECT_EQ(EncodeCommand(Command::kGetFrequency), (std::array<uint8_t, 2>{0xA5, 0x0D}));
  EXPECT_EQ(EncodeCommand(Command::kFrequencyUpOne), (std::array<uint8_t, 2>{0xA5, 0x0B}));
  EXPECT_EQ(EncodeCommand(Command::kFrequencyDownOne), (std::array<uint8_t, 2>{0xA5, 0x0C}));
  EXPECT_EQ(EncodeCommand(Command::kFrequencyUpTenth), (std::array<uint8_t, 2>{0xA5, 0x09}));
  EXPECT_EQ(EncodeCommand(Command::kFrequencyDownTenth), (std::array<uint8_t, 2>{0xA5, 0x0A}));
  EXPECT_EQ(EncodeCommand(Command::kStop), (std::array<uint8_t, 2>{0xA5, 0x65}));
  EXPECT_EQ(EncodeStopSequence(), (std::array<uint8_t, 4>{0xA5, 0x00, 0xA5, 0x65}));
}

TEST(ProtocolTest, PayloadCommandForm) {
  const uint8_t payload[] = {0x01, 0x02};
  std::array<uint8_t, 8> out{};
  ASSERT_EQ(EncodeCommandWithPayload(0x10, payload, out), 6u);
  EXPECT_EQ(out[0], 0xA5);
  EXPECT_EQ(out[1], 0x90);
  EXPECT_EQ(out[2], 2);
  EXPECT_EQ(out[5], 0xA5 ^ 0x90 ^ 0x02 ^ 0x01 ^ 0x02);
  std::array<uint8_t, 5> small{};
  EXPECT_EQ(EncodeCommandWithPayload(0x10, payload, small), 0u);
}

TEST(ProtocolTest, ScanReplyHeader) {
  const uint8_t bytes[] = {0xA5, 0x5A, 0x05, 0x00, 0x00, 0x40, 0x81};
  const auto h = DecodeReplyHeader(bytes);
  ASSERT_TRUE(h.has_value());
  EXPECT_EQ(h->length, 5u);
  EXPECT_EQ(h->mode, ReplyMode::kContinuous);
  EXPECT_EQ(h->type, kReplyTypeScan);
  const uint8_t wide[] = {0xA5, 0x5A, 0xFF, 0xFF, 0xFF, 0xBF, 0x04};
  EXPECT_EQ(DecodeReplyHeader(wide)->length, 0x3FFFFFFFu);
  EXPECT_EQ(DecodeReplyHeader(wide)->mode, ReplyMode::kUndefined2);
  const uint8_t bad[] = {0xA5, 0x5B, 0x05, 0x00, 0x00, 0x40, 0x81};
  EXPECT_FALSE(DecodeReplyHeader(bad).has_value());
}

TEST(ProtocolTest, DeviceInfoVector) {
  const uint8_t bytes[] = {0xA5, 0x5A, 0x14, 0x00, 0x00, 0x00, 0x04, 0x96, 0x00,
                           0x01, 0x02, 0x02, 0x00, 0x02, 0x02, 0x01, 0x01, 0x00,
                           0x03, 0x00, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01};
  ReplyParser parser;
  parser.Expect(kReplyTypeDeviceInfo);
  const auto r = parser.Feed(bytes);
  ASSERT_TRUE(r.complete);
  EXPECT_EQ(r.consumed, sizeof(bytes));
  const auto info = DecodeDeviceInfo(parser.payload());
  ASSERT_TRUE(info.has_value());
  EXPECT_EQ(info->model, kModelTminiPro);
  EXPECT_EQ(info->firmware_major, 1);
  EXPECT_EQ(info->firmware_minor, 0);
  EXPECT_EQ(info->hardware, 2);
  EXPECT_STREQ(info->SerialString().data(), "2022110301111111");
  EXPECT_EQ(ModelName(info->model), "T-mini Pro");
  EXPECT_EQ(ModelName(7), "unknown");
}

TEST(ProtocolTest, HealthVectors) {
  const uint8_t ok[] = {0xA5, 0x5A, 0x03, 0x00, 0x00, 0x00, 0x06, 0x00, 0x00, 0x00};
  const uint8_t err[] = {0xA5, 0x5A, 0x03, 0x00, 0x00, 0x00, 0x06, 0x02, 0x34, 0x12};
  ReplyParser parser;
  parser.Expect(kReplyTypeHealth);
  ASSERT_TRUE(parser.Feed(ok).complete);
  auto h = DecodeHealth(parser.payload());
  ASSERT_TRUE(h.has_value());
  EXPECT_EQ(h->status, 0);
  EXPECT_EQ(h->error_code, 0);
  parser.Expect(kReplyTypeHealth);
  ASSERT_TRUE(parser.Feed(err).complete);
  h = DecodeHealth(parser.payload());
  EXPECT_EQ(h->status, 2);
  EXPECT_EQ(h->error_code, 0x1234);
  EXPECT_FALSE(DecodeHealth(std::span(ok).first(2)).has_value());
}

TEST(ProtocolTest, FrequencyVector) {
  const uint8_t bytes[] = {0xA5, 0x5A, 0x04, 0x00, 0x00, 0x00, 0x04, 0xE8, 0x03, 0x00, 0x00};
  ReplyParser parser;
  parser.Expect(kReplyTypeFrequency);
  ASSERT_TRUE(parser.Feed(bytes).complete);
  EXPECT_DOUBLE_EQ(*DecodeFrequency(parser.payload()), 10.0);
}

TEST(ProtocolTest, ReplyParserSkipsGarbageRepeatedSyncAndOtherTypes) {
  // Garbage, a repeated A5, a health reply while device info is expected, then the info.
  std::vector<uint8_t> stream = {0x00, 0x13, 0xA5, 0xA5, 0x13, 0xA5};
  const uint8_t health[] = {0xA5, 0x5A, 0x03, 0x00, 0x00, 0x00, 0x06, 0x00, 0x00, 0x00};
  stream.insert(stream.end(), std::begin(health), std::end(health));
  const uint8_t info[] = {0xA5, 0xA5, 0x5A, 0x14, 0x00, 0x00, 0x00, 0x04, 0x96, 0x00,
                          0x01, 0x02, 0x09, 0x08, 0x07, 0x06, 0x05, 0x04, 0x03, 0x02,
                          0x01, 0x00, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06};
  stream.insert(stream.end(), std::begin(info), std::end(info));
  const uint8_t tail[] = {0xAA, 0x55};
  stream.insert(stream.end(), std::begin(tail), std::end(tail));
  // Byte by byte and all at once give the same reply.
  for (int mode = 0; mode < 2; ++mode) {
    ReplyParser parser;
    parser.Expect(kReplyTypeDeviceInfo);
    std::size_t used = 0;
    if (mode == 0) {
      used = parser.Feed(stream).consumed;
    } else {
      for (std::size_t i = 0; i < stream.size() && !parser.complete(); ++i) {
        used += parser.Feed(std::span(stream).subspan(i, 1)).consumed;
      }
    }
    ASSERT_TRUE(parser.complete());
    EXPECT_EQ(used, stream.size() - 2);  // the tail is left for the scan parser
    const auto decoded = DecodeDeviceInfo(parser.payload());
    ASSERT_TRUE(decoded.has_value());
    EXPECT_STREQ(decoded->SerialString().data(), "9876543210123456");
    EXPECT_EQ(decoded->hardware, 2);
  }
}

TEST(ProtocolTest, ReplyParserRejectsOversizedLength) {
  // A single reply claiming 1000 bytes is rejected; the real one after it is found.
  const uint8_t bytes[] = {0xA5, 0x5A, 0xE8, 0x03, 0x00, 0x00, 0x06, 0xA5, 0x5A,
                           0x03, 0x00, 0x00, 0x00, 0x06, 0x01, 0x05, 0x00};
  ReplyParser parser;
  parser.Expect(kReplyTypeHealth);
  ASSERT_TRUE(parser.Feed(bytes).complete);
  EXPECT_EQ(DecodeHealth(parser.payload())->status, 1);
  EXPECT_EQ(DecodeHealth(parser.payload())->error_code, 5);
  EXPECT_EQ(parser.bytes_skipped(), 7u);
}

TEST(ProtocolTest, ContinuousReplyEndsAtHeader) {
  const uint8_t bytes[] = {0x01, 0xA5, 0x5A, 0x05, 0x00, 0x00, 0x40, 0x81, 0xAA, 0x55, 0x00};
  ReplyParser parser;
  parser.Expect(kReplyTypeScan);
  const auto r = parser.Feed(bytes);
  ASSERT_TRUE(r.complete);
  EXPECT_EQ(r.consumed, 8u);
  EXPECT_EQ(parser.header().mode, ReplyMode::kContinuous);
  EXPECT_TRUE(parser.payload().empty());
  // Once complete, nothing more is consumed until the next Expect().
  EXPECT_EQ(parser.Feed(bytes).consumed, 0u);
}

}  // namespace
}  // namespace tmini
