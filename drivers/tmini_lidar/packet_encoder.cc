#include "drivers/tmini_lidar/packet_encoder.h"

#include "drivers/tmini_lidar/scan_parser.h"

namespace tmini {

std::size_t EncodeScanPacket(uint8_t ct, uint16_t fsa_field, uint16_t lsa_field,
                             std::span<const RawSample> samples, std::span<uint8_t> out) {
  const std::size_t size = kPacketHeaderSize + kSampleSize * samples.size();
  if (samples.size() > kMaxSamplesPerPacket || out.size() < size) {
    return 0;
  }
  out[0] = kPacketSync1;
  out[1] = kPacketSync2;
  out[2] = ct;
  out[3] = static_cast<uint8_t>(samples.size());
  out[4] = static_cast<uint8_t>(fsa_field & 0xFF);
  out[5] = static_cast<uint8_t>(fsa_field >> 8);
  out[6] = static_cast<uint8_t>(lsa_field & 0xFF);
  out[7] = static_cast<uint8_t>(lsa_field >> 8);
  for (std::size_t i = 0; i < samples.size(); ++i) {
    uint8_t* s = out.data() + kPacketHeaderSize + kSampleSize * i;
    s[0] = samples[i].intensity;
    s[1] = static_cast<uint8_t>(samples[i].word & 0xFF);
    s[2] = static_cast<uint8_t>(samples[i].word >> 8);
  }
  const uint16_t cs = ComputePacketChecksum(out.first(size));
  out[8] = static_cast<uint8_t>(cs & 0xFF);
  out[9] = static_cast<uint8_t>(cs >> 8);
  return size;
}

}  // namespace tmini
