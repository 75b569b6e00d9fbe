#include "drivers/tmini_lidar/scan_parser.h"

#include <algorithm>
#include <cstring>

namespace tmini {
namespace {

inline uint16_t Word(const uint8_t* p) { return static_cast<uint16_t>(p[0] | (p[1] << 8)); }

}  // namespace

uint16_t ComputePacketChecksum(std::span<const uint8_t> packet) {
  const uint8_t* p = packet.data();
  const std::size_t lsn = p[3];
  uint16_t cs = static_cast<uint16_t>(Word(p) ^ Word(p + 2) ^ Word(p + 4) ^ Word(p + 6));
  const uint8_t* s = p + kPacketHeaderSize;
  for (std::size_t i = 0; i < lsn; ++i, s += kSampleSize) {
    cs ^= static_cast<uint16_t>(s[0] ^ Word(s + 1));
  }
  return cs;
}

void DecodePacket(std::span<const uint8_t> packet, int64_t arrival_time_ns, ScanPacket* out) {
  const uint8_t* p = packet.data();
  out->ct = p[2];
  out->sample_count = p[3];
  out->fsa = Word(p + 4);
  out->lsa = Word(p + 6);
  out->checksum = Word(p + 8);
  out->zero_packet = (out->ct & 1) != 0;
  out->frequency_hz = out->zero_packet ? (out->ct >> 1) / 10.0 : 0.0;
  out->arrival_time_ns = arrival_time_ns;
  const std::size_t n = out->sample_count;
  const double first = RawAngleToDegrees(out->fsa);
  double step = 0.0;
  if (n > 1) {
    double diff = RawAngleToDegrees(out->lsa) - first;
    if (diff < 0.0) {
      diff += 360.0;
    }
    step = diff / static_cast<double>(n - 1);
  }
  const uint8_t* s = p + kPacketHeaderSize;
  for (std::size_t i = 0; i < n; ++i, s += kSampleSize) {
    ScanSample& sample = out->samples[i];
    double angle = first + static_cast<double>(i) * step;
    if (angle >= 360.0) {
      angle -= 360.0;
    }
    const uint16_t w = Word(s + 1);
    sample.angle_deg = angle;
    sample.distance_mm = static_cast<uint16_t>(w >> 2);
    sample.flag = static_cast<uint8_t>(w & 3);
    sample.intensity = s[0];
  }
}

void ScanParser::Feed(std::span<const uint8_t> bytes, int64_t arrival_time_ns, PacketSink& sink) {
  counters_.bytes += bytes.size();
  while (!bytes.empty()) {
    const std::size_t n = std::min(kBufferSize - size_, bytes.size());
    std::memcpy(buffer_.data() + size_, bytes.data(), n);
    size_ += n;
    bytes = bytes.subspan(n);
    const std::size_t consumed = Process(arrival_time_ns, sink);
    if (consumed > 0) {
      std::memmove(buffer_.data(), buffer_.data() + consumed, size_ - consumed);
      size_ -= consumed;
    }
  }
}

void ScanParser::Reset() {
  if (size_ > 0) {
    Discard(size_);
  }
  size_ = 0;
  in_sync_ = false;
}

void ScanParser::Discard(std::size_t n) {
  counters_.bytes_discarded += n;
  if (in_sync_) {
    ++counters_.resyncs;
    in_sync_ = false;
  }
}

std::size_t ScanParser::Process(int64_t arrival_time_ns, PacketSink& sink) {
  const uint8_t* const b = buffer_.data();
  std::size_t pos = 0;
  while (pos < size_) {
    const void* hit = std::memchr(b + pos, kPacketSync1, size_ - pos);
    if (hit == nullptr) {
      Discard(size_ - pos);
      return size_;
    }
    const std::size_t i = static_cast<std::size_t>(static_cast<const uint8_t*>(hit) - b);
    if (i > pos) {
      Discard(i - pos);
    }
    pos = i;
    const std::size_t avail = size_ - i;
    if (avail < 2) {
      return i;
    }
    if (b[i + 1] != kPacketSync2) {
      Discard(1);  // a lone 0xAA (or the first of AA AA 55)
      pos = i + 1;
      continue;
    }
    if (avail < kPacketHeaderSize) {
      return i;
    }
    const std::size_t lsn = b[i + 3];
    if (lsn > kMaxSamplesPerPacket) {
      ++counters_.bad_sample_counts;
      Discard(1);
      pos = i + 1;
      continue;
    }
    if ((b[i + 4] & 1) == 0 || (b[i + 6] & 1) == 0) {
      ++counters_.bad_check_bits;
      Discard(1);
      pos = i + 1;
      continue;
    }
    const std::size_t total = kPacketHeaderSize + kSampleSize * lsn;
    if (avail < total) {
      return i;
    }
    const std::span<const uint8_t> packet(b + i, total);
    if (ComputePacketChecksum(packet) != Word(b + i + 8)) {
      ++counters_.checksum_errors;
      Discard(1);
      pos = i + 1;
      continue;
    }
    if (lsn > 1) {
      double span = RawAngleToDegrees(Word(b + i + 6)) - RawAngleToDegrees(Word(b + i + 4));
      if (span < 0.0) {
        span += 360.0;
      }
      if (span > options_.max_packet_span_deg) {
        ++counters_.bad_angle_spans;
        Discard(1);
        pos = i + 1;
        continue;
      }
    }
    DecodePacket(packet, arrival_time_ns, &packet_);
    ++counters_.packets_ok;
    if (packet_.zero_packet) {
      ++counters_.zero_packets;
    }
    in_sync_ = true;
    pos = i + total;
    sink.OnPacket(packet_);
  }
  return pos;
}

}  // namespace tmini
