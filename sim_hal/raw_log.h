#ifndef LIMO_SIM_HAL_RAW_LOG_H_
#define LIMO_SIM_HAL_RAW_LOG_H_

// The raw recording format (docs/recording_format.md): every lidar byte chunk the lidar
// driver read and every CAN frame the chassis driver received or sent, each with its time,
// so that `limo-mapper replay` can pass the bytes through the real drivers again.
//
// sim::RawLogWriter writes a session: `<prefix>-<UTC yyyymmdd-hhmmss>-NNN.lmlog` files,
// NNN = 000, 001, ... (the next one begins when a file reaches max_file_bytes; every file
// starts with the header, carrying its sequence number). sim::RawLogReader reads one file,
// or a whole session in NNN order. A torn tail (a power cut in the middle of a record) ends
// a file cleanly and is counted; a corrupt record in the middle is counted and skipped by
// resynchronising on the next record whose CRC checks.
//
// Units: nanoseconds (monotonic clock; the session start also in UTC). Little-endian.
// Errors: no exceptions; status values, counters and messages naming the file.

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "hal/can_bus.h"

namespace sim {

inline constexpr std::array<uint8_t, 8> kRawLogMagic = {'L', 'I', 'M', 'O', 'L', 'O', 'G', '\n'};
inline constexpr uint16_t kRawLogVersion = 1;
// The file header: magic, version, flags, header length, the two session times, the
// sequence number and the config length (40 bytes), the config text, its CRC-32 (4 bytes).
inline constexpr std::size_t kRawLogHeaderFixedBytes = 40;
inline constexpr std::size_t kMaxRawLogConfigBytes = 1 << 20;
// A record: type (1), payload length (2), time (8), payload, CRC-32 (4).
inline constexpr std::size_t kRawLogRecordOverhead = 15;
inline constexpr std::size_t kRawLogCanPayloadBytes = 14;  // id, dlc, flags, 8 data bytes
// Longer lidar chunks are written as several records.
inline constexpr std::size_t kMaxLidarChunkBytes = 4096;
inline constexpr std::string_view kRawLogExtension = ".lmlog";

enum class RawRecordType : uint8_t {
  kLidarBytes = 1,    // payload: the bytes one read returned
  kCanReceived = 2,   // payload: the frame (14 bytes)
  kCanSent = 3,       // payload: the frame (14 bytes)
  kLidarReset = 4,    // no payload: the driver reset its decoder (bring-up, restart, reopen)
  kMaxKnownType = 4,  // types above this are skipped (counted) by this reader
};

// CAN flags byte.
inline constexpr uint8_t kRawCanExtended = 0x01;
inline constexpr uint8_t kRawCanRtr = 0x02;
inline constexpr uint8_t kRawCanError = 0x04;

// CRC-32/ISO-HDLC (zlib's crc32, poly 0xEDB88320 reflected, init and final XOR 0xFFFFFFFF).
// Chain calls by passing the previous result as `crc`.
[[nodiscard]] uint32_t Crc32(std::span<const uint8_t> bytes, uint32_t crc = 0);

// True when the file at `path` starts with kRawLogMagic (opened with O_NONBLOCK: a FIFO
// gives false at once).
[[nodiscard]] bool HasRawLogMagic(const std::string& path);

struct RawLogWriterOptions {
  std::string directory;             // created (one level) if missing
  std::string prefix = "recording";  // the file names' first part (no '/')
  std::string config_text;           // free-form UTF-8 kept in every file's header
  // A file is closed and the next one begun before a record would make it larger than
  // this (each file holds at least one record, whatever the limit).
  uint64_t max_file_bytes = 64ull << 20;
  // The write buffer; at least 2 * (kRawLogRecordOverhead + kMaxLidarChunkBytes).
  std::size_t buffer_bytes = 256 << 10;
  bool sync_on_flush = true;  // fdatasync(2) after each Flush()
  // The session start; -1: now (CLOCK_MONOTONIC, CLOCK_REALTIME). The file names carry
  // the UTC time in seconds.
  int64_t start_monotonic_ns = -1;
  int64_t start_utc_ns = -1;
  // After a failed rotation, an append tries to create the next file again at most this
  // often (CLOCK_MONOTONIC_COARSE); every Flush() tries too.
  int64_t rotation_retry_ns = 1'000'000'000;
};

struct RawLogWriterCounters {
  uint64_t records = 0;            // records accepted into the buffer
  uint64_t bytes = 0;              // bytes written to files (headers included)
  uint64_t files = 0;              // files created
  uint64_t write_errors = 0;       // failed write(2), open(2) or fdatasync(2) calls
  uint64_t records_dropped = 0;    // records lost: to a write error, refused while no file
                                   // could be created, or still held when Close() gave up
  uint64_t rotation_failures = 0;  // failed attempts to create the session's next file
};

// Writes a recording session. Threads: one (the daemon's writer thread); Open/Append*/
// Flush/Close from it only. A full disk or another write error is counted (write_errors,
// records_dropped) and the session goes on: later records are written when the disk
// accepts them again, and a record cut by the failure is skipped by the reader.
//
// A failed rotation (the next file cannot be created: the folder is gone or unwritable,
// the disk is full, or the name is taken) keeps the sequence number: the writer holds the
// records that follow in its buffer (at most one file's worth and the buffer's size; the
// newest are refused and counted in records_dropped beyond that) and tries again to create
// the same file name at each Flush() and, at most every rotation_retry_ns, on an append;
// each failed attempt counts in rotation_failures and write_errors. The session's file
// numbers so stay without holes: a hole seen by a reader is a lost file. Files are created
// with O_CREAT | O_EXCL | O_NOFOLLOW: an existing file or a planted symlink at the name is
// never followed nor overwritten (it is a failed rotation until it goes away).
// Allocates: Open() only (the buffer, the config copy, the path).
class RawLogWriter {
 public:
  RawLogWriter() = default;
  ~RawLogWriter();
  RawLogWriter(const RawLogWriter&) = delete;
  RawLogWriter& operator=(const RawLogWriter&) = delete;

  // Creates options.directory (one level) if needed and the session's first file in it.
  // False with *error naming the path (or the bad option) when that fails.
  [[nodiscard]] bool Open(const RawLogWriterOptions& options, std::string* error);
  // The same with the directory, prefix and config text given apart.
  [[nodiscard]] bool Open(const std::string& dir, std::string_view prefix,
                          std::string_view config_text, RawLogWriterOptions options,
                          std::string* error);

  // The bytes one lidar read returned, with the time the driver gave them.
  void AppendLidarBytes(std::span<const uint8_t> bytes, int64_t time_ns);
  // A CAN frame received (sent = false) or sent; its time is frame.timestamp_ns (set it to
  // the send time for a sent frame).
  void AppendCanFrame(const hal::CanFrame& frame, bool sent);
  // The same at `time_ns` (for a sent frame, whose timestamp_ns is 0).
  void AppendCanFrame(const hal::CanFrame& frame, bool sent, int64_t time_ns);
  // The lidar driver reset its decoder (tmini::ByteObserver::OnDecoderReset).
  void AppendLidarReset(int64_t time_ns);
  // Writes the buffer (write(2), then fdatasync(2) with sync_on_flush).
  void Flush();
  // Flushes and closes the current file. Idempotent.
  void Close();

  [[nodiscard]] bool is_open() const { return session_open_; }
  [[nodiscard]] const RawLogWriterCounters& counters() const { return counters_; }
  // The file being written (empty before Open()).
  [[nodiscard]] std::string_view path() const { return path_.data(); }
  [[nodiscard]] uint32_t sequence() const { return sequence_; }
  // True while the next file could not be created (records are held or refused).
  [[nodiscard]] bool rotation_pending() const { return rotation_pending_; }
  // The last failure to create a file ("cannot create PATH: REASON"); empty if none.
  [[nodiscard]] std::string_view last_error() const { return error_.data(); }

 private:
  void Append(RawRecordType type, int64_t time_ns, std::span<const uint8_t> payload);
  // Creates the file of sequence_ (fd_); false with error_ set and write_errors counted.
  [[nodiscard]] bool CreateFile();
  void PutHeader(uint8_t* p) const;  // header_bytes_ bytes
  void Rotate();                     // closes the file, begins the next one or waits for it
  void RetryRotation();
  void WriteBuffer();
  void CloseFile();
  void FormatPath();

  RawLogWriterOptions options_;
  std::array<char, 20> stamp_{};  // yyyymmdd-hhmmss
  std::array<char, 4096> path_{};
  std::vector<uint8_t> buffer_;
  std::size_t buffered_ = 0;
  uint64_t buffered_records_ = 0;
  int fd_ = -1;
  bool session_open_ = false;
  uint32_t sequence_ = 0;
  uint64_t file_bytes_ = 0;  // header and records of the current file, buffered included
  uint64_t file_records_ = 0;
  std::size_t header_bytes_ = 0;
  // The next file could not be created: buffer_ holds room for its header (zeros) and then
  // the records kept for it; fd_ is -1.
  bool rotation_pending_ = false;
  int64_t last_attempt_ns_ = 0;  // CLOCK_MONOTONIC_COARSE
  std::array<char, 4352> error_{};
  RawLogWriterCounters counters_;
};

enum class RawLogStatus : uint8_t {
  kOk,                  // Open(): ready; Next(): *record holds a record
  kEndOfLog,            // the (last) file ended; no record
  kNotOpen,             // Next() before a successful Open()
  kOpenFailed,          // a file cannot be opened or read
  kReadFailed,          // an I/O error while reading
  kBadMagic,            // not a raw recording
  kUnsupportedVersion,  // a format version this reader does not know
  kCorruptHeader,       // a complete file header whose CRC or lengths are wrong
  kTruncatedHeader,     // the first file read ends inside its header (or is empty)
  kNotRegularFile,      // a FIFO, a device, a directory: never read
};
[[nodiscard]] const char* RawLogStatusName(RawLogStatus status);

// What Open() reads.
enum class RawLogScope : uint8_t {
  kSession,       // the whole session the file belongs to, from its first file (NNN = 000)
  kFromThisFile,  // this file and the ones after it
  kThisFileOnly,
};

struct RawLogHeader {
  uint16_t version = 0;
  uint16_t flags = 0;
  int64_t start_monotonic_ns = 0;
  int64_t start_utc_ns = 0;
  uint32_t sequence = 0;
  std::string config;
};

struct RawLogRecord {
  uint8_t type = 0;  // a RawRecordType value (types above kMaxKnownType are skipped)
  int64_t time_ns = 0;
  // kLidarBytes: the bytes; valid until the next Next().
  std::span<const uint8_t> bytes;
  hal::CanFrame frame;  // kCanReceived, kCanSent (timestamp_ns = time_ns)
  uint32_t file_sequence = 0;
  // The first record of a file that does not follow the file read before it (files of the
  // session are missing or were skipped in between): the byte streams do not continue.
  bool after_gap = false;
};

// Why part of a session is not replayed (RawLogReader::gaps()).
enum class RawLogGapReason : uint8_t {
  kMissing,         // no file of that name (deleted, or never written)
  kNotRegularFile,  // the name is a FIFO, a device, a directory
  kWrongSequence,   // the file's header carries another sequence number than its name
  kOtherSession,    // the file's header carries another session's start times
};
[[nodiscard]] const char* RawLogGapReasonName(RawLogGapReason reason);

struct RawLogGap {
  RawLogGapReason reason = RawLogGapReason::kMissing;
  uint32_t first = 0;  // the sequence numbers not replayed: first..last
  uint32_t last = 0;
  int64_t previous = -1;  // the number of the session's file before the gap (-1: none)
  int64_t next = -1;      // and after it (-1: none, the gap is at the end)
  // "recording-20261224-101500-002.lmlog is missing: the replay has a gap between 001 and
  // 003", naming the file(s) without their folder.
  std::string message;
};

struct RawLogReaderStats {
  uint64_t files = 0;  // files opened
  uint64_t bytes = 0;  // bytes consumed (headers included)
  uint64_t records = 0;
  uint64_t lidar_chunks = 0;
  uint64_t lidar_bytes = 0;
  uint64_t can_received = 0;
  uint64_t can_sent = 0;
  uint64_t lidar_resets = 0;
  uint64_t unknown_records = 0;  // valid records of a type above kMaxKnownType, skipped
  uint64_t truncated_tail = 0;   // files that ended in a torn record (or a torn header)
  uint64_t tail_bytes = 0;       // the bytes of those torn tails
  uint64_t corrupt_records = 0;  // stretches of bad bytes before a valid record, skipped
  uint64_t bytes_skipped = 0;    // their bytes
  uint64_t gaps = 0;             // entries of RawLogReader::gaps()
  uint64_t files_missing = 0;    // session files not there (or not regular files)
  uint64_t files_skipped = 0;    // files there whose header does not fit the session
};

// A few lines describing the statistics. Allocates.
[[nodiscard]] std::string FormatRawLogStats(const RawLogReaderStats& stats);

// Reads a recording. Threads: one at a time. Allocates: Open() and each change of file
// (its header's config text); Next() otherwise never.
class RawLogReader {
 public:
  RawLogReader();
  ~RawLogReader();
  RawLogReader(const RawLogReader&) = delete;
  RawLogReader& operator=(const RawLogReader&) = delete;

  // Opens `path` (and, for kSession / kFromThisFile, finds the session's other files: the
  // folder's files named as `path` with another NNN). kSession reads from 000, kFromThisFile
  // from path's number, both up to the highest number found; a number missing in between
  // (or before the first file found, for kSession) is a gap, and so is a file whose header
  // carries another sequence number than its name or another session's times (it is
  // skipped when reached). Gaps never stop the read; gaps() names them. kOk, or an error
  // status with error_message() naming the file (kTruncatedHeader when the first file ends
  // inside its header; a later file torn there counts as a torn tail).
  [[nodiscard]] RawLogStatus Open(const std::string& path,
                                  RawLogScope scope = RawLogScope::kSession);
  // The next record in file order (records of unknown types skipped). After kEndOfLog or
  // an error, every further call returns the same status.
  [[nodiscard]] RawLogStatus Next(RawLogRecord* record);
  void Close();

  // The first file's header (its config is the daemon's config file text).
  [[nodiscard]] const RawLogHeader& header() const { return first_header_; }
  [[nodiscard]] const RawLogReaderStats& stats() const { return stats_; }
  [[nodiscard]] std::string_view error_message() const { return error_; }
  // The share of the session's bytes (as found at Open()) consumed: 0..1.
  [[nodiscard]] double fraction_read() const;
  // The files of the session that Open() found, in order.
  [[nodiscard]] const std::vector<std::string>& files() const { return files_; }
  // The gaps found so far: the missing files from Open(), the skipped ones as they are
  // reached (all of them once Next() has returned kEndOfLog).
  [[nodiscard]] const std::vector<RawLogGap>& gaps() const { return gaps_; }

 private:
  enum class Parse : uint8_t { kRecord, kBad, kEnd };

  enum class Opened : uint8_t { kOk, kSkipped, kFailed };

  RawLogStatus Fail(RawLogStatus status, std::string message);
  // Opens files_[index] and reads its header; kSkipped adds a gap (the file is not part of
  // the session), kFailed sets final_status_.
  [[nodiscard]] Opened OpenFile(std::size_t index);
  // OpenFile from `index` on, past skipped files; kOk (final_status_ kEndOfLog when no
  // file is left) or the error.
  [[nodiscard]] RawLogStatus OpenFrom(std::size_t index);
  void AddGap(RawLogGapReason reason, uint32_t first, uint32_t last, int64_t previous, int64_t next,
              const std::string& detail);
  void CloseFile();
  // Makes at least `n` bytes available at buffer_[begin_]; false at the end of the file
  // (or on a read error, then read_failed_ is set).
  [[nodiscard]] bool Ensure(std::size_t n);
  [[nodiscard]] Parse TryParse(bool resyncing, RawLogRecord* record);

  std::vector<std::string> files_;
  std::vector<uint64_t> file_sizes_;
  // Each file's NNN (-1 for a name without one: no sequence check).
  std::vector<int64_t> file_numbers_;
  std::string stem_;  // the session's path without "-NNN.lmlog"
  std::vector<RawLogGap> gaps_;
  bool have_session_ = false;     // first_header_ holds the session's times
  int64_t last_number_ = -1;      // the number of the last file whose records were read
  bool gap_before_file_ = false;  // the current file does not follow the last one read
  uint64_t total_bytes_ = 0;
  uint64_t done_bytes_ = 0;  // bytes of the files finished
  std::size_t file_index_ = 0;
  int fd_ = -1;
  bool eof_ = false;
  bool read_failed_ = false;
  std::vector<uint8_t> buffer_;
  std::size_t begin_ = 0;
  std::size_t end_ = 0;
  uint64_t file_offset_ = 0;  // file offset of buffer_[begin_]
  bool resyncing_ = false;
  uint64_t resync_skipped_ = 0;
  RawLogHeader first_header_;
  RawLogHeader header_;
  RawLogStatus final_status_ = RawLogStatus::kNotOpen;
  RawLogReaderStats stats_;
  std::string error_;
};

}  // namespace sim

#endif  // LIMO_SIM_HAL_RAW_LOG_H_
