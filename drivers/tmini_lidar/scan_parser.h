#ifndef LIMO_DRIVERS_TMINI_LIDAR_SCAN_PARSER_H_
#define LIMO_DRIVERS_TMINI_LIDAR_SCAN_PARSER_H_

// tmini::ScanParser: the pure parser of the T-mini Pro scan stream (the bytes after the
// `A5 60` start command). It is fed spans of bytes with the time they arrived, finds the
// `AA 55` packets, checks them (LSN <= 80, the check bit of FSA and LSA, the 16-bit XOR
// checksum over the header words, every intensity byte and every distance word) and hands
// each valid packet, decoded, to a PacketSink.
// Reference: docs/reference/tmini_pro_protocol.md, sections 4 and 5.
//
// Decoding: angle = (FSA >> 1) / 64 degrees, linear interpolation to LSA with +360 when
// LSA < FSA, no atan correction; distance = W >> 2 mm, flag = W & 3, intensity = S0. A zero
// packet (CT bit 0) starts a revolution and carries the frequency (CT >> 1) / 10 Hz.
//
// Recovery: after a bad checksum, a bad check bit, an LSN over 80 or garbage, the header
// search resumes one byte after the failed header (so `AA AA 55` is tolerated and a false
// header inside sample data cannot swallow a real one). A packet that failed its checksum
// never yields a point. Anything else (`A5 5A` replies, `AA 66` timestamp packets) is
// garbage to this parser and is skipped by the same header search.
//
// Units: angles in degrees (device frame: clockwise seen from above), distances in mm,
// times in monotonic nanoseconds. Threads: one. Allocates: never (fixed buffer).

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace tmini {

inline constexpr uint8_t kPacketSync1 = 0xAA;
inline constexpr uint8_t kPacketSync2 = 0x55;
inline constexpr std::size_t kPacketHeaderSize = 10;
inline constexpr std::size_t kSampleSize = 3;
inline constexpr std::size_t kMaxSamplesPerPacket = 80;
inline constexpr std::size_t kMaxPacketSize =
    kPacketHeaderSize + kSampleSize * kMaxSamplesPerPacket;  // 250
inline constexpr double kSampleRateHz = 4000.0;

struct ScanSample {
  double angle_deg = 0.0;    // [0, 360), device frame (clockwise)
  uint16_t distance_mm = 0;  // 0: no return
  uint8_t flag = 0;          // the 2-bit environment flag
  uint8_t intensity = 0;
};

struct ScanPacket {
  uint8_t ct = 0;
  bool zero_packet = false;   // CT bit 0: the first packet of a revolution
  double frequency_hz = 0.0;  // zero packets only: (CT >> 1) / 10; 0 when not reported
  uint16_t fsa = 0;           // raw angle fields
  uint16_t lsa = 0;
  uint16_t checksum = 0;
  int64_t arrival_time_ns = 0;  // time given with the chunk that completed the packet
  uint8_t sample_count = 0;     // LSN
  std::array<ScanSample, kMaxSamplesPerPacket> samples{};
  [[nodiscard]] std::span<const ScanSample> Samples() const {
    return std::span<const ScanSample>(samples).first(sample_count);
  }
};

class PacketSink {
 public:
  virtual ~PacketSink() = default;
  virtual void OnPacket(const ScanPacket& packet) = 0;
};

struct ScanParserCounters {
  uint64_t bytes = 0;              // bytes fed
  uint64_t packets_ok = 0;         // packets that passed every check and were emitted
  uint64_t zero_packets = 0;       // of those, zero packets
  uint64_t checksum_errors = 0;    // complete packets with a wrong checksum
  uint64_t bad_check_bits = 0;     // headers with bit 0 of FSA or LSA clear
  uint64_t bad_sample_counts = 0;  // headers with LSN over 80
  uint64_t bad_angle_spans = 0;    // valid checksum, but FSA..LSA wider than the limit
  uint64_t resyncs = 0;            // times the parser lost sync (after being in sync)
  uint64_t bytes_discarded = 0;    // bytes that belong to no valid packet
};

// The checksum of a complete packet (10 + 3 * LSN bytes; bytes 8 and 9 are left out).
[[nodiscard]] uint16_t ComputePacketChecksum(std::span<const uint8_t> packet);
// Degrees of a raw FSA/LSA field (bit 0 is the check bit).
[[nodiscard]] constexpr double RawAngleToDegrees(uint16_t raw) { return (raw >> 1) / 64.0; }
// Decodes a complete packet whose checks passed (the layout of section 4.1).
void DecodePacket(std::span<const uint8_t> packet, int64_t arrival_time_ns, ScanPacket* out);

class ScanParser {
 public:
  struct Options {
    // A packet whose angle span (LSA - FSA, unwrapped) exceeds this is dropped even with a
    // valid checksum: a false header inside sample data that happens to pass. Real packets
    // span about 35 degrees; 80 samples at 12 Hz span 86.4.
    double max_packet_span_deg = 120.0;
  };

  ScanParser() : ScanParser(Options{}) {}
  explicit ScanParser(const Options& options) : options_(options) {}

  // Feeds bytes that arrived at `arrival_time_ns`; calls sink.OnPacket() for every valid
  // packet completed by them, in stream order.
  void Feed(std::span<const uint8_t> bytes, int64_t arrival_time_ns, PacketSink& sink);
  // Forgets the buffered bytes (after a restart or a reopen); they count as discarded.
  void Reset();

  [[nodiscard]] const ScanParserCounters& counters() const { return counters_; }
  // Bytes buffered as the start of a packet not yet complete.
  [[nodiscard]] std::size_t pending_bytes() const { return size_; }

 private:
  static constexpr std::size_t kBufferSize = 4096;

  // Parses buffer_[0, size_); returns the bytes consumed (the rest is an incomplete
  // candidate, shorter than kMaxPacketSize).
  std::size_t Process(int64_t arrival_time_ns, PacketSink& sink);
  // Counts `n` bytes that belong to no valid packet; the first after sync is a resync.
  void Discard(std::size_t n);

  const Options options_;
  std::array<uint8_t, kBufferSize> buffer_{};
  std::size_t size_ = 0;
  bool in_sync_ = false;
  ScanParserCounters counters_{};
  ScanPacket packet_{};
};

}  // namespace tmini

#endif  // LIMO_DRIVERS_TMINI_LIDAR_SCAN_PARSER_H_
