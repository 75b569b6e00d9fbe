// libFuzzer target for sim::CarmenLogReader (built only with LIMO_FUZZ=ON and clang).
//
// The input is written to a file (the reader reads files) and read to its end, plain or
// bzip2 as its first bytes say. Invariants checked: the read ends (end of log or an error
// status with a message); every line is accounted for exactly once (comment or blank,
// skipped, malformed, laser, odometry); records are finite, in range and in time order.

#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "sim_hal/carmen_log.h"

namespace {

const std::string& InputPath() {
  static const std::string path = [] {
    const char* dir = std::getenv("TMPDIR");
    return std::string(dir != nullptr ? dir : "/tmp") + "/carmen_log_fuzz." +
           std::to_string(getpid());
  }();
  return path;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::FILE* file = std::fopen(InputPath().c_str(), "wb");
  if (file == nullptr) std::abort();
  if (size > 0 && std::fwrite(data, 1, size, file) != size) std::abort();
  std::fclose(file);

  sim::CarmenLogReader reader;
  if (reader.Open(InputPath()) != sim::CarmenStatus::kOk) std::abort();
  auto record = std::make_unique<sim::CarmenRecord>();
  sim::CarmenStatus status;
  int64_t previous_ns = 0;
  uint64_t records = 0;
  while ((status = reader.Next(record.get())) == sim::CarmenStatus::kOk) {
    ++records;
    if (record->time_ns < previous_ns || record->time_ns < 0) std::abort();
    previous_ns = record->time_ns;
    if (!std::isfinite(record->label_time_s)) std::abort();
    if (record->type != sim::CarmenRecordType::kLaser) continue;
    const core::LaserScan& scan = record->laser.scan;
    if (scan.beams.empty() || scan.beams.size() > core::kMaxBeamsPerScan) std::abort();
    for (const core::LaserBeam& beam : scan.beams) {
      if (!(beam.range_m >= 0.0f) || beam.range_m > 80.0f || beam.time_ns != record->time_ns) {
        std::abort();
      }
    }
  }
  if (status != sim::CarmenStatus::kEndOfLog && reader.error_message().empty()) std::abort();
  if (reader.Next(record.get()) != status) std::abort();  // sticky
  const sim::CarmenLogStats& s = reader.stats();
  if (s.laser_lines + s.odom_lines != records) std::abort();
  if (status == sim::CarmenStatus::kEndOfLog && s.lines != s.comment_or_blank_lines +
                                                               s.skipped_lines + s.malformed_lines +
                                                               s.laser_lines + s.odom_lines) {
    std::abort();
  }
  if (!reader.compressed() && s.bytes != size) std::abort();
  return 0;
}
