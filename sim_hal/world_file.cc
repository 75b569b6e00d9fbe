#include "sim_hal/world_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <numbers>
#include <system_error>

namespace sim {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;
constexpr std::size_t kMaxFields = 8;

bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

// Splits `line` at blanks into at most kMaxFields + 1 fields (one more than any statement
// takes, so that too many fields are detected); returns the count (capped).
std::size_t Split(std::string_view line, std::array<std::string_view, kMaxFields + 1>* fields) {
  std::size_t count = 0;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && IsBlank(line[i])) ++i;
    if (i >= line.size()) break;
    std::size_t j = i;
    while (j < line.size() && !IsBlank(line[j])) ++j;
    if (count < fields->size()) (*fields)[count] = line.substr(i, j - i);
    ++count;
    i = j;
  }
  return count;
}

bool ParseNumber(std::string_view text, double* value, std::string* why) {
  double v = 0.0;
  const char* begin = text.data();
  const char* end = text.data() + text.size();
  if (!text.empty() && text.front() == '+') ++begin;  // from_chars refuses a leading '+'
  const auto [ptr, ec] = std::from_chars(begin, end, v);
  if (ec == std::errc::result_out_of_range && ptr == end) {
    *why = "'" + std::string(text) + "' is out of range";
    return false;
  }
  if (ec != std::errc() || ptr != end || begin == end) {
    *why = "'" + std::string(text) + "' is not a number";
    return false;
  }
  if (!std::isfinite(v)) {
    *why = "'" + std::string(text) + "' is not finite";
    return false;
  }
  *value = v;
  return true;
}

struct Statement {
  std::string_view keyword;
  std::size_t numbers;
};

constexpr std::array<Statement, 6> kStatements = {{
    {"wall", 4},
    {"box", 5},
    {"circle", 3},
    {"start", 3},
    {"waypoint", 2},
    {"reflectivity", 1},
}};

}  // namespace

std::optional<WorldFile> ParseWorldText(std::string_view text, std::string_view name,
                                        std::string* error) {
  WorldFile out;
  double reflectivity = 0.8;
  int line_number = 0;
  std::size_t pos = 0;
  auto fail = [&](const std::string& what) {
    *error = std::string(name) + ":" + std::to_string(line_number) + ": " + what;
    return std::nullopt;
  };
  while (pos <= text.size()) {
    const std::size_t eol = std::min(text.find('\n', pos), text.size());
    std::string_view line = text.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_number;
    if (const std::size_t hash = line.find('#'); hash != std::string_view::npos) {
      line = line.substr(0, hash);
    }
    std::array<std::string_view, kMaxFields + 1> fields;
    const std::size_t count = Split(line, &fields);
    if (count == 0) {
      if (eol == text.size()) break;
      continue;
    }
    const Statement* statement = nullptr;
    for (const Statement& s : kStatements) {
      if (fields[0] == s.keyword) statement = &s;
    }
    if (statement == nullptr) {
      return fail("unknown keyword '" + std::string(fields[0]) +
                  "' (expected wall, box, circle, start, waypoint or reflectivity)");
    }
    if (count - 1 != statement->numbers) {
      return fail("'" + std::string(statement->keyword) + "' takes " +
                  std::to_string(statement->numbers) + " numbers, found " +
                  (count - 1 > kMaxFields ? "more than " + std::to_string(kMaxFields)
                                          : std::to_string(count - 1)));
    }
    std::array<double, kMaxFields> v{};
    for (std::size_t k = 0; k < statement->numbers; ++k) {
      std::string why;
      if (!ParseNumber(fields[k + 1], &v[k], &why)) return fail(why);
    }
    const std::string_view kw = statement->keyword;
    if (kw == "wall") {
      if (v[0] == v[2] && v[1] == v[3]) return fail("wall has zero length");
      out.world.AddSegment({{v[0], v[1]}, {v[2], v[3]}, reflectivity});
      ++out.walls;
    } else if (kw == "box") {
      if (v[2] <= 0.0 || v[3] <= 0.0) {
        return fail("box width and height must be positive, got " + std::string(fields[3]) + " x " +
                    std::string(fields[4]));
      }
      const double c = std::cos(v[4] * kDegToRad);
      const double s = std::sin(v[4] * kDegToRad);
      const double hw = 0.5 * v[2];
      const double hh = 0.5 * v[3];
      std::array<Vec2, 4> corners;
      const double dx[4] = {-hw, hw, hw, -hw};
      const double dy[4] = {-hh, -hh, hh, hh};
      for (int k = 0; k < 4; ++k) {
        corners[k] = {v[0] + c * dx[k] - s * dy[k], v[1] + s * dx[k] + c * dy[k]};
      }
      out.world.AddPolygon(corners, reflectivity);
      ++out.boxes;
    } else if (kw == "circle") {
      if (v[2] <= 0.0) return fail("circle radius must be positive, got " + std::string(fields[3]));
      std::array<Vec2, kWorldCircleSides> vertices;
      for (int k = 0; k < kWorldCircleSides; ++k) {
        const double a = 2.0 * std::numbers::pi * k / kWorldCircleSides;
        vertices[k] = {v[0] + v[2] * std::cos(a), v[1] + v[2] * std::sin(a)};
      }
      out.world.AddPolygon(vertices, reflectivity);
      ++out.circles;
    } else if (kw == "start") {
      if (out.has_start) return fail("a second 'start' line");
      out.start = {v[0], v[1], v[2] * kDegToRad};
      out.has_start = true;
    } else if (kw == "waypoint") {
      out.waypoints.push_back({v[0], v[1]});
    } else {  // reflectivity
      if (v[0] < 0.0 || v[0] > 1.0) {
        return fail("reflectivity must be in [0, 1], got " + std::string(fields[1]));
      }
      reflectivity = v[0];
    }
    if (eol == text.size()) break;
  }
  return out;
}

std::optional<WorldFile> LoadWorldFile(const std::string& path, std::string* error) {
  // O_NONBLOCK: a FIFO opens at once (and is then refused) instead of waiting for a writer.
  const int fd = open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    *error = path + ": " + std::strerror(errno);
    return std::nullopt;
  }
  std::string text;
  std::string failure;
  struct stat st {};
  if (fstat(fd, &st) != 0) {
    failure = path + ": " + std::strerror(errno);
  } else if (S_ISDIR(st.st_mode)) {
    failure = path + ": is a directory";
  } else if (!S_ISREG(st.st_mode)) {
    failure = path + " is not a regular file";
  } else if (static_cast<uint64_t>(st.st_size) > kMaxWorldFileBytes) {
    failure = path + ": larger than " + std::to_string(kMaxWorldFileBytes) + " bytes";
  } else {
    std::array<char, 4096> buffer;
    for (;;) {
      const ssize_t n = read(fd, buffer.data(), buffer.size());
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) {
        failure = path + ": read error: " + std::strerror(errno);
        break;
      }
      if (n == 0) break;
      text.append(buffer.data(), static_cast<std::size_t>(n));
      if (text.size() > kMaxWorldFileBytes) {  // it grew while read: never read without bound
        failure = path + ": larger than " + std::to_string(kMaxWorldFileBytes) + " bytes";
        break;
      }
    }
  }
  close(fd);
  if (!failure.empty()) {
    *error = failure;
    return std::nullopt;
  }
  if (text.find('\0') != std::string::npos) {
    *error = path + ": not a text file (contains NUL bytes)";
    return std::nullopt;
  }
  return ParseWorldText(text, path, error);
}

}  // namespace sim
