// libFuzzer target for sim::RawLogReader (built only with LIMO_FUZZ=ON and clang).
//
// The input is written to a file (the reader reads files) and read to its end as one file.
// Invariants checked: the read ends (end of log, or an error status with a message naming
// the file); a clean end accounts for every byte of the file (header, records, skipped
// stretches, torn tail); records are of known types with payloads of their type's size;
// the statistics add up; the final status is sticky.

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "sim_hal/raw_log.h"

namespace {

const std::string& InputPath() {
  static const std::string path = [] {
    const char* dir = std::getenv("TMPDIR");
    return std::string(dir != nullptr ? dir : "/tmp") + "/raw_log_fuzz." +
           std::to_string(getpid()) + ".lmlog";
  }();
  return path;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::FILE* file = std::fopen(InputPath().c_str(), "wb");
  if (file == nullptr) std::abort();
  if (size > 0 && std::fwrite(data, 1, size, file) != size) std::abort();
  std::fclose(file);

  sim::RawLogReader reader;
  sim::RawLogStatus status = reader.Open(InputPath(), sim::RawLogScope::kThisFileOnly);
  uint64_t records = 0;
  if (status == sim::RawLogStatus::kOk) {
    sim::RawLogRecord record;
    while ((status = reader.Next(&record)) == sim::RawLogStatus::kOk) {
      ++records;
      switch (static_cast<sim::RawRecordType>(record.type)) {
        case sim::RawRecordType::kLidarBytes:
          if (record.bytes.empty() || record.bytes.size() > sim::kMaxLidarChunkBytes) std::abort();
          break;
        case sim::RawRecordType::kCanReceived:
        case sim::RawRecordType::kCanSent:
          if (record.frame.timestamp_ns != record.time_ns || !record.bytes.empty()) std::abort();
          break;
        case sim::RawRecordType::kLidarReset:
          if (!record.bytes.empty()) std::abort();
          break;
        default:
          std::abort();  // unknown types are skipped, never delivered
      }
    }
    if (reader.Next(&record) != status) std::abort();  // sticky
  }
  if (status != sim::RawLogStatus::kEndOfLog && reader.error_message().empty()) std::abort();
  if (status != sim::RawLogStatus::kEndOfLog &&
      reader.error_message().find(InputPath()) == std::string_view::npos) {
    std::abort();
  }
  const sim::RawLogReaderStats& s = reader.stats();
  if (s.records != records) std::abort();
  if (s.records != s.lidar_chunks + s.can_received + s.can_sent + s.lidar_resets) std::abort();
  if (status == sim::RawLogStatus::kEndOfLog) {
    if (s.bytes != size) std::abort();
    if (reader.fraction_read() != 1.0) std::abort();
    if (s.truncated_tail > 1 || (s.truncated_tail == 0 && s.tail_bytes != 0)) std::abort();
  }
  return 0;
}
