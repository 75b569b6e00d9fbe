#include "sim_hal/raw_log.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>

#include <algorithm>
#include <array>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "sim_hal/raw_log_player.h"
#include "sim_hal/sim_clock.h"

namespace sim {
namespace {

namespace fs = std::filesystem;

// 2026-12-13 01:02:03 UTC.
constexpr int64_t kUtcNs = 1'797'123'723'000'000'000;

fs::path TestDir(const std::string& name) {
  const fs::path dir = fs::path(LIMO_TEST_TMP_DIR) / ("raw_log_test_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

RawLogWriterOptions TestOptions() {
  RawLogWriterOptions o;
  o.sync_on_flush = false;
  o.start_monotonic_ns = 123'456'789;
  o.start_utc_ns = kUtcNs;
  return o;
}

// What a test wrote, to compare with what is read.
struct Expected {
  uint8_t type = 0;
  int64_t time_ns = 0;
  std::vector<uint8_t> bytes;
  hal::CanFrame frame;
};

std::vector<uint8_t> Bytes(std::size_t n, uint8_t seed) {
  std::vector<uint8_t> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = static_cast<uint8_t>(seed * 31 + i * 7 + (i >> 3));
  return v;
}

hal::CanFrame Frame(uint32_t id, int64_t time_ns, uint8_t seed) {
  hal::CanFrame f;
  f.id = id;
  f.dlc = 8;
  for (int i = 0; i < 8; ++i) f.data[i] = static_cast<uint8_t>(seed + i);
  f.timestamp_ns = time_ns;
  return f;
}

// Writes a small mixed log; returns the records in order.
std::vector<Expected> WriteMixed(RawLogWriter* w, int count) {
  std::vector<Expected> out;
  for (int i = 0; i < count; ++i) {
    const int64_t t = 1'000'000'000 + i * 1'000'000;
    switch (i % 4) {
      case 0: {
        Expected e{1, t, Bytes(20 + i, static_cast<uint8_t>(i)), {}};
        w->AppendLidarBytes(e.bytes, t);
        out.push_back(e);
        break;
      }
      case 1:
      case 2: {
        Expected e{static_cast<uint8_t>(i % 4 == 1 ? 2 : 3),
                   t,
                   {},
                   Frame(0x221 + i, t, static_cast<uint8_t>(i))};
        w->AppendCanFrame(e.frame, i % 4 == 2);
        out.push_back(e);
        break;
      }
      default:
        w->AppendLidarReset(t);
        out.push_back(Expected{4, t, {}, {}});
        break;
    }
  }
  return out;
}

void ExpectSame(const Expected& e, const RawLogRecord& r, int index) {
  ASSERT_EQ(r.type, e.type) << index;
  EXPECT_EQ(r.time_ns, e.time_ns) << index;
  if (e.type == 1) {
    EXPECT_EQ(std::vector<uint8_t>(r.bytes.begin(), r.bytes.end()), e.bytes) << index;
  }
  if (e.type == 2 || e.type == 3) {
    EXPECT_EQ(r.frame.id, e.frame.id) << index;
    EXPECT_EQ(r.frame.dlc, e.frame.dlc) << index;
    EXPECT_EQ(r.frame.extended, e.frame.extended) << index;
    EXPECT_EQ(r.frame.rtr, e.frame.rtr) << index;
    EXPECT_EQ(r.frame.error, e.frame.error) << index;
    EXPECT_EQ(r.frame.data, e.frame.data) << index;
    EXPECT_EQ(r.frame.timestamp_ns, e.time_ns) << index;
  }
}

// Reads everything; the final status in *status.
std::vector<Expected> ReadAll(RawLogReader* reader, RawLogStatus* status) {
  std::vector<Expected> out;
  RawLogRecord r;
  while ((*status = reader->Next(&r)) == RawLogStatus::kOk) {
    Expected e{r.type, r.time_ns, std::vector<uint8_t>(r.bytes.begin(), r.bytes.end()), r.frame};
    out.push_back(e);
  }
  return out;
}

std::vector<char> ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<char>(std::istreambuf_iterator<char>(in), {});
}

void WriteFile(const fs::path& path, const std::vector<char>& bytes, std::size_t n) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(n));
}

TEST(RawLogTest, Crc32IsIsoHdlc) {
  const std::string check = "123456789";
  const auto* p = reinterpret_cast<const uint8_t*>(check.data());
  EXPECT_EQ(Crc32(std::span<const uint8_t>(p, check.size())), 0xCBF43926u);
  // Chained in two parts gives the same.
  EXPECT_EQ(Crc32(std::span<const uint8_t>(p + 4, 5), Crc32(std::span<const uint8_t>(p, 4))),
            0xCBF43926u);
  EXPECT_EQ(Crc32({}), 0u);
}

TEST(RawLogTest, RoundTripOfEveryRecordType) {
  const fs::path dir = TestDir("round_trip");
  RawLogWriter w;
  std::string error;
  const std::string config = "[output]\nrecord = true\n# ünïcode\n";
  ASSERT_TRUE(w.Open(dir.string(), "limo", config, TestOptions(), &error)) << error;
  const fs::path first = w.path();
  EXPECT_EQ(first.filename().string(), "limo-20261213-010203-000.lmlog");
  std::vector<Expected> expected;
  // A lidar chunk longer than one record's limit is split in order.
  const std::vector<uint8_t> big = Bytes(kMaxLidarChunkBytes + 100, 9);
  w.AppendLidarBytes(big, 5);
  expected.push_back({1, 5, std::vector<uint8_t>(big.begin(), big.begin() + kMaxLidarChunkBytes)});
  expected.push_back({1, 5, std::vector<uint8_t>(big.begin() + kMaxLidarChunkBytes, big.end())});
  hal::CanFrame ext = Frame(0x1ABCDEF0, 6, 3);
  ext.extended = true;
  ext.rtr = true;
  ext.dlc = 3;
  w.AppendCanFrame(ext, false);
  expected.push_back({2, 6, {}, ext});
  hal::CanFrame err = Frame(0x040, 7, 4);
  err.error = true;
  w.AppendCanFrame(err, false);
  expected.push_back({2, 7, {}, err});
  hal::CanFrame sent = Frame(0x111, -8, 5);  // negative times survive too
  w.AppendCanFrame(sent, true);
  expected.push_back({3, -8, {}, sent});
  w.AppendLidarReset(9);
  expected.push_back({4, 9, {}, {}});
  const std::vector<Expected> mixed = WriteMixed(&w, 12);
  expected.insert(expected.end(), mixed.begin(), mixed.end());
  w.Close();
  EXPECT_EQ(w.counters().records, expected.size());
  EXPECT_EQ(w.counters().files, 1u);
  EXPECT_EQ(w.counters().write_errors, 0u);
  EXPECT_EQ(w.counters().bytes, fs::file_size(first));

  RawLogReader reader;
  ASSERT_EQ(reader.Open(first.string()), RawLogStatus::kOk) << reader.error_message();
  EXPECT_EQ(reader.header().version, kRawLogVersion);
  EXPECT_EQ(reader.header().config, config);
  EXPECT_EQ(reader.header().start_monotonic_ns, 123'456'789);
  EXPECT_EQ(reader.header().start_utc_ns, kUtcNs);
  EXPECT_EQ(reader.header().sequence, 0u);
  EXPECT_DOUBLE_EQ(reader.fraction_read(), static_cast<double>(reader.header().config.size() + 44) /
                                               static_cast<double>(fs::file_size(first)));
  RawLogStatus status;
  const std::vector<Expected> got = ReadAll(&reader, &status);
  EXPECT_EQ(status, RawLogStatus::kEndOfLog);
  ASSERT_EQ(got.size(), expected.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    RawLogRecord r;
    r.type = got[i].type;
    r.time_ns = got[i].time_ns;
    r.bytes = got[i].bytes;
    r.frame = got[i].frame;
    ExpectSame(expected[i], r, static_cast<int>(i));
  }
  EXPECT_DOUBLE_EQ(reader.fraction_read(), 1.0);
  EXPECT_EQ(reader.stats().truncated_tail, 0u);
  EXPECT_EQ(reader.stats().corrupt_records, 0u);
  EXPECT_EQ(reader.stats().records, expected.size());
  EXPECT_EQ(reader.stats().bytes, fs::file_size(first));
  EXPECT_EQ(reader.Next(nullptr), RawLogStatus::kEndOfLog);  // sticky
  EXPECT_TRUE(HasRawLogMagic(first.string()));
}

TEST(RawLogTest, RotatesAndReadsAcrossFiles) {
  const fs::path dir = TestDir("rotation");
  RawLogWriter w;
  std::string error;
  RawLogWriterOptions options = TestOptions();
  options.max_file_bytes = 160;  // a header (44 + 3) and two or three records
  ASSERT_TRUE(w.Open(dir.string(), "rot", "abc", options, &error)) << error;
  const std::string first = w.path().data();
  const std::vector<Expected> expected = WriteMixed(&w, 40);
  w.Flush();
  w.Close();
  const uint64_t files = w.counters().files;
  ASSERT_GT(files, 5u);
  uint64_t total = 0;
  for (uint32_t n = 0; n < files; ++n) {
    char name[64];
    std::snprintf(name, sizeof(name), "rot-20261213-010203-%03u.lmlog", n);
    ASSERT_TRUE(fs::exists(dir / name)) << name;
    EXPECT_LE(fs::file_size(dir / name), options.max_file_bytes) << name;
    total += fs::file_size(dir / name);
  }
  EXPECT_EQ(w.counters().bytes, total);

  // The whole session, from the first file or from any other file of it.
  for (const uint32_t start : {0u, 3u, static_cast<uint32_t>(files - 1)}) {
    char name[64];
    std::snprintf(name, sizeof(name), "rot-20261213-010203-%03u.lmlog", start);
    RawLogReader reader;
    ASSERT_EQ(reader.Open((dir / name).string()), RawLogStatus::kOk) << reader.error_message();
    EXPECT_EQ(reader.files().size(), files);
    RawLogStatus status;
    const std::vector<Expected> got = ReadAll(&reader, &status);
    EXPECT_EQ(status, RawLogStatus::kEndOfLog) << reader.error_message();
    ASSERT_EQ(got.size(), expected.size()) << start;
    for (std::size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(got[i].type, expected[i].type);
      EXPECT_EQ(got[i].time_ns, expected[i].time_ns);
    }
    EXPECT_EQ(reader.stats().files, files);
    EXPECT_EQ(reader.header().config, "abc");
  }
  // From a file on, and one file only: a suffix of the records.
  char third[64];
  std::snprintf(third, sizeof(third), "rot-20261213-010203-%03u.lmlog", 3u);
  RawLogReader from;
  ASSERT_EQ(from.Open((dir / third).string(), RawLogScope::kFromThisFile), RawLogStatus::kOk);
  RawLogStatus status;
  const std::vector<Expected> tail = ReadAll(&from, &status);
  EXPECT_EQ(from.header().sequence, 3u);
  ASSERT_FALSE(tail.empty());
  EXPECT_LT(tail.size(), expected.size());
  EXPECT_EQ(tail.back().time_ns, expected.back().time_ns);
  EXPECT_EQ(tail.front().time_ns, expected[expected.size() - tail.size()].time_ns);
  RawLogReader only;
  ASSERT_EQ(only.Open((dir / third).string(), RawLogScope::kThisFileOnly), RawLogStatus::kOk);
  const std::vector<Expected> one = ReadAll(&only, &status);
  EXPECT_GE(one.size(), 1u);
  EXPECT_LT(one.size(), tail.size());
  EXPECT_EQ(one.front().time_ns, tail.front().time_ns);
  (void)first;
}

TEST(RawLogTest, TruncationAtEveryOffsetReadsEveryCompleteRecordAndNothingElse) {
  const fs::path dir = TestDir("truncation");
  RawLogWriter w;
  std::string error;
  ASSERT_TRUE(w.Open(dir.string(), "cut", "k = 1\n", TestOptions(), &error)) << error;
  const fs::path path = w.path();
  const std::vector<Expected> expected = WriteMixed(&w, 10);
  w.Close();
  const std::vector<char> whole = ReadFile(path);
  // Where each record ends.
  std::vector<std::size_t> ends;
  std::size_t offset = kRawLogHeaderFixedBytes + 6 + 4;
  const std::size_t header_end = offset;
  for (const Expected& e : expected) {
    offset += kRawLogRecordOverhead +
              (e.type == 1 ? e.bytes.size() : (e.type == 4 ? 0 : kRawLogCanPayloadBytes));
    ends.push_back(offset);
  }
  ASSERT_EQ(offset, whole.size());
  const fs::path cut = dir / "cut-20261213-010203-000.lmlog";
  for (std::size_t n = 0; n <= whole.size(); ++n) {
    WriteFile(cut, whole, n);
    RawLogReader reader;
    if (n < header_end) {
      // The first file must hold its whole header: nothing to read, said so.
      ASSERT_EQ(reader.Open(cut.string()), RawLogStatus::kTruncatedHeader) << n;
      EXPECT_NE(reader.error_message().find("truncated header"), std::string_view::npos)
          << reader.error_message();
      EXPECT_NE(reader.error_message().find(cut.filename().string()), std::string_view::npos);
      continue;
    }
    ASSERT_EQ(reader.Open(cut.string()), RawLogStatus::kOk) << n << ": " << reader.error_message();
    RawLogStatus status;
    const std::vector<Expected> got = ReadAll(&reader, &status);
    ASSERT_EQ(status, RawLogStatus::kEndOfLog) << n << ": " << reader.error_message();
    std::size_t complete = 0;
    while (complete < ends.size() && ends[complete] <= n) ++complete;
    ASSERT_EQ(got.size(), n < header_end ? 0 : complete) << n;
    for (std::size_t i = 0; i < got.size(); ++i) {
      ASSERT_EQ(got[i].type, expected[i].type) << n;
      ASSERT_EQ(got[i].time_ns, expected[i].time_ns) << n;
      ASSERT_EQ(got[i].bytes, expected[i].bytes) << n;
    }
    const bool at_boundary = n == header_end || (complete > 0 && ends[complete - 1] == n);
    EXPECT_EQ(reader.stats().truncated_tail, at_boundary ? 0u : 1u) << n;
    EXPECT_EQ(reader.stats().corrupt_records, 0u) << n;
  }
}

TEST(RawLogTest, FlippedByteInTheMiddleIsDetectedAndSkipped) {
  const fs::path dir = TestDir("flip");
  RawLogWriter w;
  std::string error;
  ASSERT_TRUE(w.Open(dir.string(), "flip", "", TestOptions(), &error)) << error;
  const fs::path path = w.path();
  const std::vector<Expected> expected = WriteMixed(&w, 9);
  w.Close();
  const std::vector<char> whole = ReadFile(path);
  // Record 4 (a lidar chunk) spans [begin, end).
  std::size_t begin = kRawLogHeaderFixedBytes + 4;
  for (int i = 0; i < 4; ++i) {
    const Expected& e = expected[i];
    begin += kRawLogRecordOverhead +
             (e.type == 1 ? e.bytes.size() : (e.type == 4 ? 0 : kRawLogCanPayloadBytes));
  }
  ASSERT_EQ(expected[4].type, 1);
  const std::size_t end = begin + kRawLogRecordOverhead + expected[4].bytes.size();
  const fs::path bad = dir / "bad.lmlog";
  for (std::size_t k = begin; k < end; ++k) {
    for (const uint8_t mask : {0x01, 0x80, 0xFF}) {
      std::vector<char> copy = whole;
      copy[k] = static_cast<char>(copy[k] ^ mask);
      WriteFile(bad, copy, copy.size());
      RawLogReader reader;
      ASSERT_EQ(reader.Open(bad.string()), RawLogStatus::kOk);
      RawLogStatus status;
      const std::vector<Expected> got = ReadAll(&reader, &status);
      ASSERT_EQ(status, RawLogStatus::kEndOfLog);
      ASSERT_EQ(got.size(), expected.size() - 1) << k;
      for (std::size_t i = 0; i < got.size(); ++i) {
        const Expected& e = expected[i < 4 ? i : i + 1];
        ASSERT_EQ(got[i].time_ns, e.time_ns) << k;
        ASSERT_EQ(got[i].bytes, e.bytes) << k;
      }
      EXPECT_EQ(reader.stats().corrupt_records, 1u) << k;
      EXPECT_EQ(reader.stats().bytes_skipped, end - begin) << k;
      EXPECT_EQ(reader.stats().truncated_tail, 0u) << k;
    }
  }
  // A flipped header byte makes the file unreadable, with a message naming it.
  std::vector<char> copy = whole;
  copy[20] = static_cast<char>(copy[20] ^ 1);
  WriteFile(bad, copy, copy.size());
  RawLogReader reader;
  EXPECT_EQ(reader.Open(bad.string()), RawLogStatus::kCorruptHeader);
  EXPECT_NE(reader.error_message().find("bad.lmlog"), std::string_view::npos);
  EXPECT_NE(reader.error_message().find("CRC"), std::string_view::npos);
}

TEST(RawLogTest, BadMagicAndUnsupportedVersionAreErrorsNamingTheFile) {
  const fs::path dir = TestDir("magic");
  RawLogWriter w;
  std::string error;
  ASSERT_TRUE(w.Open(dir.string(), "m", "", TestOptions(), &error)) << error;
  const fs::path path = w.path();
  (void)WriteMixed(&w, 3);
  w.Close();
  std::vector<char> bytes = ReadFile(path);
  const fs::path bad = dir / "other.lmlog";
  bytes[0] = 'X';
  WriteFile(bad, bytes, bytes.size());
  RawLogReader reader;
  EXPECT_EQ(reader.Open(bad.string()), RawLogStatus::kBadMagic);
  EXPECT_NE(reader.error_message().find("other.lmlog: not a limo-mapper recording (bad magic)"),
            std::string_view::npos)
      << reader.error_message();
  EXPECT_FALSE(HasRawLogMagic(bad.string()));
  bytes[0] = 'L';
  bytes[8] = 7;  // version 7
  WriteFile(bad, bytes, bytes.size());
  EXPECT_EQ(reader.Open(bad.string()), RawLogStatus::kUnsupportedVersion);
  EXPECT_NE(reader.error_message().find("other.lmlog"), std::string_view::npos);
  EXPECT_NE(reader.error_message().find("version 7"), std::string_view::npos)
      << reader.error_message();
  RawLogRecord r;
  EXPECT_EQ(reader.Next(&r), RawLogStatus::kUnsupportedVersion);  // sticky
  EXPECT_EQ(reader.Open((dir / "missing.lmlog").string()), RawLogStatus::kOpenFailed);
  EXPECT_NE(reader.error_message().find("missing.lmlog"), std::string_view::npos);
  // A text file is not a recording.
  const fs::path text = dir / "notes.txt";
  WriteFile(text, std::vector<char>{'h', 'e', 'l', 'l', 'o', '\n'}, 6);
  EXPECT_EQ(reader.Open(text.string()), RawLogStatus::kBadMagic);
}

TEST(RawLogTest, WriterRefusesBadOptionsAndAnExistingFile) {
  const fs::path dir = TestDir("options");
  RawLogWriter w;
  std::string error;
  RawLogWriterOptions small = TestOptions();
  small.buffer_bytes = 100;
  EXPECT_FALSE(w.Open(dir.string(), "x", "", small, &error));
  EXPECT_NE(error.find("100"), std::string::npos) << error;
  EXPECT_FALSE(w.Open(dir.string(), "a/b", "", TestOptions(), &error));
  EXPECT_NE(error.find("a/b"), std::string::npos) << error;
  ASSERT_TRUE(w.Open(dir.string(), "x", "", TestOptions(), &error)) << error;
  w.Close();
  RawLogWriter again;  // the same second and prefix: the file exists
  EXPECT_FALSE(again.Open(dir.string(), "x", "", TestOptions(), &error));
  EXPECT_NE(error.find("x-20261213-010203-000.lmlog"), std::string::npos) << error;
  // Appends to a writer that is not open are ignored.
  again.AppendLidarReset(1);
  EXPECT_EQ(again.counters().records, 0u);
}

// Uniform records for the session tests: a 20-byte lidar chunk at time i (35 bytes each, so
// 7 in a file of 300 bytes with its 44-byte header).
constexpr uint64_t kSmallFile = 300;
constexpr int kPerFile = 7;

void AppendNumbered(RawLogWriter* w, int from, int to) {
  for (int i = from; i < to; ++i) w->AppendLidarBytes(Bytes(20, static_cast<uint8_t>(i)), i);
}

std::vector<int64_t> ReadTimes(RawLogReader* reader, RawLogStatus* status) {
  std::vector<int64_t> times;
  RawLogRecord r;
  while ((*status = reader->Next(&r)) == RawLogStatus::kOk) times.push_back(r.time_ns);
  return times;
}

std::string SessionName(const std::string& prefix, uint32_t n) {
  char name[96];
  std::snprintf(name, sizeof(name), "%s-20261213-010203-%03u.lmlog", prefix.c_str(), n);
  return name;
}

// The defect: with the folder gone when file 001 was due, every later record advanced the
// sequence number (000, then 1886), and replay read 000 alone without a word. Now the number
// stays, the attempts are bounded, the records held for the file are written when it can be
// created, and the session reads back whole.
TEST(RawLogTest, FailedRotationKeepsTheSequenceHoldsRecordsAndRetries) {
  const fs::path root = TestDir("rotation_failure");
  const fs::path dir = root / "rec";
  RawLogWriter w;
  std::string error;
  RawLogWriterOptions options = TestOptions();
  options.max_file_bytes = kSmallFile;
  options.rotation_retry_ns = int64_t{1} << 62;  // appends never retry: only Flush() does
  ASSERT_TRUE(w.Open(dir.string(), "rot", "", options, &error)) << error;
  AppendNumbered(&w, 0, kPerFile);  // file 000 is full
  EXPECT_EQ(w.sequence(), 0u);
  // The folder is replaced by a file: creating 001 fails with ENOTDIR (a real failure, also
  // as root, who may write into any folder).
  fs::rename(dir, root / "rec.moved");
  std::ofstream(dir) << "not a folder\n";
  AppendNumbered(&w, kPerFile, 1000);
  EXPECT_EQ(w.sequence(), 1u);
  EXPECT_TRUE(w.rotation_pending());
  EXPECT_EQ(w.counters().rotation_failures, 1u);  // one attempt, not one per record
  EXPECT_EQ(w.counters().files, 1u);
  // One file's worth is held for 001; the rest is refused and counted.
  EXPECT_EQ(w.counters().records_dropped, static_cast<uint64_t>(1000 - 2 * kPerFile));
  EXPECT_NE(w.last_error().find(SessionName("rot", 1)), std::string_view::npos) << w.last_error();
  EXPECT_NE(w.last_error().find("Not a directory"), std::string_view::npos) << w.last_error();
  w.Flush();  // each flush tries again
  EXPECT_EQ(w.counters().rotation_failures, 2u);
  EXPECT_TRUE(w.rotation_pending());
  EXPECT_EQ(w.sequence(), 1u);

  // The folder comes back: the next flush creates 001 with the held records.
  fs::remove(dir);
  fs::rename(root / "rec.moved", dir);
  w.Flush();
  EXPECT_FALSE(w.rotation_pending());
  EXPECT_EQ(w.counters().files, 2u);
  AppendNumbered(&w, 1000, 1020);
  w.Close();
  EXPECT_EQ(w.counters().rotation_failures, 2u);
  EXPECT_GE(w.sequence(), 4u);

  RawLogReader reader;
  ASSERT_EQ(reader.Open((dir / SessionName("rot", 0)).string()), RawLogStatus::kOk)
      << reader.error_message();
  RawLogStatus status;
  const std::vector<int64_t> times = ReadTimes(&reader, &status);
  ASSERT_EQ(status, RawLogStatus::kEndOfLog) << reader.error_message();
  EXPECT_TRUE(reader.gaps().empty());
  EXPECT_EQ(reader.files().size(), w.sequence() + 1);
  ASSERT_EQ(times.size(), static_cast<std::size_t>(2 * kPerFile + 20));
  for (int i = 0; i < 2 * kPerFile; ++i) EXPECT_EQ(times[i], i);  // 000 and the held ones
  EXPECT_EQ(times[2 * kPerFile], 1000);
  EXPECT_EQ(times.size() + w.counters().records_dropped, 1020u);  // every record accounted
}

// A planted symlink (or any file) at the next file's name is never followed nor overwritten:
// the rotation waits for the name, and appends retry at most every rotation_retry_ns.
TEST(RawLogTest, APlantedSymlinkAtTheNextNameIsAFailedRotationNeverFollowed) {
  const fs::path dir = TestDir("rotation_symlink");
  const fs::path victim = dir / "victim.txt";
  std::ofstream(victim) << "keep me\n";
  fs::create_symlink(victim, dir / SessionName("sym", 1));
  RawLogWriter w;
  std::string error;
  RawLogWriterOptions options = TestOptions();
  options.max_file_bytes = kSmallFile;
  options.rotation_retry_ns = 0;  // every append retries: the name stays taken anyway
  ASSERT_TRUE(w.Open(dir.string(), "sym", "", options, &error)) << error;
  AppendNumbered(&w, 0, kPerFile + 3);
  EXPECT_TRUE(w.rotation_pending());
  EXPECT_EQ(w.sequence(), 1u);
  EXPECT_EQ(w.counters().rotation_failures, 3u);  // the rotation and two retries
  EXPECT_NE(w.last_error().find("File exists"), std::string_view::npos) << w.last_error();
  w.Flush();
  EXPECT_EQ(ReadFile(victim).size(), 8u);
  EXPECT_TRUE(fs::is_symlink(dir / SessionName("sym", 1)));
  AppendNumbered(&w, kPerFile + 3, 2 * kPerFile);  // 001's worth held: 7..13
  EXPECT_EQ(w.counters().records_dropped, 0u);
  // The name is freed: the next append creates a regular file there with the held records,
  // and itself goes to 002 (001 is full).
  fs::remove(dir / SessionName("sym", 1));
  AppendNumbered(&w, 2 * kPerFile, 2 * kPerFile + 1);
  EXPECT_FALSE(w.rotation_pending());
  EXPECT_EQ(w.sequence(), 2u);
  w.Close();
  EXPECT_FALSE(fs::is_symlink(dir / SessionName("sym", 1)));
  EXPECT_EQ(ReadFile(victim).size(), 8u);
  for (const uint32_t n : {0u, 1u, 2u}) {
    EXPECT_LE(fs::file_size(dir / SessionName("sym", n)), kSmallFile) << n;
  }
  RawLogReader reader;
  ASSERT_EQ(reader.Open((dir / SessionName("sym", 1)).string()), RawLogStatus::kOk);
  RawLogStatus status;
  const std::vector<int64_t> times = ReadTimes(&reader, &status);
  ASSERT_EQ(times.size(), static_cast<std::size_t>(2 * kPerFile + 1));
  for (std::size_t i = 0; i < times.size(); ++i) EXPECT_EQ(times[i], static_cast<int64_t>(i));
  EXPECT_EQ(w.counters().records_dropped, 0u);
  EXPECT_TRUE(reader.gaps().empty());
}

// A session read names every file it does not replay: missing ones in the middle or at the
// start, names that are not regular files, and files whose header does not fit the name or
// the session; the read goes on past each gap and marks the first record after it.
TEST(RawLogTest, ASessionReadNamesEveryGap) {
  const fs::path dir = TestDir("gaps");
  RawLogWriter w;
  std::string error;
  RawLogWriterOptions options = TestOptions();
  options.max_file_bytes = kSmallFile;
  ASSERT_TRUE(w.Open(dir.string(), "gap", "", options, &error)) << error;
  AppendNumbered(&w, 0, 12 * kPerFile);  // files 000..011
  w.Close();
  ASSERT_EQ(w.sequence(), 11u);
  // Another session in the same second (another monotonic start), to plant its file.
  RawLogWriterOptions other_options = options;
  other_options.start_monotonic_ns += 1;
  RawLogWriter other;
  ASSERT_TRUE(other.Open((dir / "other").string(), "gap", "", other_options, &error)) << error;
  AppendNumbered(&other, 0, 9 * kPerFile);
  other.Close();

  fs::remove(dir / SessionName("gap", 2));
  fs::remove(dir / SessionName("gap", 4));
  fs::remove(dir / SessionName("gap", 5));
  fs::copy_file(dir / SessionName("gap", 1), dir / SessionName("gap", 6),
                fs::copy_options::overwrite_existing);  // says sequence 001
  fs::copy_file(dir / "other" / SessionName("gap", 8), dir / SessionName("gap", 8),
                fs::copy_options::overwrite_existing);
  fs::remove(dir / SessionName("gap", 10));
  fs::create_directory(dir / SessionName("gap", 10));  // a folder at the name

  for (const uint32_t start : {0u, 3u, 11u}) {
    RawLogReader reader;
    ASSERT_EQ(reader.Open((dir / SessionName("gap", start)).string()), RawLogStatus::kOk)
        << reader.error_message();
    RawLogStatus status;
    std::vector<int64_t> times;
    std::vector<int64_t> after_gap;
    RawLogRecord r;
    while ((status = reader.Next(&r)) == RawLogStatus::kOk) {
      times.push_back(r.time_ns);
      if (r.after_gap) after_gap.push_back(r.time_ns);
    }
    ASSERT_EQ(status, RawLogStatus::kEndOfLog) << reader.error_message();
    std::vector<int64_t> expected;
    for (const int file : {0, 1, 3, 7, 9, 11}) {
      for (int k = 0; k < kPerFile; ++k) expected.push_back(file * kPerFile + k);
    }
    EXPECT_EQ(times, expected) << start;
    EXPECT_EQ(after_gap,
              (std::vector<int64_t>{3 * kPerFile, 7 * kPerFile, 9 * kPerFile, 11 * kPerFile}));
    const std::vector<RawLogGap>& gaps = reader.gaps();
    ASSERT_EQ(gaps.size(), 5u) << start;
    std::vector<std::string> messages;
    for (const RawLogGap& g : gaps) messages.push_back(g.message);
    std::sort(messages.begin(), messages.end());
    EXPECT_EQ(messages[0],
              SessionName("gap", 2) + " is missing: the replay has a gap between 001 and 003");
    EXPECT_EQ(messages[1], SessionName("gap", 4) + " to " + SessionName("gap", 5) +
                               " are missing (2 files): the replay has a gap between 003 and 006");
    EXPECT_EQ(messages[2], SessionName("gap", 6) +
                               ": its header says sequence 001, not 006: skipped; the replay has "
                               "a gap between 003 and 007");
    EXPECT_EQ(messages[3], SessionName("gap", 8) +
                               ": its header carries another session's start time: skipped; the "
                               "replay has a gap between 007 and 009");
    EXPECT_EQ(messages[4], SessionName("gap", 10) +
                               " is not a regular file: the replay has a gap between 009 and 011");
    EXPECT_EQ(reader.stats().gaps, 5u);
    EXPECT_EQ(reader.stats().files_missing, 4u);
    EXPECT_EQ(reader.stats().files_skipped, 2u);
    EXPECT_NE(FormatRawLogStats(reader.stats()).find("5 gaps (4 files missing, 2 skipped)"),
              std::string::npos);
  }
  // From a file on: the gaps before it are not the read's.
  RawLogReader from;
  ASSERT_EQ(from.Open((dir / SessionName("gap", 7)).string(), RawLogScope::kFromThisFile),
            RawLogStatus::kOk);
  RawLogStatus status;
  EXPECT_EQ(ReadTimes(&from, &status).size(), static_cast<std::size_t>(3 * kPerFile));
  EXPECT_EQ(from.gaps().size(), 2u);
  // The first file missing: the replay begins later, and says so.
  fs::remove(dir / SessionName("gap", 0));
  RawLogReader late;
  ASSERT_EQ(late.Open((dir / SessionName("gap", 1)).string()), RawLogStatus::kOk);
  ASSERT_FALSE(late.gaps().empty());
  EXPECT_EQ(late.gaps()[0].message,
            SessionName("gap", 0) + " is missing: the replay begins at 001");
  EXPECT_EQ(late.gaps()[0].previous, -1);
  EXPECT_EQ(late.gaps()[0].next, 1);
}

// The original report: file 000, then 1886 (every failed record took a number).
TEST(RawLogTest, AFarLaterFileOfTheSessionIsFoundAndTheGapNamed) {
  const fs::path dir = TestDir("far_gap");
  RawLogWriter w;
  std::string error;
  RawLogWriterOptions options = TestOptions();
  options.max_file_bytes = kSmallFile;
  ASSERT_TRUE(w.Open(dir.string(), "far", "", options, &error)) << error;
  AppendNumbered(&w, 0, 2 * kPerFile);  // 000, 001
  w.Close();
  std::vector<char> second = ReadFile(dir / SessionName("far", 1));
  second[32] = static_cast<char>(1886 & 0xff);  // the header's sequence: 1886, CRC redone
  second[33] = static_cast<char>(1886 >> 8);
  const std::size_t crc_at = kRawLogHeaderFixedBytes;
  const uint32_t crc =
      Crc32(std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(second.data()), crc_at));
  for (int i = 0; i < 4; ++i) second[crc_at + i] = static_cast<char>(crc >> (8 * i));
  fs::remove(dir / SessionName("far", 1));
  WriteFile(dir / SessionName("far", 1886), second, second.size());
  RawLogReader reader;
  ASSERT_EQ(reader.Open((dir / SessionName("far", 0)).string()), RawLogStatus::kOk);
  RawLogStatus status;
  EXPECT_EQ(ReadTimes(&reader, &status).size(), static_cast<std::size_t>(2 * kPerFile));
  EXPECT_EQ(status, RawLogStatus::kEndOfLog) << reader.error_message();
  ASSERT_EQ(reader.gaps().size(), 1u);
  EXPECT_EQ(reader.gaps()[0].message, SessionName("far", 1) + " to " + SessionName("far", 1885) +
                                          " are missing (1885 files): the replay has a gap "
                                          "between 000 and 1886");
}

TEST(RawLogTest, NonRegularFilesAreRefusedAtOnce) {
  const fs::path dir = TestDir("not_regular");
  const fs::path fifo = dir / "fifo-20261213-010203-000.lmlog";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0644), 0);
  RawLogReader reader;
  EXPECT_EQ(reader.Open(fifo.string()), RawLogStatus::kNotRegularFile);
  EXPECT_NE(reader.error_message().find("is not a regular file"), std::string_view::npos);
  EXPECT_FALSE(HasRawLogMagic(fifo.string()));  // O_NONBLOCK: no writer, no wait
  EXPECT_EQ(reader.Open(dir.string()), RawLogStatus::kNotRegularFile);
  EXPECT_EQ(reader.Open("/dev/zero"), RawLogStatus::kNotRegularFile);
  EXPECT_EQ(reader.error_message(), "/dev/zero is not a regular file");
}

// The child's part of AFullDiskIsCountedNeverFatal; exits 0 when the writer behaved.
[[noreturn]] void WriteIntoAFullDisk(const fs::path& dir) {
  signal(SIGXFSZ, SIG_IGN);
  rlimit limit{2000, 2000};
  setrlimit(RLIMIT_FSIZE, &limit);
  RawLogWriter w;
  std::string error;
  RawLogWriterOptions o = TestOptions();
  o.buffer_bytes = 2 * (kRawLogRecordOverhead + kMaxLidarChunkBytes);
  if (!w.Open(dir.string(), "full", "", o, &error)) std::exit(2);
  const std::vector<uint8_t> chunk = Bytes(500, 1);
  for (int i = 0; i < 100; ++i) w.AppendLidarBytes(chunk, i);
  w.Flush();
  w.Close();
  const RawLogWriterCounters& c = w.counters();
  const bool ok =
      c.write_errors > 0 && c.records_dropped > 0 && c.records == 100 && c.bytes <= 2000;
  // What reached the file reads back up to its last complete record.
  RawLogReader reader;
  if (reader.Open((dir / "full-20261213-010203-000.lmlog").string()) != RawLogStatus::kOk) {
    std::exit(3);
  }
  RawLogRecord r;
  uint64_t n = 0;
  while (reader.Next(&r) == RawLogStatus::kOk) ++n;
  std::exit(ok && n >= 1 && n < 100 ? 0 : 1);
}

TEST(RawLogTest, AFullDiskIsCountedNeverFatal) {
  const fs::path dir = TestDir("full");
  // In a child process: a file size limit makes write(2) fail with EFBIG, as a full disk
  // fails with ENOSPC.
  EXPECT_EXIT(WriteIntoAFullDisk(dir), testing::ExitedWithCode(0), "");
}

TEST(RawLogPlayerTest, ServesEachRecordAtItsTimeOnItsPort) {
  const fs::path dir = TestDir("player");
  RawLogWriter w;
  std::string error;
  ASSERT_TRUE(w.Open(dir.string(), "p", "", TestOptions(), &error)) << error;
  const std::vector<uint8_t> chunk = Bytes(300, 2);
  w.AppendLidarBytes(chunk, 5'000);
  w.AppendCanFrame(Frame(0x221, 4'000, 1), false);  // behind the lidar: its own clock
  w.AppendCanFrame(Frame(0x111, 0, 2), true, 4'500);
  w.AppendLidarReset(6'000);
  w.AppendLidarBytes(chunk, 5'500);  // before the reset's time: the reset does not move the clock
  w.AppendLidarBytes(chunk, 5'200);  // back in time: served at the clock's time, counted
  const std::string path(w.path());
  w.Close();
  RawLogReader reader;
  ASSERT_EQ(reader.Open(path), RawLogStatus::kOk);
  SimClock lidar_clock;
  SimClock can_clock;
  RawLogPlayer player(reader, lidar_clock, &can_clock);
  std::array<uint8_t, 512> buffer{};
  hal::CanFrame frame;
  // Nothing staged: both ports time out at once and move no clock.
  EXPECT_EQ(player.lidar_port().Read(buffer, 1'000'000).status, hal::SerialStatus::kTimeout);
  EXPECT_EQ(player.can_bus().Receive(&frame, 1'000'000), hal::CanStatus::kTimeout);
  EXPECT_EQ(lidar_clock.NowNs(), 0);

  ASSERT_EQ(player.Advance(), RawLogPlayer::Event::kLidarBytes);
  EXPECT_EQ(lidar_clock.NowNs(), 0);  // moved when the bytes are handed out
  std::span<uint8_t> small(buffer.data(), 200);
  hal::SerialResult r = player.lidar_port().Read(small, 0);
  ASSERT_EQ(r.status, hal::SerialStatus::kOk);
  ASSERT_EQ(r.bytes, 200u);
  EXPECT_EQ(lidar_clock.NowNs(), 5'000);
  r = player.lidar_port().Read(buffer, 0);  // the rest of the chunk
  ASSERT_EQ(r.bytes, 100u);
  EXPECT_TRUE(std::equal(buffer.begin(), buffer.begin() + 100, chunk.begin() + 200));
  EXPECT_EQ(player.lidar_port().Read(buffer, 0).status, hal::SerialStatus::kTimeout);

  ASSERT_EQ(player.Advance(), RawLogPlayer::Event::kCanReceived);
  ASSERT_EQ(player.can_bus().Receive(&frame, 0), hal::CanStatus::kOk);
  EXPECT_EQ(frame.id, 0x221u);
  EXPECT_EQ(frame.timestamp_ns, 4'000);
  EXPECT_EQ(can_clock.NowNs(), 4'000);
  EXPECT_EQ(lidar_clock.NowNs(), 5'000);
  EXPECT_EQ(player.can_bus().Receive(&frame, 0), hal::CanStatus::kTimeout);

  ASSERT_EQ(player.Advance(), RawLogPlayer::Event::kCanSent);
  EXPECT_EQ(player.record().time_ns, 4'500);
  EXPECT_EQ(player.record().frame.id, 0x111u);
  EXPECT_EQ(player.can_bus().Receive(&frame, 0), hal::CanStatus::kTimeout);  // not served

  // A reset decodes nothing and leaves the clock to the bytes after it, even when they were
  // read before the reset was noted (the start reply's read: reset at 6000, rest read at 5500).
  ASSERT_EQ(player.Advance(), RawLogPlayer::Event::kLidarReset);
  EXPECT_EQ(lidar_clock.NowNs(), 5'000);
  ASSERT_EQ(player.Advance(), RawLogPlayer::Event::kLidarBytes);
  EXPECT_EQ(player.lidar_port().Read(buffer, 0).bytes, 300u);
  EXPECT_EQ(lidar_clock.NowNs(), 5'500);
  EXPECT_EQ(player.counters().time_backsteps, 0u);
  ASSERT_EQ(player.Advance(), RawLogPlayer::Event::kLidarBytes);
  EXPECT_EQ(player.lidar_port().Read(buffer, 0).bytes, 300u);
  EXPECT_EQ(lidar_clock.NowNs(), 5'500);
  EXPECT_EQ(player.counters().time_backsteps, 1u);
  // A driver's writes are swallowed and counted.
  const std::array<uint8_t, 2> command{0xA5, 0x60};
  EXPECT_EQ(player.lidar_port().Write(command).bytes, 2u);
  EXPECT_EQ(player.counters().writes, 2u);

  EXPECT_EQ(player.Advance(), RawLogPlayer::Event::kEnd);
  EXPECT_EQ(player.status(), RawLogStatus::kEndOfLog);
  EXPECT_EQ(player.Advance(), RawLogPlayer::Event::kEnd);
}

}  // namespace
}  // namespace sim
