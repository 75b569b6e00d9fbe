// How long reading a CARMEN log takes: the Intel log (16.4 MB of text, 13631 FLASER and
// 26915 ODOM lines) read through sim::CarmenLogReader from its bzip2 file, from a plain
// copy (parsing alone), and decompressed without parsing (libbz2 alone).
//
//   carmen_log_benchmark [--benchmark_filter=...]
// The logs come from LIMO_SHARED_DATA_DIR; a benchmark whose log is absent reports an error.

#include <benchmark/benchmark.h>
#include <bzlib.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "sim_hal/carmen_log.h"

namespace {

std::string IntelPath() { return std::string(LIMO_SHARED_DATA_DIR) + "/intel/intel.clf.bz2"; }

// Decompresses the Intel log once into the build tree; "" when that fails.
const std::string& PlainIntelPath() {
  static const std::string path = [] {
    const std::filesystem::path dir = std::filesystem::path(LIMO_TEST_TMP_DIR) / "carmen_bench";
    std::filesystem::create_directories(dir);
    const std::string out_path = (dir / "intel.clf").string();
    std::FILE* in = std::fopen(IntelPath().c_str(), "rb");
    if (in == nullptr) return std::string();
    std::FILE* out = std::fopen(out_path.c_str(), "wb");
    int error = BZ_OK;
    BZFILE* bz = BZ2_bzReadOpen(&error, in, 0, 0, nullptr, 0);
    std::vector<char> chunk(1 << 16);
    while (error == BZ_OK) {
      const int n = BZ2_bzRead(&error, bz, chunk.data(), static_cast<int>(chunk.size()));
      if (n > 0) std::fwrite(chunk.data(), 1, static_cast<std::size_t>(n), out);
    }
    const bool ok = error == BZ_STREAM_END;
    BZ2_bzReadClose(&error, bz);
    std::fclose(in);
    std::fclose(out);
    return ok ? out_path : std::string();
  }();
  return path;
}

void ReadLog(benchmark::State& state, const std::string& path) {
  if (path.empty() || !std::filesystem::exists(path)) {
    state.SkipWithError("the Intel log is absent (LIMO_SHARED_DATA_DIR)");
    return;
  }
  sim::CarmenLogReader reader;
  auto record = std::make_unique<sim::CarmenRecord>();
  uint64_t records = 0;
  uint64_t bytes = 0;
  for (auto _ : state) {
    if (reader.Open(path) != sim::CarmenStatus::kOk) {
      state.SkipWithError(std::string(reader.error_message()).c_str());
      return;
    }
    sim::CarmenStatus status;
    while ((status = reader.Next(record.get())) == sim::CarmenStatus::kOk) {
      benchmark::DoNotOptimize(record->time_ns);
      ++records;
    }
    if (status != sim::CarmenStatus::kEndOfLog) {
      state.SkipWithError(std::string(reader.error_message()).c_str());
      return;
    }
    bytes += reader.stats().bytes;
  }
  state.counters["records"] =
      static_cast<double>(records) / static_cast<double>(state.iterations());
  state.SetBytesProcessed(static_cast<int64_t>(bytes));
}

void BM_ReadIntelBzip2(benchmark::State& state) { ReadLog(state, IntelPath()); }
BENCHMARK(BM_ReadIntelBzip2)->Unit(benchmark::kMillisecond)->MinTime(2.0);

void BM_ReadIntelPlain(benchmark::State& state) { ReadLog(state, PlainIntelPath()); }
BENCHMARK(BM_ReadIntelPlain)->Unit(benchmark::kMillisecond)->MinTime(2.0);

// libbz2 alone: the floor under BM_ReadIntelBzip2.
void BM_DecompressIntelOnly(benchmark::State& state) {
  std::vector<char> chunk(256 * 1024);
  for (auto _ : state) {
    std::FILE* in = std::fopen(IntelPath().c_str(), "rb");
    if (in == nullptr) {
      state.SkipWithError("the Intel log is absent (LIMO_SHARED_DATA_DIR)");
      return;
    }
    int error = BZ_OK;
    BZFILE* bz = BZ2_bzReadOpen(&error, in, 0, 0, nullptr, 0);
    int64_t total = 0;
    while (error == BZ_OK) {
      total += BZ2_bzRead(&error, bz, chunk.data(), static_cast<int>(chunk.size()));
    }
    BZ2_bzReadClose(&error, bz);
    std::fclose(in);
    benchmark::DoNotOptimize(total);
  }
}
BENCHMARK(BM_DecompressIntelOnly)->Unit(benchmark::kMillisecond)->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
