#include "sim_hal/carmen_log.h"

#include <bzlib.h>
#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdarg>
#include <cstring>
#include <numbers>
#include <system_error>

#include "core/check.h"

namespace sim {
namespace {

// Twice the longest line, so that a line that does not fit yet always fits after the
// pending bytes move to the front.
constexpr std::size_t kBufferBytes = 2 * CarmenLogReader::kMaxLineBytes;
constexpr std::size_t kMaxUnusedBytes = BZ_MAX_UNUSED;

inline bool IsFieldSpace(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

bool IsMessageName(std::string_view name) {
  const auto is_alpha = [](char c) { return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z'); };
  if (name.empty() || !is_alpha(name[0])) return false;
  return std::all_of(name.begin(), name.end(), [&](char c) {
    return is_alpha(c) || (c >= '0' && c <= '9') || c == '_' || c == '-';
  });
}

// The exact nanoseconds of a plain decimal ("976052857.337284", "-1.5", "70"); false for
// other spellings (exponents), which the caller converts through the double.
bool DecimalToNs(std::string_view text, int64_t* ns) {
  std::size_t i = 0;
  const bool negative = !text.empty() && text[0] == '-';
  if (negative) ++i;
  int64_t seconds = 0;
  int integer_digits = 0;
  while (i < text.size() && text[i] >= '0' && text[i] <= '9') {
    if (++integer_digits > 10) return false;
    seconds = seconds * 10 + (text[i] - '0');
    ++i;
  }
  int64_t fraction = 0;
  int fraction_digits = 0;
  bool any_fraction_digit = false;
  if (i < text.size() && text[i] == '.') {
    ++i;
    while (i < text.size() && text[i] >= '0' && text[i] <= '9') {
      any_fraction_digit = true;
      if (fraction_digits < 9) {  // below a nanosecond: dropped
        fraction = fraction * 10 + (text[i] - '0');
        ++fraction_digits;
      }
      ++i;
    }
  }
  if (i != text.size() || (integer_digits == 0 && !any_fraction_digit)) return false;
  for (; fraction_digits < 9; ++fraction_digits) fraction *= 10;
  const int64_t value = seconds * 1'000'000'000 + fraction;
  *ns = negative ? -value : value;
  return true;
}

double NormalizeAngle(double angle) { return std::remainder(angle, 2.0 * std::numbers::pi); }

// robot^-1 * laser: the laser pose in the robot frame.
Pose2D RelativePose(const Pose2D& robot, const Pose2D& laser) {
  const double dx = laser.x - robot.x;
  const double dy = laser.y - robot.y;
  const double c = std::cos(robot.theta);
  const double s = std::sin(robot.theta);
  return Pose2D{.x = c * dx + s * dy,
                .y = -s * dx + c * dy,
                .theta = NormalizeAngle(laser.theta - robot.theta)};
}

// Reads the fields of one line in order, remembering why the first failure failed.
class LineParser {
 public:
  // Counts the fields first, so that a line with a missing or an extra field is reported
  // as such rather than as whichever field then fails to parse.
  explicit LineParser(std::string_view line) : p_(line.data()), end_(line.data() + line.size()) {
    bool in_field = false;
    for (const char c : line) {
      const bool space = IsFieldSpace(c);
      if (!space && !in_field) ++remaining_;
      in_field = !space;
    }
  }

  [[nodiscard]] bool Field(std::string_view* field) {
    while (p_ < end_ && IsFieldSpace(*p_)) ++p_;
    if (p_ == end_) return Fail(CarmenMalformedReason::kTooFewFields);
    const char* start = p_;
    while (p_ < end_ && !IsFieldSpace(*p_)) ++p_;
    *field = std::string_view(start, static_cast<std::size_t>(p_ - start));
    --remaining_;
    return true;
  }

  // The fields not read yet must number exactly `count`.
  [[nodiscard]] bool ExpectRemaining(std::size_t count) {
    if (remaining_ < count) return Fail(CarmenMalformedReason::kTooFewFields);
    if (remaining_ > count) return Fail(CarmenMalformedReason::kTooManyFields);
    return true;
  }
  // At least `count` fields are left.
  [[nodiscard]] bool ExpectAtLeast(std::size_t count) {
    return remaining_ >= count || Fail(CarmenMalformedReason::kTooFewFields);
  }

  [[nodiscard]] bool Double(double* value) {
    std::string_view field;
    if (!Field(&field)) return false;
    return ToDouble(field, value);
  }

  [[nodiscard]] bool Pose(Pose2D* pose) {
    return Double(&pose->x) && Double(&pose->y) && Double(&pose->theta);
  }

  // A count in [minimum, core::kMaxBeamsPerScan].
  [[nodiscard]] bool Count(int64_t minimum, std::size_t* count) {
    std::string_view field;
    if (!Field(&field)) return false;
    int64_t value = 0;
    const auto [ptr, ec] = std::from_chars(field.data(), field.data() + field.size(), value);
    if (ec != std::errc() || ptr != field.data() + field.size() || value < minimum) {
      return Fail(CarmenMalformedReason::kBadBeamCount);
    }
    if (static_cast<uint64_t>(value) > core::kMaxBeamsPerScan) {
      return Fail(CarmenMalformedReason::kTooManyBeams);
    }
    *count = static_cast<std::size_t>(value);
    return true;
  }

  // ipc_timestamp: the double as parsed, and its exact nanoseconds.
  [[nodiscard]] bool Timestamp(double* seconds, int64_t* ns) {
    std::string_view field;
    if (!Field(&field) || !ToDouble(field, seconds)) return false;
    if (std::abs(*seconds) > CarmenLogReader::kMaxAbsTimestampS) {
      return Fail(CarmenMalformedReason::kTimestampOutOfRange);
    }
    if (!DecimalToNs(field, ns)) *ns = std::llround(*seconds * 1e9);
    return true;
  }

  // ipc_hostname logger_timestamp, then the end of the line.
  [[nodiscard]] bool Tail() {
    std::string_view host;
    double logger_timestamp = 0.0;
    if (!Field(&host) || !Double(&logger_timestamp)) return false;
    while (p_ < end_ && IsFieldSpace(*p_)) ++p_;
    if (p_ != end_) return Fail(CarmenMalformedReason::kTooManyFields);
    return true;
  }

  [[nodiscard]] bool Fail(CarmenMalformedReason reason) {
    reason_ = reason;
    return false;
  }
  [[nodiscard]] CarmenMalformedReason reason() const { return reason_; }

 private:
  [[nodiscard]] bool ToDouble(std::string_view field, double* value) {
    const auto [ptr, ec] = std::from_chars(field.data(), field.data() + field.size(), *value);
    if (ec != std::errc() || ptr != field.data() + field.size()) {
      return Fail(CarmenMalformedReason::kNotANumber);
    }
    if (!std::isfinite(*value)) return Fail(CarmenMalformedReason::kNonFinite);
    return true;
  }

  const char* p_;
  const char* end_;
  std::size_t remaining_ = 0;
  CarmenMalformedReason reason_ = CarmenMalformedReason::kTooFewFields;
};

// Reads n readings into scan->beams with their angles; counts the no-returns.
bool ParseReadings(LineParser& parser, std::size_t n, double start_angle, double step,
                   double max_range, bool saturation_rule, const CarmenReaderOptions& options,
                   CarmenLaserRecord* laser) {
  auto& beams = laser->scan.beams;
  beams.resize(n);
  uint32_t no_returns = 0;
  for (std::size_t k = 0; k < n; ++k) {
    double range = 0.0;
    if (!parser.Double(&range)) return false;
    if (range < 0.0) return parser.Fail(CarmenMalformedReason::kNegativeRange);
    const bool no_return =
        range >= options.no_return_at_or_above_m || (max_range > 0.0 && range >= max_range) ||
        (saturation_rule && range == options.flaser_saturation_m) || range == 0.0;
    if (no_return) ++no_returns;
    core::LaserBeam& beam = beams[k];
    beam.angle_rad = static_cast<float>(start_angle + static_cast<double>(k) * step);
    beam.range_m = no_return ? 0.0f : static_cast<float>(range);
    beam.intensity = 0;
    beam.flag = 0;
  }
  laser->no_return_beams = no_returns;
  return true;
}

// FLASER n r1..rn x y theta odom_x odom_y odom_theta ipc_timestamp ipc_hostname logger_ts
bool ParseFlaser(LineParser& parser, const CarmenReaderOptions& options, CarmenLaserRecord* laser,
                 double* label_s, int64_t* stamp_ns) {
  std::size_t n = 0;
  // n readings, two poses, ipc_timestamp ipc_hostname logger_timestamp.
  if (!parser.Count(1, &n) || !parser.ExpectRemaining(n + 9)) return false;
  // Odd counts (181, 361) have a beam at both -90 and +90 degrees.
  const double step = (n % 2 == 1 && n > 1) ? std::numbers::pi / static_cast<double>(n - 1)
                                            : std::numbers::pi / static_cast<double>(n);
  const bool saturation_rule = options.flaser_saturation_m > 0.0;
  if (!ParseReadings(parser, n, -std::numbers::pi / 2.0, step, 0.0, saturation_rule, options,
                     laser)) {
    return false;
  }
  if (!parser.Pose(&laser->laser_pose) || !parser.Pose(&laser->robot_pose) ||
      !parser.Timestamp(label_s, stamp_ns) || !parser.Tail()) {
    return false;
  }
  laser->format = CarmenLaserFormat::kFlaser;
  laser->max_range_m = 0.0;
  laser->linear_velocity_mps = 0.0;
  laser->angular_velocity_radps = 0.0;
  laser->laser_offset = RelativePose(laser->robot_pose, laser->laser_pose);
  return true;
}

// ROBOTLASER1 laser_type start_angle fov angular_res max_range accuracy remission_mode n
// r1..rn nrem rem1..remk laser_x laser_y laser_theta robot_x robot_y robot_theta tv rv
// forward_safety_dist side_safety_dist turn_axis ipc_timestamp ipc_hostname logger_ts
bool ParseRobotLaser1(LineParser& parser, const CarmenReaderOptions& options,
                      CarmenLaserRecord* laser, double* label_s, int64_t* stamp_ns) {
  double laser_type = 0.0;
  double start_angle = 0.0;
  double fov = 0.0;
  double angular_res = 0.0;
  double max_range = 0.0;
  double accuracy = 0.0;
  double remission_mode = 0.0;
  std::size_t n = 0;
  if (!parser.Double(&laser_type) || !parser.Double(&start_angle) || !parser.Double(&fov) ||
      !parser.Double(&angular_res) || !parser.Double(&max_range) || !parser.Double(&accuracy) ||
      !parser.Double(&remission_mode) || !parser.Count(1, &n) || !parser.ExpectAtLeast(n + 1)) {
    return false;
  }
  const double no_return_max = options.max_range_is_no_return ? max_range : 0.0;
  if (!ParseReadings(parser, n, start_angle, angular_res, no_return_max, false, options, laser)) {
    return false;
  }
  std::size_t remissions = 0;
  // remissions, two poses, tv rv forward_safety_dist side_safety_dist turn_axis,
  // ipc_timestamp ipc_hostname logger_timestamp.
  if (!parser.Count(0, &remissions) || !parser.ExpectRemaining(remissions + 14)) return false;
  for (std::size_t k = 0; k < remissions; ++k) {
    double remission = 0.0;
    if (!parser.Double(&remission)) return false;
  }
  double forward_safety = 0.0;
  double side_safety = 0.0;
  double turn_axis = 0.0;
  if (!parser.Pose(&laser->laser_pose) || !parser.Pose(&laser->robot_pose) ||
      !parser.Double(&laser->linear_velocity_mps) ||
      !parser.Double(&laser->angular_velocity_radps) || !parser.Double(&forward_safety) ||
      !parser.Double(&side_safety) || !parser.Double(&turn_axis) ||
      !parser.Timestamp(label_s, stamp_ns) || !parser.Tail()) {
    return false;
  }
  laser->format = CarmenLaserFormat::kRobotLaser1;
  laser->max_range_m = max_range;
  laser->laser_offset = RelativePose(laser->robot_pose, laser->laser_pose);
  return true;
}

// ODOM x y theta tv rv accel ipc_timestamp ipc_hostname logger_timestamp
bool ParseOdom(LineParser& parser, core::OdometrySample* odometry, double* label_s,
               int64_t* stamp_ns) {
  double accel = 0.0;
  if (!parser.ExpectRemaining(9) || !parser.Double(&odometry->x_m) ||
      !parser.Double(&odometry->y_m) || !parser.Double(&odometry->heading_rad) ||
      !parser.Double(&odometry->linear_velocity_mps) ||
      !parser.Double(&odometry->angular_velocity_radps) || !parser.Double(&accel) ||
      !parser.Timestamp(label_s, stamp_ns) || !parser.Tail()) {
    return false;
  }
  odometry->lateral_velocity_mps = 0.0;
  return true;
}

void Appendf(std::string* out, const char* format, ...) __attribute__((format(printf, 2, 3)));
void Appendf(std::string* out, const char* format, ...) {
  char text[512];
  va_list args;
  va_start(args, format);
  const int n = std::vsnprintf(text, sizeof(text), format, args);
  va_end(args);
  if (n > 0)
    out->append(text, std::min<std::size_t>(static_cast<std::size_t>(n), sizeof(text) - 1));
}

}  // namespace

const char* CarmenStatusName(CarmenStatus status) {
  switch (status) {
    case CarmenStatus::kOk:
      return "ok";
    case CarmenStatus::kEndOfLog:
      return "end of log";
    case CarmenStatus::kNotOpen:
      return "not open";
    case CarmenStatus::kBadOptions:
      return "bad options";
    case CarmenStatus::kOpenFailed:
      return "open failed";
    case CarmenStatus::kReadFailed:
      return "read failed";
    case CarmenStatus::kTruncatedBzip2:
      return "truncated bzip2";
    case CarmenStatus::kCorruptBzip2:
      return "corrupt bzip2";
  }
  return "unknown";
}

const char* CarmenMalformedReasonName(CarmenMalformedReason reason) {
  switch (reason) {
    case CarmenMalformedReason::kLineTooLong:
      return "line too long";
    case CarmenMalformedReason::kBadMessageName:
      return "not a message name";
    case CarmenMalformedReason::kTooFewFields:
      return "too few fields";
    case CarmenMalformedReason::kTooManyFields:
      return "too many fields";
    case CarmenMalformedReason::kNotANumber:
      return "not a number";
    case CarmenMalformedReason::kNonFinite:
      return "not finite";
    case CarmenMalformedReason::kBadBeamCount:
      return "bad beam count";
    case CarmenMalformedReason::kTooManyBeams:
      return "more beams than kMaxBeamsPerScan";
    case CarmenMalformedReason::kNegativeRange:
      return "negative range";
    case CarmenMalformedReason::kTimestampOutOfRange:
      return "timestamp out of range";
  }
  return "unknown";
}

std::string FormatCarmenLogStats(const CarmenLogStats& stats) {
  std::string out;
  Appendf(&out,
          "%llu lines: %llu laser (%llu FLASER, %llu ROBOTLASER1), %llu ODOM, "
          "%llu comment/blank, %llu skipped",
          static_cast<unsigned long long>(stats.lines),
          static_cast<unsigned long long>(stats.laser_lines),
          static_cast<unsigned long long>(stats.flaser_lines),
          static_cast<unsigned long long>(stats.robotlaser1_lines),
          static_cast<unsigned long long>(stats.odom_lines),
          static_cast<unsigned long long>(stats.comment_or_blank_lines),
          static_cast<unsigned long long>(stats.skipped_lines));
  if (!stats.skipped_by_type.empty()) {
    out += " (";
    for (std::size_t i = 0; i < stats.skipped_by_type.size(); ++i) {
      Appendf(&out, "%s%s %llu", i == 0 ? "" : ", ", stats.skipped_by_type[i].name.data(),
              static_cast<unsigned long long>(stats.skipped_by_type[i].count));
    }
    if (stats.skipped_untabled > 0) {
      Appendf(&out, ", other types %llu", static_cast<unsigned long long>(stats.skipped_untabled));
    }
    out += ")";
  }
  Appendf(&out, ", %llu malformed", static_cast<unsigned long long>(stats.malformed_lines));
  if (!stats.first_malformed.empty()) {
    out += " (first: ";
    for (std::size_t i = 0; i < stats.first_malformed.size(); ++i) {
      Appendf(&out, "%sline %llu %s", i == 0 ? "" : ", ",
              static_cast<unsigned long long>(stats.first_malformed[i].line_number),
              CarmenMalformedReasonName(stats.first_malformed[i].reason));
    }
    out += ")";
  }
  out += "\n";
  if (stats.has_records) {
    Appendf(&out,
            "data time %.6f .. %.6f s (max %.6f s); timestamps backwards: %llu laser steps "
            "(max %.6f s), %llu odom steps (max %.6f s), %llu records behind the clock "
            "(max %.6f s); %llu no-return beams\n",
            stats.first_timestamp_s, stats.last_timestamp_s, stats.max_timestamp_s,
            static_cast<unsigned long long>(stats.laser_backward_steps), stats.laser_max_backward_s,
            static_cast<unsigned long long>(stats.odom_backward_steps), stats.odom_max_backward_s,
            static_cast<unsigned long long>(stats.records_behind_clock), stats.max_behind_clock_s,
            static_cast<unsigned long long>(stats.no_return_beams));
  }
  return out;
}

CarmenLogReader::CarmenLogReader(const CarmenReaderOptions& options) : options_(options) {
  Fail(CarmenStatus::kNotOpen, "no CARMEN log is open");
}

CarmenLogReader::~CarmenLogReader() { Close(); }

double CarmenLogReader::fraction_read() const {
  if (file_ == nullptr || file_bytes_ <= 0) return -1.0;
  const long position = std::ftell(file_);
  if (position < 0) return -1.0;
  return std::min(1.0, static_cast<double>(position) / static_cast<double>(file_bytes_));
}

void CarmenLogReader::Close() {
  if (bz_ != nullptr) {
    int bz_error = BZ_OK;
    BZ2_bzReadClose(&bz_error, bz_);
    bz_ = nullptr;
  }
  if (file_ != nullptr) {
    std::fclose(file_);
    file_ = nullptr;
  }
  compressed_ = false;
  final_status_ = CarmenStatus::kNotOpen;
}

CarmenStatus CarmenLogReader::Fail(CarmenStatus status, const char* format, ...) {
  va_list args;
  va_start(args, format);
  std::vsnprintf(error_.data(), error_.size(), format, args);
  va_end(args);
  final_status_ = status;
  return status;
}

CarmenStatus CarmenLogReader::Open(const std::string& path) {
  Close();
  path_ = path;
  stats_ = CarmenLogStats{};
  begin_ = end_ = 0;
  eof_ = false;
  discarding_ = false;
  bz_streams_ = 0;
  line_number_ = 0;
  laser_sequence_ = 0;
  first_stamp_ns_ = clock_stamp_ns_ = 0;
  has_laser_stamp_ = has_odom_stamp_ = false;
  last_laser_stamp_ns_ = last_odom_stamp_ns_ = 0;
  error_[0] = '\0';

  if (!std::isfinite(options_.no_return_at_or_above_m) || options_.no_return_at_or_above_m <= 0.0) {
    return Fail(CarmenStatus::kBadOptions,
                "CARMEN reader option no_return_at_or_above_m = %g: must be a finite number "
                "> 0 (metres)",
                options_.no_return_at_or_above_m);
  }
  if (!std::isfinite(options_.flaser_saturation_m) || options_.flaser_saturation_m < 0.0) {
    return Fail(CarmenStatus::kBadOptions,
                "CARMEN reader option flaser_saturation_m = %g: must be a finite number >= 0 "
                "(metres; 0 disables it)",
                options_.flaser_saturation_m);
  }

  file_ = std::fopen(path.c_str(), "rb");
  if (file_ == nullptr) {
    return Fail(CarmenStatus::kOpenFailed, "cannot open CARMEN log '%s': %s", path.c_str(),
                std::strerror(errno));
  }
  struct stat info {};
  if (fstat(fileno(file_), &info) == 0 && S_ISDIR(info.st_mode)) {
    const CarmenStatus status = Fail(
        CarmenStatus::kOpenFailed, "cannot read CARMEN log '%s': it is a directory", path.c_str());
    Close();
    final_status_ = status;
    return status;
  }
  file_bytes_ = S_ISREG(info.st_mode) ? static_cast<int64_t>(info.st_size) : 0;
  if (!buffer_) buffer_ = std::make_unique<char[]>(kBufferBytes);

  // The magic decides, not the name. The peeked bytes stay in the buffer (plain text) or
  // go to libbz2 as its first input, so pipes work too.
  char magic[3] = {0, 0, 0};
  const std::size_t peeked = std::fread(magic, 1, sizeof(magic), file_);
  if (peeked < sizeof(magic) && std::ferror(file_)) {
    const int err = errno;
    Close();
    return Fail(CarmenStatus::kReadFailed, "cannot read CARMEN log '%s': %s", path.c_str(),
                std::strerror(err));
  }
  if (peeked == 3 && magic[0] == 'B' && magic[1] == 'Z' && magic[2] == 'h') {
    int bz_error = BZ_OK;
    bz_ = BZ2_bzReadOpen(&bz_error, file_, 0, 0, magic, 3);
    if (bz_error != BZ_OK || bz_ == nullptr) {
      bz_ = nullptr;
      Close();
      return Fail(CarmenStatus::kReadFailed, "cannot start bzip2 decompression of '%s' (%d)",
                  path.c_str(), bz_error);
    }
    compressed_ = true;
  } else {
    std::memcpy(buffer_.get(), magic, std::min(peeked, sizeof(magic)));
    end_ = peeked;
    stats_.bytes = peeked;
    if (peeked < sizeof(magic)) eof_ = true;
  }
  final_status_ = CarmenStatus::kOk;
  return CarmenStatus::kOk;
}

bool CarmenLogReader::FillBzip2(char* out, std::size_t capacity, std::size_t* added) {
  *added = 0;
  while (bz_ != nullptr) {
    int bz_error = BZ_OK;
    const int got = BZ2_bzRead(&bz_error, bz_, out, static_cast<int>(capacity));
    if (bz_error == BZ_OK || bz_error == BZ_STREAM_END) {
      if (bz_error == BZ_STREAM_END) {
        ++bz_streams_;
        // A file may hold several streams back to back (pbzip2, cat a.bz2 b.bz2): carry
        // the bytes libbz2 read past this stream's end into the next one.
        std::array<char, kMaxUnusedBytes> unused_copy;
        void* unused = nullptr;
        int unused_bytes = 0;
        BZ2_bzReadGetUnused(&bz_error, bz_, &unused, &unused_bytes);
        if (bz_error != BZ_OK) unused_bytes = 0;
        unused_bytes = std::clamp(unused_bytes, 0, static_cast<int>(kMaxUnusedBytes));
        if (unused_bytes > 0) std::memcpy(unused_copy.data(), unused, unused_bytes);
        BZ2_bzReadClose(&bz_error, bz_);
        bz_ = nullptr;
        bool more = unused_bytes > 0;
        if (!more) {
          const int c = std::fgetc(file_);
          if (c == EOF) {
            if (std::ferror(file_)) {
              Fail(CarmenStatus::kReadFailed, "cannot read CARMEN log '%s': %s", path_.c_str(),
                   std::strerror(errno));
              return false;
            }
          } else {
            std::ungetc(c, file_);
            more = true;
          }
        }
        if (more) {
          bz_ = BZ2_bzReadOpen(&bz_error, file_, 0, 0, unused_copy.data(), unused_bytes);
          if (bz_error != BZ_OK || bz_ == nullptr) {
            bz_ = nullptr;
            Fail(CarmenStatus::kReadFailed, "cannot continue bzip2 decompression of '%s' (%d)",
                 path_.c_str(), bz_error);
            return false;
          }
        }
      }
      if (got > 0) {
        *added = static_cast<std::size_t>(got);
        return true;
      }
      continue;  // an empty read at a stream boundary: go on with the next stream
    }
    const auto decompressed = static_cast<unsigned long long>(stats_.bytes);
    switch (bz_error) {
      case BZ_UNEXPECTED_EOF:
        Fail(CarmenStatus::kTruncatedBzip2,
             "bzip2 stream of CARMEN log '%s' is truncated: the file ends before the "
             "stream's end marker (after %llu decompressed bytes, %llu lines)",
             path_.c_str(), decompressed, static_cast<unsigned long long>(stats_.lines));
        break;
      case BZ_DATA_ERROR_MAGIC:
        if (bz_streams_ > 0) {
          Fail(CarmenStatus::kCorruptBzip2,
               "CARMEN log '%s': the bytes after bzip2 stream %d are not bzip2 data "
               "(after %llu decompressed bytes)",
               path_.c_str(), bz_streams_, decompressed);
        } else {
          Fail(CarmenStatus::kCorruptBzip2,
               "CARMEN log '%s' starts with the bzip2 magic 'BZh' but is not bzip2 data",
               path_.c_str());
        }
        break;
      case BZ_DATA_ERROR:
        Fail(CarmenStatus::kCorruptBzip2,
             "bzip2 data of CARMEN log '%s' is corrupt (block or CRC error after %llu "
             "decompressed bytes)",
             path_.c_str(), decompressed);
        break;
      case BZ_MEM_ERROR:
        Fail(CarmenStatus::kReadFailed, "out of memory decompressing CARMEN log '%s'",
             path_.c_str());
        break;
      case BZ_IO_ERROR:
        Fail(CarmenStatus::kReadFailed, "cannot read CARMEN log '%s': %s", path_.c_str(),
             std::strerror(errno));
        break;
      default:
        Fail(CarmenStatus::kReadFailed, "bzip2 error %d reading CARMEN log '%s'", bz_error,
             path_.c_str());
        break;
    }
    return false;
  }
  return true;  // every stream has ended: *added == 0
}

bool CarmenLogReader::Fill(std::size_t* added) {
  char* out = buffer_.get() + end_;
  const std::size_t capacity = kBufferBytes - end_;
  LIMO_CHECK(capacity >= kMaxLineBytes);  // NextLine() refills only after making room
  if (compressed_) {
    if (!FillBzip2(out, capacity, added)) return false;
  } else {
    *added = std::fread(out, 1, capacity, file_);
    if (*added == 0 && std::ferror(file_)) {
      Fail(CarmenStatus::kReadFailed, "cannot read CARMEN log '%s': %s", path_.c_str(),
           std::strerror(errno));
      return false;
    }
  }
  end_ += *added;
  stats_.bytes += *added;
  if (*added == 0) eof_ = true;
  return true;
}

CarmenLogReader::LineStatus CarmenLogReader::NextLine(std::string_view* line) {
  char* const buffer = buffer_.get();
  std::size_t added = 0;
  for (;;) {
    const std::size_t pending = end_ - begin_;
    const char* start = buffer + begin_;
    const auto* newline = static_cast<const char*>(std::memchr(start, '\n', pending));
    if (discarding_) {
      if (newline != nullptr) {
        begin_ = static_cast<std::size_t>(newline - buffer) + 1;
        discarding_ = false;
        continue;
      }
      begin_ = end_ = 0;
      if (eof_) return LineStatus::kEnd;
      if (!Fill(&added)) return LineStatus::kError;
      continue;
    }
    if (newline != nullptr) {
      const auto length = static_cast<std::size_t>(newline - start);
      begin_ = static_cast<std::size_t>(newline - buffer) + 1;
      line_number_ = ++stats_.lines;
      if (length > kMaxLineBytes) {
        CountMalformed(CarmenMalformedReason::kLineTooLong);
        continue;
      }
      *line = std::string_view(start, length);
      return LineStatus::kLine;
    }
    if (pending > kMaxLineBytes) {
      line_number_ = ++stats_.lines;
      CountMalformed(CarmenMalformedReason::kLineTooLong);
      discarding_ = true;
      begin_ = end_ = 0;
      continue;
    }
    if (eof_) {
      if (pending == 0) return LineStatus::kEnd;
      *line = std::string_view(start, pending);  // the last line has no newline
      begin_ = end_;
      line_number_ = ++stats_.lines;
      return LineStatus::kLine;
    }
    if (begin_ > 0) {
      std::memmove(buffer, start, pending);
      begin_ = 0;
      end_ = pending;
    }
    if (!Fill(&added)) return LineStatus::kError;
  }
}

void CarmenLogReader::CountMalformed(CarmenMalformedReason reason) {
  ++stats_.malformed_lines;
  if (stats_.first_malformed.size() < CarmenLogStats::kMaxKeptMalformed) {
    stats_.first_malformed.push_back({.line_number = line_number_, .reason = reason});
  }
}

void CarmenLogReader::CountSkipped(std::string_view name) {
  ++stats_.skipped_lines;
  const std::size_t kept = std::min(name.size(), CarmenLogStats::SkippedType{}.name.size() - 1);
  const std::string_view key = name.substr(0, kept);
  for (auto& type : stats_.skipped_by_type) {
    if (std::string_view(type.name.data()) == key) {
      ++type.count;
      return;
    }
  }
  if (stats_.skipped_by_type.size() == CarmenLogStats::kMaxSkippedTypes) {
    ++stats_.skipped_untabled;
    return;
  }
  CarmenLogStats::SkippedType& type = stats_.skipped_by_type.emplace_back();
  std::memcpy(type.name.data(), key.data(), kept);
  type.name[kept] = '\0';
  type.count = 1;
}

int64_t CarmenLogReader::StampRecord(CarmenRecordType type, double label_s, int64_t stamp_ns) {
  if (!stats_.has_records) {
    stats_.has_records = true;
    stats_.first_timestamp_s = label_s;
    stats_.max_timestamp_s = label_s;
    first_stamp_ns_ = stamp_ns;
    clock_stamp_ns_ = stamp_ns;
  }
  if (stamp_ns < clock_stamp_ns_) {
    ++stats_.records_behind_clock;
    stats_.max_behind_clock_s =
        std::max(stats_.max_behind_clock_s, static_cast<double>(clock_stamp_ns_ - stamp_ns) * 1e-9);
  } else {
    clock_stamp_ns_ = stamp_ns;
    stats_.max_timestamp_s = std::max(stats_.max_timestamp_s, label_s);
  }
  stats_.last_timestamp_s = label_s;
  bool& has_last = type == CarmenRecordType::kLaser ? has_laser_stamp_ : has_odom_stamp_;
  int64_t& last = type == CarmenRecordType::kLaser ? last_laser_stamp_ns_ : last_odom_stamp_ns_;
  uint64_t& steps =
      type == CarmenRecordType::kLaser ? stats_.laser_backward_steps : stats_.odom_backward_steps;
  double& max_step =
      type == CarmenRecordType::kLaser ? stats_.laser_max_backward_s : stats_.odom_max_backward_s;
  if (has_last && stamp_ns < last) {
    ++steps;
    max_step = std::max(max_step, static_cast<double>(last - stamp_ns) * 1e-9);
  }
  has_last = true;
  last = stamp_ns;
  return clock_stamp_ns_ - first_stamp_ns_;
}

CarmenLogReader::ParseResult CarmenLogReader::ParseLine(std::string_view line,
                                                        CarmenRecord* record) {
  LineParser parser(line);
  std::string_view name;
  if (!parser.Field(&name) || name[0] == '#') {
    ++stats_.comment_or_blank_lines;
    return ParseResult::kSkipped;
  }
  if (!IsMessageName(name)) {
    CountMalformed(CarmenMalformedReason::kBadMessageName);
    return ParseResult::kSkipped;
  }
  double label_s = 0.0;
  int64_t stamp_ns = 0;
  CarmenRecordType type = CarmenRecordType::kLaser;
  bool ok = false;
  if (name == "FLASER") {
    ok = ParseFlaser(parser, options_, &record->laser, &label_s, &stamp_ns);
  } else if (name == "ROBOTLASER1") {
    ok = ParseRobotLaser1(parser, options_, &record->laser, &label_s, &stamp_ns);
  } else if (name == "ODOM") {
    type = CarmenRecordType::kOdometry;
    ok = ParseOdom(parser, &record->odometry, &label_s, &stamp_ns);
  } else {
    CountSkipped(name);
    return ParseResult::kSkipped;
  }
  if (!ok) {
    CountMalformed(parser.reason());
    return ParseResult::kSkipped;
  }

  const int64_t time_ns = StampRecord(type, label_s, stamp_ns);
  record->type = type;
  record->time_ns = time_ns;
  record->label_time_s = label_s;
  record->line_number = line_number_;
  if (type == CarmenRecordType::kOdometry) {
    record->odometry.time_ns = time_ns;
    ++stats_.odom_lines;
    return ParseResult::kRecord;
  }
  core::LaserScan& scan = record->laser.scan;
  for (core::LaserBeam& beam : scan.beams) beam.time_ns = time_ns;
  scan.start_time_ns = time_ns;
  scan.end_time_ns = time_ns;
  scan.sequence = laser_sequence_++;
  scan.frequency_hz = 0.0f;
  scan.label_time_s = label_s;
  ++stats_.laser_lines;
  if (record->laser.format == CarmenLaserFormat::kFlaser) {
    ++stats_.flaser_lines;
  } else {
    ++stats_.robotlaser1_lines;
  }
  stats_.no_return_beams += record->laser.no_return_beams;
  return ParseResult::kRecord;
}

CarmenStatus CarmenLogReader::Next(CarmenRecord* record) {
  if (final_status_ != CarmenStatus::kOk) return final_status_;
  for (;;) {
    std::string_view line;
    switch (NextLine(&line)) {
      case LineStatus::kEnd:
        final_status_ = CarmenStatus::kEndOfLog;
        return final_status_;
      case LineStatus::kError:
        return final_status_;
      case LineStatus::kLine:
        break;
    }
    if (ParseLine(line, record) == ParseResult::kRecord) return CarmenStatus::kOk;
  }
}

}  // namespace sim
