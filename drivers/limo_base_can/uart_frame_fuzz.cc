// libFuzzer target for the LIMO UART framing, the payload codec and the chassis' frame
// handling (built only with LIMO_FUZZ=ON and clang).
//
// The input is split into chunks at positions its first byte chooses. Invariants checked:
// every byte fed is in an accepted frame, counted as dropped, or pending; every accepted
// frame has an 11-bit id and a matching checksum; decode and encode are idempotent after
// one round trip; the chassis' odometry stays finite whatever it is fed.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>

#include "drivers/limo_base_can/chassis.h"
#include "drivers/limo_base_can/limo_codec.h"
#include "drivers/limo_base_can/uart_frame.h"

namespace {

class NullBus final : public hal::CanBus {
 public:
  hal::CanStatus Send(const hal::CanFrame&) override { return hal::CanStatus::kOk; }
  hal::CanStatus Receive(hal::CanFrame*, int64_t) override { return hal::CanStatus::kTimeout; }
  hal::CanStatus SetFilters(std::span<const hal::CanFilter>) override {
    return hal::CanStatus::kOk;
  }
  hal::CanBusState state() const override { return hal::CanBusState::kActive; }
  hal::CanCounters counters() const override { return {}; }
};

void Check(bool ok) {
  if (!ok) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::size_t chunk = 1 + data[0] % 17;
  ++data;
  --size;
  NullBus bus;
  limo::Chassis chassis(bus, limo::ChassisOptions{});
  (void)chassis.Start(0);
  limo::UartFrameParser parser;
  int64_t t = 0;
  for (std::size_t at = 0; at < size; at += chunk) {
    const std::size_t n = at + chunk <= size ? chunk : size - at;
    parser.Feed(std::span<const uint8_t>(data + at, n), [&](const limo::UartFrame& u) {
      Check(u.id <= hal::kCanStandardIdMask);
      Check(limo::UartChecksum(std::span<const uint8_t, 8>(u.data)) ==
            limo::EncodeUartFrame(u)[13]);
      hal::CanFrame f;
      f.id = u.id;
      f.dlc = 8;
      f.data = u.data;
      f.timestamp_ns = (t += 1'000'000 * (1 + u.count % 30));
      const limo::DecodeResult r = limo::Decode(f);
      if (r.status == limo::DecodeStatus::kOk) {
        const auto once = limo::Encode(r.message);
        Check(once.has_value() && once->id == f.id);
        const limo::DecodeResult again = limo::Decode(*once);
        Check(again.status == limo::DecodeStatus::kOk);
        const auto twice = limo::Encode(again.message);
        Check(twice.has_value() && twice->data == once->data);
      } else {
        Check(r.status == limo::DecodeStatus::kUnknownId);
      }
      chassis.HandleFrame(f);
      chassis.Step(t);
      if (const auto odo = chassis.odometry()) {
        Check(std::isfinite(odo->x_m) && std::isfinite(odo->y_m) &&
              std::isfinite(odo->heading_rad));
      }
    });
  }
  const limo::UartParserCounters& c = parser.counters();
  Check(c.frames * limo::kUartFrameSize + c.discarded_bytes + c.header_errors + c.checksum_errors +
            parser.pending_bytes() ==
        size);
  return 0;
}
