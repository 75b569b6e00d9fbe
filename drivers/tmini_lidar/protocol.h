#ifndef LIMO_DRIVERS_TMINI_LIDAR_PROTOCOL_H_
#define LIMO_DRIVERS_TMINI_LIDAR_PROTOCOL_H_

// The T-mini Pro wire protocol, host side: the command encoder and the parser of the
// `A5 5A` replies to commands (device info, health, scan frequency, the scan header).
// Reference: docs/reference/tmini_pro_protocol.md (sections 2, 3 and 6.3).
//
// Units: frequencies in hertz. Threads: a ReplyParser belongs to one thread.
// Allocates: never.

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

namespace tmini {

inline constexpr uint8_t kCommandSync = 0xA5;
inline constexpr uint8_t kReplySync1 = 0xA5;
inline constexpr uint8_t kReplySync2 = 0x5A;
inline constexpr std::size_t kReplyHeaderSize = 7;
// The payload flag of the (unused by the T-mini Pro) command form with a payload.
inline constexpr uint8_t kCommandPayloadFlag = 0x80;

// Command bytes (the second byte after 0xA5).
enum class Command : uint8_t {
  kForceStop = 0x00,
  kFrequencyUpTenth = 0x09,    // +0.1 Hz
  kFrequencyDownTenth = 0x0A,  // -0.1 Hz
  kFrequencyUpOne = 0x0B,      // +1 Hz
  kFrequencyDownOne = 0x0C,    // -1 Hz
  kGetFrequency = 0x0D,
  kStartScan = 0x60,
  kForceScan = 0x61,
  kStop = 0x65,
  kReset = 0x80,
  kDeviceInfo = 0x90,
  kHealth = 0x92,
};

// Reply type codes (byte 6 of the reply header).
inline constexpr uint8_t kReplyTypeDeviceInfo = 0x04;  // also frequency replies
inline constexpr uint8_t kReplyTypeFrequency = 0x04;
inline constexpr uint8_t kReplyTypeHealth = 0x06;
inline constexpr uint8_t kReplyTypeScan = 0x81;

inline constexpr std::size_t kDeviceInfoPayloadSize = 20;
inline constexpr std::size_t kHealthPayloadSize = 3;
inline constexpr std::size_t kFrequencyPayloadSize = 4;
// The longest single-reply payload the parser accepts; longer lengths are rejected.
inline constexpr std::size_t kMaxReplyPayload = 32;

// Model codes of the device-info reply.
inline constexpr uint8_t kModelTminiPro = 150;
inline constexpr uint8_t kModelTmini = 140;
inline constexpr uint8_t kModelTminiPlus = 151;
inline constexpr uint8_t kModelTminiPlusSh = 152;

// The name of a YDLIDAR model code ("T-mini Pro"), or "unknown".
[[nodiscard]] std::string_view ModelName(uint8_t model);

// The two bytes of a command: A5 cmd.
[[nodiscard]] constexpr std::array<uint8_t, 2> EncodeCommand(Command command) {
  return {kCommandSync, static_cast<uint8_t>(command)};
}

// The stop sequence the SDK and the reference use: A5 00 A5 65.
[[nodiscard]] constexpr std::array<uint8_t, 4> EncodeStopSequence() {
  return {kCommandSync, static_cast<uint8_t>(Command::kForceStop), kCommandSync,
          static_cast<uint8_t>(Command::kStop)};
}

// The payload form: A5, cmd|0x80, length, payload..., XOR of every earlier byte. Writes
// into `out` and returns the size, or 0 when `out` is too small or the payload is longer
// than 255 bytes.
[[nodiscard]] std::size_t EncodeCommandWithPayload(uint8_t command,
                                                   std::span<const uint8_t> payload,
                                                   std::span<uint8_t> out);

enum class ReplyMode : uint8_t { kSingle = 0, kContinuous = 1, kUndefined2 = 2, kUndefined3 = 3 };

struct ReplyHeader {
  uint32_t length = 0;  // bits 0..29 of the length word
  ReplyMode mode = ReplyMode::kSingle;
  uint8_t type = 0;
};

// Decodes the 7 bytes of a reply header; nullopt when the sync bytes are wrong.
[[nodiscard]] std::optional<ReplyHeader> DecodeReplyHeader(std::span<const uint8_t> bytes);

struct DeviceInfo {
  uint8_t model = 0;
  uint8_t firmware_major = 0;  // byte 2
  uint8_t firmware_minor = 0;  // byte 1
  uint8_t hardware = 0;
  std::array<uint8_t, 16> serial_digits{};  // one decimal digit (0..9) per byte on the wire
  // The serial number as text, each digit as '0' + value ('?' for a byte over 9).
  [[nodiscard]] std::array<char, 17> SerialString() const;
};

enum class HealthStatus : uint8_t { kOk = 0, kWarning = 1, kError = 2 };

struct Health {
  uint8_t status = 0;  // 0 ok, 1 warning, 2 error (other values: unknown)
  uint16_t error_code = 0;
};

// Payload decoders; nullopt when the payload has the wrong size.
[[nodiscard]] std::optional<DeviceInfo> DecodeDeviceInfo(std::span<const uint8_t> payload);
[[nodiscard]] std::optional<Health> DecodeHealth(std::span<const uint8_t> payload);
// The scan frequency of a frequency reply, in hertz (the u32 value / 100).
[[nodiscard]] std::optional<double> DecodeFrequency(std::span<const uint8_t> payload);

// ReplyParser: finds one `A5 5A` reply of an expected type in a byte stream fed a span at
// a time, and collects its payload (none for a continuous reply such as the scan header).
// Leading garbage, repeated 0xA5, replies of another type and lengths over
// kMaxReplyPayload are skipped (the hunt resumes one byte after the rejected header).
// Bytes after the reply are not consumed, so the caller can hand them to the scan parser.
//
// Threads: one. Allocates: never (fixed buffer of kReplyHeaderSize + kMaxReplyPayload).
class ReplyParser {
 public:
  struct FeedResult {
    std::size_t consumed = 0;  // bytes of the input used (all of it unless complete)
    bool complete = false;     // a reply of the expected type is ready
  };

  // Starts the search for a reply of `type`.
  void Expect(uint8_t type);
  // Feeds bytes. Once complete, further calls consume nothing until Expect() is called.
  [[nodiscard]] FeedResult Feed(std::span<const uint8_t> bytes);

  [[nodiscard]] bool complete() const { return complete_; }
  [[nodiscard]] const ReplyHeader& header() const { return header_; }
  [[nodiscard]] std::span<const uint8_t> payload() const;
  // Bytes skipped while hunting (garbage, rejected headers, other replies).
  [[nodiscard]] uint64_t bytes_skipped() const { return bytes_skipped_; }

 private:
  // Advances the state machine by one byte.
  void FeedByte(uint8_t byte);
  // After a rejected candidate: drops its first byte and re-scans the rest.
  void DropFirstBufferedByte();

  uint8_t expected_type_ = 0;
  bool complete_ = false;
  ReplyHeader header_{};
  std::array<uint8_t, kReplyHeaderSize + kMaxReplyPayload> buffer_{};
  std::size_t size_ = 0;  // bytes in buffer_, always a prefix of a candidate reply
  uint64_t bytes_skipped_ = 0;
};

}  // namespace tmini

#endif  // LIMO_DRIVERS_TMINI_LIDAR_PROTOCOL_H_
