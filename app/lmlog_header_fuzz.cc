// libFuzzer target for a raw recording's header as `limo-mapper replay` reads it (built only
// with LIMO_FUZZ=ON and clang): the file is opened by sim::RawLogReader and the header's config
// text goes through app::ParseSlamOptions with the daemon's tables reserved, as
// app/raw_replay.cc does.
//
// Input: the first byte chooses the form. Odd: the rest is the config text, wrapped in a valid
// header (its CRC computed), so that the parser is reached on every run. Even: the rest is the
// whole file as is (the reader's checks of the header itself).
//
// Invariants checked: no crash or sanitizer report; a reader error has a message naming the
// file; a parse failure has a message naming the recorded config.

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "app/slam_config.h"
#include "sim_hal/raw_log.h"

namespace {

const std::string& InputPath() {
  static const std::string path = [] {
    const char* dir = std::getenv("TMPDIR");
    return std::string(dir != nullptr ? dir : "/tmp") + "/lmlog_header_fuzz." +
           std::to_string(getpid()) + ".lmlog";
  }();
  return path;
}

void Put(std::vector<uint8_t>* out, uint64_t value, int bytes) {
  for (int i = 0; i < bytes; ++i) out->push_back(static_cast<uint8_t>(value >> (8 * i)));
}

// A file header (docs/recording_format.md) carrying `config`.
std::vector<uint8_t> Header(const uint8_t* config, std::size_t size) {
  std::vector<uint8_t> out(sim::kRawLogMagic.begin(), sim::kRawLogMagic.end());
  Put(&out, sim::kRawLogVersion, 2);
  Put(&out, 0, 2);                                        // flags
  Put(&out, sim::kRawLogHeaderFixedBytes + size + 4, 4);  // header length
  Put(&out, 1'000'000'000, 8);                            // start, monotonic
  Put(&out, 1'700'000'000'000'000'000, 8);                // start, UTC
  Put(&out, 0, 4);                                        // sequence
  Put(&out, size, 4);
  out.insert(out.end(), config, config + size);
  Put(&out, sim::Crc32(out), 4);
  return out;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  std::vector<uint8_t> file;
  if ((data[0] & 1) != 0) {
    if (size - 1 > sim::kMaxRawLogConfigBytes) return 0;
    file = Header(data + 1, size - 1);
  } else {
    file.assign(data + 1, data + size);
  }
  std::FILE* out = std::fopen(InputPath().c_str(), "wb");
  if (out == nullptr) std::abort();
  if (!file.empty() && std::fwrite(file.data(), 1, file.size(), out) != file.size()) std::abort();
  std::fclose(out);

  sim::RawLogReader reader;
  if (reader.Open(InputPath(), sim::RawLogScope::kThisFileOnly) != sim::RawLogStatus::kOk) {
    if (reader.error_message().find(InputPath()) == std::string::npos) std::abort();
    if ((data[0] & 1) != 0) std::abort();  // a valid header is always read
    return 0;
  }
  const std::string source = InputPath() + " (the recorded config)";
  app::SlamOptions options;
  std::string error;
  if (!app::ParseSlamOptions(reader.header().config, source, &options, &error,
                             app::kDaemonTables)) {
    if (error.find(source) == std::string::npos) std::abort();
  }
  return 0;
}
