#include "drivers/tmini_lidar/protocol.h"

#include <algorithm>

namespace tmini {

std::string_view ModelName(uint8_t model) {
  switch (model) {
    case 150:
      return "T-mini Pro";
    case 140:
      return "T-mini";
    case 151:
      return "T-mini Plus";
    case 152:
      return "T-mini Plus SH";
    case 131:
      return "TSA Pro";
    case 130:
      return "TSA";
    default:
      return "unknown";
  }
}

std::size_t EncodeCommandWithPayload(uint8_t command, std::span<const uint8_t> payload,
                                     std::span<uint8_t> out) {
  if (payload.size() > 255 || out.size() < payload.size() + 4) {
    return 0;
  }
  out[0] = kCommandSync;
  out[1] = static_cast<uint8_t>(command | kCommandPayloadFlag);
  out[2] = static_cast<uint8_t>(payload.size());
  std::copy(payload.begin(), payload.end(), out.begin() + 3);
  uint8_t x = 0;
  for (std::size_t i = 0; i < payload.size() + 3; ++i) {
    x ^= out[i];
  }
  out[payload.size() + 3] = x;
  return payload.size() + 4;
}

std::optional<ReplyHeader> DecodeReplyHeader(std::span<const uint8_t> bytes) {
  if (bytes.size() < kReplyHeaderSize || bytes[0] != kReplySync1 || bytes[1] != kReplySync2) {
    return std::nullopt;
  }
  const uint32_t word = static_cast<uint32_t>(bytes[2]) | (static_cast<uint32_t>(bytes[3]) << 8) |
                        (static_cast<uint32_t>(bytes[4]) << 16) |
                        (static_cast<uint32_t>(bytes[5]) << 24);
  ReplyHeader h;
  h.length = word & 0x3FFFFFFFu;
  h.mode = static_cast<ReplyMode>(word >> 30);
  h.type = bytes[6];
  return h;
}

std::array<char, 17> DeviceInfo::SerialString() const {
  std::array<char, 17> s{};
  for (std::size_t i = 0; i < serial_digits.size(); ++i) {
    s[i] = serial_digits[i] <= 9 ? static_cast<char>('0' + serial_digits[i]) : '?';
  }
  s[16] = '\0';
  return s;
}

std::optional<DeviceInfo> DecodeDeviceInfo(std::span<const uint8_t> payload) {
  if (payload.size() != kDeviceInfoPayloadSize) {
    return std::nullopt;
  }
  DeviceInfo info;
  info.model = payload[0];
  info.firmware_minor = payload[1];
  info.firmware_major = payload[2];
  info.hardware = payload[3];
  std::copy(payload.begin() + 4, payload.end(), info.serial_digits.begin());
  return info;
}

std::optional<Health> DecodeHealth(std::span<const uint8_t> payload) {
  if (payload.size() != kHealthPayloadSize) {
    return std::nullopt;
  }
  Health h;
  h.status = payload[0];
  h.error_code = static_cast<uint16_t>(payload[1] | (payload[2] << 8));
  return h;
}

std::optional<double> DecodeFrequency(std::span<const uint8_t> payload) {
  if (payload.size() != kFrequencyPayloadSize) {
    return std::nullopt;
  }
  const uint32_t v = static_cast<uint32_t>(payload[0]) | (static_cast<uint32_t>(payload[1]) << 8) |
                     (static_cast<uint32_t>(payload[2]) << 16) |
                     (static_cast<uint32_t>(payload[3]) << 24);
  return static_cast<double>(v) / 100.0;
}

void ReplyParser::Expect(uint8_t type) {
  expected_type_ = type;
  complete_ = false;
  size_ = 0;
  header_ = {};
}

std::span<const uint8_t> ReplyParser::payload() const {
  if (!complete_ || header_.mode != ReplyMode::kSingle) {
    return {};
  }
  return std::span<const uint8_t>(buffer_).subspan(kReplyHeaderSize, header_.length);
}

ReplyParser::FeedResult ReplyParser::Feed(std::span<const uint8_t> bytes) {
  FeedResult r;
  while (r.consumed < bytes.size() && !complete_) {
    FeedByte(bytes[r.consumed]);
    ++r.consumed;
  }
  r.complete = complete_;
  return r;
}

void ReplyParser::FeedByte(uint8_t byte) {
  if (size_ == 0) {
    if (byte == kReplySync1) {
      buffer_[size_++] = byte;
    } else {
      ++bytes_skipped_;
    }
    return;
  }
  if (size_ == 1) {
    if (byte == kReplySync2) {
      buffer_[size_++] = byte;
    } else if (byte == kReplySync1) {
      ++bytes_skipped_;  // the earlier 0xA5; this one is the new candidate
    } else {
      bytes_skipped_ += 2;
      size_ = 0;
    }
    return;
  }
  buffer_[size_++] = byte;
  if (size_ == kReplyHeaderSize) {
    const std::optional<ReplyHeader> h = DecodeReplyHeader(std::span(buffer_).first(size_));
    const bool single_fits = h && h->mode == ReplyMode::kSingle && h->length <= kMaxReplyPayload;
    if (!h || h->type != expected_type_ || (h->mode != ReplyMode::kContinuous && !single_fits)) {
      DropFirstBufferedByte();
      return;
    }
    header_ = *h;
    if (h->mode == ReplyMode::kContinuous || h->length == 0) {
      complete_ = true;
    }
    return;
  }
  if (size_ > kReplyHeaderSize && size_ == kReplyHeaderSize + header_.length) {
    complete_ = true;
  }
}

void ReplyParser::DropFirstBufferedByte() {
  std::array<uint8_t, kReplyHeaderSize + kMaxReplyPayload> rest{};
  const std::size_t n = size_ - 1;
  std::copy(buffer_.begin() + 1, buffer_.begin() + static_cast<std::ptrdiff_t>(size_),
            rest.begin());
  size_ = 0;
  ++bytes_skipped_;
  for (std::size_t i = 0; i < n && !complete_; ++i) {
    FeedByte(rest[i]);
  }
}

}  // namespace tmini
