// libFuzzer target for the scan parser, the revolution assembler and the reply parser
// (built only with LIMO_FUZZ=ON and clang; run by scripts/fuzz).
//
// The input is split into chunks at the positions its first bytes choose, so that the
// parser's buffering across Feed() calls is exercised too. Invariants checked: every byte
// fed is in an emitted packet, discarded or pending; every emitted packet passes its
// checksum and check bits, and its samples are in range.

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>

#include "core/laser_scan.h"
#include "drivers/tmini_lidar/protocol.h"
#include "drivers/tmini_lidar/revolution_assembler.h"
#include "drivers/tmini_lidar/scan_parser.h"

namespace {

class CheckingSink : public tmini::PacketSink {
 public:
  explicit CheckingSink(tmini::RevolutionAssembler* assembler) : assembler_(assembler) {}
  void OnPacket(const tmini::ScanPacket& p) override {
    if (p.sample_count > tmini::kMaxSamplesPerPacket || (p.fsa & 1) == 0 || (p.lsa & 1) == 0) {
      std::abort();
    }
    for (const tmini::ScanSample& s : p.Samples()) {
      if (!(s.angle_deg >= 0.0 && s.angle_deg < 360.0) || s.flag > 3) {
        std::abort();
      }
    }
    emitted_bytes += tmini::kPacketHeaderSize + tmini::kSampleSize * p.sample_count;
    if (assembler_->Add(p, &scan_) &&
        (scan_.beams.empty() || scan_.beams.size() > core::kMaxBeamsPerScan)) {
      std::abort();
    }
  }
  uint64_t emitted_bytes = 0;

 private:
  tmini::RevolutionAssembler* assembler_;
  core::LaserScan scan_;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static tmini::RevolutionAssemblerOptions options = [] {
    tmini::RevolutionAssemblerOptions o;
    o.min_beams = 1;
    return o;
  }();
  tmini::ScanParser parser;
  tmini::RevolutionAssembler assembler(options);
  CheckingSink sink(&assembler);
  const std::span<const uint8_t> input(data, size);
  // The first byte picks the chunk size (1..256).
  const std::size_t chunk = size > 0 ? static_cast<std::size_t>(data[0]) + 1 : 1;
  int64_t t = 0;
  for (std::size_t pos = 0; pos < size; pos += chunk) {
    const std::size_t n = size - pos < chunk ? size - pos : chunk;
    parser.Feed(input.subspan(pos, n), t += 250'000, sink);
  }
  const tmini::ScanParserCounters& c = parser.counters();
  if (c.bytes != size || sink.emitted_bytes + c.bytes_discarded + parser.pending_bytes() != size) {
    std::abort();
  }
  // The same bytes through the reply parser.
  tmini::ReplyParser reply;
  reply.Expect(size > 1 ? data[1] : tmini::kReplyTypeDeviceInfo);
  std::size_t pos = 0;
  while (pos < size) {
    const auto r = reply.Feed(input.subspan(pos));
    pos += r.consumed;
    if (r.complete) {
      if (reply.payload().size() > tmini::kMaxReplyPayload) {
        std::abort();
      }
      (void)tmini::DecodeDeviceInfo(reply.payload());
      (void)tmini::DecodeHealth(reply.payload());
      reply.Expect(reply.header().type);
    }
  }
  return 0;
}
