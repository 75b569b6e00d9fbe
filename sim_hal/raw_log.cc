#include "sim_hal/raw_log.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>

namespace sim {
namespace {

constexpr std::array<uint32_t, 256> MakeCrcTable() {
  std::array<uint32_t, 256> table{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) != 0 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    table[i] = c;
  }
  return table;
}
constexpr std::array<uint32_t, 256> kCrcTable = MakeCrcTable();

void PutU16(uint8_t* p, uint16_t v) {
  p[0] = static_cast<uint8_t>(v);
  p[1] = static_cast<uint8_t>(v >> 8);
}
void PutU32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}
void PutU64(uint8_t* p, uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}
uint16_t GetU16(const uint8_t* p) { return static_cast<uint16_t>(p[0] | (p[1] << 8)); }
uint32_t GetU32(const uint8_t* p) {
  uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
uint64_t GetU64(const uint8_t* p) {
  uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

int64_t ClockNs(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// Payload lengths a record of a known type may have (0..kMaxLidarChunkBytes for unknown).
bool PlausibleLength(uint8_t type, std::size_t length) {
  switch (type) {
    case static_cast<uint8_t>(RawRecordType::kLidarBytes):
      return length >= 1 && length <= kMaxLidarChunkBytes;
    case static_cast<uint8_t>(RawRecordType::kCanReceived):
    case static_cast<uint8_t>(RawRecordType::kCanSent):
      return length == kRawLogCanPayloadBytes;
    case static_cast<uint8_t>(RawRecordType::kLidarReset):
      return length == 0;
    default:
      return false;
  }
}

// "<stem>-NNN.lmlog": the stem and NNN (3 or more digits). False for other names.
bool SplitSessionName(const std::string& path, std::string* stem, uint32_t* number) {
  if (path.size() < kRawLogExtension.size() + 5 ||
      path.compare(path.size() - kRawLogExtension.size(), kRawLogExtension.size(),
                   kRawLogExtension) != 0) {
    return false;
  }
  const std::size_t end = path.size() - kRawLogExtension.size();
  std::size_t begin = end;
  while (begin > 0 && path[begin - 1] >= '0' && path[begin - 1] <= '9') --begin;
  if (end - begin < 3 || end - begin > 9 || begin == 0 || path[begin - 1] != '-') return false;
  uint32_t n = 0;
  for (std::size_t i = begin; i < end; ++i) n = n * 10 + static_cast<uint32_t>(path[i] - '0');
  *stem = path.substr(0, begin - 1);
  *number = n;
  return true;
}

std::string SessionFile(const std::string& stem, uint32_t number) {
  char digits[16];
  std::snprintf(digits, sizeof(digits), "-%03u", number);
  return stem + digits + std::string(kRawLogExtension);
}

bool RegularFileSize(const std::string& path, uint64_t* size) {
  struct stat st {};
  if (stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) return false;
  *size = static_cast<uint64_t>(st.st_size);
  return true;
}

std::string BaseName(const std::string& path) {
  const std::size_t slash = path.rfind('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

std::string Number(int64_t n) {
  char text[16];
  std::snprintf(text, sizeof(text), "%03lld", static_cast<long long>(n));
  return text;
}

// The numbers of the files in stem's folder named SessionFile(stem, n) exactly (so 3 digits
// at least, no extra leading zeros), whatever their type; sorted.
std::vector<uint32_t> SessionNumbers(const std::string& stem) {
  std::vector<uint32_t> numbers;
  const std::size_t slash = stem.rfind('/');
  const std::string dir = slash == std::string::npos ? "." : stem.substr(0, slash + 1);
  const std::string base = (slash == std::string::npos ? stem : stem.substr(slash + 1)) + "-";
  DIR* d = opendir(dir.c_str());
  if (d == nullptr) return numbers;
  while (const dirent* e = readdir(d)) {
    const std::string name = e->d_name;
    if (name.size() <= base.size() || name.compare(0, base.size(), base) != 0) continue;
    std::string file_stem;
    uint32_t n = 0;
    if (!SplitSessionName(name, &file_stem, &n)) continue;
    if (file_stem + "-" != base || SessionFile(file_stem, n) != name) continue;
    numbers.push_back(n);
  }
  closedir(d);
  std::sort(numbers.begin(), numbers.end());
  numbers.erase(std::unique(numbers.begin(), numbers.end()), numbers.end());
  return numbers;
}

}  // namespace

uint32_t Crc32(std::span<const uint8_t> bytes, uint32_t crc) {
  crc = ~crc;
  for (const uint8_t b : bytes) crc = kCrcTable[(crc ^ b) & 0xFFu] ^ (crc >> 8);
  return ~crc;
}

bool HasRawLogMagic(const std::string& path) {
  const int fd = open(path.c_str(), O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
  if (fd < 0) return false;
  std::array<uint8_t, 8> head{};
  const ssize_t n = read(fd, head.data(), head.size());
  close(fd);
  return n == static_cast<ssize_t>(head.size()) && head == kRawLogMagic;
}

// ---------------------------------------------------------------------------------------
// Writer

RawLogWriter::~RawLogWriter() { Close(); }

bool RawLogWriter::Open(const std::string& dir, std::string_view prefix,
                        std::string_view config_text, RawLogWriterOptions options,
                        std::string* error) {
  options.directory = dir;
  options.prefix = std::string(prefix);
  options.config_text = std::string(config_text);
  return Open(options, error);
}

bool RawLogWriter::Open(const RawLogWriterOptions& options, std::string* error) {
  Close();
  const std::string_view prefix = options.prefix;
  const std::string_view config_text = options.config_text;
  if (options.buffer_bytes < 2 * (kRawLogRecordOverhead + kMaxLidarChunkBytes)) {
    *error = "recording buffer of " + std::to_string(options.buffer_bytes) +
             " bytes is too small (at least " +
             std::to_string(2 * (kRawLogRecordOverhead + kMaxLidarChunkBytes)) + ")";
    return false;
  }
  if (options.max_file_bytes == 0) {
    *error = "recording max_file_bytes must be > 0";
    return false;
  }
  if (config_text.size() > kMaxRawLogConfigBytes) {
    *error = "recording config text of " + std::to_string(config_text.size()) +
             " bytes is longer than " + std::to_string(kMaxRawLogConfigBytes);
    return false;
  }
  if (prefix.empty() || prefix.find('/') != std::string_view::npos) {
    *error = "recording prefix '" + std::string(prefix) + "' must be a non-empty file name part";
    return false;
  }
  options_ = options;
  if (options_.start_monotonic_ns < 0) options_.start_monotonic_ns = ClockNs(CLOCK_MONOTONIC);
  if (options_.start_utc_ns < 0) options_.start_utc_ns = ClockNs(CLOCK_REALTIME);
  if (options_.directory.empty()) options_.directory = ".";
  const time_t seconds = static_cast<time_t>(options_.start_utc_ns / 1'000'000'000);
  tm utc{};
  gmtime_r(&seconds, &utc);
  std::strftime(stamp_.data(), stamp_.size(), "%Y%m%d-%H%M%S", &utc);
  if (mkdir(options_.directory.c_str(), 0755) != 0 && errno != EEXIST) {
    *error =
        "cannot create the recording folder " + options_.directory + ": " + std::strerror(errno);
    return false;
  }
  const std::size_t longest = options_.buffer_bytes;
  const std::size_t header = kRawLogHeaderFixedBytes + options_.config_text.size() + 4;
  buffer_.assign(std::max(longest, header + kRawLogRecordOverhead + kMaxLidarChunkBytes), 0);
  buffered_ = 0;
  buffered_records_ = 0;
  sequence_ = 0;
  rotation_pending_ = false;
  error_[0] = '\0';
  header_bytes_ = header;
  counters_ = RawLogWriterCounters{};
  FormatPath();
  if (std::strlen(path_.data()) + 1 >= path_.size()) {
    *error = "recording path in " + options_.directory + " is too long";
    return false;
  }
  if (!CreateFile()) {
    *error = error_.data();
    counters_ = RawLogWriterCounters{};
    return false;
  }
  PutHeader(buffer_.data());
  buffered_ = header_bytes_;
  file_bytes_ = header_bytes_;
  file_records_ = 0;
  session_open_ = true;
  return true;
}

void RawLogWriter::FormatPath() {
  std::snprintf(path_.data(), path_.size(), "%s/%s-%s-%03u%.*s", options_.directory.c_str(),
                options_.prefix.c_str(), stamp_.data(), sequence_,
                static_cast<int>(kRawLogExtension.size()), kRawLogExtension.data());
}

bool RawLogWriter::CreateFile() {
  FormatPath();
  // O_EXCL: never an existing file; O_NOFOLLOW: never through a symlink planted at the name
  // (O_EXCL already refuses one; said twice on purpose).
  fd_ = open(path_.data(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (fd_ < 0) {
    const int err = errno;
    std::snprintf(error_.data(), error_.size(), "cannot create %s: %s", path_.data(),
                  std::strerror(err));
    errno = err;
    ++counters_.write_errors;
    return false;
  }
  ++counters_.files;
  return true;
}

void RawLogWriter::PutHeader(uint8_t* p) const {
  const std::size_t length = header_bytes_;
  std::memcpy(p, kRawLogMagic.data(), kRawLogMagic.size());
  PutU16(p + 8, kRawLogVersion);
  PutU16(p + 10, 0);
  PutU32(p + 12, static_cast<uint32_t>(length));
  PutU64(p + 16, static_cast<uint64_t>(options_.start_monotonic_ns));
  PutU64(p + 24, static_cast<uint64_t>(options_.start_utc_ns));
  PutU32(p + 32, sequence_);
  PutU32(p + 36, static_cast<uint32_t>(options_.config_text.size()));
  std::memcpy(p + kRawLogHeaderFixedBytes, options_.config_text.data(),
              options_.config_text.size());
  PutU32(p + length - 4, Crc32(std::span<const uint8_t>(p, length - 4)));
}

void RawLogWriter::Rotate() {
  CloseFile();  // the buffer is empty after it
  ++sequence_;
  last_attempt_ns_ = ClockNs(CLOCK_MONOTONIC_COARSE);
  buffered_records_ = 0;
  file_bytes_ = header_bytes_;
  file_records_ = 0;
  if (CreateFile()) {
    PutHeader(buffer_.data());
    buffered_ = header_bytes_;
    return;
  }
  // Keep the number; hold the records for this file behind room for its header.
  ++counters_.rotation_failures;
  rotation_pending_ = true;
  std::memset(buffer_.data(), 0, header_bytes_);
  buffered_ = header_bytes_;
}

void RawLogWriter::RetryRotation() {
  last_attempt_ns_ = ClockNs(CLOCK_MONOTONIC_COARSE);
  if (!CreateFile()) {
    ++counters_.rotation_failures;
    return;
  }
  PutHeader(buffer_.data());
  rotation_pending_ = false;
}

void RawLogWriter::WriteBuffer() {
  if (buffered_ == 0 || rotation_pending_) return;  // pending: held for the next file
  if (fd_ < 0) {
    counters_.records_dropped += buffered_records_;
    buffered_ = 0;
    buffered_records_ = 0;
    return;
  }
  std::size_t done = 0;
  while (done < buffered_) {
    const ssize_t n = write(fd_, buffer_.data() + done, buffered_ - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      // A full disk or an I/O error: what is left of the buffer is lost (a record cut here
      // is skipped by the reader's resynchronisation).
      ++counters_.write_errors;
      counters_.records_dropped += buffered_records_;
      break;
    }
    done += static_cast<std::size_t>(n);
    counters_.bytes += static_cast<uint64_t>(n);
  }
  buffered_ = 0;
  buffered_records_ = 0;
}

void RawLogWriter::CloseFile() {
  WriteBuffer();
  if (fd_ >= 0) {
    if (options_.sync_on_flush && fdatasync(fd_) != 0) ++counters_.write_errors;
    close(fd_);
    fd_ = -1;
  }
}

void RawLogWriter::Append(RawRecordType type, int64_t time_ns, std::span<const uint8_t> payload) {
  if (!session_open_) return;
  const std::size_t size = kRawLogRecordOverhead + payload.size();
  if (rotation_pending_ &&
      ClockNs(CLOCK_MONOTONIC_COARSE) - last_attempt_ns_ >= options_.rotation_retry_ns) {
    RetryRotation();
  }
  // Also right after a retry created a file already full of held records.
  if (!rotation_pending_ && file_records_ > 0 && file_bytes_ + size > options_.max_file_bytes) {
    Rotate();
  }
  if (rotation_pending_) {
    // Held records: one file's worth, within the buffer; the newest are refused beyond.
    if (buffered_ + size > buffer_.size() ||
        (file_records_ > 0 && file_bytes_ + size > options_.max_file_bytes)) {
      ++counters_.records_dropped;
      return;
    }
  } else if (buffered_ + size > buffer_.size()) {
    WriteBuffer();
  }
  uint8_t* p = buffer_.data() + buffered_;
  p[0] = static_cast<uint8_t>(type);
  PutU16(p + 1, static_cast<uint16_t>(payload.size()));
  PutU64(p + 3, static_cast<uint64_t>(time_ns));
  if (!payload.empty()) std::memcpy(p + 11, payload.data(), payload.size());
  PutU32(p + 11 + payload.size(), Crc32(std::span<const uint8_t>(p, 11 + payload.size())));
  buffered_ += size;
  ++buffered_records_;
  ++counters_.records;
  file_bytes_ += size;
  ++file_records_;
}

void RawLogWriter::AppendLidarBytes(std::span<const uint8_t> bytes, int64_t time_ns) {
  while (!bytes.empty()) {
    const std::size_t n = std::min(bytes.size(), kMaxLidarChunkBytes);
    Append(RawRecordType::kLidarBytes, time_ns, bytes.first(n));
    bytes = bytes.subspan(n);
  }
}

void RawLogWriter::AppendCanFrame(const hal::CanFrame& frame, bool sent) {
  AppendCanFrame(frame, sent, frame.timestamp_ns);
}

void RawLogWriter::AppendCanFrame(const hal::CanFrame& frame, bool sent, int64_t time_ns) {
  std::array<uint8_t, kRawLogCanPayloadBytes> payload{};
  PutU32(payload.data(), frame.id);
  payload[4] = frame.dlc;
  payload[5] =
      static_cast<uint8_t>((frame.extended ? kRawCanExtended : 0) | (frame.rtr ? kRawCanRtr : 0) |
                           (frame.error ? kRawCanError : 0));
  std::memcpy(payload.data() + 6, frame.data.data(), 8);
  Append(sent ? RawRecordType::kCanSent : RawRecordType::kCanReceived, time_ns, payload);
}

void RawLogWriter::AppendLidarReset(int64_t time_ns) {
  Append(RawRecordType::kLidarReset, time_ns, {});
}

void RawLogWriter::Flush() {
  if (!session_open_) return;
  if (rotation_pending_) {
    RetryRotation();
    if (rotation_pending_) return;
  }
  WriteBuffer();
  if (options_.sync_on_flush && fd_ >= 0 && fdatasync(fd_) != 0) ++counters_.write_errors;
}

void RawLogWriter::Close() {
  if (!session_open_) return;
  if (rotation_pending_) {
    RetryRotation();  // a last try; the held records are lost when it fails too
    if (rotation_pending_) {
      counters_.records_dropped += buffered_records_;
      buffered_ = 0;
      buffered_records_ = 0;
      rotation_pending_ = false;
    }
  }
  CloseFile();
  session_open_ = false;
}

// ---------------------------------------------------------------------------------------
// Reader

const char* RawLogStatusName(RawLogStatus status) {
  switch (status) {
    case RawLogStatus::kOk:
      return "ok";
    case RawLogStatus::kEndOfLog:
      return "end of log";
    case RawLogStatus::kNotOpen:
      return "not open";
    case RawLogStatus::kOpenFailed:
      return "open failed";
    case RawLogStatus::kReadFailed:
      return "read failed";
    case RawLogStatus::kBadMagic:
      return "not a raw recording";
    case RawLogStatus::kUnsupportedVersion:
      return "unsupported format version";
    case RawLogStatus::kCorruptHeader:
      return "corrupt file header";
    case RawLogStatus::kTruncatedHeader:
      return "truncated file header";
    case RawLogStatus::kNotRegularFile:
      return "not a regular file";
  }
  return "unknown";
}

const char* RawLogGapReasonName(RawLogGapReason reason) {
  switch (reason) {
    case RawLogGapReason::kMissing:
      return "missing";
    case RawLogGapReason::kNotRegularFile:
      return "not a regular file";
    case RawLogGapReason::kWrongSequence:
      return "wrong sequence";
    case RawLogGapReason::kOtherSession:
      return "other session";
  }
  return "unknown";
}

std::string FormatRawLogStats(const RawLogReaderStats& s) {
  char text[512];
  std::snprintf(
      text, sizeof(text),
      "  recording: %llu files, %llu bytes, %llu records (%llu lidar chunks of %llu "
      "bytes, %llu CAN frames received, %llu sent, %llu lidar resets, %llu of unknown "
      "types)\n  recording faults: %llu corrupt stretches (%llu bytes skipped), %llu "
      "torn file tails (%llu bytes), %llu gaps (%llu files missing, %llu skipped)\n",
      static_cast<unsigned long long>(s.files), static_cast<unsigned long long>(s.bytes),
      static_cast<unsigned long long>(s.records), static_cast<unsigned long long>(s.lidar_chunks),
      static_cast<unsigned long long>(s.lidar_bytes),
      static_cast<unsigned long long>(s.can_received), static_cast<unsigned long long>(s.can_sent),
      static_cast<unsigned long long>(s.lidar_resets),
      static_cast<unsigned long long>(s.unknown_records),
      static_cast<unsigned long long>(s.corrupt_records),
      static_cast<unsigned long long>(s.bytes_skipped),
      static_cast<unsigned long long>(s.truncated_tail),
      static_cast<unsigned long long>(s.tail_bytes), static_cast<unsigned long long>(s.gaps),
      static_cast<unsigned long long>(s.files_missing),
      static_cast<unsigned long long>(s.files_skipped));
  return text;
}

namespace {
// Two of the longest records, so that a record starting anywhere in the window fits.
constexpr std::size_t kReadBufferBytes = 4 * (kRawLogRecordOverhead + 65535);
}  // namespace

RawLogReader::RawLogReader() = default;
RawLogReader::~RawLogReader() { Close(); }

void RawLogReader::Close() {
  CloseFile();
  files_.clear();
  file_sizes_.clear();
  file_numbers_.clear();
  stem_.clear();
  final_status_ = RawLogStatus::kNotOpen;
}

void RawLogReader::CloseFile() {
  if (fd_ >= 0) close(fd_);
  fd_ = -1;
}

RawLogStatus RawLogReader::Fail(RawLogStatus status, std::string message) {
  error_ = std::move(message);
  final_status_ = status;
  CloseFile();
  return status;
}

void RawLogReader::AddGap(RawLogGapReason reason, uint32_t first, uint32_t last, int64_t previous,
                          int64_t next, const std::string& detail) {
  RawLogGap gap;
  gap.reason = reason;
  gap.first = first;
  gap.last = last;
  gap.previous = previous;
  gap.next = next;
  const std::string first_name = BaseName(SessionFile(stem_, first));
  std::string where;
  if (previous >= 0 && next >= 0) {
    where = "the replay has a gap between " + Number(previous) + " and " + Number(next);
  } else if (next >= 0) {
    where = "the replay begins at " + Number(next);
  } else if (previous >= 0) {
    where = "the replay ends at " + Number(previous);
  } else {
    where = "nothing of the session is replayed";
  }
  if (!detail.empty()) {
    gap.message = first_name + ": " + detail + ": skipped; " + where;
  } else if (first == last) {
    gap.message =
        first_name +
        (reason == RawLogGapReason::kMissing ? " is missing: " : " is not a regular file: ") +
        where;
  } else {
    gap.message = first_name + " to " + BaseName(SessionFile(stem_, last)) + " are missing (" +
                  std::to_string(static_cast<uint64_t>(last) - first + 1) + " files): " + where;
  }
  gaps_.push_back(std::move(gap));
  ++stats_.gaps;
  if (reason == RawLogGapReason::kMissing || reason == RawLogGapReason::kNotRegularFile) {
    stats_.files_missing += static_cast<uint64_t>(last) - first + 1;
  } else {
    ++stats_.files_skipped;
  }
}

RawLogStatus RawLogReader::Open(const std::string& path, RawLogScope scope) {
  Close();
  stats_ = RawLogReaderStats{};
  error_.clear();
  gaps_.clear();
  first_header_ = RawLogHeader{};
  header_ = RawLogHeader{};
  have_session_ = false;
  last_number_ = -1;
  gap_before_file_ = false;
  total_bytes_ = done_bytes_ = 0;
  struct stat st {};
  if (stat(path.c_str(), &st) != 0) {
    return Fail(RawLogStatus::kOpenFailed, path + ": cannot open: " + std::strerror(errno));
  }
  if (!S_ISREG(st.st_mode)) {
    return Fail(RawLogStatus::kNotRegularFile, path + " is not a regular file");
  }
  std::string stem;
  uint32_t number = 0;
  if (!SplitSessionName(path, &stem, &number)) {
    files_.push_back(path);
    file_sizes_.push_back(static_cast<uint64_t>(st.st_size));
    file_numbers_.push_back(-1);
  } else if (scope == RawLogScope::kThisFileOnly) {
    stem_ = stem;
    files_.push_back(path);
    file_sizes_.push_back(static_cast<uint64_t>(st.st_size));
    file_numbers_.push_back(number);
  } else {
    // Every file of the folder named like this one; from 000 (or this file) to the last.
    stem_ = stem;
    std::vector<uint32_t> numbers = SessionNumbers(stem);
    if (!std::binary_search(numbers.begin(), numbers.end(), number)) {
      numbers.insert(std::upper_bound(numbers.begin(), numbers.end(), number), number);
    }
    const uint32_t first = scope == RawLogScope::kSession ? 0 : number;
    int64_t expected = first;
    int64_t previous = -1;
    struct Hole {
      RawLogGapReason reason;
      uint32_t first;
      uint32_t last;
      int64_t previous;
      std::size_t next_index;  // the index in files_ of the file after it (may be past the end)
    };
    std::vector<Hole> holes;
    for (const uint32_t n : numbers) {
      if (n < first) continue;
      const std::string name = n == number ? path : SessionFile(stem, n);
      uint64_t file_size = 0;
      const bool regular = RegularFileSize(name, &file_size);
      if (n > expected) {
        holes.push_back({RawLogGapReason::kMissing, static_cast<uint32_t>(expected), n - 1,
                         previous, files_.size()});
      }
      if (!regular) {
        holes.push_back({RawLogGapReason::kNotRegularFile, n, n, previous, files_.size()});
      } else {
        files_.push_back(name);
        file_sizes_.push_back(file_size);
        file_numbers_.push_back(n);
        previous = n;
      }
      expected = static_cast<int64_t>(n) + 1;
    }
    // A missing stretch and a not-regular name next to it stay two gaps: each says what it is.
    for (const Hole& h : holes) {
      const int64_t next = h.next_index < files_.size() ? file_numbers_[h.next_index] : -1;
      AddGap(h.reason, h.first, h.last, h.previous, next, "");
    }
  }
  for (const uint64_t s : file_sizes_) total_bytes_ += s;
  buffer_.assign(kReadBufferBytes, 0);
  final_status_ = RawLogStatus::kOk;
  if (files_.empty()) {
    final_status_ = RawLogStatus::kEndOfLog;
    return RawLogStatus::kOk;
  }
  return OpenFrom(0);
}

RawLogStatus RawLogReader::OpenFrom(std::size_t index) {
  for (; index < files_.size(); ++index) {
    const Opened opened = OpenFile(index);
    if (opened == Opened::kOk) return RawLogStatus::kOk;
    if (opened == Opened::kFailed) return final_status_;
    done_bytes_ += file_sizes_[index];
  }
  final_status_ = RawLogStatus::kEndOfLog;
  return RawLogStatus::kOk;
}

bool RawLogReader::Ensure(std::size_t n) {
  if (end_ - begin_ >= n) return true;
  if (begin_ > 0) {
    std::memmove(buffer_.data(), buffer_.data() + begin_, end_ - begin_);
    end_ -= begin_;
    begin_ = 0;
  }
  while (end_ < n && !eof_ && fd_ >= 0) {
    const ssize_t got = read(fd_, buffer_.data() + end_, buffer_.size() - end_);
    if (got < 0 && errno == EINTR) continue;
    if (got < 0) {
      read_failed_ = true;
      eof_ = true;
      break;
    }
    if (got == 0) {
      eof_ = true;
      break;
    }
    end_ += static_cast<std::size_t>(got);
  }
  return end_ - begin_ >= n;
}

RawLogReader::Opened RawLogReader::OpenFile(std::size_t index) {
  CloseFile();
  file_index_ = index;
  const std::string& path = files_[index];
  // O_NONBLOCK: a name turned into a FIFO since Open() never blocks; it is refused below.
  fd_ = open(path.c_str(), O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
  if (fd_ < 0) {
    Fail(RawLogStatus::kOpenFailed, path + ": cannot open: " + std::strerror(errno));
    return Opened::kFailed;
  }
  struct stat st {};
  if (fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
    Fail(RawLogStatus::kNotRegularFile, path + " is not a regular file");
    return Opened::kFailed;
  }
  ++stats_.files;
  begin_ = end_ = 0;
  eof_ = read_failed_ = false;
  file_offset_ = 0;
  resyncing_ = false;
  resync_skipped_ = 0;
  header_ = RawLogHeader{};
  // The first file read must hold a whole header; a later one torn in it is a torn tail.
  const bool first_read = !have_session_;
  // The fixed part. A file shorter than its header is a header torn by a power cut when
  // what is there agrees with the format; it holds no records.
  const bool have_fixed = Ensure(kRawLogHeaderFixedBytes);
  const std::size_t have = end_ - begin_;
  const uint8_t* p = buffer_.data() + begin_;
  if (std::memcmp(p, kRawLogMagic.data(), std::min(have, kRawLogMagic.size())) != 0) {
    Fail(RawLogStatus::kBadMagic, path + ": not a limo-mapper recording (bad magic)");
    return Opened::kFailed;
  }
  if (have >= 10) {
    header_.version = GetU16(p + 8);
    if (header_.version != kRawLogVersion) {
      Fail(RawLogStatus::kUnsupportedVersion, path + ": format version " +
                                                  std::to_string(header_.version) +
                                                  " is not supported (this build reads version " +
                                                  std::to_string(kRawLogVersion) + ")");
      return Opened::kFailed;
    }
  }
  if (read_failed_) {
    Fail(RawLogStatus::kReadFailed, path + ": read error in the header");
    return Opened::kFailed;
  }
  auto torn_header = [&] {
    if (first_read) {
      Fail(RawLogStatus::kTruncatedHeader, file_sizes_[index] == 0
                                               ? path + ": truncated header: the file is empty"
                                               : path + ": truncated header: the file ends after " +
                                                     std::to_string(file_sizes_[index]) +
                                                     " bytes, inside its header");
      return Opened::kFailed;
    }
    if (file_sizes_[index] > 0) ++stats_.truncated_tail;  // an empty file holds nothing torn
    stats_.tail_bytes += file_sizes_[index];
    stats_.bytes += file_sizes_[index];
    file_offset_ = file_sizes_[index];
    begin_ = end_;
    eof_ = true;
    return Opened::kOk;
  };
  if (!have_fixed) return torn_header();
  header_.flags = GetU16(p + 10);
  const uint32_t header_length = GetU32(p + 12);
  header_.start_monotonic_ns = static_cast<int64_t>(GetU64(p + 16));
  header_.start_utc_ns = static_cast<int64_t>(GetU64(p + 24));
  header_.sequence = GetU32(p + 32);
  const uint32_t config_length = GetU32(p + 36);
  if (config_length > kMaxRawLogConfigBytes ||
      header_length != kRawLogHeaderFixedBytes + config_length + 4) {
    Fail(RawLogStatus::kCorruptHeader, path + ": corrupt header (header length " +
                                           std::to_string(header_length) + ", config length " +
                                           std::to_string(config_length) + ")");
    return Opened::kFailed;
  }
  // The config text may be longer than the read buffer: read it through in pieces.
  uint32_t crc = Crc32(std::span<const uint8_t>(p, kRawLogHeaderFixedBytes));
  begin_ += kRawLogHeaderFixedBytes;
  header_.config.clear();
  header_.config.reserve(config_length);
  std::size_t left = config_length;
  while (left > 0) {
    const std::size_t piece = std::min<std::size_t>(left, buffer_.size() / 2);
    if (!Ensure(piece)) {
      if (read_failed_) {
        Fail(RawLogStatus::kReadFailed, path + ": read error");
        return Opened::kFailed;
      }
      return torn_header();
    }
    const std::span<const uint8_t> bytes(buffer_.data() + begin_, piece);
    crc = Crc32(bytes, crc);
    header_.config.append(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    begin_ += piece;
    left -= piece;
  }
  if (!Ensure(4)) {
    if (read_failed_) {
      Fail(RawLogStatus::kReadFailed, path + ": read error");
      return Opened::kFailed;
    }
    return torn_header();
  }
  if (GetU32(buffer_.data() + begin_) != crc) {
    Fail(RawLogStatus::kCorruptHeader, path + ": corrupt header: its CRC does not match");
    return Opened::kFailed;
  }
  begin_ += 4;
  file_offset_ = header_length;
  stats_.bytes += header_length;
  // A file that does not belong here is skipped as a gap: its sequence must be its name's,
  // its session times those of the session's first file read.
  const int64_t number = file_numbers_[index];
  const int64_t previous = last_number_;
  const int64_t next = index + 1 < files_.size() ? file_numbers_[index + 1] : -1;
  if (number >= 0 && header_.sequence != static_cast<uint64_t>(number)) {
    AddGap(RawLogGapReason::kWrongSequence, static_cast<uint32_t>(number),
           static_cast<uint32_t>(number), previous, next,
           "its header says sequence " + Number(header_.sequence) + ", not " + Number(number));
    CloseFile();
    return Opened::kSkipped;
  }
  if (have_session_ && (header_.start_monotonic_ns != first_header_.start_monotonic_ns ||
                        header_.start_utc_ns != first_header_.start_utc_ns)) {
    AddGap(RawLogGapReason::kOtherSession, static_cast<uint32_t>(number),
           static_cast<uint32_t>(number), previous, next,
           "its header carries another session's start time");
    CloseFile();
    return Opened::kSkipped;
  }
  if (!have_session_) {
    first_header_ = header_;
    have_session_ = true;
  }
  gap_before_file_ = number >= 0 && previous >= 0 && number != previous + 1;
  return Opened::kOk;
}

RawLogReader::Parse RawLogReader::TryParse(bool resyncing, RawLogRecord* record) {
  if (!Ensure(11)) return end_ == begin_ ? Parse::kEnd : Parse::kBad;
  const uint8_t* p = buffer_.data() + begin_;
  const uint8_t type = p[0];
  const std::size_t length = GetU16(p + 1);
  if (type == 0) return Parse::kBad;
  // While resynchronising, only a record of a known type with a plausible length can end
  // the bad stretch (this keeps the search cheap and false matches unlikely).
  if ((resyncing || type <= static_cast<uint8_t>(RawRecordType::kMaxKnownType)) &&
      !PlausibleLength(type, length)) {
    return Parse::kBad;
  }
  const std::size_t size = kRawLogRecordOverhead + length;
  if (!Ensure(size)) return Parse::kBad;
  p = buffer_.data() + begin_;
  if (Crc32(std::span<const uint8_t>(p, size - 4)) != GetU32(p + size - 4)) return Parse::kBad;
  record->type = type;
  record->time_ns = static_cast<int64_t>(GetU64(p + 3));
  record->file_sequence = header_.sequence;
  record->bytes = {};
  if (type == static_cast<uint8_t>(RawRecordType::kLidarBytes)) {
    record->bytes = std::span<const uint8_t>(p + 11, length);
  } else if (type == static_cast<uint8_t>(RawRecordType::kCanReceived) ||
             type == static_cast<uint8_t>(RawRecordType::kCanSent)) {
    hal::CanFrame& f = record->frame;
    f = hal::CanFrame{};
    f.id = GetU32(p + 11);
    f.dlc = p[15];
    f.extended = (p[16] & kRawCanExtended) != 0;
    f.rtr = (p[16] & kRawCanRtr) != 0;
    f.error = (p[16] & kRawCanError) != 0;
    std::memcpy(f.data.data(), p + 17, 8);
    f.timestamp_ns = record->time_ns;
  }
  begin_ += size;
  file_offset_ += size;
  stats_.bytes += size;
  return Parse::kRecord;
}

RawLogStatus RawLogReader::Next(RawLogRecord* record) {
  if (final_status_ != RawLogStatus::kOk) return final_status_;
  for (;;) {
    const Parse parse = eof_ && begin_ == end_ ? Parse::kEnd : TryParse(resyncing_, record);
    if (read_failed_) {
      return Fail(RawLogStatus::kReadFailed,
                  files_[file_index_] + ": read error at offset " + std::to_string(file_offset_));
    }
    if (parse == Parse::kRecord) {
      if (resyncing_) {
        ++stats_.corrupt_records;
        stats_.bytes_skipped += resync_skipped_;
        resyncing_ = false;
        resync_skipped_ = 0;
      }
      if (record->type > static_cast<uint8_t>(RawRecordType::kMaxKnownType)) {
        ++stats_.unknown_records;
        continue;
      }
      ++stats_.records;
      record->after_gap = gap_before_file_;
      gap_before_file_ = false;
      last_number_ = file_numbers_[file_index_];
      switch (static_cast<RawRecordType>(record->type)) {
        case RawRecordType::kLidarBytes:
          ++stats_.lidar_chunks;
          stats_.lidar_bytes += record->bytes.size();
          break;
        case RawRecordType::kCanReceived:
          ++stats_.can_received;
          break;
        case RawRecordType::kCanSent:
          ++stats_.can_sent;
          break;
        default:
          ++stats_.lidar_resets;
          break;
      }
      return RawLogStatus::kOk;
    }
    if (parse == Parse::kBad) {
      // Resynchronise: step one byte and try again.
      resyncing_ = true;
      ++resync_skipped_;
      ++begin_;
      ++file_offset_;
      ++stats_.bytes;
      continue;
    }
    // The end of this file: bytes skipped up to here were a torn tail.
    if (resyncing_) {
      ++stats_.truncated_tail;
      stats_.tail_bytes += resync_skipped_;
      resyncing_ = false;
      resync_skipped_ = 0;
    }
    done_bytes_ += file_sizes_[file_index_];
    CloseFile();
    const RawLogStatus opened = OpenFrom(file_index_ + 1);
    if (opened != RawLogStatus::kOk || final_status_ != RawLogStatus::kOk) return final_status_;
  }
}

double RawLogReader::fraction_read() const {
  if (total_bytes_ == 0) return final_status_ == RawLogStatus::kEndOfLog ? 1.0 : 0.0;
  const uint64_t done = fd_ >= 0 ? done_bytes_ + file_offset_ : done_bytes_;
  return std::min(1.0, static_cast<double>(done) / static_cast<double>(total_bytes_));
}

}  // namespace sim
