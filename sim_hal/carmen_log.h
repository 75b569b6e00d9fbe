#ifndef LIMO_SIM_HAL_CARMEN_LOG_H_
#define LIMO_SIM_HAL_CARMEN_LOG_H_

// sim::CarmenLogReader: reads a CARMEN log (the Freiburg benchmark's .clf files), plain text
// or bzip2-compressed, one record at a time, for replaying recorded lidar and odometry.
//
// The compression is detected from the file's first bytes (the "BZh" magic), not its name,
// and bzip2 is decompressed as a stream through libbz2 (concatenated streams included); the
// file is never decompressed as a whole, into memory or onto disk.
//
// Records (formats in ../shared/data/README.md):
// - FLASER and ROBOTLASER1 lines become a core::LaserScan with one beam per reading, all
//   at the line's time, plus the laser pose, the robot (odometry) pose and the laser's
//   offset in the robot frame (laser_pose = robot_pose * offset) the line carries.
//   FLASER angles: n beams over 180 deg from -90 deg, 180/n apart for even n; odd n (181,
//   361) puts a beam at both ends, 180/(n-1) apart. ROBOTLASER1 angles: start_angle +
//   k * angular_res.
// - ODOM lines become a core::OdometrySample (tv, rv are the velocities; accel is dropped).
// - Every other message type (PARAM, SYNC, TRUEPOS, RLASER, RAWLASER1, ...) is skipped and
//   counted by type; '#' comments and blank lines are counted and skipped; malformed lines
//   (too few or too many fields, a non-numeric or non-finite number, a beam count that is
//   not positive or exceeds core::kMaxBeamsPerScan, a negative range, an over-long line)
//   are skipped and counted, and the line numbers of the first few are kept.
//
// No-return rule (the default treats the four benchmark logs correctly): a reading is a
// no-return (range_m = 0: free space along the ray, never a hit) when
//   - it is >= options.no_return_at_or_above_m (80 m: Intel's 81.83, CSAIL's 81.91), or
//   - ROBOTLASER1 only, max_range_is_no_return and the line's max_range > 0: it is
//     >= max_range (fr-clinic: 81.9), or
//   - FLASER only, options.flaser_saturation_m > 0: it equals flaser_saturation_m exactly
//     (ACES saturates at exactly 50.0; FLASER lines carry no max range, so it has to be
//     given; fr-clinic's ROBOTLASER1 lines hold real 50.000 m readings, which stay hits).
//
// Time: time_ns of every record is the largest ipc_timestamp seen so far (laser and odom
// lines), in nanoseconds after the first record's ipc_timestamp, so it starts at 0 and
// never decreases. The conversion is exact for decimal timestamps (no rounding through
// double). label_time_s keeps each line's own ipc_timestamp as parsed (std::from_chars),
// because relations files name scans by it.
//
// Units: metres, radians, seconds (data time), nanoseconds (record time).
// Errors: bad lines are skipped and counted; a read error, a truncated or corrupt bzip2
// stream end the read with a status that says so (records before it were delivered as
// decoded: bzip2 checks a block's CRC only at the block's end).
// Ownership: the reader owns its file and buffers; Next() fills a record the caller owns
// (a CarmenRecord holds a whole scan, about 50 KB: keep one and reuse it).
// Threads: one thread at a time per reader.
// Allocates: Open() (the read buffer and libbz2's stream state); otherwise Next() never,
// except inside libbz2, which allocates its block buffer (up to 3.6 MB) at the first read
// of each bzip2 stream and frees it when the stream ends.

#include <array>
#include <boost/container/static_vector.hpp>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <string_view>

#include "core/laser_scan.h"
#include "core/odometry_sample.h"
#include "sim_hal/world_2d.h"

namespace sim {

enum class CarmenStatus : uint8_t {
  kOk,              // Open(): the log is open; Next(): *record holds a new record
  kEndOfLog,        // the log ended cleanly; no record
  kNotOpen,         // Next() before a successful Open()
  kBadOptions,      // the reader's options are invalid (error_message() names the field)
  kOpenFailed,      // the file cannot be opened, or is a directory
  kReadFailed,      // an I/O error while reading
  kTruncatedBzip2,  // the bzip2 stream ended before its end-of-stream marker
  kCorruptBzip2,    // bzip2 data that fails to decompress (bad magic, CRC, block data)
};
[[nodiscard]] const char* CarmenStatusName(CarmenStatus status);

enum class CarmenRecordType : uint8_t { kLaser, kOdometry };
enum class CarmenLaserFormat : uint8_t { kFlaser, kRobotLaser1 };

enum class CarmenMalformedReason : uint8_t {
  kLineTooLong,         // longer than CarmenLogReader::kMaxLineBytes
  kBadMessageName,      // the first field is not a message name ([A-Za-z][A-Za-z0-9_-]*)
  kTooFewFields,        // the line ends early (truncated, or fewer readings than n)
  kTooManyFields,       // fields left after the last one (more readings than n)
  kNotANumber,          // a numeric field does not parse completely
  kNonFinite,           // NaN or infinity
  kBadBeamCount,        // n (or the remission count) is not a positive integer
  kTooManyBeams,        // n > core::kMaxBeamsPerScan
  kNegativeRange,       // a reading below 0
  kTimestampOutOfRange  // |ipc_timestamp| > kMaxAbsTimestampS
};
[[nodiscard]] const char* CarmenMalformedReasonName(CarmenMalformedReason reason);

struct CarmenReaderOptions {
  // Every laser line: readings at or above this (metres) are no-returns. Must be > 0.
  double no_return_at_or_above_m = 80.0;
  // ROBOTLASER1: readings at or above the line's max_range (when > 0) are no-returns.
  bool max_range_is_no_return = true;
  // FLASER: a reading exactly equal to this is a no-return (ACES saturates at 50.0).
  // 0 disables the rule. Must be finite and >= 0.
  double flaser_saturation_m = 50.0;
};

struct CarmenLaserRecord {
  CarmenLaserFormat format = CarmenLaserFormat::kFlaser;
  // beams: angle per the header's conventions, range_m = reading or 0 (no-return),
  // time_ns = the record's time_ns; sequence = index of this laser record in the file
  // (0-based, valid lines only); label_time_s = ipc_timestamp.
  core::LaserScan scan;
  Pose2D laser_pose;                    // FLASER x y theta; ROBOTLASER1 laser_x laser_y laser_theta
  Pose2D robot_pose;                    // FLASER odom_x odom_y odom_theta; ROBOTLASER1 robot_x ...
  Pose2D laser_offset;                  // robot_pose^-1 * laser_pose: the laser in the robot frame
  double max_range_m = 0.0;             // ROBOTLASER1's max_range; 0 for FLASER
  double linear_velocity_mps = 0.0;     // ROBOTLASER1's tv; 0 for FLASER
  double angular_velocity_radps = 0.0;  // ROBOTLASER1's rv; 0 for FLASER
  uint32_t no_return_beams = 0;         // beams of this scan with range_m = 0
};

struct CarmenRecord {
  CarmenRecordType type = CarmenRecordType::kLaser;
  int64_t time_ns = 0;            // monotonic, from the first record's ipc_timestamp
  double label_time_s = 0;        // this line's ipc_timestamp as parsed
  uint64_t line_number = 0;       // 1-based line of the log
  CarmenLaserRecord laser;        // valid when type == kLaser
  core::OdometrySample odometry;  // valid when type == kOdometry (time_ns = time_ns)
};

struct CarmenLogStats {
  static constexpr std::size_t kMaxKeptMalformed = 5;
  static constexpr std::size_t kMaxSkippedTypes = 16;
  struct SkippedType {
    std::array<char, 24> name{};  // NUL-terminated (names longer than 23 are cut)
    uint64_t count = 0;
  };
  struct MalformedLine {
    uint64_t line_number = 0;
    CarmenMalformedReason reason = CarmenMalformedReason::kTooFewFields;
  };

  uint64_t bytes = 0;  // (decompressed) bytes read
  uint64_t lines = 0;  // every line, whatever it holds
  uint64_t comment_or_blank_lines = 0;
  uint64_t laser_lines = 0;  // valid laser records: flaser_lines + robotlaser1_lines
  uint64_t flaser_lines = 0;
  uint64_t robotlaser1_lines = 0;
  uint64_t odom_lines = 0;  // valid odometry records
  uint64_t no_return_beams = 0;

  uint64_t skipped_lines = 0;  // well-named lines of other message types
  boost::container::static_vector<SkippedType, kMaxSkippedTypes> skipped_by_type;
  uint64_t skipped_untabled = 0;  // skipped lines of types beyond the table's capacity

  uint64_t malformed_lines = 0;
  boost::container::static_vector<MalformedLine, kMaxKeptMalformed> first_malformed;

  // A laser (odom) line whose ipc_timestamp is below the previous laser (odom) line's.
  uint64_t laser_backward_steps = 0;
  double laser_max_backward_s = 0.0;
  uint64_t odom_backward_steps = 0;
  double odom_max_backward_s = 0.0;
  // A record (either kind) whose ipc_timestamp is below the monotonic time so far, so
  // that its time_ns was held at the clock; and the largest such lag.
  uint64_t records_behind_clock = 0;
  double max_behind_clock_s = 0.0;

  bool has_records = false;
  double first_timestamp_s = 0.0;  // ipc_timestamp of the first record
  double last_timestamp_s = 0.0;   // ipc_timestamp of the last record so far
  double max_timestamp_s = 0.0;    // the largest ipc_timestamp so far
};

// A few lines describing the statistics (for logs and error messages). Allocates.
[[nodiscard]] std::string FormatCarmenLogStats(const CarmenLogStats& stats);

class CarmenLogReader {
 public:
  // Longest accepted line; longer ones are skipped as malformed (kLineTooLong). A
  // ROBOTLASER1 line with kMaxBeamsPerScan readings and remissions of 12 characters each
  // is under 50 KB.
  static constexpr std::size_t kMaxLineBytes = 128 * 1024;
  // Timestamps beyond this magnitude (seconds; year 2112 in Unix time) are malformed, so
  // that every time difference fits int64 nanoseconds.
  static constexpr double kMaxAbsTimestampS = 4.5e9;

  explicit CarmenLogReader(const CarmenReaderOptions& options = {});
  ~CarmenLogReader();
  CarmenLogReader(const CarmenLogReader&) = delete;
  CarmenLogReader& operator=(const CarmenLogReader&) = delete;

  // Opens the log at `path` (closing any open one and clearing the statistics). kOk, or
  // kBadOptions / kOpenFailed / kReadFailed with error_message(). An empty file opens and
  // reads as kEndOfLog at once (stats().lines == 0): the caller decides whether that is
  // an error. Bad bzip2 data is reported by Next().
  [[nodiscard]] CarmenStatus Open(const std::string& path);

  // The next laser or odometry record: kOk with *record filled, kEndOfLog, or an error
  // status (with error_message()). After kEndOfLog or an error, every further call
  // returns the same status.
  [[nodiscard]] CarmenStatus Next(CarmenRecord* record);

  void Close();

  [[nodiscard]] const CarmenLogStats& stats() const { return stats_; }
  // The last failure, naming the file (and the line or offset where it helps).
  [[nodiscard]] std::string_view error_message() const { return error_.data(); }
  [[nodiscard]] bool compressed() const { return compressed_; }
  [[nodiscard]] const std::string& path() const { return path_; }
  // How much of the file (compressed bytes, for bzip2) has been read: 0..1, or -1 when no
  // regular file is open. For progress displays.
  [[nodiscard]] double fraction_read() const;
  [[nodiscard]] const CarmenReaderOptions& options() const { return options_; }

 private:
  enum class LineStatus : uint8_t { kLine, kEnd, kError };
  enum class ParseResult : uint8_t { kRecord, kSkipped };

  // Records the message and makes `status` the sticky final status; returns it.
  CarmenStatus Fail(CarmenStatus status, const char* format, ...)
      __attribute__((format(printf, 3, 4)));
  [[nodiscard]] LineStatus NextLine(std::string_view* line);
  // Appends decompressed or plain bytes at buffer_[end_..]; 0 at the end of the log.
  [[nodiscard]] bool Fill(std::size_t* added);
  [[nodiscard]] bool FillBzip2(char* out, std::size_t capacity, std::size_t* added);
  [[nodiscard]] ParseResult ParseLine(std::string_view line, CarmenRecord* record);
  void CountMalformed(CarmenMalformedReason reason);
  void CountSkipped(std::string_view name);
  // Applies the monotonic-time rule to a valid record's timestamp; returns its time_ns.
  int64_t StampRecord(CarmenRecordType type, double label_s, int64_t stamp_ns);

  const CarmenReaderOptions options_;
  std::string path_;
  std::FILE* file_ = nullptr;
  int64_t file_bytes_ = 0;  // size of the open regular file
  void* bz_ = nullptr;      // BZFILE* of the current bzip2 stream
  bool compressed_ = false;
  int bz_streams_ = 0;              // bzip2 streams finished so far
  std::unique_ptr<char[]> buffer_;  // kBufferBytes
  std::size_t begin_ = 0;           // first unread byte of buffer_
  std::size_t end_ = 0;             // one past the last valid byte
  bool eof_ = false;
  bool discarding_ = false;  // inside an over-long line, skipping to its newline
  CarmenStatus final_status_ = CarmenStatus::kNotOpen;  // sticky once not kOk
  uint64_t line_number_ = 0;
  uint32_t laser_sequence_ = 0;

  int64_t first_stamp_ns_ = 0;
  int64_t clock_stamp_ns_ = 0;
  bool has_laser_stamp_ = false;
  int64_t last_laser_stamp_ns_ = 0;
  bool has_odom_stamp_ = false;
  int64_t last_odom_stamp_ns_ = 0;

  CarmenLogStats stats_;
  std::array<char, 512> error_{};
};

}  // namespace sim

#endif  // LIMO_SIM_HAL_CARMEN_LOG_H_
